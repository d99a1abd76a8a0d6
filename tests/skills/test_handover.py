"""No transients at the primitives' hand-overs, on both shipped arms (PyBullet).

A position-servoed arm turns every step of the commanded motion into a joint-torque step:
the guarded_move → press_to_force hand-over used to stop the arm within one physics step
(a one-tick spike of ~100 N·m on the iiwa's joint 2), enough to trip an arm with real effort
limits (the Panda's 87 / 12 N·m). Here the measured joint torques of every tick of an
approach (move_to from home, move_above, guarded_move, press_to_force, record_contact,
depart) must not step by more than 10 % of the URDF effort limit from one tick to the next.
"""
from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from explore.app.run import RunOptions, run_plan
from explore.types import Pose
from skills import runtime as runtime_module
from skills.testing import SceneSession

ARMS = ("iiwa", "panda")
STEP_LIMIT = 0.10  # of the effort limit, per tick


class TorqueLog:
    """Measured joint torques of every tick of a runtime (wraps its ``tick``)."""

    def __init__(self, runtime: runtime_module.Runtime) -> None:
        self.runtime = runtime
        self.effort = np.asarray(runtime.robot.joint_limits.effort, dtype=float)
        self.tau: list[np.ndarray] = []
        inner = runtime.tick

        def tick(on_tick=None) -> None:  # type: ignore[no-untyped-def]
            inner(on_tick)
            self.tau.append(runtime.robot.joint_state().tau.copy())

        runtime.tick = tick  # type: ignore[method-assign]

    def ratio(self) -> float:
        return float((np.abs(np.asarray(self.tau)) / self.effort).max())

    def worst_step(self) -> tuple[float, int, int]:
        """(max over ticks and joints of |tau(t+1) − tau(t)| / effort, its tick, its joint)."""
        d = np.abs(np.diff(np.asarray(self.tau), axis=0)) / self.effort
        k, j = np.unravel_index(int(np.argmax(d)), d.shape)
        return float(d[k, j]), int(k) + 1, int(j)


@pytest.mark.parametrize("arm", ARMS)
def test_approach_press_depart_has_no_torque_steps(arm: str) -> None:
    with SceneSession("default", seed=0, robot=arm) as s:
        log = TorqueLog(s.runtime)
        # from home: the move_to start, then down onto the box top (z = 0.25 m), press, depart
        trace = s.run("approach", {"start_pose": {"xyz": [0.55, 0.0, 0.30], "rpy_deg": [180.0, 0.0, 0.0]},
                                   "direction": [0.0, 0.0, -1.0], "force_n": 8.0, "max_travel_m": 0.1})
        assert trace.status.value == "SUCCESS", trace.failure
        assert {"approach", "press", "depart"} <= set(trace.state_sequence())
        assert 6.0 < trace.max_force_n < s.runtime.ctx.force_limit_n
        assert s.runtime.safety.trip_count == 0
        step, tick, joint = log.worst_step()
        assert step <= STEP_LIMIT, f"{arm}: joint {joint} torque stepped by {step:.0%} of its effort at tick {tick}"
        assert log.ratio() < 0.9
        # the runtime keeps the same figure
        assert s.runtime.max_joint_torque_ratio == pytest.approx(log.ratio(), rel=1e-12)


