"""Plan files are checked before the first tick; each problem is one located line."""
from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from explore.errors import ConfigError
from planner import load_plan, load_subtree
from planner.plan import ConditionNode, IncludeNode, SequenceNode, SkillNode
from planner.testing import ScriptedLibrary
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

HEADER = """\
kind: plan
name: t
scene: box_edge_tilted
"""


def write(tmp_path: Path, body: str, name: str = "plan.yaml", header: str = HEADER) -> Path:
    p = tmp_path / name
    p.write_text(header + textwrap.dedent(body), encoding="utf-8")
    return p


def error_of(path: Path, library: ScriptedLibrary | None = None) -> str:
    with pytest.raises(ConfigError) as info:
        load_plan(path, library)
    msg = str(info.value)
    assert "\n" not in msg
    return msg


def assert_located(msg: str, path: Path, line: int, key: str) -> None:
    m = re.match(r"^(.+?):(\d+): '([^']+)': ", msg)
    assert m, msg
    assert m.group(1).endswith(path.name), msg
    assert int(m.group(2)) == line, msg
    assert m.group(3) == key, msg


def test_a_valid_plan_loads_into_nodes(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequence:
            memory: true
            children:
              - skill: approach
                params: {max_travel_m: 0.1}
              - condition: "n_contacts >= 1"
        """)
    plan = load_plan(p, ScriptedLibrary())
    assert isinstance(plan.tree, SequenceNode) and plan.tree.memory is True
    skill, cond = plan.tree.children
    assert isinstance(skill, SkillNode) and skill.skill == "approach"
    assert skill.params == {"max_travel_m": 0.1}
    assert skill.location.line == 8
    assert isinstance(cond, ConditionNode) and cond.expression.source == "n_contacts >= 1"
    assert plan.name == "t" and plan.robot == "iiwa" and plan.limits.max_sim_time_s == 300


def test_unknown_node_type_suggests_the_closest(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequnce:
            memory: true
            children: [{condition: "True"}]
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "sequnce")
    assert "'sequnce' is not a node type (did you mean 'sequence'?)" in msg


def test_unknown_skill_suggests_the_closest(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequence:
            memory: true
            children:
              - skill: aproach
        """)
    msg = error_of(p, ScriptedLibrary())
    assert_located(msg, p, 8, "skill")
    assert "unknown skill 'aproach' (did you mean 'approach'?)" in msg


def test_unknown_parameter_points_at_its_line(tmp_path):
    p = write(tmp_path, """\
        tree:
          skill: approach
          params:
            direction: [0, 0, -1]
            max_travle_m: 0.1
        """)
    msg = error_of(p, ScriptedLibrary())
    assert_located(msg, p, 8, "params.max_travle_m")
    assert "'max_travle_m' is not a parameter of 'approach' (did you mean 'max_travel_m'?)" in msg


def test_parameter_out_of_range_names_both_values(tmp_path):
    p = write(tmp_path, """\
        tree:
          skill: approach
          params: {max_travel_m: 5.0}
        """)
    msg = error_of(p, ScriptedLibrary())
    assert_located(msg, p, 6, "params.max_travel_m")
    assert "5 m is above the maximum 1 m" in msg


def test_parameter_of_the_wrong_type(tmp_path):
    p = write(tmp_path, """\
        tree:
          skill: discrete_edge_track
          params:
            sensors: tactile
        """)
    msg = error_of(p, ScriptedLibrary())
    assert_located(msg, p, 7, "params.sensors")
    assert "'tactile' is not a valid choice" in msg


def test_skill_force_limit_may_not_exceed_the_plans(tmp_path):
    p = write(tmp_path, """\
        limits: {force_limit_n: 15}
        tree:
          skill: approach
          params: {force_limit_n: 30}
        """)
    msg = error_of(p, ScriptedLibrary())
    assert_located(msg, p, 7, "params.force_limit_n")
    assert "force_limit_n 30 N exceeds the plan's limits.force_limit_n 15 N" in msg


def test_plan_force_limit_is_the_skills_default(tmp_path):
    from planner import bind_skills

    p = write(tmp_path, """\
        limits: {force_limit_n: 15}
        tree: {skill: approach}
        """)
    lib = ScriptedLibrary()
    bound = bind_skills(load_plan(p), lib)
    (params,) = bound.values()
    assert params["force_limit_n"] == 15
    assert params["max_travel_m"] == 0.15  # default filled in by the library


def test_expression_syntax_error(tmp_path):
    p = write(tmp_path, """\
        tree:
          condition: "scores.z_local >="
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "condition")
    assert "invalid condition 'scores.z_local >='" in msg


def test_expression_unknown_name(tmp_path):
    p = write(tmp_path, """\
        blackboard: {z_threshold: 8}
        tree:
          condition: "n_contact >= 2 and scores.z_local >= z_treshold"
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "condition")
    assert "unknown name 'n_contact'" in msg and "(did you mean 'n_contacts'?)" in msg


