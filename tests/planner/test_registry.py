"""Registered behaviours as plan leaves, and skill leaves with ``params_from``."""
from __future__ import annotations

import textwrap
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Access, Status

from explore.config import StrictModel
from explore.errors import ConfigError
from planner import build_tree, load_plan, read_blackboard
from planner.display import render_unicode
from planner.registry import BehaviourContext, behaviour_types, get_behaviour, register_behaviour
from planner.testing import FakeClock, ScriptedLibrary, ScriptedRun, make_contact, make_context
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

R, S, F = Status.RUNNING, Status.SUCCESS, Status.FAILURE


class _NextPointParams(StrictModel):
    z: float = 0.25
    budget: int = 3


class _NextPoint(py_trees.behaviour.Behaviour):
    """Writes palpation parameters for the next touch until the budget is spent."""

    def __init__(self, name: str, params: _NextPointParams, ctx: BehaviourContext) -> None:
        super().__init__(name=name)
        self.params, self.ctx = params, ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        self.bb.register_key(key="touch", access=Access.WRITE)
        self.bb.register_key(key="touches_left", access=Access.WRITE)
        self.issued = 0

    def update(self) -> Status:
        n = len(self.ctx.skill_ctx.estimate.contacts)
        if self.issued >= self.params.budget:
            self.ctx.report["recognition"] = {"touches": self.issued, "contacts": n}
            return Status.FAILURE
        self.issued += 1
        self.bb.touch = {"points": [[0.5, 0.01 * self.issued, self.params.z]]}
        self.bb.touches_left = self.params.budget - self.issued
        return Status.SUCCESS


@register_behaviour("next_point_test", params=_NextPointParams, writes=("touch", "touches_left"))
def _make_next_point(name: str, params: _NextPointParams, ctx: BehaviourContext):
    """test behaviour: the next palpation point"""
    return _NextPoint(name, params, ctx)


def _plan(tmp_path: Path, tree_yaml: str, blackboard: str = "") -> Path:
    text = "kind: plan\nscene: box_edge_tilted\n" + blackboard + "tree:\n" + textwrap.indent(
        textwrap.dedent(tree_yaml), "  ")
    p = tmp_path / "plan.yaml"
    p.write_text(text, encoding="utf-8")
    return p


LOOP = """\
    repeat:
      count: 5
      child:
        sequence:
          memory: true
          children:
            - behaviour: next_point_test
              name: choose the next touch
              params: {budget: 2}
            - skill: palpate
              params_from: touch
              params: {force_n: 3.0}
    """


def test_registered_behaviour_drives_a_skill_through_params_from(tmp_path):
    lib = ScriptedLibrary()
    lib.script("palpate", ScriptedRun((R.value, S.value), contacts=[make_contact("TS")]),
               ScriptedRun((R.value, S.value), contacts=[make_contact("FTS")]))
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    report: dict = {}
    tree = build_tree(load_plan(_plan(tmp_path, LOOP), lib), lib, lambda: ctx, clock,
                      time_limit=False, report=report)
    statuses = []
    for _ in range(12):
        tree.tick()
        statuses.append(tree.root.status)
        clock.advance()
        if tree.root.status != R:
            break
    # two touches (each: behaviour SUCCESS + palpate RUNNING, then palpate SUCCESS), then the
    # budget is spent and the repeat fails
    assert statuses == [R, R, R, R, F]
    touched = [s.params for s in lib.created]
    assert [t["points"] for t in touched] == [[[0.5, 0.01, 0.25]], [[0.5, 0.02, 0.25]]]
    assert all(t["force_n"] == 3.0 for t in touched)           # the leaf's own parameter stays
    assert touched[0]["depart_m"] == 0.01                      # defaults filled by bind
    assert report["recognition"] == {"touches": 2, "contacts": 2}
    assert read_blackboard()["touches_left"] == 0


