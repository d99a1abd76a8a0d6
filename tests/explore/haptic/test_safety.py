"""The safety monitor below every skill (explore.haptic.safety via skills.runtime) and the
sensor-health detectors with their TS → FTS fallback (explore.haptic.health)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from explore.haptic.perception import HapticLayer
from explore.haptic.safety import SafetyLimits, SafetyMonitor
from explore.specs import FaultSpec
from explore.types import Pose, Wrench
from sim.faults import FaultyRobot
from skills.base import SkillContext, SkillOutputs, SkillStatus
from skills.runtime import MonitoredRunner, Runtime
from skills.testing import ScriptedSkill, plane_robot, scripted_robot


class PushHard:
    """A reckless skill: raises the context's force limit and drives into the plane."""

    name = "push_hard"

    def __init__(self) -> None:
        self._out = SkillOutputs()
        self.ticks = 0
        self.halted = False

    def start(self, ctx: SkillContext) -> None:
        ctx.force_limit_n = 150.0          # a skill may scribble on its context ...
        self._out = SkillOutputs(start_time_s=ctx.time_s())

    def tick(self, ctx: SkillContext) -> SkillStatus:
        self.ticks += 1
        z = ctx.robot.tool_pose().R[:, 2]
        ctx.controller.set_twist(0.02 * z)  # ... and push along the pad normal without end
        return SkillStatus.RUNNING

    def halt(self, ctx: SkillContext) -> None:
        self.halted = True
        ctx.controller.hold()

    @property
    def outputs(self) -> SkillOutputs:
        return self._out


def test_monitor_trips_on_over_force_and_retracts_even_if_the_skill_raises_its_limit() -> None:
    robot, plane = plane_robot(gap_m=0.002, stiffness_n_per_m=5000.0)
    rt = Runtime(robot, force_limit_n=20.0)
    skill = PushHard()
    status, out = rt.run_skill(skill, timeout_s=5.0)
    # running -> trip at 90 % of 20 N -> FAILURE with the reason; then retract and hold
    assert status is SkillStatus.FAILURE and skill.halted
    assert out.failure.startswith("safety monitor: F/T force") and "limit 20 N" in out.failure
    assert rt.max_force_n <= 20.0
    assert rt.safety.trip_count == 1 and rt.safety.last_violation.kind == "force"
    assert plane.depth(robot.tool_pose()) * plane.k < 18.0 * 0.8  # backed off the plane
    assert rt.safety.armed
    with pytest.raises(AttributeError):
        rt.safety = None  # type: ignore[misc]  # no way to swap the monitor out


def test_skill_force_limit_tightens_the_monitor() -> None:
    robot, _ = plane_robot(gap_m=0.002)
    rt = Runtime(robot, force_limit_n=20.0)
    skill = PushHard()
    skill.params = {"force_limit_n": 5.0}  # type: ignore[attr-defined]
    status, out = rt.run_skill(skill, timeout_s=5.0)
    assert status is SkillStatus.FAILURE and "limit 5 N" in out.failure
    assert rt.max_force_n <= 5.0
    assert rt.safety.force_limit_n == 20.0  # the skill's limit ends with the skill


def test_workspace_violation_fails_the_skill_and_the_next_waits_for_the_monitor() -> None:
    robot, _ = plane_robot(gap_m=0.05)
    p = robot.tool_pose().position
    # a workspace whose top is 1 cm below the pad
    rt = Runtime(robot, workspace_m=((-2.0, -2.0, -1.0), (2.0, 2.0, float(p[2]) - 0.01)))
    skill = ScriptedSkill(statuses=[SkillStatus.RUNNING])
    status, out = rt.run_skill(skill, timeout_s=1.0)
    # RUNNING -> trip (workspace) -> FAILURE; not in contact: no retract, just hold
    assert status is SkillStatus.FAILURE and skill.halted
    assert "outside the workspace z" in out.failure
    assert rt.safety.last_violation.kind == "workspace"


