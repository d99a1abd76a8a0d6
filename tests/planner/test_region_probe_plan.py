"""End to end: the shipped plan region_probe classifies the points of its region plane as the
default scene's truth says (seed 002's rule: a surface within ``cavity_travel_m`` below the
plane is a surface, deeper but within ``max_travel_m`` a cavity, nothing within
``max_travel_m`` a hole), and records a contact for every surface it touches."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from explore.app.run import RunOptions, run_plan
from explore.config import load_yaml
from skills.testing import SceneTruth

PLAN = Path(__file__).resolve().parents[2] / "planner" / "plans" / "region_probe.yaml"


def _truth_class(point, truth: SceneTruth, cavity_m: float, max_travel_m: float) -> str:
    """The class of a plane point from the scene file: the highest top (box or table) below it."""
    x, y, z = point
    tops = [truth.scene.table.height] if truth.scene.table is not None else []
    for o in truth.objects:
        half = np.asarray(o.model.shape.size, dtype=float) / 2.0
        local = o.pose.R.T @ (np.array([x, y, o.pose.position[2]]) - o.pose.position)
        if abs(local[0]) <= half[0] and abs(local[1]) <= half[1]:
            tops.append(o.pose.position[2] + half[2])
    depth = z - max(tops) if tops else np.inf
    return "surface" if depth <= cavity_m else "cavity" if depth <= max_travel_m else "hole"


def test_region_probe_classifies_its_plane_as_the_scene_is(tmp_path):
    plan = load_yaml(PLAN).data
    params = plan["tree"]["sequence"]["children"][0]["params"]
    truth = SceneTruth.load(plan["scene"])
    expected = [_truth_class(p, truth, params["cavity_travel_m"], params["max_travel_m"]) for p in params["points"]]
    assert "surface" in expected and len(set(expected)) > 1  # the plan probes both on and beside the box

    run_plan("region_probe", RunOptions(seed=1, out_dir=tmp_path, record=False))
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["status"] == "success", result["reason"]
    assert result["estimates"]["values"]["classes"] == expected
    for r in result["estimates"]["values"]["regions"]:
        if r["class"] == "surface":  # the pad stopped on the plane (its 1.3 mm foam recess)
            assert abs(r["depth_m"]) < 0.003
    assert result["counts"]["ts"] + result["counts"]["fts"] == expected.count("surface")
    assert result["extra"]["safety"]["trips"] == 0
