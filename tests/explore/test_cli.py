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
    assert main(["validate", str(bad)]) == 1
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
    assert main(["validate", "does/not/exist.yaml"]) == 1
    assert "file not found" in capsys.readouterr().out