def test_a_bad_dynamic_parameter_fails_the_leaf_with_the_reason(tmp_path):
    lib = ScriptedLibrary()
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    p = _plan(tmp_path, """\
        skill: palpate
        params_from: touch
        """, blackboard="blackboard: {touch: {points: [[0.5, 0.0, 0.2]], force_n: -1.0}}\n")
    tree = build_tree(load_plan(p, lib), lib, lambda: ctx, clock, time_limit=False)
    tree.tick()
    assert tree.root.status == F
    assert "force_n" in tree.root.feedback_message
    assert lib.created and not lib.created[0].started        # the skill never started
    assert read_blackboard()["last_skill"]["status"] == "FAILURE"


def test_dynamic_force_limit_may_not_exceed_the_plan(tmp_path):
    lib = ScriptedLibrary()
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    p = _plan(tmp_path, """\
        skill: palpate
        params_from: touch
        """, blackboard="limits: {force_limit_n: 10}\n"
                        "blackboard: {touch: {points: [[0.5, 0.0, 0.2]], force_limit_n: 30}}\n")
    tree = build_tree(load_plan(p, lib), lib, lambda: ctx, clock, time_limit=False)
    tree.tick()
    assert tree.root.status == F
    assert "exceeds" in tree.root.feedback_message


@pytest.mark.parametrize("tree_yaml, blackboard, message, line", [
    ("behaviour: next_point_tset\n", "", "did you mean 'next_point_test'", 4),
    ("behaviour: next_point_test\nparams: {budgt: 2}\n", "", "'params.budgt'", 5),
    ("behaviour: next_point_test\nparams: {budget: many}\n", "", "'params.budget'", 5),
    ("behaviour: next_point_test\nparams: [1]\n", "", "params must be a mapping", 5),
    ("behaviour: next_point_test\nfoo: 1\n", "", "'foo' is not a key of a 'behaviour' node", 5),
    ("skill: palpate\nparams_from: tuoch\n", "blackboard: {touch: null}\n",
     "unknown variable 'tuoch' (declare it in 'blackboard:' or let a behaviour write it) "
     "(did you mean 'touch'?)", 6),
    ("skill: palpate\nparams_from: touch\nparams: {forse_n: 3}\n", "blackboard: {touch: null}\n",
     "'forse_n' is not a parameter of 'palpate'", 7),
    ("skill: palpate\nparams_from: 3\n", "", "must be a plain identifier", 5),
])
def test_plan_errors_name_file_line_and_key(tmp_path, tree_yaml, blackboard, message, line):
    p = _plan(tmp_path, tree_yaml, blackboard)
    with pytest.raises(ConfigError) as err:
        load_plan(p, ScriptedLibrary())
    assert message in str(err.value)
    assert f"plan.yaml:{line}" in str(err.value)


def test_conditions_may_read_what_a_behaviour_writes_and_the_tree_renders(tmp_path):
    p = _plan(tmp_path, """\
        sequence:
          memory: true
          children:
            - behaviour: next_point_test
            - condition: "touches_left == 2"
        """)
    plan = load_plan(p, ScriptedLibrary())
    assert {"touch", "touches_left"} <= plan.variables
    text = render_unicode(plan)
    assert "behaviour next_point_test" in text
    lib = ScriptedLibrary()
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    tree = build_tree(plan, lib, lambda: ctx, clock, time_limit=False)
    tree.tick()
    assert tree.root.status == S


def test_registry_refuses_conflicts_and_bad_declarations():
    assert "next_point_test" in behaviour_types()
    assert get_behaviour("next_point_test").writes == ("touch", "touches_left")
    assert "test behaviour" in get_behaviour("next_point_test").description
    with pytest.raises(ValueError, match="already registered"):
        register_behaviour("next_point_test", params=_NextPointParams)(lambda n, p, c: None)
    with pytest.raises(TypeError):
        register_behaviour("x_test", params=dict)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        register_behaviour("x_test", params=_NextPointParams, writes=("_hidden",))
    with pytest.raises(ConfigError, match="did you mean 'next_point_test'"):
        get_behaviour("next_point_tes")
