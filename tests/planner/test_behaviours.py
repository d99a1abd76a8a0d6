"""Trees of scripted skills: status sequences per tick, sim-time timeouts, halting, blackboard."""
from __future__ import annotations

import textwrap
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status

from explore.errors import IKError
from explore.haptic.fusion import AlignmentTracker
from planner import build_tree, halt_tree, load_plan, read_blackboard, skill_leaves
from planner.behaviours import SkillLeaf
from planner.testing import (
    FakeClock,
    ScriptedLibrary,
    ScriptedRun,
    ScriptedSkill,
    make_contact,
    make_context,
)
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

R, S, F = Status.RUNNING, Status.SUCCESS, Status.FAILURE


def make_tree(tmp_path: Path, tree_yaml: str, lib: ScriptedLibrary, clock: FakeClock,
              ctx=None, blackboard: str = ""):
    text = "kind: plan\nscene: box_edge_tilted\n" + blackboard + "tree:\n" + textwrap.indent(
        textwrap.dedent(tree_yaml), "  ")
    p = tmp_path / "plan.yaml"
    p.write_text(text, encoding="utf-8")
    ctx = ctx or make_context(clock)
    tree = build_tree(load_plan(p, lib), lib, lambda: ctx, clock, time_limit=False)
    return tree, ctx


def run(tree, clock: FakeClock, n: int) -> list[Status]:
    """Tick ``n`` times (the clock advances after each tick); the root status per tick."""
    out = []
    for _ in range(n):
        tree.tick()
        out.append(tree.root.status)
        clock.advance()
    return out


def test_sequence_with_retry_status_per_tick(tmp_path):
    lib = ScriptedLibrary()
    lib.script("approach", ScriptedRun((R.value, S.value), contacts=[make_contact("FTS")]))
    lib.script("discrete_edge_track",
               ScriptedRun((F.value,)),
               ScriptedRun((R.value, S.value), contacts=[make_contact("TS")]))
    clock = FakeClock(step_s=0.01)
    tree, _ = make_tree(tmp_path, """\
        sequence:
          memory: true
          children:
            - skill: approach
            - retry:
                attempts: 2
                child: {skill: discrete_edge_track}
            - condition: "n_contacts >= 2"
        """, lib, clock)
    # tick 1: approach RUNNING                                         -> RUNNING
    # tick 2: approach SUCCESS, track #1 FAILURE, retry absorbs it     -> RUNNING
    # tick 3: track #2 (a fresh runner) RUNNING                        -> RUNNING
    # tick 4: track #2 SUCCESS, condition n_contacts >= 2 SUCCESS      -> SUCCESS
    assert run(tree, clock, 4) == [R, R, R, S]
    assert lib.executed() == ["approach", "discrete_edge_track", "discrete_edge_track"]
    assert [s.events for s in lib.created] == [
        ["start", "tick:RUNNING", "tick:SUCCESS"],
        ["start", "tick:FAILURE"],
        ["start", "tick:RUNNING", "tick:SUCCESS"],
    ]
    assert all(not s.halted for s in lib.created)


def test_sim_time_timeout_halts_the_skill(tmp_path):
    lib = ScriptedLibrary().script("continuous_edge_follow", ScriptedRun.forever())
    clock = FakeClock(step_s=0.25)
    tree, _ = make_tree(tmp_path, """\
        timeout:
          sim_time_s: 1.0
          child: {skill: continuous_edge_follow}
        """, lib, clock)
    # t = 0, 0.25, 0.5, 0.75: the skill runs                          -> RUNNING x4
    # t = 1.0: 1.0 s of simulation time elapsed, the skill is halted  -> FAILURE
    assert run(tree, clock, 5) == [R, R, R, R, F]
    (skill,) = lib.created
    assert skill.halts == 1 and skill.ticks == 5
    assert read_blackboard()["last_skill"]["status"] == "HALTED"


def test_sim_time_timeout_ignores_the_wall_clock(tmp_path):
    lib = ScriptedLibrary().script("continuous_edge_follow", ScriptedRun.forever())
    clock = FakeClock(step_s=100.0)
    tree, _ = make_tree(tmp_path, """\
        timeout: {sim_time_s: 1000, child: {skill: continuous_edge_follow}}
        """, lib, clock)
    # 1000 s of simulated time pass in 11 ticks, in microseconds of wall time
    assert run(tree, clock, 11) == [R] * 10 + [F]


def test_timeout_rearms_on_each_activation(tmp_path):
    lib = ScriptedLibrary().script("continuous_edge_follow", ScriptedRun.forever())
    clock = FakeClock(step_s=0.5)
    tree, _ = make_tree(tmp_path, """\
        retry:
          attempts: 2
          child:
            timeout: {sim_time_s: 1.0, child: {skill: continuous_edge_follow}}
        """, lib, clock)
    # t = 0, 0.5: attempt 1 runs; t = 1.0: it times out, retry goes on  -> R R R
    # t = 1.5 (attempt 2 starts), 2.0; t = 2.5: times out, retry gives up -> R R F
    assert run(tree, clock, 6) == [R, R, R, R, R, F]
    assert [s.halts for s in lib.created] == [1, 1]