def test_joint_limit_violation_is_reported() -> None:
    robot, _ = plane_robot(gap_m=0.05)
    rt = Runtime(robot)
    q = robot.joint_state().q
    jl = robot.joint_limits
    limits = dataclasses.replace(SafetyLimits.for_robot(robot, 20.0),
                                 joint_upper=np.where(np.arange(len(q)) == 3, q[3] - 0.1, jl.upper))
    mon = SafetyMonitor(robot, rt.controller, limits, rt.haptic.health)
    v = mon.check(rt.haptic.update())
    assert v is not None and v.kind == "joint_position" and "joint 3" in v.reason
    assert not mon.armed  # holding
    # a runner started under a tripped monitor waits; it fails on the next trip
    runner = MonitoredRunner(ScriptedSkill(statuses=[SkillStatus.SUCCESS]), mon)
    runner.start(rt.ctx)
    assert runner.tick(rt.ctx) is SkillStatus.RUNNING and not runner.inner.ticks


def test_a_joint_torque_trip_gives_way_and_holds_without_a_retract() -> None:
    """At a joint's effort limit the servo pushed something it could not move: the command
    becomes the measured joints, and the arm holds there (a retract along the pad's normal
    drove an elbow resting on a box back into it, a trip each time the monitor re-armed)."""
    robot, plane = plane_robot(gap_m=0.002, stiffness_n_per_m=5000.0)
    rt = Runtime(robot, force_limit_n=150.0)
    tau0 = np.abs(robot.joint_state().tau)
    # effort limits a little above the torques at rest: a press of a few N reaches one
    limits = dataclasses.replace(SafetyLimits.for_robot(robot, 150.0), joint_effort=(tau0 + 1.0) / 0.99)
    mon = SafetyMonitor(robot, rt.controller, limits, rt.haptic.health)
    z = robot.tool_pose().R[:, 2]
    rt.controller.set_twist(0.02 * z)
    v = None
    for _ in range(3000):
        v = mon.check(rt.haptic.update())
        if v is not None:
            break
        mon.enforce()
        rt.controller.update()
        robot.step()
    assert v is not None and v.kind == "joint_torque", v
    pressed = plane.depth(robot.tool_pose())
    assert pressed > 0.0  # the pad is on the plane: a force trip would retract
    assert mon.state == SafetyMonitor.HOLDING
    np.testing.assert_allclose(rt.controller.commanded_q, robot.joint_state().q, atol=1e-9)
    p_trip = robot.tool_pose().position
    for _ in range(int(0.5 * mon.hold_s / robot.dt_s)):
        mon.enforce()
        rt.controller.update()
        robot.step()
        mon.check(rt.haptic.update())
    # braked from 2 cm/s within the smoothing's lead (under a mm, on into the plane), not
    # retracted by retract_m along the normal
    moved = robot.tool_pose().position - p_trip
    assert float(np.linalg.norm(moved)) < 1e-3 < mon.retract_m
    assert float(moved @ -z) < 1e-4


def test_joint_velocity_limit_from_the_urdf() -> None:
    robot, _ = plane_robot(gap_m=0.05)
    rt = Runtime(robot)
    limits = SafetyLimits.for_robot(robot, 20.0)
    np.testing.assert_array_equal(limits.joint_velocity, robot.joint_limits.velocity)
    assert limits.force_n == 20.0 and SafetyLimits.for_robot(robot, 1e6).force_n == 150.0  # F/T range
    tight = dataclasses.replace(limits, joint_velocity=np.full(robot.n_joints, 1e-3))
    mon = SafetyMonitor(robot, rt.controller, tight, rt.haptic.health)
    rt.controller.set_twist([0.05, 0.0, 0.0])
    for _ in range(30):
        rt.controller.update()
        robot.step()
    v = mon.check(rt.haptic.update())
    assert v is not None and v.kind == "joint_velocity"


