"""Fault injection (sim.faults): each fault changes the read-outs as declared, from the
run's generator; --fault and the sensor file's faults: section are validated."""
from __future__ import annotations

import textwrap

import numpy as np
import pytest

from explore.app.cli import main
from explore.errors import ConfigError
from explore.specs import FaultSpec
from explore.types import Pose, TactileFrame, Wrench
from sim.arm import load_robot_file
from sim.faults import FaultInjector, faults_from_sensor_refs, parse_fault_args
from sim.sensor_files import load_sensor_file

RF = load_robot_file("iiwa")[0]
TS, FT = RF.tactile_spec(), RF.ft_spec()


def injector(**kw) -> FaultInjector:
    return FaultInjector(FaultSpec(**kw), np.random.default_rng(0), TS, FT)


def frame(t: float = 0.0, value: int = 5) -> TactileFrame:
    return TactileFrame(np.full((TS.rows, TS.cols), value, dtype=np.int32), t, TS, 0)


def wrench(t: float = 1.0, fz: float = -10.0) -> Wrench:
    return Wrench(np.array([0.5, 0.0, fz]), np.array([0.3, 0.0, 0.0]), t)


def test_tactile_faults() -> None:
    inj = injector(stuck_taxels=3, dead_taxels=4)
    out = inj.frame(frame()).counts.reshape(-1)
    assert np.all(out[inj.dead_index] == 0) and np.array_equal(out[inj.stuck_index], inj.stuck_value)
    assert np.all(inj.stuck_value > TS.threshold_counts) and len(set(inj.dead_index) & set(inj.stuck_index)) == 0
    assert np.sum(out == 5) == TS.rows * TS.cols - 7
    inj = injector(tactile_nan=1.0)
    assert np.all(np.isnan(inj.frame(frame()).counts))
    inj = injector(tactile_dropout=0.5)
    lost = sum(inj.frame(frame(i * 0.004)) is None for i in range(400))
    assert 150 < lost < 250 and inj.counts["frames_dropped"] == lost


def test_ft_faults() -> None:
    w = injector(ft_saturation_n=6.0).wrench(wrench())
    assert w.force[2] == -6.0 and w.force[0] == 0.5
    assert abs(w.torque[0]) == pytest.approx(4.0 * 6.0 / 150.0)
    inj = injector(ft_bias_drift_n_per_s=2.0)
    d = inj.wrench(wrench(t=3.0)).force - wrench().force
    assert np.linalg.norm(d) == pytest.approx(6.0) and np.allclose(d / 6.0, inj.drift_dir)
    assert np.all(np.isnan(injector(ft_nan=1.0).wrench(wrench()).force))
    late = injector(ft_nan=1.0, onset_s=5.0).wrench(wrench(t=1.0))
    assert np.all(np.isfinite(late.force))  # before the onset the sensor is fine


def test_same_seed_same_faults() -> None:
    a = FaultInjector(FaultSpec(stuck_taxels=5, tactile_dropout=0.3), np.random.default_rng(11), TS, FT)
    b = FaultInjector(FaultSpec(stuck_taxels=5, tactile_dropout=0.3), np.random.default_rng(11), TS, FT)
    assert np.array_equal(a.stuck_index, b.stuck_index)
    assert [a.frame(frame(i)) is None for i in range(50)] == [b.frame(frame(i)) is None for i in range(50)]


def test_fault_args() -> None:
    f = parse_fault_args(["tactile_dropout=0.3", "ft_saturation_n=12"])
    assert f.tactile_dropout == 0.3 and f.ft_saturation_n == 12.0
    assert f.active == ["tactile_dropout", "ft_saturation_n"]
    for bad, match in (("tactil_dropout=0.3", "did you mean 'tactile_dropout'"),
                       ("tactile_dropout=2", "less than 1"), ("stuck_taxels=x", "stuck_taxels=x"),
                       ("latency_s", "expected NAME=VALUE")):
        with pytest.raises(ConfigError, match=match) as e:
            parse_fault_args([bad])
        assert "\n" not in str(e.value)


