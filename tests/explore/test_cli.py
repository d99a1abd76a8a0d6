"""The command line: validation of shipped and malformed files, one-line errors, exit codes."""
from __future__ import annotations

from pathlib import Path

import pytest

from explore.cli import main, shipped_files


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
    (["run", "default", "--rrd", "x.rrd", "--spawn"], "not both"),
    (["run", "default", "--out", ""], "argument --out: expected a non-empty path, got ''"),
    (["run", "default", "--out", "  "], "argument --out: expected a non-empty path, got '  '"),
    (["run", "default", "--rrd", ""], "argument --rrd: expected a non-empty path"),
    (["run", "default", "--robot", ""], "argument --robot: expected a non-empty robot name or file"),
    (["run", ""], "argument plan: expected a non-empty path"),
    (["batch", "approach_force", "--out", ""], "argument --out: expected a non-empty path"),
    (["dataset", "collect", "--out", ""], "argument --out: expected a non-empty path"),
    (["dataset", "info", ""], "argument folder: expected a non-empty path"),
    (["validate", ""], "argument paths: expected a non-empty path"),
    (["run", "default", "--bogus"], "unrecognized arguments: --bogus"),
    (["run"], "the following arguments are required: plan"),
    (["plan", "show", "no_such_plan"], "unknown plan"),
    (["skills", "explode"], "invalid choice: 'explode'"),
    (["skills", "show"], "needs a skill name"),
    (["skills", "show", "aproach"], "did you mean 'approach'"),
    (["bench", "no_such_bench"], "unknown benchmark"),
    (["bench", "sim", "--sim-minutes", "2"], "--sim-minutes applies to 'explore bench soak'"),
    (["bench", "soak", "--sim-minutes", "0"], "--sim-minutes must be a positive number"),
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
    from explore.cli import build_parser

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
    proc = subprocess.run([sys.executable, "-m", "explore.cli", "run", "default", "--seed", "-1"],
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
    proc = subprocess.Popen([sys.executable, "-m", "explore.cli", "plan", "show", "default"], cwd=tmp_path,
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141 and err == ""
