"""The Cartesian controller's joint-space moves and joint limits, on the PyBullet-free
KinematicRobot.
"""
from __future__ import annotations

import numpy as np
import pytest

from explore.errors import ConfigError, UnreachablePoseError
from explore.haptic.motion import CartesianController, move_to
from explore.testing import KinematicRobot, padded_urdf

from ._motion_helpers import HOME, TOL_M, _joint_accel_trace, _run, make_robot, offset

# --- CartesianController: joint-space moves and limits -----------------------------------


def test_joint_move_arrives_on_every_joint_together_within_its_limits(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    goal = HOME + np.deg2rad([120.0, -20.0, 30.0, 20.0, -40.0, 15.0, 90.0])
    ctrl.set_joint_target(goal, speed_rad_s=0.8, accel_rad_s2=1.5)
    assert ctrl.joint_move_active and not ctrl.at_target()
    trace, ticks = [], 0
    while ctrl.joint_move_active and ticks < 20000:
        ctrl.update()
        robot.step()
        trace.append(ctrl._q_cmd.copy())
        ticks += 1
    q = np.asarray(trace)
    np.testing.assert_allclose(q[-1], goal, atol=1e-9)
    # along the joint line: every joint is the same fraction of the way at every tick
    frac = (q - HOME) / (goal - HOME)
    assert np.ptp(frac, axis=1).max() < 1e-6
    dq = np.diff(q, axis=0) / robot.dt_s
    assert np.abs(dq).max() <= 0.8 * (1 + 1e-6)  # the fastest joint at the asked speed
    ddq = np.diff(dq, axis=0) / robot.dt_s
    assert np.abs(ddq).max() <= 1.5 * 1.2  # the stopping profile's last ticks, smoothed
    # the Cartesian side takes over where the joints went: the target is the pose there,
    # the null-space posture too (it holds there, without a pull back to HOME)
    assert ctrl.at_target()
    np.testing.assert_allclose(ctrl._posture, goal, atol=1e-12)
    _run(robot, ctrl, 0.5)
    np.testing.assert_allclose(robot.joint_state().q, goal, atol=1e-6)
    assert move_to(robot, ctrl, offset(robot.tool_pose(), (0.0, 0.0, 0.05), "x", 0.0), timeout_s=5.0)


def test_joint_move_brakes_on_hold_and_hands_over_to_a_pose_target_without_a_step(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    goal = HOME + np.deg2rad([90.0, 0.0, 0.0, 20.0, 0.0, 0.0, 0.0])
    script = [
        (0.8, lambda: ctrl.set_joint_target(goal, speed_rad_s=0.6, accel_rad_s2=1.0)),
        (1.0, ctrl.hold),                                    # brakes along the joint line
        (0.5, lambda: ctrl.set_joint_target(goal, speed_rad_s=0.6, accel_rad_s2=1.0)),
        (1.0, lambda: ctrl.set_target_pose(offset(robot.tool_pose(), (0.05, 0.0, 0.0), "x", 0.0))),
    ]
    dq, _ = _joint_accel_trace(robot, ctrl, script)
    ddq = np.diff(dq, axis=0) / robot.dt_s
    assert np.abs(ddq).max() < 20.0, f"joint acceleration {np.abs(ddq).max():.1f} rad/s²"
    assert not ctrl.joint_move_active
    with pytest.raises(UnreachablePoseError, match="outside"):
        ctrl.set_joint_target(np.asarray(robot.joint_limits.upper) + 0.1)
    ctrl.set_mode("impedance")
    with pytest.raises(ConfigError, match="position mode"):
        ctrl.set_joint_target(HOME)


def test_commanded_joints_stay_inside_the_limit_margin(padded) -> None:
    """A target beyond a joint limit: the command stops the margin short of the limit (a
    command on the limit stop is a push into it at full effort), and the IK keeps to the
    same range."""
    from explore.haptic.motion import JOINT_LIMIT_MARGIN_RAD

    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    lower, upper = robot.joint_limits.lower, robot.joint_limits.upper
    far = offset(robot.tool_pose(), (-0.45, 0.0, -0.3), "x", 0.0)  # in at the base: folds the elbow
    move_to(robot, ctrl, far, timeout_s=8.0)
    q = ctrl._q_cmd
    gap = np.minimum(q - lower, upper - q)
    assert gap.min() >= JOINT_LIMIT_MARGIN_RAD - 1e-9
    assert gap.min() < JOINT_LIMIT_MARGIN_RAD + 0.05  # it did go to the margin
    model = ctrl.model
    q_ik = model.ik(robot.tool_pose(), q0=HOME)
    assert np.all(q_ik >= model.ik_lower - 1e-12) and np.all(q_ik <= model.ik_upper + 1e-12)


def test_the_commanded_joint_velocity_changes_at_most_at_the_joint_acceleration_limit(padded) -> None:
    """A move at the default speeds through a configuration where the IK asks for a
    joint-velocity step of thousands of rad/s² in one tick (checked without the limit):
    the command keeps to the limit and the move arrives all the same."""
    def trace(limit: float | None) -> tuple[float, bool]:
        robot = make_robot(padded)
        ctrl = CartesianController(robot, joint_accel_limit_rad_s2=limit)
        target = offset(robot.tool_pose(), (0.1, -0.1, 0.05), "y", 20.0)
        dq, _ = _joint_accel_trace(robot, ctrl, [(0.1, lambda: ctrl.set_target_pose(target)), (4.0, None)])
        return float(np.abs(np.diff(dq, axis=0)).max()) / robot.dt_s, ctrl.at_target()

    free, _ = trace(None)
    assert free > 1000.0  # the scenario does ask for it
    limited, arrived = trace(30.0)
    assert limited <= 30.0 * (1 + 1e-9)
    assert arrived


def test_a_joint_at_the_edge_of_its_range_hands_its_share_of_the_motion_to_the_others(padded) -> None:
    """Joint 1 frozen (its range one value wide): a 6 cm move sideways is tracked by the
    other six joints tick by tick, not caught up after the clamp took joint 1's share."""
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    ctrl._lower[0] = ctrl._upper[0] = HOME[0]
    ctrl.reset()
    target = offset(robot.tool_pose(), (0.0, 0.06, 0.0), "x", 0.0)
    ctrl.set_target_pose(target)
    worst = 0.0
    for _ in range(1500):
        ctrl.update()
        robot.step()
        worst = max(worst, ctrl.ik_residual()[0])
    assert robot.joint_state().q[0] == pytest.approx(HOME[0], abs=1e-12)
    assert ctrl.at_target()
    assert robot.tool_pose().distance_to(target)[0] < TOL_M
    # the residual is the IK step's error before the step: one tick of motion at 0.1 m/s
    assert worst < 2.5e-4, f"the tool fell {worst * 1e3:.2f} mm behind its commanded pose"


def test_the_posture_pull_never_moves_the_tool_near_a_singularity(padded) -> None:
    """Near a singularity (σ below the damping threshold, so the IK is damped along the
    near-singular direction) the null-space posture pull keeps the tool where it is: held at
    a pose with σ ≈ 0.04 (a drawn box pose's scan) and pulled towards that run's posture,
    the joints move and the tool does not."""
    q0 = np.array([1.179, -0.144, 1.53, -1.625, 0.514, 1.513, 2.707])
    robot = make_robot(padded, q0=q0)
    ctrl = CartesianController(robot)
    start = robot.tool_pose()
    ctrl.update()
    assert ctrl.singular_value < ctrl.singular_value_threshold
    ctrl.set_posture(np.array([0.832, -0.308, 1.74, -1.082, 0.333, 1.985, 2.718]))   # that run's
    poses = _run(robot, ctrl, 2.0)
    drift = max(start.distance_to(p)[0] for p in poses)
    turn = max(start.distance_to(p)[1] for p in poses)
    assert drift < 2e-4 and turn < np.deg2rad(0.05), (drift, np.rad2deg(turn))
    assert np.abs(robot.joint_state().q - q0).max() > 0.01    # the pull did move the joints


def test_the_commanded_acceleration_asks_no_joint_for_more_than_its_torque_share() -> None:
    """On the Panda with its URDF effort limits (87 / 12 N·m): a move sideways with a turn
    that, with the joint-acceleration limit alone, asks the heavy joints for accelerations
    whose torque ``M(q) q'' + g(q)`` goes past 0.9 of their effort (the servo makes a
    commanded acceleration within one step); with the torque share (0.6) no joint is asked
    for more than its share (up to the inertia's 10-tick refresh), and the move arrives."""
    urdf, pad = padded_urdf("panda")
    home = np.deg2rad([0.0, -10.0, 0.0, -120.0, 0.0, 110.0, 45.0])

    def trace(share: float | None) -> tuple[float, bool]:
        robot = KinematicRobot(urdf, "pad_surface", pad, q0=home)
        ctrl = CartesianController(robot, joint_torque_share=share, max_linear_speed_m_s=0.5,
                                   max_linear_accel_m_s2=20.0, max_angular_speed_rad_s=3.0,
                                   max_angular_accel_rad_s2=60.0)
        target = offset(robot.tool_pose(), (0.15, -0.15, 0.05), "y", 30.0)
        effort = robot.joint_limits.effort
        model = ctrl.model
        worst, q_last, dq_last = 0.0, ctrl._q_cmd.copy(), ctrl._dq_cmd.copy()
        ctrl.set_target_pose(target)
        for _ in range(int(round(6.0 / robot.dt_s))):  # 1.7 s without the share, 3.8 s with
            ctrl.update()
            robot.step()
            ddq = (ctrl._dq_cmd - dq_last) / robot.dt_s
            tau = model.mass_matrix(q_last) @ ddq + model.gravity_torques(q_last)
            worst = max(worst, float(np.max(np.abs(tau) / effort)))
            q_last, dq_last = ctrl._q_cmd.copy(), ctrl._dq_cmd.copy()
        return worst, ctrl.at_target()

    free, _ = trace(None)
    assert free > 0.9  # the scenario does ask for it
    shared, arrived = trace(0.6)
    assert shared <= 0.65, shared
    assert arrived
