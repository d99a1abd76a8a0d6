"""The simulated arm: loading from YAML, F/T sign and accuracy, determinism, bad input."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as p
import pytest

from explore.errors import ConfigError
from explore.robot import Robot
from sim.arm import ROBOT_FILES, load_robot_file
from sim.robot import SimRobot
from sim.world import World

ROBOTS = ["iiwa", "panda"]


@pytest.fixture(params=ROBOTS)
def robot(request):
    with World(seed=3) as world:
        yield SimRobot(world, request.param)


def test_implements_the_robot_protocol(robot: SimRobot) -> None:
    assert isinstance(robot, Robot)
    assert robot.n_joints == 7
    assert robot.raw_tactile().counts.shape == (robot.tactile_spec.rows, robot.tactile_spec.cols)


def test_holds_home_posture_with_pad_facing_down(robot: SimRobot) -> None:
    robot.step(500)
    q = robot.joint_state().q
    assert np.max(np.abs(q - robot.q_home)) < 1e-4
    normal = robot.tool_pose().R[:, 2]
    assert normal[2] < -0.99  # the shipped home postures press downwards
    assert robot.time_s() == pytest.approx(0.5)


def _contact_force_in_ft(robot: SimRobot, raw: np.ndarray) -> np.ndarray:
    R = robot.ft_pose().R
    return raw[:3] - robot.pad.mass_kg * R.T @ robot.gravity


def test_free_space_reading_is_the_pad_weight(robot: SimRobot) -> None:
    robot.step(200)
    R = robot.ft_pose().R
    expected = robot.pad.mass_kg * R.T @ robot.gravity
    readings = []
    for _ in range(200):
        robot.step()
        readings.append(robot.raw_wrench().force)
    mean = np.mean(readings, axis=0)
    assert np.allclose(mean, expected, atol=0.03)


def _ideal_ft_spec(robot_name: str = "iiwa"):
    """The robot's F/T spec without its calibration error (noise and range kept)."""
    with World(seed=0) as world:
        spec = SimRobot(world, robot_name).ft_spec
    return spec.model_copy(update={"calibration_error_fs": 0.0})


def _mean_reading_under_load(load_n: float, seed: int = 5, ft_spec=None) -> tuple[np.ndarray, np.ndarray]:
    """(mean contact force in F/T axes, expected one) for a known push on the pad centre."""
    with World(seed=seed) as world:
        robot = SimRobot(world, "iiwa", ft_spec=ft_spec)
        robot.step(300)
        samples = []
        for k in range(400):
            surface = robot.tool_pose()
            push = -surface.R[:, 2] * load_n  # along -z_tool (into the pad)
            p.applyExternalForce(robot.body, robot.surface_link, push.tolist(),
                                 surface.position.tolist(), p.WORLD_FRAME, physicsClientId=world.client)
            robot.step()
            if k >= 200:
                samples.append(_contact_force_in_ft(robot, robot.raw_wrench().as_array()))
        return np.mean(samples, axis=0), robot.ft_pose().R.T @ (-robot.tool_pose().R[:, 2] * load_n)


@pytest.mark.parametrize("seed", [5, 6, 7])
def test_ft_reading_is_within_the_sensors_accuracy_class(seed: int) -> None:
    """The shipped FTC 50-40 has a 5 % class: its calibration error shows at 20 N, inside it."""
    f, expected = _mean_reading_under_load(20.0, seed)
    err = np.linalg.norm(f - expected) / 20.0
    assert err < 0.05
    ideal, _ = _mean_reading_under_load(20.0, seed, _ideal_ft_spec())
    assert np.linalg.norm(ideal - expected) / 20.0 < 0.01  # the rest is the calibration error
    assert np.linalg.norm(f - ideal) / 20.0 > 0.002


def test_calibration_error_is_fixed_per_sensor_and_scales_with_the_load() -> None:
    """Same seed, same sensor: the same error matrix; twice the load, twice the error."""
    f1, e1 = _mean_reading_under_load(8.0, 9)
    f2, e2 = _mean_reading_under_load(16.0, 9)
    assert np.allclose(f2 - e2, 2.0 * (f1 - e1), atol=0.03)


