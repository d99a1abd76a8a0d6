"""Safe expressions: whitelisted at load time, evaluated over the documented namespace."""
from __future__ import annotations

import pytest

from explore.errors import ConfigError
from planner.expressions import (
    BUILTIN_NAMES,
    ExpressionError,
    make_namespace,
    parse_expression,
)
from planner.testing import make_contact
from skills.base import ShapeEstimate
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)


def ns(**variables):
    est = ShapeEstimate(
        contacts=[make_contact("TS"), make_contact("FTS"), make_contact("FTS")],
        edges=[{"start": [0, 0, 0], "end": [1, 0, 0]}],
        corners=[[1.0, 0.0, 0.0]],
        values={"radius_m": 0.03, "items": 7},
    )
    return make_namespace(est, {"z_local": 9.0, "xy_local": 4.0},
                          {"name": "approach", "status": "SUCCESS"}, 12.5, variables)


@pytest.mark.parametrize("source, expected", [
    ("n_contacts == 3 and n_ts == 1 and n_fts == 2", True),
    ("n_edges + n_corners", 2),
    ("scores.z_local >= 8", True),
    ("scores['xy_local'] < 5", True),
    ("scores.z_2point is None", True),
    ("scores.z_2point is not None and scores.z_2point > 1", False),
    ("values.radius_m * 2", 0.06),
    ("values.unknown_estimate is None", True),       # open record: missing names read None
    ("values.items", 7),                              # a value, never dict.items
    ("last_skill.status == 'SUCCESS' and last_skill.failure is None", True),
    ("time_s > 10", True),
    ("abs(-2) + min(1, 2) + max(3, 4) + len(values)", 9),
    ("thr - 1 if thr > 5 else 0", 7),
    ("not (n_ts > 1) or time_s < 0", True),
    ("'TS' in 'FTS'", True),
    ("limits.z", 3),                                  # a dict variable reads by attribute
])
def test_evaluation(source, expected):
    expr = parse_expression(source)
    expr.check_names(set(BUILTIN_NAMES) | {"thr", "limits"})
    value = expr.evaluate(ns(thr=8, limits={"z": 3}))
    assert value == pytest.approx(expected) if isinstance(expected, float) else value == expected


@pytest.mark.parametrize("source, reason", [
    ("lambda: 1", "lambda is not allowed"),
    ("[c for c in values]", "a comprehension is not allowed"),
    ("(x := 3)", "':=' is not allowed"),
    ("values.__class__", "private attribute '__class__'"),
    ("open('f')", "cannot call 'open'"),
    ("min", "'min' must be called"),
    ("max(1, default=2)", "keyword arguments"),
    ("1 | 2", "'|' is not allowed"),
    ("[1, 2]", "a list literal is not allowed"),
    ("f'{n_ts}'", "an f-string is not allowed"),
    ("n_ts >", "invalid expression"),
    ("   ", "is empty"),
    ("last_skill.state", "'last_skill' has no field 'state' in expression 'last_skill.state' (did you mean 'status'?)"),
])
def test_rejected_at_parse_time(source, reason):
    with pytest.raises(ConfigError, match=None) as info:
        parse_expression(source)
    assert reason in str(info.value)


def test_non_string_expression_hints_quoting():
    with pytest.raises(ConfigError, match=r'must be a string, got int \(quote it: "3"\)'):
        parse_expression(3)


def test_unknown_name_suggests_the_closest():
    expr = parse_expression("n_contact > 1")
    with pytest.raises(ConfigError, match=r"unknown name 'n_contact'.*\(did you mean 'n_contacts'\?\)"):
        expr.check_names(BUILTIN_NAMES)


def test_runtime_errors_are_expression_errors():
    expr = parse_expression("scores.z_2point >= 8")   # None >= 8
    with pytest.raises(ExpressionError, match="TypeError"):
        expr.evaluate(ns())


def test_huge_powers_are_refused():
    with pytest.raises(ExpressionError):
        parse_expression("10 ** 10 ** 10").evaluate(ns())


def test_namespace_without_an_estimate():
    space = make_namespace(None, None, None, 0.0)
    assert set(space) == set(BUILTIN_NAMES)
    assert space["n_contacts"] == 0 and space["scores"]["z_local"] is None
    assert space["last_skill"].name is None