def test_selector_without_memory_preempts_and_halts_a_running_skill(tmp_path):
    lib = ScriptedLibrary().script("discrete_edge_track", ScriptedRun.forever())
    clock = FakeClock(step_s=0.25)
    tree, _ = make_tree(tmp_path, """\
        selector:
          memory: false
          children:
            - condition: "time_s >= 0.5"
            - skill: discrete_edge_track
        """, lib, clock)
    # t = 0, 0.25: the condition fails, the skill runs                 -> RUNNING x2
    # t = 0.5: the higher-priority condition succeeds, skill halted    -> SUCCESS
    assert run(tree, clock, 3) == [R, R, S]
    (skill,) = lib.created
    assert skill.events == ["start", "tick:RUNNING", "tick:RUNNING", "halt"]
    last = read_blackboard()["last_skill"]
    assert last["status"] == "HALTED" and last["name"] == "discrete_edge_track"


def test_parallel_success_on_one_halts_the_other_branch(tmp_path):
    lib = ScriptedLibrary()
    lib.script("zero_force_align", ScriptedRun((R.value, R.value, S.value)))
    lib.script("contour_follow", ScriptedRun.forever())
    clock = FakeClock(step_s=0.1)
    tree, _ = make_tree(tmp_path, """\
        parallel:
          policy: success_on_one
          children:
            - skill: zero_force_align
            - skill: contour_follow
        """, lib, clock)
    # ticks 1, 2: both run; tick 3: the first succeeds, the second is halted
    assert run(tree, clock, 3) == [R, R, S]
    align, follow = lib.created
    assert align.halts == 0 and follow.halts == 1


def test_aborting_the_tree_halts_the_running_skill(tmp_path):
    lib = ScriptedLibrary().script("approach", ScriptedRun.forever())
    clock = FakeClock(step_s=0.1)
    tree, _ = make_tree(tmp_path, """\
        sequence:
          memory: true
          children: [{skill: approach}]
        """, lib, clock)
    assert run(tree, clock, 2) == [R, R]
    halt_tree(tree)
    assert lib.created[0].halts == 1
    assert tree.root.status == Status.INVALID
    tree.shutdown()                  # nothing is running any more: no second halt
    assert lib.created[0].halts == 1


def test_shutdown_halts_a_running_skill(tmp_path):
    lib = ScriptedLibrary().script("approach", ScriptedRun.forever())
    clock = FakeClock(step_s=0.1)
    tree, _ = make_tree(tmp_path, "skill: approach\n", lib, clock)
    run(tree, clock, 1)
    tree.shutdown()
    assert lib.created[0].halts == 1


def test_invalid_after_success_does_not_halt_or_publish_twice():
    lib = ScriptedLibrary().script("approach", ScriptedRun((S.value,), contacts=[make_contact()]))
    clock = FakeClock()
    ctx = make_context(clock)
    leaf = SkillLeaf("approach", "approach", lib.bind("approach", {}), lib, lambda: ctx)
    leaf.tick_once()
    assert leaf.status == S
    leaf.stop(Status.INVALID)       # what a parent resetting its children does
    leaf.stop(Status.INVALID)
    assert lib.created[0].halts == 0
    assert len(ctx.estimate.contacts) == 1


def test_blackboard_after_a_skill(tmp_path):
    tracker = AlignmentTracker((0.06, 0.02))
    contacts = [
        make_contact("FTS", (0.00, 0.0, 0.0), time_s=0.0),
        make_contact("TS", (0.02, 0.0, 0.0), time_s=0.1),
    ]
    lib = ScriptedLibrary().script("discrete_edge_track", ScriptedRun(
        (R.value, S.value), contacts=contacts, tracker=tracker,
        edges=[{"start": [0, 0, 0], "end": [0.02, 0, 0]}], values={"edge_length_m": 0.02}))
    clock = FakeClock(step_s=0.1)
    tree, ctx = make_tree(tmp_path, "skill: discrete_edge_track\n", lib, clock)
    assert run(tree, clock, 2) == [R, S]
    bb = read_blackboard()
    assert bb["estimate"] is ctx.estimate
    assert [c.kind.value for c in ctx.estimate.contacts] == ["FTS", "TS"]
    assert ctx.estimate.edges == [{"start": [0, 0, 0], "end": [0.02, 0, 0], "source": "discrete_edge_track"}]
    assert ctx.estimate.values == {"edge_length_m": 0.02}
    # the pad (identity pose) lies on the edge estimate: perfect XY and Z scores
    assert bb["scores"] == pytest.approx({"xy_2point": 10.0, "z_2point": 10.0, "xy_local": 10.0, "z_local": 10.0})
    assert ctx.estimate.scores == bb["scores"]
    assert bb["last_skill"] == {"name": "discrete_edge_track", "label": "discrete_edge_track",
                                "status": "SUCCESS", "failure": None, "n_contacts": 2}


