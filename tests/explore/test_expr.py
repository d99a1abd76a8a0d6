"""The one expression core: whitelist, name check, located errors, shared by skills and plans."""
from __future__ import annotations

import pytest

from explore.errors import ConfigError, ExploreError, Location
from explore.expr import FUNCTIONS, Expression, ExpressionError
from explore.profile import Profile, ProfileError
from explore.recognize.features import FeatureError, FeatureKind, TactileFeature
from planner.expressions import make_namespace, parse_expression
from skills.expr import Expression as SkillExpression
from skills.expr import resolve

WHERE = Location(file="skills/library/poke.yaml", line=12, key="when")


def test_an_unknown_name_is_a_located_explore_error_with_did_you_mean():
    expr = Expression("depth_m * 2 > force_nn", WHERE)
    with pytest.raises(ExpressionError) as info:
        expr.check_names({"depth_m", "force_n"})
    err = info.value
    assert isinstance(err, ExploreError) and isinstance(err, ConfigError) and isinstance(err, ValueError)
    assert err.location == WHERE
    assert str(err) == ("skills/library/poke.yaml:12: 'when': unknown name 'force_nn' in expression "
                        "'depth_m * 2 > force_nn' (did you mean 'force_n'?)")


@pytest.mark.parametrize("compound", [False, True])
def test_a_function_outside_the_whitelist_is_refused_at_parse_time(compound):
    with pytest.raises(ExpressionError, match=r"poke\.yaml:12: 'when': cannot call 'open'"):
        Expression("open('f')", WHERE, compound=compound)
    with pytest.raises(ExpressionError, match="cannot call 'x.upper'"):   # no method calls
        Expression("x.upper()", WHERE, compound=compound)


def test_the_dialects_differ_only_in_compound_syntax():
    assert Expression("[c for c in xs if c > 1]", compound=True).evaluate({"xs": [1, 2, 3]}) == [2, 3]
    with pytest.raises(ExpressionError, match="a comprehension is not allowed"):
        Expression("[c for c in xs if c > 1]")
    for compound in (False, True):
        with pytest.raises(ExpressionError, match="'|' is not allowed"):
            Expression("a | b", compound=compound)


def test_a_failure_while_evaluating_is_located_too():
    with pytest.raises(ExpressionError) as info:
        Expression("x >= 8", WHERE).evaluate({"x": None})
    assert str(info.value).startswith("skills/library/poke.yaml:12: 'when': cannot evaluate 'x >= 8': TypeError")


def test_skills_and_plans_share_the_whitelist():
    # every core function is callable through both public entry points, with the same result
    source = "round(sqrt(16) + clip(7, 0, 2) + degrees(radians(90)) + sum(range(4)) + abs(-pi), 3)"
    assert resolve("$" + source, {}) == pytest.approx(105.142)                  # 4 + 2 + 90 + 6 + 3.142
    assert parse_expression(source).evaluate(make_namespace(None, None, None, 0.0)) == pytest.approx(105.142)
    for name in FUNCTIONS:
        SkillExpression(f"{name}(x)")
        parse_expression(f"{name}(x)", what="condition")
    for parse in (SkillExpression, parse_expression):
        with pytest.raises(ExpressionError, match="cannot call 'eval'"):
            parse("eval('1')")


def test_the_skill_helpers_add_to_the_core_and_never_replace_it():
    assert SkillExpression("len(grid_points(g))").evaluate({"g": {"n": [2, 3]}}) == 6
    with pytest.raises(ExpressionError, match="cannot call 'grid_points'"):
        parse_expression("len(grid_points(g))")
    with pytest.raises(ValueError, match="would replace"):
        Expression("abs(x)", helpers={"abs": abs})


def test_profile_and_feature_errors_are_explore_errors():
    with pytest.raises(ProfileError) as p_info:
        Profile.polygon([[0.0, 0.0], [1.0, 0.0]])
    with pytest.raises(FeatureError) as f_info:
        TactileFeature(FeatureKind.EDGE, 0.0, 0.0, 0.0)
    for err in (p_info.value, f_info.value):
        assert isinstance(err, ExploreError) and isinstance(err, ValueError)
