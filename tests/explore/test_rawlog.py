"""Raw logs (``explore run --log``) and offline replay (``explore replay``).

One short simulated run (the touch plan, ~5.5 s of sim time) is made twice, with and without
the log; its log is replayed. Bags from elsewhere are written by ``rosbags``' own writer
(:mod:`tests.explore.rawlog_bags`) under a robot's own topic names.
"""
from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from explore.app.cli import main
from explore.app.rawlog.reader import ReplayCommandError, ReplayRobot, read_log, replay_setup
from explore.app.rawlog.replay import PressDetector, PressRule, replay_log
from explore.app.rawlog.topics import DEFAULT_TOPICS, MESSAGE_TYPES, load_topic_map
from explore.app.rawlog.writer import RawLogWriter
from explore.app.run import RunOptions, run_plan
from explore.errors import ConfigError
from explore.haptic.perception import HapticLayer, HapticState
from tests.explore.rawlog_bags import ROBOT_TOPICS, TOPIC_MAP_YAML, write_press_bag
from tests.plans import TOUCH_PLAN

#: features a skill adds to the haptic layer's contact when it takes it (not the layer's output)
_SKILL_KEYS = ("skill", "evidence")


def _digest(s: HapticState) -> tuple[Any, ...]:
    """Everything the haptic layer put out at one tick, exactly (floats as bytes)."""
    c = None
    if s.contact is not None:
        c = s.contact.to_dict()
        c["features"] = {k: v for k, v in c["features"].items() if k not in _SKILL_KEYS}
        c = json.dumps(c, sort_keys=True)
    k = s.kinesthetic
    return (s.time_s, s.tool_pose.position.tobytes(), s.tool_pose.quat_xyzw.tobytes(), c,
            json.dumps(s.tactile.as_dict(), sort_keys=True, default=repr),
            k.wrench_ft.as_array().tobytes(), k.contact_wrench.as_array().tobytes(), k.normal_force_n,
            k.in_contact)


def _logged_run(out: Path, **options: Any) -> tuple[dict[str, Any], list[tuple[Any, ...]]]:
    """The touch plan run with ``--log`` into ``out``; its result and every tick's haptic
    output (digested after the run: the skill adds its keys to a contact it takes later)."""
    out.mkdir(parents=True, exist_ok=True)
    plan = out / "touch.yaml"
    plan.write_text(TOUCH_PLAN)
    states: list[HapticState] = []
    real = HapticLayer.update

    def update(self: HapticLayer) -> HapticState:
        s = real(self)
        states.append(s)
        return s

    mp = pytest.MonkeyPatch()
    mp.setattr(HapticLayer, "update", update)
    try:
        logged = run_plan(plan, RunOptions(out_dir=out, record=False, log=out / "run.mcap", **options))
    finally:
        mp.undo()
    return logged.to_dict(), [_digest(s) for s in states]


def _same_ticks(got: list[tuple[Any, ...]], want: list[tuple[Any, ...]]) -> None:
    # the log also holds the state the last tick's step left, which no live tick read
    assert len(got) == len(want) + 1
    got = got[:-1]
    first = next((i for i, (a, b) in enumerate(zip(got, want, strict=False)) if a != b), None)
    assert first is None, f"tick {first} differs: {got[first]} != {want[first]}"
    assert sum(d[3] is not None for d in got) > 50  # the touch's ticks are compared, not only free air


