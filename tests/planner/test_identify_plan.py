"""End to end: the shipped plan identify_object touches the object of rec_lying in PyBullet
until one interpretation remains, writes the recognition into result.json and records the
hypotheses as ghost outlines. (The slowest recognizer test: a few touches of simulated time.)"""
from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from explore.app.run import RunOptions, run_plan


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("identify")
    run_plan("identify_object", RunOptions(out_dir=out))
    return json.loads((out / "result.json").read_text()), out


def test_the_plan_recognises_the_notch_block(run):
    result, _ = run
    assert result["status"] == "success", result.get("reason")
    rec = result["recognition"]
    got = rec["recognized"]
    assert got["object"] == "rec_notch"
    # rec_lying: the notch block at (θ 0, x 0.55, y -0.205) in its plane frame (rpy -90, 0, 0)
    assert abs(math.remainder(got["theta"], 2 * math.pi)) < math.radians(3)
    assert math.hypot(got["x"] - 0.55, got["y"] + 0.205) < 4e-3
    assert rec["n_interpretations"] == 1
    assert 2 <= rec["touches"] <= 6 and len(rec["features"]) >= 2
    assert result["max_force_n"] <= 20.0


def test_the_recording_shows_the_hypotheses(run):
    _, out = run
    paths = {str(ch.entity_path) for ch in RrdReader(out / "run.rrd").stream().to_chunks()}
    assert "/world/estimate/hypotheses" in paths
