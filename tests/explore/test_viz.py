"""The run recorder (explore.app.recorder): what lands in the .rrd, decimation, atomic files, batching."""
from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from explore.app.recorder import CONTACT_COLORS, UNSAFE_RING_COLOR, Recorder, joint_transforms
from explore.haptic.fusion import Contact, ContactKind
from explore.haptic.perception import HapticLayer
from explore.testing import KinematicRobot, padded_urdf
from explore.types import Pose, Wrench
from skills.base import ShapeEstimate
from tests.explore.rrd import read_rrd, rows, static_value

HOME = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
DT = 0.001
DURATION_S = 2.0
RATE_HZ = 30.0
ROBOT = "lbr_iiwa"
LINKS = [f"lbr_iiwa_link_{i}" for i in range(8)]


def packed(rgba: tuple[int, int, int, int]) -> int:
    r, g, b, a = rgba
    return (r << 24) | (g << 16) | (b << 8) | a


def make_robot() -> KinematicRobot:
    urdf, pad = padded_urdf("iiwa")

    def tactile(t: float, pose: Pose) -> np.ndarray:
        img = np.zeros((6, 14))
        j = int(t * 5) % 14
        img[2:4, j] = 1500.0
        return img

    def wrench(t: float, pose: Pose) -> Wrench:
        return Wrench(np.array([0.0, 0.0, -3.0 * (1 + math.sin(3 * t))]), np.zeros(3), t, "ft")

    return KinematicRobot(urdf, "pad_surface", pad, q0=HOME, dt_s=DT, tactile=tactile,
                          external_wrench=wrench)


def contact(t: float, kind: ContactKind, safe: bool, p: np.ndarray) -> Contact:
    return Contact(time_s=t, kind=kind, position_w=p, normal_w=[0.0, 0.0, 1.0], force_n=2.0,
                   position_pad_m=[0.0, 0.0], sigma_m=0.002, safe=safe)


#: (time at which the skill reports it, kind, safe)
CONTACT_PLAN = [
    (0.20, ContactKind.TS, True),
    (0.45, ContactKind.TS, True),
    (0.70, ContactKind.FTS, True),
    (0.90, ContactKind.FTS, False),
    (1.10, ContactKind.TS, False),
    (1.40, ContactKind.TS, True),
    (1.60, ContactKind.FTS, True),
]


def run(recorder: Recorder, duration_s: float = DURATION_S, scene: list[dict] | None = None,
        ) -> tuple[KinematicRobot, ShapeEstimate]:
    """Drive the fake robot at 1 kHz and let the recorder observe every tick."""
    robot = make_robot()
    haptic = HapticLayer(robot)
    est = ShapeEstimate()
    recorder.start(robot, scene)
    plan = list(CONTACT_PLAN)
    n = int(round(duration_s / DT))
    for k in range(n):
        state = haptic.update()
        t = state.time_s
        while plan and t >= plan[0][0] - 1e-9:
            _, kind, safe = plan.pop(0)
            est.contacts.append(contact(t, kind, safe, state.tool_pose.position))
        if k == 1000:
            est.edges.append({"start": [0.5, 0.0, 0.3], "end": [0.6, 0.1, 0.3], "source": "follow_edge"})
            est.corners.append([0.6, 0.1, 0.3])
            est.values["radius_m"] = 0.05
        est.scores.update(xy_2point=5.0 + math.sin(t), z_2point=None)
        if k == 500:
            recorder.log_event(t, "follow_edge: RUNNING -> SUCCESS", "warning")
        recorder.observe(robot, state, est)
        robot.command_joint_positions(HOME + 0.3 * math.sin(2 * math.pi * 0.5 * t))
        robot.step()
    return robot, est


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, list[Any]], ShapeEstimate, Path]:
    path = tmp_path_factory.mktemp("viz") / "run.rrd"
    scene = [
        {"name": "block", "kind": "box", "pose": Pose([0.6, 0.0, 0.05]), "size": [0.1, 0.08, 0.1]},
        {"name": "can", "kind": "cylinder", "pose": Pose([0.5, 0.2, 0.05]), "radius": 0.03,
         "height": 0.1},
        {"name": "ball", "kind": "sphere", "pose": Pose([0.4, -0.2, 0.05]), "radius": 0.04},
        {"name": "prism", "kind": "profile", "pose": Pose([0.7, 0.2, 0.05]), "height": 0.1,
         "outline": [[0, 0], [0.05, 0], [0.05, 0.03], [0, 0.03]]},
    ]
    with Recorder(path, rate_hz=RATE_HZ) as rec:
        _, est = run(rec, scene=scene)
    return read_rrd(path), est, path


