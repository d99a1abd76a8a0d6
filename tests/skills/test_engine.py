"""The skill engines and the control loop on the scripted robot (no PyBullet)."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from skills.base import SkillStatus
from skills.library import SkillLibrary
from skills.runtime import Runtime
from skills.testing import ScriptedSkill, plane_robot

POKE = """\
kind: skill
name: poke
description: touch a plane once
type: discrete
params:
  press_n: {type: float, unit: N, default: 4.0, min: 0.5, max: 40, description: press force}
  reach_m: {type: float, unit: m, default: 0.03, description: approach travel}
  hold_s: {type: float, unit: s, default: 0.0, description: hold in contact}
vars: {n: 0}
outputs: [contacts, n]
states:
  approach:
    do:
      - guarded_move: {max_travel_m: $reach_m, speed_m_s: 0.02}
    transitions:
      - {when: "not found", goto: failure, reason: nothing there}
      - {goto: press}
  press:
    do:
      - press_to_force: {force_n: $press_n}
      - record_contact: {edge: false}
      - {hold: {duration_s: $hold_s}, if: "hold_s > 0"}
    timeout_s: 1.0
    set: {n: "n + 1"}
    transitions:
      - {when: "'timeout' in events", goto: failure, reason: held too long}
      - {when: "n < 2", goto: depart}
      - {goto: success}
  depart:
    do:
      - depart: {distance_m: 0.005}
    transitions:
      - {goto: approach}
"""

HOLD = """\
kind: skill
name: hold_force
description: hold a force on a plane with the cascade's outer loop
type: continuous
params:
  force_n: {type: float, unit: N, default: 5.0, description: force}
outputs: [phases]
controller:
  force: {setpoint_n: $force_n, tolerance_n: 0.5, gain_m_s_per_n: 0.004, max_speed_m_s: 0.01}
  phases:
    - name: approach
      do: [{guarded_move: {max_travel_m: 0.03}}]
      fail_on: [no_contact]
    - {name: hold, until: [timeout], timeout_s: 1.0}
"""


def library(tmp_path: Path, *texts: str) -> SkillLibrary:
    lib = SkillLibrary.default()
    for i, t in enumerate(texts):
        p = tmp_path / f"s{i}.yaml"
        p.write_text(textwrap.dedent(t))
        lib.load(p)
    return lib


def run(lib: SkillLibrary, name: str, params: dict, gap_m: float = 0.01, **kw):
    robot, plane = plane_robot(gap_m=gap_m, **kw)
    rt = Runtime(robot, force_limit_n=20.0)
    status, out = rt.run_skill(lib.create(name, lib.bind(name, params)), timeout_s=30.0)
    return status, out, rt, robot, plane


def test_discrete_engine_runs_the_state_machine(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, rt, robot, plane = run(lib, "poke", {})
    # approach -> press -> depart -> approach -> press -> success
    assert out.states == ["approach", "press", "depart", "approach", "press", "success"]
    assert status is SkillStatus.SUCCESS and out.failure is None
    assert out.values["n"] == 2
    assert [c.kind.value for c in out.contacts] == ["TS", "TS"]
    assert [c.force_n for c in out.contacts] == pytest.approx([4.0, 4.0], abs=0.5)
    assert plane.depth(robot.tool_pose()) * plane.k == pytest.approx(4.0, abs=0.5)
    assert 3.5 <= out.max_force_n <= 5.0 and rt.max_force_n <= 5.0


def test_no_contact_goes_to_failure_with_the_reason(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"reach_m": 0.02}, gap_m=0.05)
    # approach -> failure
    assert out.states == ["approach", "failure"]
    assert status is SkillStatus.FAILURE and out.failure == "nothing there"


def test_state_timeout_raises_the_timeout_event(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"hold_s": 5.0})
    # approach -> press (the hold outlasts timeout_s) -> failure
    assert out.states == ["approach", "press", "failure"]
    assert out.failure == "held too long"
    assert out.end_time_s - out.start_time_s < 3.0


def test_force_limit_fails_the_skill_and_retracts(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, rt, robot, plane = run(lib, "poke", {"press_n": 10.0, "force_limit_n": 5.0})
    assert status is SkillStatus.FAILURE
    # the safety monitor below the skill trips first, at 90 % of the limit
    assert "limit 5 N" in out.failure and "press" in out.failure
    assert out.max_force_n <= 5.3 and rt.max_force_n <= 5.3
    assert plane.depth(robot.tool_pose()) == 0.0  # backed off the plane
    assert not out.contacts


def test_continuous_force_loop_holds_the_setpoint(tmp_path: Path) -> None:
    lib = library(tmp_path, HOLD)
    status, out, rt, robot, plane = run(lib, "hold_force", {"force_n": 5.0})
    assert status is SkillStatus.SUCCESS, out.failure
    assert [p["name"] for p in out.values["phases"]] == ["approach", "hold"]
    assert plane.k * plane.depth(robot.tool_pose()) == pytest.approx(5.0, abs=0.3)


def test_runtime_tick_order_and_run_skill() -> None:
    robot, _ = plane_robot(gap_m=0.05)
    rt = Runtime(robot)
    calls: list[str] = []
    for obj, name in ((rt.haptic, "update"), (rt.controller, "update"), (robot, "step")):
        f = getattr(obj, name)
        label = f"{type(obj).__name__}.{name}"
        setattr(obj, name, lambda *a, _f=f, _n=label, **k: (calls.append(_n), _f(*a, **k))[1])
    rt.tick(lambda: calls.append("on_tick"))
    assert calls == ["HapticLayer.update", "on_tick", "CartesianController.update", "KinematicRobot.step"]
    skill = ScriptedSkill(statuses=[SkillStatus.RUNNING] * 3 + [SkillStatus.SUCCESS])
    t0 = rt.time_s()
    status, _ = rt.run_skill(skill)
    assert status is SkillStatus.SUCCESS and skill.ticks == 4
    assert rt.time_s() - t0 == pytest.approx(4 * robot.dt_s)
    never = ScriptedSkill(statuses=[SkillStatus.RUNNING])
    status, out = rt.run_skill(never, timeout_s=0.01)
    assert status is SkillStatus.FAILURE and never.halted and "timed out" in out.failure


def test_the_context_force_limit_applies_too(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    robot, plane = plane_robot(gap_m=0.01)
    rt = Runtime(robot, force_limit_n=3.0)  # the run's limit is below the skill's 20 N
    status, out = rt.run_skill(lib.create("poke", lib.bind("poke", {})), timeout_s=30.0)
    assert status is SkillStatus.FAILURE and "limit 3 N" in out.failure
