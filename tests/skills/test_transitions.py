"""Every skill run keeps its state transitions (``SkillOutputs.transitions``): from-state,
to-state, sim time and the reason where the transition has one (on the scripted robot, no
PyBullet)."""
from __future__ import annotations

from pathlib import Path

import pytest

from skills.base import SkillStatus, StateTransition
from skills.runtime import Runtime
from skills.testing import ScriptedSkill, plane_robot
from tests.skills.test_engine import HOLD, POKE, library, run


def steps(transitions: list[StateTransition]) -> list[tuple[str | None, str]]:
    return [(t.from_state, t.to_state) for t in transitions]


def test_a_discrete_run_keeps_every_transition_in_time_order(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {})
    assert status is SkillStatus.SUCCESS
    # start -> approach -> press -> depart -> approach -> press -> success
    assert steps(out.transitions) == [(None, "approach"), ("approach", "press"), ("press", "depart"),
                                      ("depart", "approach"), ("approach", "press"), ("press", "success")]
    # the same states the run reports it visited
    assert [t.to_state for t in out.transitions] == out.states
    times = [t.time_s for t in out.transitions]
    assert times == sorted(times)
    assert times[0] == pytest.approx(out.start_time_s) and times[-1] == pytest.approx(out.end_time_s)
    assert all(t.reason is None for t in out.transitions)  # POKE's taken transitions give none


def test_the_failure_transition_carries_the_skill_files_reason(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"reach_m": 0.02}, gap_m=0.05)
    # start -> approach -> failure ("nothing there", the transition's reason:)
    assert status is SkillStatus.FAILURE
    assert steps(out.transitions) == [(None, "approach"), ("approach", "failure")]
    assert out.transitions[-1].reason == out.failure == "nothing there"


def test_a_force_limit_failure_ends_with_the_limit_as_reason(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"press_n": 10.0, "force_limit_n": 5.0})
    assert status is SkillStatus.FAILURE
    last = out.transitions[-1]
    assert (last.from_state, last.to_state) == ("press", "failure")
    # the safety monitor tripped and halted the skill: the halt's transition tells why
    assert last.reason == out.failure and "limit 5 N" in last.reason and last.reason != "halted"


def test_a_continuous_run_keeps_its_phases_with_how_each_ended(tmp_path: Path) -> None:
    lib = library(tmp_path, HOLD)
    status, out, *_ = run(lib, "hold_force", {"force_n": 5.0})
    assert status is SkillStatus.SUCCESS, out.failure
    # start -> approach (do: ends "done") -> hold (until timeout) -> success
    assert [(t.from_state, t.to_state, t.reason) for t in out.transitions] == [
        (None, "approach", None), ("approach", "hold", "done"), ("hold", "success", "timeout")]


def test_a_halted_run_ends_with_halted_and_run_skill_timeout_says_so(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    robot, _ = plane_robot(gap_m=0.01)
    rt = Runtime(robot)
    status, out = rt.run_skill(lib.create("poke", lib.bind("poke", {"hold_s": 0.5})), timeout_s=0.05)
    assert status is SkillStatus.FAILURE
    assert out.transitions[-1].to_state == "failure"
    assert out.transitions[-1].reason == out.failure == "run_skill timed out after 0.05 s"
    never = ScriptedSkill(statuses=[SkillStatus.RUNNING])  # no state machine: nothing recorded
    rt.run_skill(never, timeout_s=0.01)
    assert never.outputs.transitions == []