def test_cli_fault_errors_are_one_line(capsys) -> None:
    assert main(["run", "default", "--fault", "ft_nan=-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("explore: error: --fault ft_nan=-1") and "\n" not in err


def test_sensor_file_faults_section(tmp_path) -> None:
    p = tmp_path / "faulty.yaml"
    p.write_text(textwrap.dedent("""\
        kind: sensor
        tactile: {name: faulty, rows: 6, cols: 14}
        faults:
          dead_taxels: 3
          latency_s: 0.01
    """))
    assert load_sensor_file(p).faults.dead_taxels == 3
    f = faults_from_sensor_refs([p, "ftc50_40"])
    assert f.active == ["dead_taxels", "latency_s"]
    p.write_text("kind: sensor\ntactile: {rows: 6}\nfaults:\n  dead_taxel: 3\n")
    with pytest.raises(ConfigError, match=r"faulty.yaml:4.*dead_taxel.*did you mean 'dead_taxels'"):
        load_sensor_file(p)


def _disturbed_box(seed: int, seconds: float, probe_at_s: float | None = None):
    """The tilted box edge pressed by the iiwa's pad (3 mm in from home, where its sensing
    surface just touches the edge), pushed 4 mm and turned 3° after the first touch: (its
    start and end poses, the move event, its base velocity at ``probe_at_s``)."""
    import pybullet as p

    from explore.haptic.motion import ArmModel
    from sim.faults import FaultyRobot
    from sim.robot import SimRobot
    from sim.scene import build_scene, load_scene
    from sim.world import World

    world = World(seed=seed)
    try:
        objects = build_scene(world.client, load_scene("box_edge_tilted"))
        robot = FaultyRobot(SimRobot(world, "iiwa"), FaultSpec(object_push_m=0.004, object_rotate_deg=3.0,
                                                               disturb_delay_s=0.05, disturb_speed_m_s=0.05),
                            world.spawn_rng(), objects)
        box = next(o for o in objects if o.role != "table").body_id
        home = robot.tool_pose()
        pressed = Pose(home.position + 0.003 * home.R[:, 2], home.quat_xyzw)
        robot.command_joint_positions(ArmModel.from_robot(robot).ik(pressed, robot.q_home))
        start = p.getBasePositionAndOrientation(box, physicsClientId=world.client)
        velocity = None
        for _ in range(int(round(seconds / robot.dt_s))):
            robot.step()
            if probe_at_s is not None and abs(robot.time_s() - probe_at_s) < 0.5 * robot.dt_s:
                velocity = p.getBaseVelocity(box, physicsClientId=world.client)
        end = p.getBasePositionAndOrientation(box, physicsClientId=world.client)
        return start, end, [e["event"] for e in robot.events], velocity
    finally:
        world.close()


def test_the_touched_object_is_moved_through_the_dynamics_to_its_pushed_and_turned_pose() -> None:
    from scipy.spatial.transform import Rotation

    (p0, q0), (p1, q1), events, (v, w) = _disturbed_box(0, 0.5, probe_at_s=0.15)
    assert events[0] == "pad touches 'box_edge'"
    heading = float(events[1].split(" towards ")[1].split(" deg")[0])
    push = 0.004 * np.array([np.cos(np.radians(heading)), np.sin(np.radians(heading)), 0.0])
    np.testing.assert_allclose(np.subtract(p1, p0), push, atol=5e-5)   # heading printed to 1 deg
    turn = Rotation.from_quat(q1) * Rotation.from_quat(q0).inv()
    np.testing.assert_allclose(turn.as_rotvec(), [0.0, 0.0, np.radians(3.0)], atol=1e-4)
    # mid-move the object has the path's velocity (a fixed body too: PyBullet integrates it),
    # not a pose reset with zero velocity: 4 mm and 3 deg over the move's duration
    dur = float(events[1].split(" over ")[1].split(" s")[0])
    np.testing.assert_allclose(np.linalg.norm(v[:2]), 0.004 / dur, rtol=0.05)
    np.testing.assert_allclose(w, [0.0, 0.0, np.radians(3.0) / dur], rtol=0.05, atol=1e-3)
    # the same seed, the same move; after it the object stays where it was taken
    (_, _), (p2, q2), events2, _ = _disturbed_box(0, 0.7)
    assert events2 == events
    np.testing.assert_allclose(p2, p1, atol=1e-9)
    np.testing.assert_allclose(q2, q1, atol=1e-9)