def test_panda_default_plan_moves_freely_and_touches_without_a_trip(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    """The default plan on the Panda: the free move from home to the start pose and the
    first contact, without a safety trip; before the pad first touches anything the F/T
    sensor reads no more than noise (it read 47-60 N with the arm started inside the box)."""
    seen: dict[str, float] = {"free_force": 0.0, "touch_t": -1.0, "max_force": 0.0}
    inner = runtime_module.Runtime.tick

    def tick(self, on_tick=None):  # type: ignore[no-untyped-def]
        inner(self, on_tick)
        f = float(self.haptic.state.kinesthetic.force_n)
        seen["max_force"] = max(seen["max_force"], f)
        if seen["touch_t"] < 0:
            robot = self.robot
            if p.getContactPoints(bodyA=robot.body, physicsClientId=robot.client):
                seen["touch_t"] = robot.time_s()
            else:
                seen["free_force"] = max(seen["free_force"], f)

    monkeypatch.setattr(runtime_module.Runtime, "tick", tick)
    r = run_plan("default", RunOptions(out_dir=tmp_path, record=False, max_sim_time_s=30.0,
                                       plan_overrides={"robot": "panda"}))
    assert r.status == "timeout", r.reason  # the time limit, not a failure
    safety = r.extra["safety"]
    assert safety["trips"] == 0, safety["violations"]
    assert safety["peak_ratio"]["joint_torque"] < 0.9
    assert seen["touch_t"] > 0.5, "the pad touched something at the start"
    assert seen["free_force"] < 2.0
    assert 0.8 <= seen["max_force"] < 20.0


@pytest.mark.parametrize("arm", ARMS)
def test_mode_switches_while_pressing_are_bumpless(arm: str) -> None:
    """Position → impedance → position at 8 N on the box top: the impedance spring takes
    over the load the servo carried (the force stays), and no joint torque steps."""
    with SceneSession("default", seed=0, robot=arm) as s:
        trace = s.run("approach", {"start_pose": {"xyz": [0.55, 0.0, 0.30], "rpy_deg": [180.0, 0.0, 0.0]},
                                   "direction": [0.0, 0.0, -1.0], "force_n": 8.0, "max_travel_m": 0.1,
                                   "depart_m": 0.0})
        assert trace.status.value == "SUCCESS", trace.failure
        rt = s.runtime
        rt.settle(0.1)
        log = TorqueLog(rt)
        forces = []
        for mode in ("impedance", "position"):
            rt.controller.set_mode(mode)
            for _ in range(300):
                rt.tick()
                forces.append(float(rt.haptic.state.kinesthetic.force_n))
        assert min(forces) > 7.0 and max(forces) < 9.0, (min(forces), max(forces))
        step, tick, joint = log.worst_step()
        assert step <= STEP_LIMIT, f"{arm}: joint {joint} torque stepped by {step:.0%} of its effort at tick {tick}"
        assert rt.safety.trip_count == 0


@pytest.mark.parametrize("arm", ARMS)
def test_joint_transit_behind_the_robot_has_no_torque_steps(arm: str) -> None:
    """A joint-space transit (the controller's set_joint_target) from home to a pad pose
    behind the robot, turned round: every joint arrives together, no torque step, no trip,
    and the null-space posture stays where the move went (a pull back to home afterwards
    once tripped the Panda's joint 0)."""
    from skills.transit import choose_solution, ik_choices

    with SceneSession("default", seed=0, robot=arm) as s:
        rt = s.runtime
        c = rt.controller
        target = Pose.from_xyz_rpy([-0.45, 0.2, 0.55], [np.pi, 0.0, np.pi / 2])
        q_now = rt.robot.joint_state().q.copy()
        q_goal = choose_solution(rt.ctx.model, ik_choices(rt.ctx.model, target, q_now), q_now)
        log = TorqueLog(rt)
        c.set_joint_target(q_goal, speed_rad_s=0.6, accel_rad_s2=1.0)
        ticks = 0
        while c.joint_move_active and ticks < 30000:
            rt.tick()
            ticks += 1
        assert not c.joint_move_active
        for _ in range(500):  # holding there: nothing drifts
            rt.tick()
        assert rt.robot.tool_pose().distance_to(target)[0] < 2e-3
        np.testing.assert_allclose(rt.robot.joint_state().q, q_goal, atol=5e-3)
        step, tick, joint = log.worst_step()
        assert step <= STEP_LIMIT, f"{arm}: joint {joint} torque stepped by {step:.0%} of its effort at tick {tick}"
        assert log.ratio() < 0.8
        assert rt.safety.trip_count == 0


@pytest.mark.parametrize("arm", ARMS)
def test_a_pose_move_onto_a_joint_limit_does_not_push_into_the_stop(arm: str) -> None:
    """A Cartesian move the arm can only follow until a joint reaches its limit: the joint
    stops short of the limit stop (the controller's margin), the torque stays far from the
    effort limit (it stepped to the full effort, -300 N·m on the iiwa, when the command sat
    on the stop), and the IK residual says the arm cannot follow."""
    with SceneSession("default", seed=0, robot=arm) as s:
        rt = s.runtime
        c = rt.controller
        lower = np.asarray(rt.robot.joint_limits.lower, dtype=float)
        upper = np.asarray(rt.robot.joint_limits.upper, dtype=float)
        now = rt.robot.tool_pose()
        c.max_linear_speed_m_s = 0.1
        log = TorqueLog(rt)
        # the pad pulled in towards the base column and down: the elbow folds to its limit;
        # the arm is held once it cannot follow (as the pose moves do)
        c.set_target_pose(Pose(np.array([0.12, 0.0, 0.25]), now.quat_xyzw))
        followed = True
        for _ in range(8000):
            rt.tick()
            if c.ik_residual()[0] > 1e-3:
                followed = False
                c.hold()
                break
        for _ in range(500):
            rt.tick()
        assert not followed, f"{arm}: reached the pose: no joint came to its limit"
        q = rt.robot.joint_state().q
        gap = np.minimum(q - lower, upper - q)
        assert float(gap.min()) > 0.01, f"{arm}: joint {int(np.argmin(gap))} on its limit stop"
        assert log.ratio() < 0.8, f"{arm}: joint torque at {log.ratio():.0%} of its effort"
        assert rt.safety.trip_count == 0


@pytest.mark.parametrize("arm", ARMS)
def test_find_edge_compliant_touches_hand_over_without_torque_steps(arm: str) -> None:
    """find_edge touches under impedance control (guarded_move compliant) and presses,
    levels and scans under the position servo: every switch, on contact and between scan
    touches, is bumpless on both arms."""
    with SceneSession("default", seed=0, robot=arm) as s:
        log = TorqueLog(s.runtime)
        trace = s.run("find_edge", {"region_center": [0.57, 0.03, 0.2], "region_size": [0.45, 0.9, 0.45]})
        assert trace.status.value == "SUCCESS", trace.failure
        assert len(trace.values["scan"]) >= 2  # a touch and scan touches: compliant moves ended on contact
        assert s.runtime.safety.trip_count == 0
        step, tick, joint = log.worst_step()
        assert step <= STEP_LIMIT, f"{arm}: joint {joint} torque stepped by {step:.0%} of its effort at tick {tick}"


DASH_TOUCH = """\
kind: skill
name: dash_touch
description: a fast move, then at once a compliant touch into free space
type: discrete
params: {}
outputs: [contacts]
states:
  dash:
    do:
      - move_relative: {translation_m: [0.0, 0.12, 0.0], frame: world, speed_m_s: 0.2}
      - guarded_move: {direction_world: [0.0, 0.0, -1.0], max_travel_m: 0.02, speed_m_s: 0.025, compliant: true}
    transitions:
      - {goto: success}
"""


@pytest.mark.parametrize("arm", ARMS)
def test_a_compliant_touch_switches_to_impedance_at_rest(arm: str, tmp_path) -> None:
    """A compliant guarded_move right after a fast move waits under the servo for the arm to
    come to rest before the impedance mode takes it: the switch offsets the spring by the
    joint torques beyond gravity, which on a moving arm carry its acceleration (the Panda,
    switched at 0.6 rad/s after a sidestep, reached its joint velocity limit in 60 ms)."""
    from skills.library import SkillLibrary
    from skills.primitives import REST_JOINT_SPEED_RAD_S

    skill = tmp_path / "dash_touch.yaml"
    skill.write_text(DASH_TOUCH)
    lib = SkillLibrary.default()
    lib.load(skill)
    with SceneSession("default", seed=0, robot=arm, library=lib) as s:
        s.place_pad(Pose.from_xyz_rpy([0.45, -0.35, 0.45], [np.pi, 0.0, 0.0]))
        rt = s.runtime
        seen: list[tuple[str, float]] = []
        inner = rt.tick

        def tick(on_tick=None) -> None:  # type: ignore[no-untyped-def]
            inner(on_tick)
            seen.append((rt.controller.mode, float(np.abs(rt.robot.joint_state().dq).max())))

        rt.tick = tick  # type: ignore[method-assign]
        trace = s.run("dash_touch")
        assert trace.status.value == "SUCCESS", trace.failure
        modes = [m for m, _ in seen]
        first = modes.index("impedance")
        assert max(v for _, v in seen[:first]) > 10 * REST_JOINT_SPEED_RAD_S  # it was moving
        # the tick before the switch: the arm at rest under the servo
        assert seen[first - 1][1] < REST_JOINT_SPEED_RAD_S, f"{arm}: switched at {seen[first - 1][1]:.3f} rad/s"
        speeds = [v for m, v in seen[first:] if m == "impedance"]
        # well below the slowest velocity limit (2.17 rad/s): the iiwa's last joint, started at
        # its limit margin here, was kicked to 6.7 rad/s by a limit spring too stiff for it
        assert speeds and max(speeds) < 1.0, f"{arm}: {max(speeds):.2f} rad/s under impedance"
        assert rt.safety.trip_count == 0