@pytest.mark.parametrize("load_n", [2.0, 8.0, 20.0])
def test_ft_reading_matches_a_known_load_within_2_percent(load_n: float) -> None:
    """A known force on the pad surface centre, pushing the pad back towards the flange
    (sensor without calibration error: the simulated joint sensor itself is this exact)."""
    f, expected_ft = _mean_reading_under_load(load_n, 5, _ideal_ft_spec())
    assert np.linalg.norm(f - expected_ft) / load_n < 0.02


def test_same_seed_same_sensor_stream() -> None:
    def stream(seed: int) -> tuple[np.ndarray, np.ndarray]:
        with World(seed=seed) as world:
            robot = SimRobot(world, "iiwa")
            w, t = [], []
            for _ in range(60):
                robot.step(5)
                w.append(robot.raw_wrench().as_array())
                t.append(robot.raw_tactile().counts.copy())
            return np.array(w), np.array(t)

    a, b, c = stream(11), stream(11), stream(12)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])


def test_every_shipped_robot_file_loads() -> None:
    paths = ROBOT_FILES.paths()  # the package's folder, wherever pytest runs from
    assert {"iiwa", "panda"} <= {p.stem for p in paths}
    for path in paths:
        rf, folder = load_robot_file(path)
        assert rf.urdf_path(folder).exists()


@pytest.mark.parametrize(
    "change, line, key, words",
    [
        (("flange_link: lbr_iiwa_link_7", "flange_lnk: lbr_iiwa_link_7"), 7, "flange_lnk", "did you mean 'flange_link'"),
        (("tactile: wts0614", "tactile: wts0641"), None, "tactile", "did you mean 'wts0614'"),
        (("  mass_kg: 0.05", "  mass_kg: -1"), None, "pad.mass_kg", "greater than 0"),
        (("urdf: pybullet_data:kuka_iiwa/model.urdf", "urdf: nowhere/model.urdf"), None, "urdf", "not found"),
    ],
)
def test_malformed_robot_file_gives_one_located_line(tmp_path: Path, change, line, key, words) -> None:
    text = Path("sim/robots/iiwa.yaml").read_text()
    old, new = change
    assert old in text
    bad = tmp_path / "bad_robot.yaml"
    bad.write_text(text.replace(old, new))
    with pytest.raises(ConfigError) as err:
        load_robot_file(bad)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{bad}:") or "bad_robot.yaml:" in msg
    expected_line = line or next(i for i, l in enumerate(bad.read_text().splitlines(), 1) if new.strip() in l)
    assert f"bad_robot.yaml:{expected_line}:" in msg
    assert f"'{key}'" in msg
    assert words in msg


def test_panda_gripper_is_replaced_by_the_pad() -> None:
    with World() as world:
        robot = SimRobot(world, "panda")
        names = {p.getJointInfo(robot.body, j, physicsClientId=world.client)[12].decode()
                 for j in range(p.getNumJoints(robot.body, physicsClientId=world.client))}
        assert "panda_hand" not in names and "panda_leftfinger" not in names
        assert {"ft_body", "pad", "pad_surface"} <= names


