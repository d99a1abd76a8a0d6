"""The command line: validation of shipped and malformed files, one-line errors, exit codes."""
from __future__ import annotations

from pathlib import Path

import pytest

from explore.app.cli import main, shipped_files


def test_every_shipped_yaml_file_validates(capsys: pytest.CaptureFixture[str]) -> None:
    files = shipped_files()
    kinds = {p.parent.name for p in files}
    assert {"robots", "sensors", "scenes", "objects"} <= kinds
    assert main(["validate", "--all"]) == 0
    out = capsys.readouterr().out
    assert f"{len(files)} valid, 0 invalid" in out


@pytest.mark.parametrize(
    "text, line, key, words",
    [
        ("kind: sensor\ntactile:\n  rows: 6\n  pitch: 0.003\n", 4, "tactile.pitch", "did you mean 'pitch_m'"),
        ("kind: sensor\nforce_torque:\n  force_range_n: [150, 150]\n", 3, "force_torque.force_range_n",
         "expected at least 3 values, got 2"),
        ("kind: scene\nobjects:\n  - model: box_edg\n    pose: {xyz: [0.5, 0, 0.1]}\n", 3, "objects[0].model",
         "did you mean 'box_edge'"),
        ("kind: scnee\n", 1, "kind", "did you mean 'scene'"),
        ("kind: sensor\ntactile: [1, 2\n", 3, None, "flow sequence started at line 2"),
    ],
)
def test_malformed_file_gives_one_located_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               text: str, line: int, key: str | None, words: str) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    assert main(["validate", str(bad)]) == 2
    out = capsys.readouterr().out.strip().splitlines()
    error = [l for l in out if l.startswith("error")]
    assert len(error) == 1
    assert f"bad.yaml:{line}:" in error[0]
    if key:
        assert f"'{key}'" in error[0]
    assert words in error[0]


