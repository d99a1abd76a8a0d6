"""Arm kinematics and the Cartesian controller, on the PyBullet-free KinematicRobot."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet_data
import pytest
from scipy.spatial.transform import Rotation

from explore.errors import ConfigError, UnreachablePoseError
from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.robot import Robot
from explore.testing import KinematicRobot, padded_urdf
from explore.types import PadGeometry, Pose, Wrench

DATA = Path(pybullet_data.getDataPath())
IIWA = DATA / "kuka_iiwa" / "model.urdf"
HOME = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])  # pad facing down, 0.64 m out
TOL_M = 5e-4
TOL_RAD = float(np.deg2rad(0.5))


@pytest.fixture(scope="module")
def padded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, PadGeometry]:
    return padded_urdf("iiwa")


def make_robot(padded: tuple[Path, PadGeometry], **kwargs: object) -> KinematicRobot:
    urdf, pad = padded
    kwargs.setdefault("q0", HOME)
    return KinematicRobot(urdf, "pad_surface", pad, **kwargs)  # type: ignore[arg-type]


def offset(pose: Pose, dp: tuple[float, float, float], axis: str, deg: float) -> Pose:
    """``pose`` moved by ``dp`` (world) and turned by ``deg`` about its own ``axis``."""
    rot = pose.rotation * Rotation.from_euler(axis, deg, degrees=True)
    return Pose(pose.position + np.asarray(dp), rot.as_quat())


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


def _run(robot: KinematicRobot, ctrl: CartesianController, seconds: float) -> list[Pose]:
    poses = []
    for _ in range(int(round(seconds / robot.dt_s))):
        ctrl.update()
        robot.step()
        poses.append(robot.tool_pose())
    return poses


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


def _joint_accel_trace(robot, ctrl, script) -> tuple[np.ndarray, np.ndarray]:
    """Run ``script`` (a list of (seconds, action or None)) tick by tick; return the
    commanded joint velocities and the commanded tool twists of every tick."""
    dq, tw = [], []
    for duration, action in script:
        if action is not None:
            action()
        for _ in range(int(round(duration / robot.dt_s))):
            ctrl.update()
            robot.step()
            dq.append(ctrl._dq_cmd.copy())
            tw.append(ctrl.commanded_twist)
    return np.asarray(dq), np.asarray(tw)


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