def test_expression_unknown_score_field(tmp_path):
    p = write(tmp_path, """\
        tree:
          condition: "scores.z_locl >= 8"
        """)
    msg = error_of(p)
    assert "'scores' has no field 'z_locl'" in msg and "(did you mean 'z_local'?)" in msg


def test_expression_disallowed_syntax(tmp_path):
    p = write(tmp_path, """\
        tree:
          condition: "__import__('os').system('true')"
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "condition")
    assert "cannot call '__import__('os').system'" in msg
    assert "(expected one of: abs, all, any, atan2, bool, clip, cos, degrees, float, int, len, list, ...)" in msg


def test_set_keys_are_expression_names(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequence:
            memory: true
            children:
              - set: {rounds: 0}
              - set: {rounds: "rounds + 1"}
              - condition: "rounds >= 1"
        """)
    plan = load_plan(p)
    assert "rounds" in plan.variables


def test_set_cannot_overwrite_a_builtin(tmp_path):
    p = write(tmp_path, """\
        tree:
          set: {n_contacts: 3}
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "set.n_contacts")
    assert "built-in name" in msg


def test_missing_memory_on_a_composite(tmp_path):
    p = write(tmp_path, """\
        tree:
          selector:
            children:
              - condition: "True"
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "selector.memory")
    assert "required key is missing: write 'memory: true'" in msg


def test_memory_must_be_a_boolean(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequence:
            memory: 1
            children: [{condition: "True"}]
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "sequence.memory")


def test_bad_decorator_argument(tmp_path):
    p = write(tmp_path, """\
        tree:
          retry:
            attempts: 0
            child: {condition: "True"}
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "retry.attempts")
    assert "greater than or equal to 1" in msg


def test_decorator_child_must_be_under_child(tmp_path):
    p = write(tmp_path, """\
        tree:
          inverter:
            condition: "True"
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "inverter.condition")
    assert "takes its node under 'child:'" in msg


def test_misspelt_sibling_key(tmp_path):
    p = write(tmp_path, """\
        tree:
          skill: approach
          parms: {max_travel_m: 0.1}
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "parms")
    assert "(did you mean 'params'?)" in msg


def test_body_key_written_beside_the_type_gets_an_indent_hint(tmp_path):
    p = write(tmp_path, """\
        tree:
          sequence:
          memory: true
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "memory")
    assert "indent it under 'sequence:'" in msg


def test_two_node_types_in_one_mapping(tmp_path):
    p = write(tmp_path, """\
        tree:
          skill: approach
          condition: "True"
        """)
    msg = error_of(p)
    assert_located(msg, p, 6, "condition")
    assert "exactly one type" in msg


def test_unknown_header_key(tmp_path):
    p = write(tmp_path, """\
        limts: {max_sim_time_s: 10}
        tree: {condition: "True"}
        """)
    msg = error_of(p)
    assert_located(msg, p, 4, "limts")
    assert "(did you mean 'limits'?)" in msg


def test_include_cycle(tmp_path):
    sub = "kind: subtree\n"
    (tmp_path / "a.yaml").write_text(sub + "tree:\n  include: b.yaml\n", encoding="utf-8")
    (tmp_path / "b.yaml").write_text(sub + "tree:\n  sequence:\n    memory: false\n"
                                     "    children:\n      - include: a\n", encoding="utf-8")
    p = write(tmp_path, """\
        tree:
          include: a.yaml
        """)
    msg = error_of(p)
    assert re.match(r"^.*b\.yaml:6: 'include': include cycle: a\.yaml -> b\.yaml -> a\.yaml$", msg), msg


