"""End to end: the shipped plan bent_bar starts its approach above the bar, so the pad (not the
forearm) meets the bar's top edge. From the iiwa's home pose, beside the bar and below its top
edge, the approach went past the bar and the forearm came down on it: a joint-torque safety
trip 6.85 s into the run."""
from __future__ import annotations

import json

from explore.run import RunOptions, run_plan


def test_the_approach_of_bent_bar_touches_the_top_edge_with_the_pad(tmp_path):
    run_plan("bent_bar", RunOptions(seed=0, out_dir=tmp_path, record=False, max_sim_time_s=6.5))
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["extra"]["safety"]["trips"] == 0, result["extra"]["safety"]["violations"]
    assert result["extra"]["safety"]["peak_ratio"]["joint_torque"] < 0.6
    # (moving to the start pose and approaching take ~6 s) the plan's blackboard keeps the
    # approach's contact: on the top edge (z 0.315 m) of the bar's first straight part
    # (x 0.5 m, y 0.1-0.2 m)
    point = result["estimates"]["values"]["contact_point"]
    assert len(point) == 3, "the approach has not touched anything"
    x, y, z = point
    assert abs(x - 0.5) < 0.004 and 0.1 < y < 0.2 and abs(z - 0.315) < 0.002