# ------------------------------------------------------------------ health + fallback
def _border_press(x_m: float = 0.015, force_n: float = 5.0):
    """A scripted robot pressed at pad x = ``x_m`` (inside the active area): the F/T sees the
    force and its moment, the TS an imprint there plus read-out noise."""
    from explore.testing import padded_urdf
    from sim.arm import load_robot_file

    _, pad = padded_urdf("iiwa")
    spec = load_robot_file("iiwa")[0].tactile_spec()
    rng = np.random.default_rng(7)

    def wrench(t: float, tool: Pose) -> Wrench:
        ft = tool @ pad.surface_in_ft.inverse()
        f = -force_n * tool.R[:, 2]
        pc = tool.transform_point([x_m, 0.0, 0.0])
        return Wrench(f, np.cross(pc - ft.position, f), t, "world")

    def counts(t: float, tool: Pose) -> np.ndarray:
        c = spec.taxel_centres_m()
        img = np.where(np.abs(c[..., 0] - x_m) < spec.pitch_m, 600.0, 0.0)
        return np.clip(np.rint(img + rng.normal(0.0, 2.0, img.shape)), 0, None)

    return scripted_robot(wrench, counts)


def load_tactile_spec():
    from sim.arm import load_robot_file

    return load_robot_file("iiwa")[0].tactile_spec()


def load_ft_spec():
    from sim.arm import load_robot_file

    return load_robot_file("iiwa")[0].ft_spec()


def _contacts(robot, seconds: float) -> tuple[HapticLayer, list]:
    haptic = HapticLayer(robot)
    kinds = []
    for _ in range(int(seconds / robot.dt_s)):
        s = haptic.update()
        kinds.append(s.contact.kind.value if s.contact is not None else None)
        robot.step()
    return haptic, kinds


def test_healthy_press_gives_ts_contacts() -> None:
    haptic, kinds = _contacts(_border_press(), 0.4)
    assert set(kinds[20:]) == {"TS"}
    assert haptic.health.summary()["detected"] == {}


def test_a_few_dead_taxels_are_detected_and_repaired_so_ts_contacts_go_on() -> None:
    healthy, _ = _contacts(_border_press(), 0.4)
    robot = FaultyRobot(_border_press(), FaultSpec(dead_taxels=12), np.random.default_rng(1))
    haptic, kinds = _contacts(robot, 0.4)
    # found after ~50 frames (0.2 s), then repaired from their neighbours: TS all the way
    assert set(kinds[20:]) == {"TS"}
    det = haptic.health.summary()
    assert "dead_taxels" in det["detected"] and len(haptic.health.bad_taxels) == 12
    assert "repaired from their neighbours" in next(e["message"] for e in det["events"] if e["fault"] == "dead_taxels")
    assert haptic.state.tactile.fault is None
    # the repaired imprint locates the press as the healthy one does (x = 15 mm)
    got, want = haptic.state.contact.position_pad_m, healthy.state.contact.position_pad_m
    assert np.linalg.norm(got - want) < 1e-3


def test_many_dead_taxels_blind_the_array_and_fusion_falls_back_to_fts() -> None:
    robot = FaultyRobot(_border_press(), FaultSpec(dead_taxels=30), np.random.default_rng(1))
    haptic, kinds = _contacts(robot, 0.4)
    # TS while the dead taxels are unproven, FTS from ~50 frames (0.2 s) on: 30 of 84 are
    # more than a quarter, too many to repair
    assert kinds[-1] == "FTS" and "TS" not in kinds[-100:]
    assert "dead_taxels" in haptic.health.summary()["detected"]
    assert "dead" in haptic.state.tactile.fault and not haptic.state.tactile.in_contact