def test_include_self_cycle(tmp_path):
    p = write(tmp_path, """\
        tree:
          include: plan.yaml
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "include")
    assert "include cycle: plan.yaml -> plan.yaml" in msg


def test_include_unknown_subtree(tmp_path):
    p = write(tmp_path, """\
        tree:
          include: align_ft
        """)
    msg = error_of(p)
    assert_located(msg, p, 5, "include")
    assert "unknown subtree 'align_ft' (did you mean 'align_fts'?)" in msg


def test_error_inside_an_included_file_names_that_file(tmp_path):
    (tmp_path / "sub.yaml").write_text("kind: subtree\ntree:\n  condition: \"n_tss > 1\"\n",
                                       encoding="utf-8")
    p = write(tmp_path, """\
        tree:
          include: sub
        """)
    msg = error_of(p)
    assert_located(msg, tmp_path / "sub.yaml", 3, "condition")
    assert "unknown name 'n_tss' in expression 'n_tss > 1' (did you mean 'n_ts'?)" in msg


def test_subtree_blackboard_defaults_reach_the_plan(tmp_path):
    (tmp_path / "sub.yaml").write_text(
        "kind: subtree\nblackboard: {thr: 5, other: 1}\ntree:\n  condition: \"scores.z_local >= thr\"\n",
        encoding="utf-8")
    p = write(tmp_path, """\
        blackboard: {thr: 7}
        tree:
          include: sub
        """)
    plan = load_plan(p)
    assert plan.blackboard == {"thr": 7, "other": 1}  # the plan's own value wins
    assert isinstance(plan.tree, IncludeNode) and plan.includes == (tmp_path / "sub.yaml",)
    assert load_subtree(tmp_path / "sub.yaml").variables == {"thr", "other"}


def test_a_subtree_is_not_a_plan(tmp_path):
    p = tmp_path / "sub.yaml"
    p.write_text("kind: subtree\ntree: {condition: \"True\"}\n", encoding="utf-8")
    msg = error_of(p)
    assert_located(msg, p, 1, "kind")
    assert "this file is a subtree" in msg


def test_unknown_shipped_plan_name():
    with pytest.raises(ConfigError, match=r"unknown plan 'edge_discrte' \(did you mean 'edge_discrete'\?\)"):
        load_plan("edge_discrte")


def _tap_plan(tmp_path: Path, skills_line: str, params: str = "{point: [0.5, 0.0, 0.3]}") -> Path:
    return write(tmp_path, f"""\
        {skills_line}
        tree:
          skill: tap_twice
          params: {params}
        """)


def test_a_plan_brings_its_own_skill_files(tmp_path):
    """``skills:`` files/folders (relative to the plan) join the built-in library for this plan
    only: their parameters are bound like built-in ones, a missing file is a located error."""
    from skills.library import SkillLibrary

    example = Path(__file__).resolve().parents[2] / "examples" / "skills"
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "tap_twice.yaml").write_text((example / "tap_twice.yaml").read_text())
    library = SkillLibrary.default()
    plan = load_plan(_tap_plan(tmp_path, "skills: [mine]"), library)
    assert plan.skill_files == ((tmp_path / "mine").resolve(),)
    assert "tap_twice" not in library  # the shared library is not changed
    msg = error_of(_tap_plan(tmp_path, "skills: [mine/tap_twice.yaml]", "{point: [0, 0, 0], taps: 0}"), library)
    assert "below the minimum 1" in msg and "taps" in msg
    msg = error_of(_tap_plan(tmp_path, "skills: [mine, nowhere.yaml]"), library)
    assert_located(msg, tmp_path / "plan.yaml", 4, "skills[1]")
    assert "'nowhere.yaml' not found" in msg
    msg = error_of(_tap_plan(tmp_path, "skills: []"), library)
    assert "unknown skill 'tap_twice'" in msg
    # a skill file may not redefine a built-in skill
    (tmp_path / "dup.yaml").write_text((example / "tap_twice.yaml").read_text().replace(
        "name: tap_twice", "name: approach"))
    msg = error_of(_tap_plan(tmp_path, "skills: [dup.yaml]"), library)
    assert "skill 'approach' is already defined" in msg


def test_check_plan_collects_every_problem_in_file_order(tmp_path):
    """Header keys, each broken node, each unknown expression name and each bad skill leaf are
    separate problems; load_plan raises the first (a ConfigErrors holding all of them)."""
    from explore.config import ConfigErrors
    from planner.plan import check_plan
    from skills.library import SkillLibrary

    path = tmp_path / "many.yaml"
    path.write_text(textwrap.dedent("""\
        kind: plan
        scene: default
        seed: -1
        limits: {max_sim_time_s: 0}
        blackboard: {z: 1.0}
        tree:
          sequence:
            memory: true
            children:
              - repeat: {count: 0, child: {condition: "z > 0"}}
              - condition: "zz > 0"
              - skill: aproach
              - skill: approach
                params: {force_n: 100}
              - set: {_hidden: 1}
        """))
    plan, problems = check_plan(path, SkillLibrary.default())
    assert plan is None  # the header is unusable
    lines = [(e.location.line, e.location.key) for e in problems]
    assert lines[:2] == [(3, "seed"), (4, "limits.max_sim_time_s")]
    assert {10, 12, 14, 15} <= {line for line, _ in lines}  # repeat, aproach, force_n, _hidden
    with pytest.raises(ConfigErrors) as info:
        load_plan(path, SkillLibrary.default())
    assert str(info.value).startswith(f"{path}:3: 'seed'") or ":3: 'seed'" in str(info.value)
    assert len(info.value.problems) == len(problems)
    # with a usable header, the expression names are checked too
    path.write_text(path.read_text().replace("seed: -1\nlimits: {max_sim_time_s: 0}\n", ""))
    plan, problems = check_plan(path, SkillLibrary.default())
    keys = [e.location.key for e in problems]
    assert plan is not None and any("'zz'" in str(e) and "did you mean 'z'" in str(e) for e in problems), keys
    assert sum(1 for e in problems if e.location.line == 8) == 1  # the repeat (its child is fine)