def test_failure_reason_reaches_last_skill(tmp_path):
    lib = ScriptedLibrary().script("approach", ScriptedRun((R.value, F.value), failure="no contact within 0.15 m"))
    clock = FakeClock(step_s=0.1)
    tree, _ = make_tree(tmp_path, "skill: approach\n", lib, clock)
    assert run(tree, clock, 2) == [R, F]
    assert read_blackboard()["last_skill"]["failure"] == "no contact within 0.15 m"


def test_skill_that_cannot_reach_fails_and_is_halted(tmp_path):
    class Unreachable(ScriptedSkill):
        def tick(self, ctx):
            super().tick(ctx)
            raise IKError("target 1.2 m from the base is out of reach")

    lib = ScriptedLibrary().script("approach", ScriptedRun.forever())
    lib.create = lambda name, params: lib.created.append(Unreachable(name)) or lib.created[-1]  # type: ignore[method-assign]
    clock = FakeClock(step_s=0.1)
    tree, _ = make_tree(tmp_path, """\
        selector:
          memory: true
          children:
            - skill: approach
            - condition: "last_skill.failure is not None"
        """, lib, clock)
    assert run(tree, clock, 1) == [S]     # the selector chose the fallback
    assert lib.created[0].halts == 1
    assert read_blackboard()["last_skill"]["failure"].startswith("IKError: target 1.2 m")


def test_condition_that_raises_fails_without_an_exception(tmp_path, caplog):
    lib = ScriptedLibrary()
    clock = FakeClock()
    tree, _ = make_tree(tmp_path, 'condition: "scores.z_local >= 8"\n', lib, clock)
    assert run(tree, clock, 1) == [F]
    assert "failed to evaluate" in caplog.text


def test_set_counts_rounds(tmp_path):
    lib = ScriptedLibrary()
    clock = FakeClock(step_s=1.0)
    tree, _ = make_tree(tmp_path, """\
        sequence:
          memory: true
          children:
            - set: {rounds: 0}
            - retry:
                attempts: 5
                child:
                  sequence:
                    memory: true
                    children:
                      - set: {rounds: "rounds + 1", half: "rounds / 2"}
                      - condition: "rounds >= 3"
        """, lib, clock)
    # ticks 1, 2: rounds 1, 2 fail the condition, retry goes on -> RUNNING x2
    # tick 3: rounds 3                                          -> SUCCESS
    assert run(tree, clock, 3) == [R, R, S]
    bb = read_blackboard()
    assert bb["rounds"] == 3 and bb["half"] == 1.5


def test_conditions_see_the_estimate_before_any_skill(tmp_path):
    lib = ScriptedLibrary()
    clock = FakeClock()
    ctx = make_context(clock)
    ctx.estimate.contacts.append(make_contact("TS"))
    tree, _ = make_tree(tmp_path, 'condition: "n_ts == 1"\n', lib, clock, ctx=ctx)
    assert run(tree, clock, 1) == [S]


def test_a_contact_already_in_the_estimate_is_not_added_twice(tmp_path):
    c = make_contact("TS")
    lib = ScriptedLibrary().script("approach", ScriptedRun((S.value,), contacts=[c]))
    clock = FakeClock()
    ctx = make_context(clock)
    ctx.estimate.contacts.append(c)    # a skill that also published it itself
    tree, _ = make_tree(tmp_path, "skill: approach\n", lib, clock, ctx=ctx)
    assert run(tree, clock, 1) == [S]
    assert len(ctx.estimate.contacts) == 1
    assert read_blackboard()["last_skill"]["n_contacts"] == 0


def test_plan_time_limit_wraps_the_root(tmp_path):
    lib = ScriptedLibrary().script("contour_follow", ScriptedRun.forever())
    p = tmp_path / "plan.yaml"
    p.write_text("kind: plan\nscene: s\nlimits: {max_sim_time_s: 2}\ntree: {skill: contour_follow}\n")
    clock = FakeClock(step_s=1.0)
    ctx = make_context(clock)
    tree = build_tree(load_plan(p), lib, lambda: ctx, clock)
    assert run(tree, clock, 3) == [R, R, F]
    assert lib.created[0].halts == 1
    assert len(skill_leaves(tree)) == 1


def test_rebuilding_resets_the_blackboard(tmp_path):
    lib = ScriptedLibrary()
    clock = FakeClock()
    tree, _ = make_tree(tmp_path, "set: {x: 5}\n", lib, clock, blackboard="blackboard: {x: 1}\n")
    run(tree, clock, 1)
    assert read_blackboard()["x"] == 5
    make_tree(tmp_path, "set: {x: 5}\n", lib, clock, blackboard="blackboard: {x: 1}\n")
    assert read_blackboard()["x"] == 1
    assert py_trees.blackboard.Blackboard.exists("/explore/x")
