"""The Cartesian controller's impedance mode and its hand-overs (no step in the commanded
motion), on the PyBullet-free KinematicRobot.
"""
from __future__ import annotations

import numpy as np
import pytest

from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.types import Pose, Wrench

from ._motion_helpers import HOME, _joint_accel_trace, _run, make_robot, offset

# --- CartesianController: impedance mode -------------------------------------------------


def test_impedance_mode_converges_on_the_torque_path(padded) -> None:
    """Exact gravity model + no friction: converges far below the few mm we promise."""
    robot = make_robot(padded)
    ctrl = CartesianController(robot, mode="impedance")
    target = offset(robot.tool_pose(), (0.1, 0.0, 0.0), "x", 20.0)
    assert move_to(robot, ctrl, target, timeout_s=4.0, tol_m=2e-3, tol_rad=np.deg2rad(1.0))
    _run(robot, ctrl, 1.5)
    e_m, e_rad = ctrl.error()
    assert e_m < 1e-4 and e_rad < np.deg2rad(0.05)
    assert np.max(np.abs(robot.joint_state().dq)) < 1e-3


def test_impedance_mode_yields_to_an_external_force_by_f_over_k(padded) -> None:
    push = np.array([0.0, 0.0, 5.0])  # 5 N upwards on the pad

    def wrench(t: float, tool: Pose) -> Wrench:
        return Wrench(push if t > 0.2 else np.zeros(3), np.zeros(3), frame="world")

    robot = make_robot(padded, external_wrench=wrench)
    ctrl = CartesianController(robot, mode="impedance", stiffness=(1000.0, 50.0))
    start = robot.tool_pose()
    _run(robot, ctrl, 3.0)
    d = robot.tool_pose().position - start.position
    np.testing.assert_allclose(d, push / 1000.0, atol=3e-4)


