"""Arm kinematics and the Cartesian controller, on the PyBullet-free KinematicRobot: the robot,
the arm model and the position mode. The impedance mode and the hand-overs are tested in
``test_motion_impedance.py``, the joint-space moves and limits in ``test_motion_joints.py``.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from explore.errors import ConfigError, UnreachablePoseError
from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.robot import Robot
from explore.testing import padded_urdf
from explore.types import Pose, Wrench

from ._motion_helpers import HOME, IIWA, TOL_M, TOL_RAD, _run, make_robot, offset

# --- KinematicRobot --------------------------------------------------------------------


def test_kinematic_robot_implements_the_protocol_and_reads_the_pad_weight(padded) -> None:
    robot = make_robot(padded)
    assert isinstance(robot, Robot)
    assert robot.joint_names == tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
    assert robot.tool_pose().R[:, 2] @ np.array([0.0, 0.0, -1.0]) > 0.999  # pad faces down
    w = robot.raw_wrench()
    R = robot.ft_pose().R
    f = robot.pad.mass_kg * R.T @ robot.gravity
    np.testing.assert_allclose(w.force, f, atol=1e-12)
    np.testing.assert_allclose(w.torque, np.cross(robot.pad.com_in_ft_m, f), atol=1e-12)
    assert w.force[2] == pytest.approx(robot.pad.mass_kg * 9.81, rel=1e-3)  # ft z points down
    # ft = tool * surface_in_ft^-1: the ft origin is 6 mm behind the surface, same axes
    d = robot.tool_pose().position - robot.ft_pose().position
    np.testing.assert_allclose(d, robot.tool_pose().R[:, 2] * 0.006, atol=1e-12)
    assert robot.raw_tactile().counts.shape == (6, 14)
    assert not robot.raw_tactile().counts.any()


def test_kinematic_robot_scripts_wrench_and_tactile_frames(padded) -> None:
    def wrench(t: float, tool: Pose) -> Wrench:
        return Wrench(np.array([0.0, 0.0, 2.0]), np.zeros(3), frame="world")

    def tactile(t: float, tool: Pose) -> np.ndarray:
        return np.full((6, 14), 100.0 + 1000.0 * t)

    robot = make_robot(padded, external_wrench=wrench, tactile=tactile)
    weight = robot.pad.mass_kg * robot.ft_pose().R.T @ robot.gravity
    np.testing.assert_allclose(robot.raw_wrench().force, weight + robot.ft_pose().R.T @ [0, 0, 2.0],
                               atol=1e-12)
    seen = []
    for _ in range(20):
        robot.step()
        f = robot.raw_tactile()
        seen.append((f.sequence, f.time_s, int(f.counts[0, 0])))
    # 250 Hz sample-and-hold: a new frame every 4 steps, stamped with its sampling time
    assert sorted(set(seen)) == [(k, pytest.approx(k * 0.004), 100 + 4 * k) for k in range(6)]


def test_kinematic_robot_tracks_positions_and_integrates_torques(padded) -> None:
    robot = make_robot(padded)
    q = HOME + 0.1
    robot.command_joint_positions(q)
    robot.step()
    np.testing.assert_allclose(robot.joint_state().q, q)
    assert robot.joint_state().dq == pytest.approx(np.full(7, 0.1 / robot.dt_s))
    robot.step()  # now at rest
    # gravity compensation holds still, zero torque falls
    robot.command_joint_torques(robot.arm.gravity_torques(robot.joint_state().q))
    robot.step(200)
    np.testing.assert_allclose(robot.joint_state().q, q, atol=1e-9)
    robot.command_joint_torques(np.zeros(7))
    robot.step(100)
    assert np.max(np.abs(robot.joint_state().q - q)) > 1e-2
    # rate limit
    slow = make_robot(padded, rate_limit=True)
    slow.command_joint_positions(HOME + 1.0)
    slow.step()
    np.testing.assert_allclose(slow.joint_state().q - HOME, 10.0 * 0.001)  # 10 rad/s * dt


def test_kinematic_robot_rejects_bad_commands(padded) -> None:
    robot = make_robot(padded)
    with pytest.raises(ValueError, match="7 joints"):
        robot.command_joint_positions(np.zeros(6))
    with pytest.raises(ValueError, match="finite"):
        robot.command_joint_torques(np.full(7, np.nan))


# --- ArmModel ---------------------------------------------------------------------------


def test_model_checks_joint_order_and_frame_names(padded) -> None:
    urdf, _ = padded
    names = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
    assert ArmModel(urdf, "pad_surface", names).joint_names == names
    with pytest.raises(ConfigError, match="joint order"):
        ArmModel(urdf, "pad_surface", names[::-1])
    with pytest.raises(ConfigError, match="did you mean 'pad_surface'"):
        ArmModel(urdf, "pad_surfce")
    with pytest.raises(ConfigError, match="not found"):
        ArmModel(urdf.parent / "missing.urdf", "pad_surface")


def test_jacobian_matches_finite_differences_of_fk(padded) -> None:
    model = ArmModel(padded[0], "pad_surface")
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = rng.uniform(model.lower, model.upper) * 0.9
        J = model.jacobian(q)
        T0 = model.fk(q)
        h = 1e-6
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            T1 = model.fk(q + dq)
            v = (T1.position - T0.position) / h
            w = (T1.rotation * T0.rotation.inv()).as_rotvec() / h
            np.testing.assert_allclose(J[:3, i], v, atol=1e-5)
            np.testing.assert_allclose(J[3:, i], w, atol=1e-5)
    M = model.mass_matrix(q)
    np.testing.assert_allclose(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    # gravity torques are the gradient of the potential energy
    g = model.gravity_torques(q)
    for i in range(7):
        dq = np.zeros(7)
        dq[i] = 1e-6
        V = [pin.computePotentialEnergy(model.model, model.data, q + s * dq) for s in (1, -1)]
        assert g[i] == pytest.approx((V[0] - V[1]) / 2e-6, abs=1e-5)


@pytest.mark.parametrize("tool", ["lbr_iiwa_link_7", "pad_surface"])
def test_ik_reaches_random_reachable_targets(padded, tool: str) -> None:
    model = ArmModel(IIWA if tool == "lbr_iiwa_link_7" else padded[0], tool)
    rng = np.random.default_rng(42)
    for _ in range(40):
        target = model.fk(rng.uniform(model.lower, model.upper))
        q = model.ik(target, HOME)
        assert np.all(q >= model.lower) and np.all(q <= model.upper)
        e_m, e_rad = model.fk(q).distance_to(target)
        assert e_m < TOL_M and e_rad < TOL_RAD


@pytest.mark.parametrize("arm, trial, direction", [("iiwa", 0, 0), ("iiwa", 7, 3), ("panda", 0, 1),
                                                  ("panda", 9, 2)])
def test_ik_from_a_joint_at_its_bound_moves_the_others(arm: str, trial: int, direction: int) -> None:
    """A pose 2 cm from a configuration with one joint at its IK bound, from that seed and
    no restarts (as a move's reach check seeds from where the arm is): the joint stays at
    its bound, the others make the move. (With the step clamped after the solve, these
    stalled at 0.1–1 mm: 'depart: IK did not converge' at a few cm from where the arm was.)"""
    model = ArmModel(padded_urdf(arm)[0], "pad_surface")
    rng = np.random.default_rng(1)
    for t in range(trial + 1):  # the draws of the survey these cases come from
        q = rng.uniform(model.ik_lower, model.ik_upper)
        k = t % model.n_joints
        q[k] = model.ik_lower[k] if t % 2 else model.ik_upper[k]
    P = model.fk(q)
    dp = (np.eye(3).tolist() + (-np.eye(3)).tolist())[direction]
    target = Pose(P.position + 0.02 * np.array(dp), P.quat_xyzw)
    sol = model.ik(target, q0=q, restarts=0)
    e_m, e_rad = model.fk(sol).distance_to(target)
    assert e_m < 1e-4 and e_rad < 1e-3
    assert np.all(sol >= model.ik_lower) and np.all(sol <= model.ik_upper)


def test_ik_of_an_unreachable_target_says_how_far_off_it_is(padded) -> None:
    model = ArmModel(padded[0], "pad_surface")
    target = Pose(model.fk(HOME).position + np.array([2.0, 0.0, 0.0]))
    with pytest.raises(UnreachablePoseError, match=r"residual \d+\.\d+ mm / \d+\.\d+ deg") as info:
        model.ik(target, HOME)
    assert "2.64" in str(info.value)  # the target is in the message


# --- CartesianController: position mode -------------------------------------------------


def _speeds(poses: list[Pose], dt: float) -> tuple[np.ndarray, np.ndarray]:
    lin = np.array([np.linalg.norm(b.position - a.position) / dt for a, b in zip(poses, poses[1:], strict=False)])
    ang = np.array([a.distance_to(b)[1] / dt for a, b in zip(poses, poses[1:], strict=False)])
    return lin, ang


@pytest.mark.parametrize(
    "dp, axis, deg",
    [((0.1, 0.0, 0.0), "x", 20.0), ((0.0, -0.08, 0.06), "y", -20.0), ((-0.05, 0.05, 0.07), "z", 25.0)],
)
def test_position_mode_reaches_targets_within_limits(padded, dp, axis, deg) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot, max_linear_speed_m_s=0.1, max_angular_speed_rad_s=0.5)
    start = robot.tool_pose()
    target = offset(start, dp, axis, deg)
    t0 = robot.time_s()
    poses = [start]
    ctrl.set_target_pose(target)
    while not ctrl.at_target(TOL_M, TOL_RAD):
        assert robot.time_s() - t0 < 5.0, ctrl.error()
        ctrl.update()
        robot.step()
        poses.append(robot.tool_pose())
    lin, ang = _speeds(poses, robot.dt_s)
    assert lin.max() <= 0.1 * 1.01 and ang.max() <= 0.5 * 1.01
    assert lin.max() > 0.099  # the trapezoid reaches its cruise speed on 10 cm
    # the move takes about distance / speed + speed / accel
    assert robot.time_s() - t0 == pytest.approx(np.linalg.norm(dp) / 0.1 + 0.1, abs=0.05)
    # and then holds exactly: differential IK from the commanded q does not drift
    _run(robot, ctrl, 1.0)
    e_m, e_rad = ctrl.error()
    assert e_m < 1e-6 and e_rad < 1e-6
    assert ctrl.commanded_pose.distance_to(target)[0] < 1e-9


def test_move_to_returns_false_on_timeout_and_update_never_steps(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    ctrl.update()
    ctrl.update()
    assert robot.time_s() == 0.0
    far = offset(robot.tool_pose(), (-0.2, 0.0, 0.0), "x", 0.0)
    assert not move_to(robot, ctrl, far, timeout_s=0.5)
    assert move_to(robot, ctrl, far, timeout_s=5.0)


def test_twist_in_tool_frame_moves_along_the_tool_axis(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    start = robot.tool_pose()
    ctrl.set_twist([0.0, 0.0, 0.05], frame="tool")
    _run(robot, ctrl, 1.0)
    ctrl.hold()
    _run(robot, ctrl, 0.2)
    end = robot.tool_pose()
    d = end.position - start.position
    z = start.R[:, 2]
    # the ramp-up loses v²/2a, the braking of hold() (at the same 1 m/s²) adds it back
    assert d @ z == pytest.approx(0.05, abs=1e-4)
    assert np.linalg.norm(d - (d @ z) * z) < 1e-6
    assert start.distance_to(end)[1] < 1e-6
    assert ctrl.at_target()


def test_twist_in_world_frame_turns_about_the_tool_origin_and_is_clipped(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot, max_angular_speed_rad_s=0.3)
    start = robot.tool_pose()
    ctrl.set_twist([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], frame="world")  # clipped to 0.3 rad/s
    poses = _run(robot, ctrl, 1.0)
    _, ang = _speeds(poses, robot.dt_s)
    assert ang.max() <= 0.3 * 1.01
    end = robot.tool_pose()
    assert np.linalg.norm(end.position - start.position) < 1e-6
    turn = (end.rotation * start.rotation.inv()).as_rotvec()
    # minus the ramp-up and the smoothing's lag (2 tau = 10 ms at 0.3 rad/s)
    assert turn[2] == pytest.approx(0.3 * (1.0 - 0.5 * 0.3 / 5.0) - 2 * ctrl.smoothing_time_s * 0.3, abs=2e-3)
    assert np.linalg.norm(turn[:2]) < 1e-6


def test_position_mode_respects_joint_speed_limits(padded) -> None:
    robot = make_robot(padded, rate_limit=True)
    ctrl = CartesianController(robot)
    target = offset(robot.tool_pose(), (0.05, 0.05, 0.0), "x", 10.0)
    assert move_to(robot, ctrl, target, timeout_s=5.0)


def test_an_unreachable_target_saturates_safely_and_shows_in_the_ik_residual(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    far = offset(robot.tool_pose(), (0.6, 0.0, 0.0), "x", 0.0)
    assert not move_to(robot, ctrl, far, timeout_s=8.0)
    q = robot.joint_state().q
    assert np.all(np.isfinite(q))
    assert np.all(q >= robot.joint_limits.lower) and np.all(q <= robot.joint_limits.upper)
    assert ctrl.ik_residual()[0] > 0.05
    assert ctrl.error()[0] > 0.05
    # stretched out, at the singularity: the joints rest (no whipping about the singular
    # direction), and the controller's estimate of the smallest singular value is right
    dq = []
    for _ in range(500):
        ctrl.update()
        robot.step()
        dq.append(np.abs(ctrl._dq_cmd).max())
    assert max(dq) < 0.05
    sigma = np.linalg.svd(ctrl.model.jacobian(ctrl.commanded_q), compute_uv=False)[-1]
    assert sigma < ctrl.singular_value_threshold
    assert ctrl.singular_value == pytest.approx(sigma, rel=0.05)
    # and it comes back
    ctrl.reset()
    assert move_to(robot, ctrl, offset(robot.tool_pose(), (-0.1, 0.0, -0.1), "x", 0.0), timeout_s=5.0)
    # the arm, held back by its acceleration limit on the way out of the stretched pose,
    # catches up with the commanded pose once it is at rest
    _run(robot, ctrl, 0.5)
    assert ctrl.ik_residual()[0] < 1e-5


def test_reset_resynchronises_with_the_measured_state(padded) -> None:
    robot = make_robot(padded)
    ctrl = CartesianController(robot)
    robot.set_joint_positions(HOME + 0.05)  # moved by someone else
    ctrl.reset()
    assert ctrl.commanded_pose.distance_to(robot.tool_pose())[0] < 1e-12
    pose = robot.tool_pose()
    _run(robot, ctrl, 0.5)  # holds that pose (the null-space posture stays the old one)
    assert robot.tool_pose().distance_to(pose)[0] < 1e-6
    assert robot.tool_pose().distance_to(pose)[1] < 1e-6
