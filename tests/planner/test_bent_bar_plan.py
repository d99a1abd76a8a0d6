"""End to end: the shipped plan bent_bar starts from the iiwa's home pose, beside the bar and
below its top edge, with only a coarse region prior. find_edge must back off upwards before it
crosses over (a straight move went past the bar and the forearm came down on it: a
joint-torque safety trip 6.85 s into the old run), so the pad, not the forearm, meets the bar's
top edge, and it takes the bar's top (a strip narrower than the pad) for the edge."""
from __future__ import annotations

import json

import numpy as np

from explore.app.run import RunOptions, run_plan
from sim.truth import SceneTruth


def test_find_edge_of_bent_bar_touches_the_top_edge_with_the_pad(tmp_path):
    run_plan("bent_bar", RunOptions(seed=0, out_dir=tmp_path, record=False, max_sim_time_s=30.0))
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["extra"]["safety"]["trips"] == 0, result["extra"]["safety"]["violations"]
    assert result["extra"]["safety"]["peak_ratio"]["joint_torque"] < 0.6
    # every touch (find_edge's, then the follow's, as far as it gets in 30 s) lies on the
    # bar's top edge (z 0.315 m), judged against the scene's truth
    truth = SceneTruth.load("bent_bar")
    touches = [c["position_w"] for c in result["contacts"]]
    assert any((c.get("features") or {}).get("skill") == "find_edge" for c in result["contacts"]), \
        "find_edge has not touched anything"
    for pt in touches:
        assert truth.bars[0].distance(np.asarray(pt)) < 0.002, pt
        assert abs(pt[2] - 0.315) < 0.002, pt
    prior = result["estimates"]["values"]["edge_prior"]   # find_edge ends within 30 s
    assert prior["source"] == "line"                       # the bar's top is the edge itself
    assert abs(abs(np.asarray(prior["direction"])[1]) - 1.0) < 0.01   # along the bar, y