def test_unknown_command_and_benchmark_are_one_line_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "nosuch"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "unknown benchmark 'nosuch'" in err
    assert main(["frobnicate"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_missing_file_is_reported(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate", "does/not/exist.yaml"]) == 2
    assert "file not found" in capsys.readouterr().out


# ------------------------------------------------ every option: bad values are one line, exit 2
BAD_OPTIONS = [
    (["run", "default", "--seed", "abc"], "invalid int value"),
    (["run", "default", "--seed", "-1"], "--seed must be a non-negative integer"),
    (["run", "default", "--max-sim-time", "nan"], "--max-sim-time must be a positive"),
    (["run", "default", "--max-sim-time", "-3"], "--max-sim-time must be a positive"),
    (["run", "default", "--max-sim-time", "soon"], "invalid float value"),
    (["run", "no_such_plan"], "unknown plan 'no_such_plan'"),
    (["run", "missing/plan.yaml"], "not found"),
    (["run", "default", "--out", "{file}"], "is a file, expected a folder"),
    (["run", "default", "--out", "{file}/sub"], "is a file, expected a folder"),
    (["run", "default", "--rrd", "{dir}"], "is a folder, expected a file name"),
    (["run", "default", "--rrd", "{file}/x.rrd"], "is a file, expected a folder"),
    (["run", "default", "--connect", "localhost:9876"], "--connect: invalid endpoint \"localhost:9876\""),
    (["run", "default", "--connect", ""], "argument --connect: expected a non-empty address"),
    (["run", "default", "--out", ""], "argument --out: expected a non-empty path, got ''"),
    (["run", "default", "--out", "  "], "argument --out: expected a non-empty path, got '  '"),
    (["run", "default", "--rrd", ""], "argument --rrd: expected a non-empty path"),
    (["run", "default", "--robot", ""], "argument --robot: expected a non-empty robot name or file"),
    (["run", ""], "argument plan: expected a non-empty path"),
    (["batch", "approach_force", "--out", ""], "argument --out: expected a non-empty path"),
    (["dataset", "collect", "--out", ""], "argument --out: expected a non-empty path"),
    (["dataset", "info", ""], "argument folder: expected a non-empty path"),
    (["validate", ""], "argument paths: expected a non-empty path"),
    (["validate", "{file}"], "1 of 1 file invalid"),  # the report on stdout, the verdict here
    (["batch", "approach_force", "--out", "{file}"], "is a file, expected a folder"),
    (["dataset", "collect", "--out", "{file}"], "is a file, expected a folder"),
    (["dataset", "collect", "--workers", "0"], "--workers must be >= 1, got 0"),
    (["dataset", "collect", "--seed", "-1"], "--seed must be a non-negative integer"),
    (["dataset", "collect", "--objects", "bow_bar", "bow_bra"], "unknown object 'bow_bra' (did you mean 'bow_bar'"),
    (["bench", "soak", "--sim-minutes", "inf"], "--sim-minutes must be a positive number, got inf"),
    (["bench", "edge_anywhere", "--seed", "-1"], "--seed must be a non-negative integer"),
    (["bench", "edge_anywhere", "--workers", "0"], "--workers must be >= 1, got 0"),
    (["bench", "edge_anywhere", "--max-sim-time", "inf"], "--max-sim-time must be a positive number"),
    (["run", "default", "--bogus"], "unrecognized arguments: --bogus"),
    (["run"], "the following arguments are required: plan"),
    (["plan", "show", "no_such_plan"], "unknown plan"),
    (["skills", "explode"], "invalid choice: 'explode'"),
    (["skills", "show"], "needs a skill name"),
    (["skills", "show", "aproach"], "did you mean 'approach'"),
    (["bench", "no_such_bench"], "unknown benchmark"),
    (["bench", "sim", "--sim-minutes", "2"], "--sim-minutes applies to 'explore bench soak'"),
    (["bench", "soak", "--sim-minutes", "0"], "--sim-minutes must be a positive number"),
    (["bench", "edge_anywhere", "--seeds", "0"], "--seeds applies to 'explore bench safety'"),
    (["bench", "safety", "--seeds", "0", "-2"], "--seeds must be a non-negative integer, got -2"),
    (["bench", "safety", "--plans", "edge_discrte"], "'edge_discrte' is not a shipped plan (did you mean 'edge_discrete'"),
    (["bench", "sim", "--plans", "default"], "--plans applies to 'explore bench safety'"),
    (["bench", "sim", "--ft-sensor", "ftc50_40"], "--ft-sensor applies to 'explore bench contacts'"),
    (["bench", "contacts", "--ft-sensor", "ftc50_40_drfit"], "did you mean 'ftc50_40_drift'"),
    (["bench", "edge", "--ft-sensor", "wts0614"], "has no force_torque section"),
    (["validate"], "give one or more files"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["--nope"], "unrecognized arguments"),
]


@pytest.mark.parametrize("argv,expected", BAD_OPTIONS, ids=[" ".join(a) for a, _ in BAD_OPTIONS])
def test_bad_option_values_are_one_line_and_exit_2(argv: list[str], expected: str, tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    argv = [a.format(file=a_file, dir=tmp_path) for a in argv]
    assert main(argv) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.count("\n") == 0 and err.startswith("explore: error: "), err
    assert expected in err and "Traceback" not in captured.out + captured.err
    assert not list(tmp_path.rglob("result.json"))


@pytest.mark.skipif(not __import__("sys").platform.startswith("linux"), reason="DISPLAY is X11/Wayland")
def test_gui_without_a_display_is_one_line(monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "default", "--gui"]) == 2
    assert "--gui needs a display" in capsys.readouterr().err


# ------------------------------------------- options spelt out, global options anywhere, --version
@pytest.mark.parametrize("argv, option", [
    (["run", "default", "--se", "-1"], "--se"),          # was taken for --seed
    (["run", "default", "--max-sim", "-3"], "--max-sim"),
    (["bench", "sim", "--js"], "--js"),
    (["validate", "--al"], "--al"),
    (["--verb", "validate", "--all"], "--verb"),
])
def test_an_abbreviated_option_is_not_taken_for_the_long_one(argv: list[str], option: str,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"unrecognized arguments: {option}" in err, err


def test_global_options_may_follow_the_command(capsys: pytest.CaptureFixture[str]) -> None:
    from explore.app.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["-v", "run", "default"]).verbose
    assert parser.parse_args(["run", "default", "-v"]).verbose
    assert parser.parse_args(["run", "-v", "default", "--seed", "2"]).verbose
    assert parser.parse_args(["plan", "show", "default", "--verbose"]).verbose
    assert not parser.parse_args(["run", "default"]).verbose
    robot = str(Path(__file__).resolve().parents[2] / "sim" / "robots" / "iiwa.yaml")
    assert main(["validate", robot, "-v"]) == 0
    assert "1 valid, 0 invalid" in capsys.readouterr().out


@pytest.mark.parametrize("argv", [["--version"], ["run", "--version"], ["plan", "show", "--version"]])
def test_version_prints_the_package_version(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    from importlib.metadata import version

    assert main(argv) == 0
    assert capsys.readouterr().out == f"explore {version('explore')}\n"


def test_a_bad_option_in_a_fresh_process_is_one_line_on_stderr(tmp_path: Path) -> None:
    """PyBullet writes a banner to stderr when first imported; ``explore run`` imports it
    before it checks ``--seed``: the error must still be the only line."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.run([sys.executable, "-m", "explore.app.cli", "run", "default", "--seed", "-1"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == ["explore: error: --seed must be a non-negative integer, got -1"]
    assert proc.stdout == ""


@pytest.mark.parametrize("command, actions", [("plan", "show"), ("dataset", "collect, info"),
                                              ("skills", "list, show")])
def test_a_command_without_its_action_prints_its_own_usage_and_exits_2(
        command: str, actions: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main([command]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith(f"usage: explore {command} ")  # its own, not the top-level help
    for action in actions.split(", "):
        assert action in captured.out
    assert captured.err.strip() == f"explore: error: 'explore {command}' needs an action: {actions}"


def test_a_reader_that_leaves_early_is_no_traceback(tmp_path: Path) -> None:
    """``explore plan show default | head -1``: stdout closed before the command writes."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[2]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen([sys.executable, "-m", "explore.app.cli", "plan", "show", "default"], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and err == ""


# ------------------------------------------------------- --json: one JSON document on stdout
def test_skills_list_json_lists_every_shipped_skill(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from explore.config import load_yaml
    from skills.library import SkillLibrary

    assert main(["skills", "list", "--json"]) == 0
    skills = json.loads(capsys.readouterr().out)
    names = [s["name"] for s in skills]
    assert names == SkillLibrary.default().names()
    shipped = Path(__file__).resolve().parents[2] / "skills" / "library"
    assert set(names) == {load_yaml(f).data["name"] for f in shipped.glob("*.yaml")}
    assert {"approach", "find_edge", "discrete_edge_track"} <= set(names)
    approach = skills[names.index("approach")]
    assert approach["kind"] == "discrete" and "direction" in approach["params"]
    assert approach["params"]["direction"]["default"] == [0.0, 0.0, -1.0]


def test_validate_json_reports_every_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    bad = tmp_path / "bad.yaml"
    bad.write_text("kind: sensor\ntactile:\n  rows: 6\n  pitch: 0.003\n")
    robot = Path(__file__).resolve().parents[2] / "sim" / "robots" / "iiwa.yaml"
    assert main(["validate", "--json", str(robot), str(bad)]) == 2
    doc = json.loads(capsys.readouterr().out)
    assert (doc["valid"], doc["invalid"], doc["problems"]) == (1, 1, 1)
    good, wrong = doc["files"]
    assert good == {"path": str(robot), "kind": "robot", "ok": True, "problems": [], "warnings": []}
    assert not wrong["ok"] and len(wrong["problems"]) == 1
    assert "bad.yaml:4:" in wrong["problems"][0] and "did you mean 'pitch_m'" in wrong["problems"][0]


def test_validate_json_holds_a_plans_warnings(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import json

    plan = Path(__file__).resolve().parents[2] / "planner" / "plans" / "name_by_pressing.yaml"
    monkeypatch.chdir(tmp_path)  # no data/bow_sim here
    assert main(["validate", "--json", str(plan)]) == 0
    (entry,) = json.loads(capsys.readouterr().out)["files"]
    assert entry["ok"] and len(entry["warnings"]) == 1 and "dataset folder 'data/bow_sim' not found" \
        in entry["warnings"][0]


def test_plan_show_json_is_the_tree_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from planner import load_plan

    assert main(["plan", "show", "default", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    plan = load_plan("default")
    assert (doc["kind"], doc["name"], doc["scene"], doc["seed"]) == ("plan", "default", plan.scene, plan.seed)
    assert doc["limits"] == {"max_sim_time_s": plan.limits.max_sim_time_s,
                             "force_limit_n": plan.limits.force_limit_n}

    def skills(node: dict) -> list[str]:
        here = [node["skill"]] if node["type"] == "skill" else []
        return here + [s for kid in node.get("children", []) for s in skills(kid)]

    assert skills(doc["tree"]) == [n.skill for n in plan.skill_nodes()]
    find_edge = next(n for n in plan.skill_nodes() if n.skill == "find_edge")
    assert doc["tree"]["type"] == plan.tree.type and doc["tree"]["at"].startswith("planner/plans/default.yaml:")
    assert json.dumps(dict(find_edge.params)) in json.dumps(doc)


def test_dataset_info_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    from explore.recognize.dataset import write_manifest

    runs = [{"object": "bow_bar", "label": 0, "run": 0, "split": "train", "n_frames": 80},
            {"object": "bow_bar", "label": 0, "run": 1, "split": "test", "n_frames": 78},
            {"object": "bow_ring", "label": 1, "run": 0, "split": "train", "n_frames": 80}]
    write_manifest(tmp_path, runs, sensor="wts0614", rows=14, cols=6)
    assert main(["dataset", "info", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == {"folder": str(tmp_path), "sensor": "wts0614", "rows": 14, "cols": 6, "objects": 2, "runs": 3,
                   "sensor_model": None, "stale": None,  # no collector named: not a simulated collection
                   "frames": {"bow_bar": {"train": 80, "test": 78}, "bow_ring": {"train": 80, "test": 0}}}


def test_a_run_stopped_by_max_sim_time_is_a_timeout(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    code = main(["run", "default", "--max-sim-time", "0.3", "--no-record", "-q", "--out", str(tmp_path), "--json"])
    assert code == 1  # not a success; 130 is for Ctrl-C only
    printed = json.loads(capsys.readouterr().out)
    on_disk = json.loads((tmp_path / "result.json").read_text())
    assert on_disk["status"] == "timeout" and on_disk["reason"] == "sim-time limit of 0.3 s reached"
    assert printed == on_disk


# ------------------------------------------------------------- bench output without --json
def _sensor_like_result() -> dict:
    """What ``bench_sensor`` returns, in shape: nested figures, a sweep of rows, the spec."""
    from sim.sensor_files import load_sensor_file

    spec = load_sensor_file("wts0614").tactile
    assert spec is not None
    return {
        "critical_angle_deg": 18.0, "critical_angle_deg_by_force_n": {"4": 16.5, "8": 18.0, "12": None},
        "critical_angle_axis": "pad x (long side): the long edge goes down, lever = l_y/2",
        "critical_angle_sweep": [{"tilt_deg": 15.0 + k / 2, "ft_normal_n": 8.0123, "max_counts": 3000 - 100 * k,
                                  "ts_contact": k < 7, "settle_s": 0.123} for k in range(20)],
        "taxel_force_over_ft_force_by_tilt": {"0": 0.99, "5": 0.985, "10": 0.9812},
        "frame_us": {"flat": 120.3, "sphere": 98.1, "rays": 3321},
        "spec": spec.model_dump(mode="json"), "pad_size_m": list(spec.pad_size_m),
        "long_list": list(range(500)), "seed": 0,
    }


def test_bench_sensor_without_json_prints_short_readable_lines(monkeypatch: pytest.MonkeyPatch,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    import bench.sensor
    from explore.app.cli import TEXT_WIDTH

    monkeypatch.setattr(bench.sensor, "bench_sensor", lambda **kw: _sensor_like_result())
    assert main(["bench", "sensor"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert max(len(line) for line in lines) <= TEXT_WIDTH
    assert not any("{" in line or "':" in line for line in lines)  # no dict reprs
    by_key = {line.split()[0]: line.split(None, 1)[1] for line in lines if line and not line.startswith(" ")}
    assert by_key["critical_angle_deg"] == "18.0"
    assert by_key["critical_angle_deg_by_force_n.4"] == "16.5" and by_key["critical_angle_deg_by_force_n.12"] == "-"
    assert by_key["frame_us.rays"] == "3321" and by_key["spec.rows"] == "6" and by_key["spec.pitch_m"] == "0.0034"
    assert by_key["critical_angle_sweep:"] == "20 rows"
    sweep = lines.index("critical_angle_sweep: 20 rows")
    assert lines[sweep + 1].split() == ["tilt_deg", "ft_normal_n", "max_counts", "ts_contact", "settle_s"]
    assert lines[sweep + 2].split() == ["15.0", "8.0123", "3000", "true", "0.123"]
    assert lines[sweep + 14] == "  ... and 8 more (--json)"  # after the first 12 rows
    assert by_key["long_list"].startswith("[0, 1, 2") and by_key["long_list"].endswith("… (500 values, --json)")


def test_bench_json_is_the_whole_result(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import json

    import bench.sensor

    result = {**_sensor_like_result(), "not_measured": float("nan")}
    monkeypatch.setattr(bench.sensor, "bench_sensor", lambda **kw: result)
    assert main(["bench", "sensor", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)  # strict JSON: NaN is null
    assert doc["not_measured"] is None and doc["critical_angle_sweep"] == result["critical_angle_sweep"]


def test_validate_and_dataset_info_warn_of_a_dataset_of_another_sensor_model(
        capsys: pytest.CaptureFixture[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import json

    from explore.app.dataset import COLLECTOR, sensor_model_id
    from explore.recognize.dataset import write_manifest

    plan = Path(__file__).resolve().parents[2] / "planner" / "plans" / "name_by_pressing.yaml"
    monkeypatch.chdir(tmp_path)
    runs = [{"object": "bow_dots", "label": 0, "run": r, "split": "train", "n_frames": 1} for r in range(2)]
    write_manifest(tmp_path / "data" / "bow_sim", runs, sensor="wts0614", rows=6, cols=14,
                   info={"collector": COLLECTOR, "sensor_model": "0123456789abcdef", "seed": 0})
    assert main(["validate", "--json", str(plan)]) == 0
    (entry,) = json.loads(capsys.readouterr().out)["files"]
    assert entry["ok"] and len(entry["warnings"]) == 1
    assert "pressed with model 0123456789abcdef of sensor 'wts0614'" in entry["warnings"][0]
    assert main(["dataset", "info", "--json", "data/bow_sim"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sensor_model"] == "0123456789abcdef" and sensor_model_id("wts0614") in doc["stale"]