def test_mode_switch_keeps_the_pose(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    start = robot.tool_pose()
    ctrl.set_mode("impedance")
    _run(robot, ctrl, 0.5)
    assert robot.tool_pose().distance_to(start)[0] < 1e-4
    ctrl.set_mode("position")
    _run(robot, ctrl, 0.2)
    assert robot.tool_pose().distance_to(start)[0] < 1e-4
    with pytest.raises(ValueError, match="mode"):
        ctrl.set_mode("velocity")  # type: ignore[arg-type]


def test_into_impedance_the_null_space_stays_where_the_servo_held_it(padded) -> None:
    """A posture pull under way in position mode does not become a null-space motion under
    impedance (which the servo would stop within one tick on the way back); back in position
    mode the posture goes on to the one set before, at the posture rate."""
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    q0 = robot.joint_state().q.copy()
    goal = q0.copy()
    goal[2] += 0.3  # the iiwa's elbow: a null-space direction at this pose
    ctrl.set_posture(goal)
    _run(robot, ctrl, 0.2)  # the pull has started
    start = robot.tool_pose()
    ctrl.set_mode("impedance")
    held = robot.joint_state().q.copy()
    _run(robot, ctrl, 1.0)
    assert np.abs(robot.joint_state().q - held).max() < 2e-3  # no null-space motion
    assert robot.tool_pose().distance_to(start)[0] < 1e-3
    ctrl.set_mode("position")
    _run(robot, ctrl, 3.0)
    assert robot.joint_state().q[2] > held[2] + 0.05  # on towards the posture set before
    assert robot.tool_pose().distance_to(start)[0] < 1e-3


def test_brake_posture_brings_a_held_arm_to_rest_without_a_step(padded) -> None:
    """hold() stops the tool; the pull towards the posture goes on moving the joints in the
    null space; brake_posture() ramps it down (the arm at rest within the ramp and a few
    ticks, the commanded joint velocity changing gradually), and set_joint_target brings the
    pull back."""
    from explore.haptic.motion import POSTURE_BRAKE_S

    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    goal = robot.joint_state().q.copy()
    goal[2] += 0.3  # the iiwa's elbow: a null-space direction at this pose
    ctrl.set_posture(goal)
    _run(robot, ctrl, 0.5)  # the pull is under way
    start = robot.tool_pose()
    ctrl.hold()
    _run(robot, ctrl, 0.2)
    assert np.abs(ctrl._dq_cmd).max() > 0.01  # the pad held, the joints still moving
    gain = ctrl.posture_gain
    ctrl.brake_posture()
    dq = [ctrl._dq_cmd.copy()]
    for _ in range(int(POSTURE_BRAKE_S / robot.dt_s) + 20):
        ctrl.update()
        robot.step()
        dq.append(ctrl._dq_cmd.copy())
    steps = np.abs(np.diff(np.asarray(dq), axis=0)).max()
    assert np.abs(ctrl._dq_cmd).max() < 1e-4  # at rest
    assert steps < 0.01 * np.abs(dq[0]).max() + 1e-9  # ramped over the brake's ticks, no step
    assert robot.tool_pose().distance_to(start)[0] < 1e-4
    ctrl.set_joint_target(robot.joint_state().q + 0.01)
    assert ctrl.posture_gain == gain


def test_impedance_mode_pushes_a_joint_back_out_of_its_limit_margin(padded) -> None:
    """A torque controller knows no limit stop: within ``JOINT_LIMIT_MARGIN_RAD`` of a limit
    a spring pushes the joint back (half its effort at the limit), so the arm is not held
    against its own stop (a torque the model cannot explain)."""
    from explore.haptic.motion import JOINT_LIMIT_MARGIN_RAD, LIMIT_SPRING_FRACTION

    robot0 = make_robot(padded)
    upper = robot0.joint_limits.upper
    effort = robot0.joint_limits.effort
    q0 = HOME.copy()
    q0[3] = -np.deg2rad(30.0)
    into = 0.25 * JOINT_LIMIT_MARGIN_RAD
    q0[1] = upper[1] - JOINT_LIMIT_MARGIN_RAD + into  # a quarter into joint 1's margin
    robot = make_robot(padded, q0=q0)
    ctrl = CartesianController(robot, mode="impedance")
    ctrl.update()
    robot.step()  # the measured torques are the commanded ones from the step on
    js = robot.joint_state()
    g = ArmModel.from_robot(robot).gravity_torques(q0)
    push = float(js.tau[1] - g[1])
    expected = -LIMIT_SPRING_FRACTION * effort[1] * into / JOINT_LIMIT_MARGIN_RAD
    assert push == pytest.approx(expected, rel=0.1)
    for _ in range(500):  # holding the pose, the joint leaves the band; the others take over
        ctrl.update()
        robot.step()
    assert robot.joint_state().q[1] <= upper[1] - JOINT_LIMIT_MARGIN_RAD + 0.002


def test_runs_are_bit_identical(padded) -> None:
    def run() -> np.ndarray:
        robot = make_robot(padded)
        ctrl = CartesianController(robot, mode="impedance")
        ctrl.set_target_pose(offset(robot.tool_pose(), (0.03, 0.0, 0.0), "y", 5.0))
        _run(robot, ctrl, 0.3)
        return robot.joint_state().q

    assert np.array_equal(run(), run())


# --- hand-overs: no step in the commanded motion ----------------------------------------


def test_no_hand_over_steps_the_commanded_joint_velocity(padded) -> None:
    """Every change of command — a target reset sideways in mid-move, a twist set point,
    a hold in mid-motion, a reversal, a new posture, a reset while moving — bends the
    commanded motion: the commanded twist changes by at most the acceleration limits per
    tick and the commanded joint velocity has no step (a step is a joint-torque spike on
    a position-servoed arm: 0.05 m/s stopped in one tick is ~80 rad/s² at the joints)."""
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    start = robot.tool_pose()
    q_other = HOME + np.deg2rad([20.0, 0.0, -20.0, 0.0, 15.0, 0.0, 10.0])
    script = [
        (0.3, lambda: ctrl.set_target_pose(offset(start, (0.1, 0.0, 0.0), "x", 10.0))),
        (0.3, lambda: ctrl.set_target_pose(offset(start, (0.0, 0.1, -0.05), "y", -10.0))),
        (0.2, ctrl.hold),                                      # stop in mid-motion
        (0.3, lambda: ctrl.set_twist([0.0, 0.0, 0.05], [0.0, 0.2, 0.0], frame="tool")),
        (0.3, lambda: ctrl.set_twist([0.0, 0.0, -0.05], frame="tool")),  # reverse
        (0.2, lambda: ctrl.set_target_pose(start)),            # twist -> target
        (0.4, lambda: ctrl.set_posture(q_other)),               # a posture far away
        (0.2, ctrl.reset),                                     # while moving
        (1.5, lambda: ctrl.set_target_pose(start)),
    ]
    dq, tw = _joint_accel_trace(robot, ctrl, script)
    dt = robot.dt_s
    acc = np.diff(tw, axis=0) / dt
    assert np.linalg.norm(acc[:, :3], axis=1).max() <= ctrl.max_linear_accel_m_s2 * (1 + 1e-9)
    assert np.linalg.norm(acc[:, 3:], axis=1).max() <= ctrl.max_angular_accel_rad_s2 * (1 + 1e-9)
    ddq = np.diff(dq, axis=0) / dt
    jerk = np.abs(np.diff(ddq, axis=0)).max(axis=1)  # change of joint acceleration per tick
    print("max joint acc", np.abs(ddq).max(), "max change per tick", jerk.max())
    assert np.abs(ddq).max() < 20.0, f"joint acceleration {np.abs(ddq).max():.1f} rad/s²"
    assert jerk.max() < 2.0, f"joint acceleration steps by {jerk.max():.1f} rad/s² at tick {jerk.argmax()}"
    # and the hand-overs still get there
    assert ctrl.at_target()


def test_hold_brakes_within_v2_over_2a_and_holds(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    ctrl.set_twist([0.05, 0.0, 0.0], frame="world")
    _run(robot, ctrl, 0.5)
    p0 = ctrl.commanded_pose.position
    ctrl.hold()
    _run(robot, ctrl, 0.3)
    travel = ctrl.commanded_pose.position - p0
    assert travel[0] == pytest.approx(0.05 ** 2 / (2 * ctrl.max_linear_accel_m_s2), rel=0.05)
    assert np.linalg.norm(travel[1:]) < 1e-9
    assert ctrl.at_target()
    assert np.abs(ctrl._dq_cmd).max() < 1e-9


def test_set_posture_moves_the_pull_target_at_its_rate(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot, posture_rate_rad_s=0.25)
    goal = HOME + 0.5
    ctrl.set_posture(goal)
    _run(robot, ctrl, 1.0)
    np.testing.assert_allclose(ctrl._posture, HOME + 0.25, atol=2e-3)
    _run(robot, ctrl, 1.2)
    np.testing.assert_allclose(ctrl._posture, goal, atol=1e-12)