def _free_space_torques(seed: int, ft_spec, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """(raw torque readings, the sensor's drift offset at each) over ``steps`` 1 ms steps."""
    with World(seed=seed) as world:
        robot = SimRobot(world, "iiwa", ft_spec=ft_spec)
        out, drift = [], []
        for _ in range(steps):
            robot.step()
            out.append(robot.raw_wrench().torque.copy())
            drift.append(robot.ft.drift[3:])
        return np.array(out), np.array(drift)


def test_zero_drift_is_off_in_the_datasheet_sensor_and_on_in_the_rig_sensor() -> None:
    from sim.sensor_files import load_sensor_file

    assert _ideal_ft_spec().drift_torque_nm == 0.0
    rig = load_sensor_file("ftc50_40_drift").force_torque
    assert rig.drift_torque_nm > 0 and rig.noise_torque_nm == _ideal_ft_spec().noise_torque_nm


def test_zero_drift_adds_a_slow_offset_and_leaves_the_noise_stream_alone() -> None:
    """Same seed with and without drift: the readings differ by exactly the drift offset,
    which is almost constant over a press (50 ms) and wanders with its stationary spread."""
    base = _ideal_ft_spec()
    sigma, tau = 0.02, 0.05
    drifting = base.model_copy(update={"drift_torque_nm": sigma, "drift_time_s": tau})
    clean, zero = _free_space_torques(11, base, 3000)
    dirty, drift = _free_space_torques(11, drifting, 3000)
    assert np.all(zero == 0.0)
    assert np.allclose(dirty - clean, drift, atol=1e-12)
    # 5 ms apart (a tenth of tau) the offset is strongly correlated: exp(-0.1) = 0.90
    x = drift - drift.mean(axis=0)
    lag5 = float((x[5:] * x[:-5]).sum() / (x * x).sum())
    assert 0.8 < lag5 < 0.97
    # over 3 s = 60 tau: its spread is sigma (about 60 independent values per axis)
    assert 0.7 * sigma < drift.std(axis=0).mean() < 1.3 * sigma
    assert drift.std() > 3 * base.noise_torque_nm  # far above the white noise


def test_a_robot_whose_home_is_inside_an_object_is_refused() -> None:
    """The arm starts at home_q_deg: a link inside an object would be pushed out with every
    joint at its effort limit and the F/T reading the push (the Panda's old home put the pad
    13 mm into the default plan's box)."""
    from explore.errors import SimulationError

    with World(seed=0) as world:
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.05, 0.05, 0.05], physicsClientId=world.client)
        p.createMultiBody(0, shape, -1, [0.643, 0.0, 0.30], physicsClientId=world.client)  # the iiwa's pad at home
        with pytest.raises(SimulationError, match=r"link '.*' is .* mm inside body 0"):
            SimRobot(world, "iiwa")
    with World(seed=0) as world:  # clear of it: fine
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.05, 0.05, 0.05], physicsClientId=world.client)
        p.createMultiBody(0, shape, -1, [0.643, 0.0, 0.15], physicsClientId=world.client)
        SimRobot(world, "iiwa")


@pytest.mark.parametrize("arm", ["iiwa", "panda"])
def test_under_torque_control_the_measured_joint_torques_are_those_applied(arm: str) -> None:
    """PyBullet reports a TORQUE_CONTROL joint's applied torque as that of its disabled
    velocity motor (about 0): the measured torques must be what the joints carry, so that the
    arm's dynamics (Pinocchio's RNEA on the measured motion) explain them and the outside-pad
    check and the safety monitor read the truth under impedance control too."""
    import pinocchio as pin

    from explore.haptic.motion import ArmModel

    with World(seed=0) as world:
        robot = SimRobot(world, arm)
        model = ArmModel.from_robot(robot)
        push = np.zeros(robot.n_joints)
        push[1], push[3] = 0.5, 0.3
        prev = robot.joint_state()
        worst = 0.0
        for i in range(600):
            js = robot.joint_state()
            tau = pin.rnea(model.model, model.data, js.q, js.dq, np.zeros(robot.n_joints)) + (push if i < 200 else 0.0)
            robot.command_joint_torques(tau)
            robot.step()
            now = robot.joint_state()
            assert np.allclose(now.tau, np.clip(tau, -robot.joint_limits.effort, robot.joint_limits.effort))
            ddq = (now.dq - js.dq) / robot.dt_s
            explained = pin.rnea(model.model, model.data, now.q, now.dq, ddq)
            if i > 0:
                worst = max(worst, float(np.max(np.abs(now.tau - explained) / robot.joint_limits.effort)))
            prev = now
        assert np.abs(prev.dq).max() > 1e-3  # the push moved the arm
        assert worst < 0.01, worst