@pytest.fixture(scope="module")
def live(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The touch plan run with ``--log`` (every tick's haptic state kept) and without."""
    out = tmp_path_factory.mktemp("rawlog")
    logged, states = _logged_run(out / "logged")
    (out / "touch.yaml").write_text(TOUCH_PLAN)
    plain = run_plan(out / "touch.yaml", RunOptions(out_dir=out / "plain", record=False))
    return {"out": out, "logged": logged, "plain": plain.to_dict(), "log": out / "logged" / "run.mcap",
            "states": states}


@pytest.fixture(scope="module")
def replayed(live: dict[str, Any]) -> Any:
    return replay_log(live["log"], out_dir=live["out"] / "replay", keep_ticks=True)


# ----------------------------------------------------------------------------- the log
def test_logging_does_not_change_the_run(live: dict[str, Any]) -> None:
    a, b = live["logged"], live["plain"]
    assert a["status"] == b["status"] == "success"
    assert a["contacts"] == b["contacts"] and len(a["contacts"]) >= 1
    assert a["estimates"] == b["estimates"] and a["alignment"] == b["alignment"]
    assert a["max_force_n"] == b["max_force_n"]


def test_the_log_says_its_size_and_holds_every_stream(live: dict[str, Any]) -> None:
    info = live["logged"]["extra"]["log"]
    assert Path(info["path"]).stat().st_size == info["bytes"] > 0
    sim = live["logged"]["timings"]["sim_time_s"]
    assert info["mb_per_sim_minute"] == pytest.approx(info["bytes"] / 1e6 / (info["sim_time_s"] / 60.0))
    ticks = int(round(sim / 0.001))
    m = info["messages"]
    assert m["joint_state"] == m["tool_pose"] == m["tf"] == ticks + 1  # the state before each tick
    assert m["command"] == ticks  # the controller commands once a tick
    assert m["wrench"] == ticks + 1  # a 1 kHz F/T sensor: a new sample every tick
    assert m["tactile"] == ticks // 4 + 1  # 250 Hz frames
    assert not list(Path(info["path"]).parent.glob(".*.partial"))


def test_the_log_reads_with_rosbags_as_ros2_messages(live: dict[str, Any]) -> None:
    from rosbags.highlevel import AnyReader

    with AnyReader([live["log"]]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types == {DEFAULT_TOPICS[k]: MESSAGE_TYPES[k] for k in DEFAULT_TOPICS}
        con = next(c for c in reader.connections if c.topic == DEFAULT_TOPICS["tactile"])
        _, t, raw = next(reader.messages(connections=[con]))
        img = reader.deserialize(raw, con.msgtype)
        assert (img.encoding, img.height, img.width, img.step) == ("mono16", 6, 14, 28)
        con = next(c for c in reader.connections if c.topic == "/tf")
        _, t, raw = next(reader.messages(connections=[con]))
        tf = reader.deserialize(raw, con.msgtype)
        assert [x.child_frame_id for x in tf.transforms] == ["ft", "tool"]
        assert {x.header.frame_id for x in tf.transforms} == {"world"}


def test_the_log_decodes_with_mcap_ros2(live: dict[str, Any]) -> None:
    """The MCAP library's own ROS 2 decoder (what Foxglove-style tools use) reads every stream."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    seen: dict[str, Any] = {}
    with open(live["log"], "rb") as f:
        for schema, channel, _, msg in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            seen.setdefault(channel.topic, (schema.name, msg))
            if len(seen) == 6:
                break
    assert set(seen) == set(DEFAULT_TOPICS.values())
    name, w = seen["/explore/wrench"]
    assert name == "geometry_msgs/msg/WrenchStamped" and w.header.frame_id == "ft"
    _, js = seen["/explore/joint_states"]
    assert len(js.name) == len(js.position) == 7


def test_the_log_holds_the_run_and_the_sensors(live: dict[str, Any]) -> None:
    log = read_log(live["log"])
    run = log.run
    assert run["plan"] == "touch_box_top" and run["seed"] == 3 and run["format"] == "explore-rawlog-1"
    assert any(k.endswith("touch.yaml") for k in run["files"]) and all(len(h) == 64 for h in run["files"].values())
    assert any("wts0614" in k or "iiwa" in k for k in run["files"])
    s = log.sensors
    assert (s["tactile"]["rows"], s["tactile"]["cols"], s["tactile"]["pitch_m"]) == (6, 14, 0.0034)
    assert s["force_torque"]["name"] and len(s["joint_names"]) == 7
    assert log.physics_dt_s == 0.001 and "robot.urdf" in log.attachments
    assert log.end["status"] == "success"


def test_a_run_that_errors_leaves_a_complete_log(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from skills.runtime import Runtime

    plan = tmp_path / "touch.yaml"
    plan.write_text(TOUCH_PLAN)
    real = Runtime.tick

    def tick(self: Runtime, on_tick: Any = None) -> None:
        if self.ticks == 300:
            raise RuntimeError("the arm broke")
        real(self, on_tick)

    monkeypatch.setattr(Runtime, "tick", tick)
    r = run_plan(plan, RunOptions(out_dir=tmp_path, record=False, log=tmp_path / "run.mcap"))
    assert r.status == "error"
    log = read_log(tmp_path / "run.mcap")
    assert log.end["status"] == "error" and len(log.streams["joint_state"]) == 301
    assert r.extra["log"]["messages"]["joint_state"] == 301


def test_a_log_that_cannot_be_finished_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import mcap_ros2.writer

    plan = tmp_path / "touch.yaml"
    plan.write_text(TOUCH_PLAN)

    def finish(self: Any) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(mcap_ros2.writer.Writer, "finish", finish)
    r = run_plan(plan, RunOptions(out_dir=tmp_path, record=False, log=tmp_path / "run.mcap", max_sim_time_s=0.2))
    assert not (tmp_path / "run.mcap").exists() and not list(tmp_path.glob(".run.mcap*"))
    assert "disk full" in r.extra["log"]["error"] and r.status == "timeout"  # the result is not lost


def test_the_writer_abort_publishes_nothing(tmp_path: Path) -> None:
    w = RawLogWriter(tmp_path / "x.mcap")
    w.abort()
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------- replay
def test_replay_gives_the_live_haptic_output_tick_by_tick(live: dict[str, Any], replayed: Any) -> None:
    assert replayed.ticks == len(replayed.states)
    _same_ticks([_digest(s) for s in replayed.states], live["states"])


def test_replay_is_bit_identical_with_faulty_sensors_too(tmp_path: Path) -> None:
    """NaN frames (logged as 64FC1), NaN F/T samples, dead taxels, samples delivered 3 ms late
    (stamped with their acquisition time, logged when they arrived)."""
    from explore.specs import FaultSpec

    faults = FaultSpec(tactile_nan=0.05, ft_nan=0.01, dead_taxels=6, latency_s=0.003)
    result, states = _logged_run(tmp_path, faults=faults)
    counts = result["extra"]["faults"]["counts"]
    assert counts["frames_nan"] > 0 and counts["ft_nan"] > 0
    replayed = replay_log(tmp_path / "run.mcap", out_dir=tmp_path / "replay", record=False, keep_ticks=True)
    _same_ticks([_digest(s) for s in replayed.states], states)


def test_replay_writes_result_json_and_an_rrd(live: dict[str, Any], replayed: Any) -> None:
    out = live["out"] / "replay"
    r = json.loads((out / "result.json").read_text())
    assert r["status"] == "success" and r["plan"] == "touch_box_top" and r["seed"] == 3
    assert r["extra"]["replay"]["ticks"] == replayed.ticks == len(live["states"]) + 1
    assert (out / "replay.rrd").stat().st_size > 0
    # the press detector took the touch: one TS-contact on the box top, near the skill's
    live_c, = live["logged"]["contacts"]
    c, = r["contacts"]
    assert c["kind"] == live_c["kind"] == "TS"
    assert np.linalg.norm(np.subtract(c["position_w"], live_c["position_w"])) < 2e-3


def test_the_replay_robot_cannot_be_commanded(live: dict[str, Any]) -> None:
    log = read_log(live["log"])
    robot = ReplayRobot(log, replay_setup(log))
    with pytest.raises(ReplayCommandError, match="open loop"):
        robot.command_joint_positions(np.zeros(7))
    with pytest.raises(ConfigError, match="open loop"):
        robot.command_joint_torques(np.zeros(7))


def test_the_press_detector_takes_one_contact_per_steady_press(tmp_path: Path) -> None:
    bag = write_press_bag(tmp_path / "bag", force_n=4.0)
    o = replay_log(bag, sensor="wts0614", topics=_map(tmp_path), out_dir=tmp_path / "out", record=False,
                   keep_ticks=True)
    c, = o.result.contacts
    # the force ramps 0.2–0.5 s (13 N/s: not steady), holds 4 N to 1.1 s: taken on the plateau
    assert 0.5 <= c.time_s <= 0.6 and c.force_n == pytest.approx(4.0, abs=0.05)
    assert c.position_w == pytest.approx([0.5, 0.0, 0.2], abs=1e-6)
    # a rule that never finds the pad steady takes none
    none = replay_log(bag, sensor="wts0614", topics=_map(tmp_path), out_dir=tmp_path / "out2", record=False,
                      rule=PressRule(max_force_rate_n_s=-1.0))
    assert none.result.contacts == []
    assert isinstance(PressDetector().rule, PressRule)


# ----------------------------------------------------------------------------- bags from elsewhere
def _map(folder: Path) -> Path:
    p = folder / "my_topics.yaml"
    p.write_text(TOPIC_MAP_YAML)
    return p


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_replay_of_a_rosbags_bag_with_the_robots_own_topics(tmp_path: Path, storage: str,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_press_bag(tmp_path / "bag", storage=storage)
    code = main(["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "wts0614",
                 "--out", str(tmp_path / "out"), "--json"])
    assert code == 0, capsys.readouterr().err
    r = json.loads(capsys.readouterr().out)
    assert r["status"] == "success" and r["counts"] == {"ts": 1, "fts": 0}
    assert r["extra"]["replay"]["topics"]["wrench"] == ROBOT_TOPICS["wrench"]
    assert (tmp_path / "out" / "replay.rrd").is_file()
    assert json.loads((tmp_path / "out" / "result.json").read_text())["contacts"] == r["contacts"]


def _bad_input(capsys: pytest.CaptureFixture[str], out: Path, argv: list[str], *words: str) -> str:
    code = main(argv + ["--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("explore: error: "), err
    for w in words:
        assert w in err, err
    assert not (out / "result.json").exists() and not (out / "replay.rrd").exists()
    return err


def test_a_truncated_log_is_one_line_and_exit_2(live: dict[str, Any], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    data = live["log"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    _bad_input(capsys, tmp_path / "out", ["replay", str(cut)], "cut.mcap", "not a complete MCAP file")


def test_a_missing_topic_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_press_bag(tmp_path / "bag", skip=("tactile",))
    _bad_input(capsys, tmp_path / "out", ["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "wts0614"],
               "no messages on topic '/wts/frame'", "tactile", "--topics")
    # the robot's names without a topic map: the default topics are missing
    _bad_input(capsys, tmp_path / "out", ["replay", str(write_press_bag(tmp_path / "bag2")), "--sensor", "wts0614"],
               "'/explore/joint_states'", "/iiwa/joint_states")


def test_a_wrong_message_type_is_one_line_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_press_bag(tmp_path / "bag", wrong_type="wrench")
    _bad_input(capsys, tmp_path / "out", ["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "wts0614"],
               "'/ft_sensor/raw' carries sensor_msgs/msg/Imu, expected geometry_msgs/msg/WrenchStamped")


def test_a_tactile_frame_of_another_size_is_one_line_and_exit_2(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_press_bag(tmp_path / "bag", rows=16, cols=16)
    _bad_input(capsys, tmp_path / "out", ["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "wts0614"],
               "tactile frame 0", "16 x 16", "'wts0614' has 6 x 14")
    # with the matching sensor file it replays
    assert main(["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "array16x16",
                 "--out", str(tmp_path / "ok"), "--no-record"]) == 0


def test_a_bag_without_sensor_specs_needs_sensor(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = write_press_bag(tmp_path / "bag")
    _bad_input(capsys, tmp_path / "out", ["replay", str(bag), "--topics", str(_map(tmp_path))], "--sensor SENSOR")


def test_a_bad_topic_map_is_one_located_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    m = tmp_path / "map.yaml"
    m.write_text("topics:\n  joint_state: /js\n  wrenh: /ft\n")
    with pytest.raises(ConfigError, match=r"map\.yaml:3: 'topics\.wrenh': .*did you mean 'wrench'"):
        load_topic_map(m)
    m.write_text("topics:\n  wrench: /a\n  tactile: /a\n")
    with pytest.raises(ConfigError, match=r"map\.yaml:\d+: .*both name topic '/a'"):
        load_topic_map(m)
    bag = write_press_bag(tmp_path / "bag")
    m.write_text("frames:\n  wrold: base\n")
    _bad_input(capsys, tmp_path / "out", ["replay", str(bag), "--topics", str(m)], "map.yaml:2: 'frames.wrold'")


def test_run_log_option_is_checked_before_the_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "default", "--log", str(tmp_path / "run.bag"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--log" in err and ".mcap" in err and err.count("\n") == 1
    assert not (tmp_path / "result.json").exists()


def test_a_missing_log_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _bad_input(capsys, tmp_path / "out", ["replay", str(tmp_path / "nothing.mcap")], "no such file")


def test_replay_keeps_an_old_result_only_when_it_fails(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A failed replay writes nothing: an existing result.json is left as it was."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "result.json").write_text('{"status": "old"}')
    bag = write_press_bag(tmp_path / "bag", rows=16, cols=16)
    assert main(["replay", str(bag), "--topics", str(_map(tmp_path)), "--sensor", "wts0614", "--out", str(out)]) == 2
    assert (out / "result.json").read_text() == '{"status": "old"}'
    shutil.rmtree(out)


def test_the_python_facade_takes_the_log_option(tmp_path: Path) -> None:
    import explore

    plan = tmp_path / "touch.yaml"
    plan.write_text(TOUCH_PLAN)
    r = explore.run_plan(plan, max_sim_time_s=0.05, log=tmp_path / "run.mcap")
    assert r.extra["log"]["path"] == str(tmp_path / "run.mcap") and (tmp_path / "run.mcap").is_file()
    assert read_log(tmp_path / "run.mcap").end["ticks"] == r.extra["log"]["messages"]["joint_state"] - 1


def test_bench_replay_takes_max_sim_time(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "replay", "--max-sim-time", "-1"]) == 2
    assert "--max-sim-time must be a positive number" in capsys.readouterr().err
    assert main(["bench", "replay", "--runs", "2"]) == 2  # the run-many options stay edge_anywhere's
    capsys.readouterr()
    assert main(["bench", "replay", "--json", "--max-sim-time", "0.3"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["plan"] == "default" and r["status"] == "timeout" and r["sim_time_s"] == pytest.approx(0.3)
    assert r["contacts_compared"] == 0 and r["contacts_identical"] is None
    # the calibration fitter on simulated presses with a known truth (bench.calibration)
    cal = r["calibration_errors"]
    assert set(cal) >= {"worst", "clean", "dead3_gain10"}
    assert cal["worst"]["dead_missed_or_false"] == 0 and abs(cal["worst"]["curve_pressure_rel"]) < 0.01
    assert r["log_mb_per_sim_minute"] > 0 and r["replay_real_time_factor"] > 0