def test_entity_paths(recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path]) -> None:
    data, _, _ = recorded
    expected = {
        "/world",
        "/world/robot/base",
        "/world/robot/joint_transforms",
        "/tf_static",
        "/world/pad",
        "/world/pad/outline",
        "/world/pad/active_area",
        "/world/pad/force",
        "/world/pad/tactile",
        "/plots/normal_force",
        "/plots/scores/xy_2point",
        "/plots/scores/z_2point",
        "/world/contacts/ts",
        "/world/contacts/fts",
        "/world/contacts/unsafe",
        "/world/estimate/edges",
        "/world/estimate/corners",
        "/estimate/values",
        "/log",
        "/world/objects/block/geometry",
        "/world/objects/can/geometry",
        "/world/objects/ball/geometry",
        "/world/objects/prism/outline",
    }
    expected |= {f"/plots/{q}/{a}" for q in ("force", "torque") for a in "xyz"}
    expected |= {f"/world/robot/{ROBOT}/visual_geometries/{link}/visual_0" for link in LINKS}
    missing = expected - set(data)
    assert not missing, f"missing entities: {sorted(missing)}"


def test_blueprint_is_in_the_file(recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path]) -> None:
    _, _, path = recorded
    assert len(RrdReader(path).blueprints()) == 1


def test_decimation_gives_rate_hz_frames(recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path]) -> None:
    data, _, _ = recorded
    frames = rows(data["/world/pad/tactile"], "DepthImage:buffer")
    expected = DURATION_S * RATE_HZ
    assert abs(len(frames) - expected) <= 2, len(frames)
    gaps = np.diff([t for t, _ in frames])
    assert np.all(gaps > 0.5 / RATE_HZ) and np.all(gaps < 2.0 / RATE_HZ)
    for entity in ("/world/pad", "/plots/force/z", "/plots/normal_force"):
        col = "Transform3D:translation" if entity == "/world/pad" else "Scalars:scalars"
        assert abs(len(rows(data[entity], col)) - expected) <= 2, entity
    # the raw counts are the robot's image, colormapped over the ADC range
    buf = np.frombuffer(bytes(frames[-1][1][0]), dtype=np.uint16).reshape(6, 14)
    assert buf.max() == 1500 and (buf > 0).sum() == 2
    max_counts = make_robot().tactile_spec.max_counts
    assert static_value(data["/world/pad/tactile"], "DepthImage:depth_range") == [[0.0, max_counts]]


def test_force_plots_follow_the_contact_wrench(recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path]) -> None:
    data, _, _ = recorded
    fz = rows(data["/plots/force/z"], "Scalars:scalars")
    normal = rows(data["/plots/normal_force"], "Scalars:scalars")
    # scripted press −3(1 + sin 3t) N along z (ft axes = tool axes here); the haptic layer's
    # median filter delays it by a few ms
    t, v = fz[30]
    assert v[0] == pytest.approx(-3.0 * (1 + math.sin(3 * t)), abs=0.1)
    assert normal[30][1][0] == pytest.approx(-v[0], abs=1e-6)