def test_stuck_taxels_are_detected_and_repaired() -> None:
    robot = FaultyRobot(_border_press(), FaultSpec(stuck_taxels=3), np.random.default_rng(2))
    haptic, kinds = _contacts(robot, 0.4)
    assert "stuck_taxels" in haptic.health.summary()["detected"] and kinds[-1] == "TS"
    bad = robot.injector.stuck_index
    assert np.array_equal(haptic.health.bad_taxels, bad)
    # a stuck taxel reads its neighbours' mean in the frame the perception sees
    frame = robot.raw_tactile()
    fixed = np.asarray(haptic.health.repair(frame).counts, dtype=float).reshape(-1)
    assert not np.array_equal(fixed[bad], np.asarray(frame.counts).reshape(-1)[bad])


def test_repair_replaces_a_bad_taxel_by_the_mean_of_its_working_neighbours() -> None:
    from explore.haptic.health import SensorHealth
    from explore.haptic.tactile import TactilePerception
    from explore.types import TactileFrame

    spec = load_tactile_spec()
    health = SensorHealth(spec, load_ft_spec(), TactilePerception(spec))
    counts = np.arange(spec.rows * spec.cols, dtype=float).reshape(spec.rows, spec.cols) * 10.0
    frame = TactileFrame(counts.astype(np.int64), 0.0, spec)
    assert health.repair(frame) is frame  # nothing found bad: the frame itself
    health._bad[[spec.cols + 1, 0]] = True  # taxel (1, 1) and the corner (0, 0)
    fixed = np.asarray(health.repair(frame).counts)
    # (1, 1): its 8 neighbours but the bad corner (0, 0): (10+20+140+160+280+290+300)/7
    assert fixed[1, 1] == round((10 + 20 + 140 + 160 + 280 + 290 + 300) / 7)
    assert fixed[0, 0] == round((10 + 140) / 2)  # (0, 1) and (1, 0); (1, 1) is bad too
    assert np.array_equal(np.delete(fixed.reshape(-1), [0, spec.cols + 1]),
                          np.delete(np.asarray(frame.counts).reshape(-1), [0, spec.cols + 1]))


def test_nan_frames_and_dropouts_are_detected() -> None:
    robot = FaultyRobot(_border_press(), FaultSpec(tactile_nan=0.5), np.random.default_rng(3))
    haptic, kinds = _contacts(robot, 0.2)
    assert "tactile_nan" in haptic.health.summary()["detected"] and kinds[-1] == "FTS"
    robot = FaultyRobot(_border_press(), FaultSpec(tactile_dropout=0.9), np.random.default_rng(4))
    haptic, kinds = _contacts(robot, 0.3)
    assert "tactile_dropout" in haptic.health.summary()["detected"]


def test_ft_saturation_is_detected_and_withholds_fts_contacts() -> None:
    robot = FaultyRobot(_border_press(x_m=0.026), FaultSpec(ft_saturation_n=2.0), np.random.default_rng(5))
    # the scripted F/T has no noise of its own: add the spec's noise so "frozen" is visible
    inner = robot._robot
    rng = np.random.default_rng(9)
    raw = inner.raw_wrench

    def noisy() -> Wrench:
        w = raw()
        return Wrench(w.force + rng.normal(0, 0.13, 3), w.torque + rng.normal(0, 0.004, 3), w.time_s)

    inner.raw_wrench = noisy  # type: ignore[method-assign]
    haptic, kinds = _contacts(robot, 0.1)
    assert "ft_saturation" in haptic.health.summary()["detected"]
    assert kinds[-1] is None  # a border contact, F/T saturated: no garbage FTS-contact
    rt = Runtime(robot, haptic=haptic)
    rt.tick()
    assert rt.safety.last_violation is not None and rt.safety.last_violation.kind == "ft_fault"


def test_latency_is_reported_not_trusted_less() -> None:
    robot = FaultyRobot(_border_press(), FaultSpec(latency_s=0.02), np.random.default_rng(6))
    haptic, kinds = _contacts(robot, 0.2)
    det = haptic.health.summary()["detected"]
    assert "ft_latency" in det and "tactile_latency" in det and kinds[-1] == "TS"
