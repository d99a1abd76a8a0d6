"""bench.edge_anywhere without running a plan: the drawn poses and a plan that cannot load."""
from __future__ import annotations

import numpy as np
import pytest

from bench.edge_anywhere import _scene_overrides, draw_poses, run_case
from explore.app.cli import main
from sim.truth import SceneTruth


@pytest.fixture(scope="module")
def drawn():
    return draw_poses(5, 4)


def test_poses_are_drawn_from_the_seed_within_the_stated_ranges(drawn):
    assert draw_poses(5, 4) == drawn
    assert drawn["draws"] == 4 + sum(drawn["rejected"].values())
    assert len(drawn["poses"]) == 4
    for pose in drawn["poses"]:
        assert len(pose["size"]) == 3 and all(0.1 <= s <= 0.4 for s in pose["size"])
        assert pose["edge"]["length_m"] >= 0.1 and pose["tilt_deg"] <= 35.0 + 1e-9
        # the scene built from the pose holds that edge, above the workspace floor
        truth = SceneTruth.load("box_edge_tilted", overrides=_scene_overrides(pose))
        box = truth.box("box_edge")
        assert box.size == pytest.approx(tuple(pose["size"]))
        edge, d = truth.nearest_edge(0.5 * (np.array(pose["edge"]["start"]) + pose["edge"]["end"]))
        assert d == pytest.approx(0.0, abs=1e-9) and edge.length == pytest.approx(pose["edge"]["length_m"])
        assert box.corners[:, 2].min() >= 0.0
        # the prior: 3x the world extent, its centre within 3 cm of the box's
        extent = box.corners.max(axis=0) - box.corners.min(axis=0)
        assert pose["region_size"] == pytest.approx(3 * extent)
        assert np.linalg.norm(np.array(pose["region_center"]) - box.pose.position) <= 0.03 + 1e-12


def test_a_plan_that_cannot_start_is_not_run_with_its_reason(drawn, tmp_path):
    """A case that cannot run (its plan names a scene that is not there) is counted as
    ``not_run`` with the loader's reason, not as a failure of the exploration."""
    plan = tmp_path / "no_scene.yaml"
    plan.write_text("kind: plan\nname: no_scene\nrobot: iiwa\nscene: no_such_scene\n"
                    "tree:\n  skill: find_edge\n  params: {region_center: [0.5, 0, 0.3], region_size: [0.3, 0.3, 0.3]}\n")
    r = run_case(str(plan), "iiwa", drawn["poses"][0], seed=0)
    assert r["status"] == "not_run" and r["prior_given"] is True
    assert "no_such_scene" in r["reason"]


def test_the_run_options_belong_to_edge_anywhere_only(capsys):
    assert main(["bench", "sim", "--runs", "3"]) == 2
    assert "apply to 'explore bench edge_anywhere'" in capsys.readouterr().err
    assert main(["bench", "edge_anywhere", "--runs", "0"]) == 2
    assert "--runs must be >= 1" in capsys.readouterr().err


def test_the_readme_command_prints_every_key_per_case(capsys):
    """``explore bench edge_anywhere --json`` as the README shows it, with short settings
    (one pose, 3 s of simulated time a run: the runs end on the time cap)."""
    import json

    assert main(["bench", "edge_anywhere", "--json", "--runs", "1", "--workers", "1", "--max-sim-time", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"runs", "success_rate", "false_success", "direction_error_deg_p90", "endpoint_error_mm_p90",
            "max_force_over_limit", "max_joint_torque_over_limit", "safety_trips", "sim_time_s_median", "wall_s"}
    assert keys <= set(out) and out["runs"] == 6 and out["poses"] == 1
    assert set(out["by_case"]) == {f"{p}/{r}" for p in ("edge_discrete", "combined_25deg", "edge_continuous")
                                   for r in ("iiwa", "panda")}
    assert all(keys <= set(c) and c["runs"] == 1 for c in out["by_case"].values())
    # nothing succeeds in 3 s: every run is listed as a failure with its status and reason
    assert len(out["failures"]) == 6 and all(f["status"] == "timeout" for f in out["failures"])
    # where each came nearest its limits: a time within the run and the skill state then
    for f in out["failures"]:
        for kind in ("force", "joint_torque"):
            at = f["peaks_at"][kind]
            assert 0.0 <= at["t_s"] <= 3.0 and at["state"].startswith("find_edge/"), (kind, at)
        assert 0 <= f["peaks_at"]["joint_torque"]["joint"] < 7
    assert [r["max_joint_torque_over_limit"] > 0.8 for r in out["joint_torque_over_target"]] == \
        [True] * len(out["joint_torque_over_target"])


def test_the_reach_check_needs_every_point_of_the_edge_not_its_mirror_image():
    """An edge from 0.6 to 0.95 m out, pad face down: the check asks for the pad across
    the edge at each point (either way round at that point), and the iiwa does not reach the
    far end. (The check that tried the pad turned round at the mirrored point, 1 - at,
    passed it: only the near half of such an edge was checked.)"""
    import numpy as np

    from bench.edge_anywhere import _Reach

    rc = _Reach("iiwa")
    up = np.array([0.0, 0.0, 1.0])
    assert rc.reaches(np.array([0.5, 0.0, 0.3]), np.array([0.65, 0.0, 0.3]), up)
    assert not rc.reaches(np.array([0.6, 0.0, 0.3]), np.array([0.95, 0.0, 0.3]), up)