def test_arm_link_transforms_reproduce_the_tool_pose(
    recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path],
) -> None:
    """Composing what the file holds (base, joint transforms, static URDF joints) gives the pad
    pose the recorder logged: the arm in the viewer is where the robot says it is."""
    data, _, _ = recorded
    joints: dict[str, list[tuple[float, dict[str, Any]]]] = defaultdict(list)
    for rb in data["/world/robot/joint_transforms"]:
        for r in rb.to_pylist():
            joints[r["Transform3D:child_frame"][0]].append((r["sim_time"].total_seconds(), r))
    assert set(joints) == set(LINKS[1:])
    n_frames = DURATION_S * RATE_HZ
    assert all(abs(len(v) - n_frames) <= 2 for v in joints.values())

    static: dict[str, dict[str, Any]] = {}
    for rb in data["/tf_static"]:
        for r in rb.to_pylist():
            static[r["Transform3D:child_frame"][0]] = r
    base = data["/world/robot/base"][0].to_pylist()[0]
    assert base["Transform3D:parent_frame"] == ["tf#/world/robot"]
    assert base["Transform3D:child_frame"] == [LINKS[0]]

    def pose(r: dict[str, Any]) -> Pose:
        return Pose(r["Transform3D:translation"][0], r["Transform3D:quaternion"][0])

    pads = rows(data["/world/pad"], "Transform3D:translation")
    quats = dict(rows(data["/world/pad"], "Transform3D:quaternion"))
    for k in (0, 25, len(pads) - 1):
        t, trans = pads[k]
        T = pose(base)
        for link in LINKS[1:]:
            row = next(r for (tt, r) in joints[link] if abs(tt - t) < 1e-9)
            assert row["Transform3D:parent_frame"][0] in LINKS
            T = T @ pose(row)
        for link in ("ft_body", "ft_plate", "foam_link", "foam_tilt_x_link", "pad", "pad_surface"):
            T = T @ pose(static[link])
        pad = Pose(trans[0], quats[t][0])
        dp, dr = T.distance_to(pad)
        assert dp < 1e-5 and dr < 1e-5, (t, dp, dr)
    # and the pad moved: the arm is not frozen
    assert np.linalg.norm(np.subtract(pads[0][1][0], pads[len(pads) // 4][1][0])) > 0.05


def test_joint_transforms_match_rerun_urdf_loader() -> None:
    urdf, _ = padded_urdf("iiwa")
    tree = rr.urdf.UrdfTree.from_file_path(str(urdf))
    names = [j.name for j in tree.joints() if j.joint_type == "revolute"]
    rng = np.random.default_rng(0)
    q = rng.uniform(-1.5, 1.5, len(names))
    ours = joint_transforms(urdf, names, q)
    for tf, name, v in zip(ours, names, q, strict=False):
        ref = tree.get_joint_by_name(name).compute_transform(float(v))
        assert tf.child_frame == ref.child_frame and tf.parent_frame == ref.parent_frame
        np.testing.assert_allclose(tf.translation.as_arrow_array().to_pylist(),
                                   ref.translation.as_arrow_array().to_pylist(), atol=1e-6)
        a = np.array(tf.quaternion.as_arrow_array().to_pylist()[0])
        b = np.array(ref.quaternion.as_arrow_array().to_pylist()[0])
        assert min(np.abs(a - b).max(), np.abs(a + b).max()) < 1e-5


def test_contacts_logged_once_with_colours_per_kind(
    recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path],
) -> None:
    data, est, _ = recorded
    assert len(est.contacts) == len(CONTACT_PLAN)
    for kind, entity in ((ContactKind.TS, "/world/contacts/ts"), (ContactKind.FTS, "/world/contacts/fts")):
        mine = [c for c in est.contacts if c.kind is kind]
        got = rows(data[entity], "Points3D:colors")
        pos = rows(data[entity], "Points3D:positions")
        assert len(got) == len(mine), (entity, len(got))  # each one exactly once
        for c, (t, colors), (_, p) in zip(mine, got, pos, strict=False):
            assert t == pytest.approx(c.time_s, abs=1e-9)
            assert colors == [packed(CONTACT_COLORS[(kind.value, c.safe)])]
            np.testing.assert_allclose(p[0], c.position_w, atol=1e-6)
    rings = rows(data["/world/contacts/unsafe"], "LineStrips3D:colors")
    unsafe = [c for c in est.contacts if not c.safe]
    assert [t for t, _ in rings] == pytest.approx([c.time_s for c in unsafe])
    assert all(col == [packed(UNSAFE_RING_COLOR)] for _, col in rings)
    # the colours differ per kind and safety
    assert len({packed(v) for v in CONTACT_COLORS.values()}) == 4


def test_edges_corners_events(recorded: tuple[dict[str, list[Any]], ShapeEstimate, Path]) -> None:
    data, _, _ = recorded
    end_s = DURATION_S - DT  # the last observed tick
    # logged at the first sample after the edge was made (t = 1.0 s), and once more at close
    edges = rows(data["/world/estimate/edges"], "LineStrips3D:strips")
    assert [t for t, _ in edges] == [pytest.approx(1.0, abs=1.0 / RATE_HZ), pytest.approx(end_s)]
    for _, strips in edges:
        np.testing.assert_allclose(strips, [[[0.5, 0.0, 0.3], [0.6, 0.1, 0.3]]], atol=1e-6)
    assert rows(data["/world/estimate/edges"], "LineStrips3D:labels")[-1][1] == ["follow_edge"]
    corners = rows(data["/world/estimate/corners"], "Points3D:positions")
    assert [t for t, _ in corners] == [pytest.approx(1.0, abs=1.0 / RATE_HZ), pytest.approx(end_s)]
    np.testing.assert_allclose(corners[-1][1], [[0.6, 0.1, 0.3]], atol=1e-6)
    radius = rows(data["/plots/estimate/radius_m"], "Scalars:scalars")
    assert [v for _, v in radius] == [[0.05], [0.05]]
    log = rows(data["/log"], "TextLog:text")
    levels = rows(data["/log"], "TextLog:level")
    assert log == [(pytest.approx(0.5), ["follow_edge: RUNNING -> SUCCESS"])]
    assert levels[0][1] == ["WARN"]
    values = rows(data["/estimate/values"], "TextDocument:text")
    assert "radius_m" in values[-1][1][0]
    z_scores = rows(data["/plots/scores/z_2point"], "Scalars:scalars")
    xy_scores = rows(data["/plots/scores/xy_2point"], "Scalars:scalars")
    # z_2point is None at every sample: a NaN row at each sample xy_2point has a value at
    assert len(z_scores) == len(xy_scores) > 0
    assert all(math.isnan(v[0]) for _, v in z_scores)


def test_an_estimate_made_in_an_unsampled_last_tick_is_in_the_file(tmp_path: Path) -> None:
    """A run's result is made in the tick where its tree ends, rarely a sampled one: close()
    logs the estimate as it ends, at that tick's time: edges (a curve through its points),
    corners, regions, hypotheses with their probabilities, the radius, the values."""
    robot = make_robot()
    haptic = HapticLayer(robot)
    est = ShapeEstimate()
    path = tmp_path / "end.rrd"
    outline = [[0.5, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.1, 0.0]]
    with Recorder(path, rate_hz=RATE_HZ) as rec:
        rec.start(robot)
        for k in range(100):
            state = haptic.update()
            if k == 99:  # t = 0.099 s; the samples are at 0, 1/30, 2/30 and 0.1 s
                est.edges.append({"start": [0.5, 0.0, 0.3], "end": [0.6, 0.1, 0.3], "source": "track"})
                est.edges.append({"start": [0.5, 0.0, 0.2], "end": [0.7, 0.0, 0.2], "model": "curve",
                                  "points": [[0.5, 0.0, 0.2], [0.6, 0.01, 0.2], [0.7, 0.0, 0.2]],
                                  "source": "follow"})
                est.corners.extend([[0.5, 0.0, 0.3], [0.6, 0.1, 0.3]])
                est.values["regions"] = [{"class": "hole", "depth_m": None, "point": [0.4, 0.0, 0.1]},
                                         {"class": "surface", "depth_m": 0.0, "point": None}]
                est.values["hypotheses"] = [
                    {"object": "block", "theta": 0.1, "x": 0.5, "y": 0.0, "probability": 0.7,
                     "outline_w": outline},
                    {"object": "notch", "theta": 0.2, "x": 0.5, "y": 0.0, "probability": 0.3,
                     "outline_w": outline}]
                est.values["radius_m"] = 0.25
            rec.observe(robot, state, est)
            robot.step()
        assert rec.frames_logged == 3  # the last tick was not sampled
    data = read_rrd(path)
    end_s = 0.099

    edges = rows(data["/world/estimate/edges"], "LineStrips3D:strips")
    assert [t for t, _ in edges] == [pytest.approx(end_s)]
    straight, curve = edges[0][1]
    np.testing.assert_allclose(straight, [[0.5, 0.0, 0.3], [0.6, 0.1, 0.3]], atol=1e-6)
    np.testing.assert_allclose(curve, est.edges[1]["points"], atol=1e-6)
    corners = rows(data["/world/estimate/corners"], "Points3D:positions")
    assert [t for t, _ in corners] == [pytest.approx(end_s)]
    np.testing.assert_allclose(corners[0][1], est.corners, atol=1e-6)
    # a region is drawn where it was probed; one without a point is in the values only
    regions = rows(data["/world/estimate/regions"], "Points3D:positions")
    assert [t for t, _ in regions] == [pytest.approx(end_s)]
    np.testing.assert_allclose(regions[0][1], [[0.4, 0.0, 0.1]], atol=1e-6)
    assert rows(data["/world/estimate/regions"], "Points3D:labels")[0][1] == ["hole"]
    hyps = rows(data["/world/estimate/hypotheses"], "LineStrips3D:strips")
    assert [t for t, _ in hyps] == [pytest.approx(end_s)]
    assert [len(s) for s in hyps[0][1]] == [4, 4]  # closed outlines
    labels = rows(data["/world/estimate/hypotheses"], "LineStrips3D:labels")
    assert labels[0][1] == ["block p=0.70", "notch p=0.30"]
    assert rows(data["/plots/estimate/radius_m"], "Scalars:scalars") == [(pytest.approx(end_s), [0.25])]
    values = rows(data["/estimate/values"], "TextDocument:text")
    assert values[-1][0] == pytest.approx(end_s)
    text = values[-1][1][0]
    assert '"probability": 0.7' in text and '"surface"' in text and "outline_w" not in text


def test_a_recognizers_class_probabilities_are_plotted_when_they_change(tmp_path: Path) -> None:
    """The bag-of-words recognizer's decision (``values.recognition``, planner.bow_behaviours)
    after each touch: each class's probability a plot, a row where it changed."""
    robot = make_robot()
    haptic = HapticLayer(robot)
    est = ShapeEstimate()
    path = tmp_path / "bow.rrd"
    touches = {20: {"cube": 0.6, "cylinder": 0.4}, 60: {"cube": 0.9, "cylinder": 0.1}}
    with Recorder(path, rate_hz=RATE_HZ) as rec:
        rec.start(robot)
        for k in range(100):
            state = haptic.update()
            if k in touches:
                est.values["recognition"] = {"object": "cube", "probability": touches[k]["cube"],
                                             "touches": 1 + (k == 60), "probabilities": touches[k]}
            rec.observe(robot, state, est)
            robot.step()
    data = read_rrd(path)
    cube = rows(data["/plots/recognition/cube"], "Scalars:scalars")
    cylinder = rows(data["/plots/recognition/cylinder"], "Scalars:scalars")
    assert [v[0] for _, v in cube][:2] == pytest.approx([0.6, 0.9])
    assert [v[0] for _, v in cylinder][:2] == pytest.approx([0.4, 0.1])
    assert cube[0][0] < cube[1][0]


def test_an_estimate_with_nothing_in_it_logs_no_sets(tmp_path: Path) -> None:
    path = tmp_path / "empty.rrd"
    with Recorder(path) as rec:
        run(rec, duration_s=0.5)  # contacts only: the edge and corner come at t = 1 s
    data = read_rrd(path)
    assert "/world/contacts/ts" in data
    for entity in ("edges", "corners", "regions", "hypotheses"):
        assert f"/world/estimate/{entity}" not in data, entity
    assert "/plots/estimate/radius_m" not in data


def test_rrd_appears_only_on_close(tmp_path: Path) -> None:
    path = tmp_path / "out.rrd"
    rec = Recorder(path)
    run(rec, duration_s=0.2)
    assert not path.exists()
    rec.close()
    assert path.is_file()
    assert os.listdir(tmp_path) == ["out.rrd"]
    assert "/world/pad/tactile" in read_rrd(path)
    rec.close()  # idempotent


def test_crash_before_close_leaves_no_file_at_the_target(tmp_path: Path) -> None:
    path = tmp_path / "crash.rrd"
    path.write_bytes(b"previous run")
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(Path(__file__).parent)!r})
        from test_viz import Recorder, run
        rec = Recorder({str(path)!r})
        run(rec, duration_s=0.3)
        rec.flush()
        os._exit(3)  # dies without close
    """)
    env = dict(os.environ)
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    proc = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, timeout=120)
    assert proc.returncode == 3, proc.stderr.decode()
    assert path.read_bytes() == b"previous run"  # untouched
    leftovers = [p.name for p in tmp_path.iterdir() if p.name != "crash.rrd"]
    assert all(name.endswith(".partial") and name.startswith(".crash.rrd.") for name in leftovers)


def test_abort_publishes_nothing(tmp_path: Path) -> None:
    path = tmp_path / "a.rrd"
    rec = Recorder(path)
    run(rec, duration_s=0.1)
    rec.abort()
    rec.close()
    assert list(tmp_path.iterdir()) == []


def test_memory_recording_and_disabled_recorder() -> None:
    stream = rr.RecordingStream("explore-test")
    mem = stream.memory_recording()
    rec = Recorder(recording=stream)
    run(rec, duration_s=0.2)
    rec.close()
    assert len(mem.drain_as_bytes()) > 10_000

    off = Recorder()
    assert not off.enabled
    run(off, duration_s=0.05)
    off.log_event(0.0, "ignored")
    off.close()


def test_clock_going_back_restarts_decimation(tmp_path: Path) -> None:
    path = tmp_path / "two.rrd"
    with Recorder(path) as rec:
        run(rec, duration_s=0.5)
        run(rec, duration_s=0.5)  # a second robot whose clock starts at 0 again
    frames = rows(read_rrd(path)["/world/pad/tactile"], "DepthImage:buffer")
    assert abs(len(frames) - 2 * 0.5 * RATE_HZ) <= 2


def test_observe_samples_only_due_ticks_and_sends_them_in_batches(tmp_path: Path) -> None:
    """A tick that is not due logs nothing; due ticks (every 1/30 s of simulation time) are
    buffered and sent every ``batch_frames`` samples, the rest on close; the .rrd holds one
    row per due tick. (What observe() costs is measured in a benchmark, not here.)"""
    robot = make_robot()
    haptic = HapticLayer(robot)
    est = ShapeEstimate(contacts=[contact(0.0, ContactKind.TS, True, np.zeros(3))])
    path = tmp_path / "batches.rrd"
    rec = Recorder(path, rate_hz=RATE_HZ)
    sends: list[int] = []  # frames_logged at each batch send
    send = rec.flush

    def counting_flush() -> None:
        sends.append(rec.frames_logged)
        send()

    rec.flush = counting_flush  # type: ignore[method-assign]
    rec.start(robot)
    state = haptic.update()
    rec.observe(robot, state, est)  # t = 0: due, now the next one is at 1/30 s
    for _ in range(1000):
        rec.observe(robot, state, est)  # the same tick again: not due
    assert rec.frames_logged == 1 and sends == []

    due_t: list[float] = []
    for k in range(1, 3001):  # 3 s at 1 kHz
        robot.command_joint_positions(HOME + 0.2 * math.sin(k * 0.002))
        robot.step()
        state = haptic.update()
        before = rec.frames_logged
        rec.observe(robot, state, est)
        if rec.frames_logged != before:
            due_t.append(state.time_s)
    # t = 0, then the first 1 ms tick at or after each k/30 s up to 3 s: 1 + 90 samples,
    # sent 15 at a time
    due = [math.ceil(k / RATE_HZ / DT - 1e-6) * DT for k in range(1, 91)]
    assert rec.batch_frames == 15
    assert rec.frames_logged == 1 + 90 == 1 + len(due_t)
    assert due_t == pytest.approx(due, abs=1e-9)
    assert sends == [15, 30, 45, 60, 75, 90]
    rec.close()
    assert sends[-1] == 91  # close sends the last, partial batch
    fz = rows(read_rrd(path)["/plots/force/z"], "Scalars:scalars")
    assert [t for t, _ in fz] == pytest.approx([0.0] + due, abs=1e-6)
