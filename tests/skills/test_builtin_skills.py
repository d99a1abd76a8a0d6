"""Each built-in skill on a simulated scene, asserting its outcome (PyBullet; a few
seconds each). Every run also checks the force limit: the largest F/T force stays below
the skill's ``force_limit_n``."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from explore.types import Pose
from skills.base import SkillStatus
from skills.testing import SceneTruth, distance_to_segment, pose_over_edge

DOWN = Rotation.from_euler("x", math.pi)  # pad normal (tool z) pointing down
LIMIT_N = 20.0


def check_force(trace) -> None:
    assert trace.max_force_n <= LIMIT_N, f"max force {trace.max_force_n:.1f} N"


def test_approach_reports_the_contact_side(run_skill_on_scene) -> None:
    # over the front edge of the box (x = 0.49 m, top z = 0.25 m), tilted so the pad's
    # -x border comes down first: an FTS contact on the -x side
    start = Pose([0.522, -0.05, 0.27], DOWN.as_quat())
    tr = run_skill_on_scene("approach", "default", {"tilt_deg": 25.0}, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert tr.state_sequence() == ["prepare", "approach", "press", "depart", "success"]
    assert tr.values["kind"] == "FTS" and tr.values["side"] == "-x"
    assert tr.values["contact_point"][2] == pytest.approx(0.25, abs=0.004)
    check_force(tr)


def test_same_seed_same_contact_trace(run_skill_on_scene) -> None:
    start = Pose([0.522, -0.05, 0.27], DOWN.as_quat())
    one = run_skill_on_scene("approach", "default", {"tilt_deg": 25.0}, seed=11, start_pose=start)
    two = run_skill_on_scene("approach", "default", {"tilt_deg": 25.0}, seed=11, start_pose=start)
    assert one.contacts and one.contacts == two.contacts and one.ticks == two.ticks


def test_palpate_touches_every_point(run_skill_on_scene) -> None:
    pts = [[0.53, -0.05, 0.25], [0.57, 0.06, 0.25], [0.40, 0.25, 0.10]]  # two on the box, one on the table
    start = Pose([0.53, -0.05, 0.29], DOWN.as_quat())
    tr = run_skill_on_scene("palpate", "default", {"points": pts, "offset_m": 0.02, "depart_m": 0.01},
                            start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert tr.values["missed"] == [] and len(tr.contacts) == 3
    for c, p in zip(tr.contacts, pts, strict=False):
        assert np.linalg.norm(c.position_w - np.array(p)) < 0.004
    check_force(tr)


def test_zero_force_align_levels_the_pad(run_skill_on_scene) -> None:
    start = Pose([0.55, 0.0, 0.27], (DOWN * Rotation.from_euler("xy", np.radians([8.0, -5.0]))).as_quat())
    tr = run_skill_on_scene("zero_force_align", "default", {}, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    n = np.array(tr.values["normal"])
    assert math.degrees(math.acos(n @ [0.0, 0.0, 1.0])) < 1.0  # the box top is level
    check_force(tr)


def edge_errors(tr, a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    e = tr.outputs.edges[-1]
    s, t = np.array(e["start"]), np.array(e["end"])
    if np.linalg.norm(s - a) > np.linalg.norm(s - b):
        s, t = t, s
    d = (b - a) / np.linalg.norm(b - a)
    ang = math.degrees(math.acos(min(1.0, abs(float(np.dot(e["direction"], d))))))
    return float(np.linalg.norm(s - a)), float(np.linalg.norm(t - b)), ang


def test_discrete_edge_track_finds_the_edge_of_box_edge_tilted(run_skill_on_scene) -> None:
    a, b, out = SceneTruth.load("box_edge_tilted").highest_long_edge()
    start = pose_over_edge(a, b, out, pitch_deg=10.0, yaw_deg=5.0, roll_deg=10.0)
    tr = run_skill_on_scene("discrete_edge_track", "box_edge_tilted", {"sensors": "ts", "step_m": 0.03},
                            seed=3, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    # first contact, align, collect ... corner, reverse, collect ... corner, fit
    assert tr.state_sequence() == ["first_contact", "align", "collect", "corner", "reverse", "collect",
                                   "corner", "finish", "success"]
    assert set(tr.contact_kinds) == {"TS"} and len(tr.outputs.corners) == 2
    e_a, e_b, ang = edge_errors(tr, a, b)
    assert e_a < 0.005 and e_b < 0.005 and ang < 1.0
    for c in tr.contacts:
        assert distance_to_segment(c.position_w, a, b) < 0.004
    later = [s for s in tr.values["scores"][3:]]
    assert min(s["z_local"] for s in later) > 9.0 and min(s["xy_local"] for s in later) > 9.0
    check_force(tr)


def test_discrete_edge_track_combined_hands_over_to_the_tactile_sensor(run_skill_on_scene) -> None:
    a, b, out = SceneTruth.load("box_edge_tilted").highest_long_edge()
    start = pose_over_edge(a, b, out, pitch_deg=25.0, yaw_deg=12.5, roll_deg=10.0)  # above the critical angle
    tr = run_skill_on_scene("discrete_edge_track", "box_edge_tilted",
                            {"sensors": "combined", "step_m": 0.03, "both_directions": False},
                            seed=4, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    kinds = tr.contact_kinds
    assert kinds[0] == "FTS"                      # the tactile sensor is blind at 25 deg
    first_ts = kinds.index("TS")
    assert first_ts <= 2 and "FTS" not in kinds[first_ts:]   # takes over, never loses it
    check_force(tr)


def test_continuous_edge_follow_completes_its_phases(run_skill_on_scene) -> None:
    a, b, out = SceneTruth.load("box_edge_tilted").highest_long_edge()
    start = pose_over_edge(a, b, out, at=0.4, pitch_deg=8.0, yaw_deg=5.0, roll_deg=10.0)
    tr = run_skill_on_scene("continuous_edge_follow", "box_edge_tilted", {"speed_m_s": 0.02}, seed=5,
                            start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    phases = tr.values["phases"]
    assert [p["name"] for p in phases] == ["room", "approach", "align", "follow", "return", "follow_back", "finish"]
    assert [p["end"] for p in phases if p["name"].startswith("follow")] == ["corner", "corner"]
    e_a, e_b, ang = edge_errors(tr, a, b)
    assert e_a < 0.006 and e_b < 0.006 and ang < 1.0
    check_force(tr)


REGIONS = """\
kind: scene
description: two slabs (top z = 0.2 m) with a 14 cm slot; a table under part of the slot
table: {height: 0.17, size: [0.4, 0.3], xy: [0.6, 0.15], legs: false}
objects:
  - {name: slab_a, shape: {type: box, size: [0.10, 0.5, 0.02]}, mass_kg: 0.0, pose: {xyz: [0.45, 0.05, 0.19]}}
  - {name: slab_b, shape: {type: box, size: [0.10, 0.5, 0.02]}, mass_kg: 0.0, pose: {xyz: [0.69, 0.05, 0.19]}}
"""


def test_probe_region_tells_surface_cavity_and_hole(run_skill_on_scene, tmp_path: Path) -> None:
    scene = tmp_path / "regions.yaml"
    scene.write_text(REGIONS)
    pts = [[0.45, 0.10, 0.20],   # on slab a: surface
           [0.57, 0.15, 0.20],   # over the slot, table 3 cm below: cavity
           [0.57, -0.12, 0.20]]  # over the slot, nothing below: hole
    start = Pose([0.45, 0.10, 0.24], (DOWN * Rotation.from_euler("z", math.pi / 2)).as_quat())
    tr = run_skill_on_scene("probe_region", scene, {"points": pts}, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert tr.values["classes"] == ["surface", "cavity", "hole"]
    depths = [r["depth_m"] for r in tr.values["regions"]]
    assert depths[0] == pytest.approx(0.0, abs=0.002) and depths[1] == pytest.approx(0.03, abs=0.003)
    check_force(tr)


TALL_D = """\
kind: scene
description: a 16 cm tall D-shaped prism on a table (contour following with an upright pad)
table: {height: 0.10, size: [0.6, 0.8], xy: [0.6, 0.0], friction: 0.5}
objects:
  - name: tall_d
    shape:
      type: profile
      height: 0.16
      start: [-0.03, -0.05]
      path:
        - {type: line, to: [0.01, -0.05]}
        - {type: arc, to: [0.01, 0.05], angle_deg: 180}
        - {type: line, to: [-0.03, 0.05]}
        - {type: line, to: [-0.03, -0.05]}
    mass_kg: 0.0
    friction: 0.3
    on_table: {xy: [0.66, 0.08], yaw_deg: 30}
"""


def test_contour_follow_goes_round_a_corner(run_skill_on_scene, tmp_path: Path) -> None:
    scene = tmp_path / "tall_d.yaml"
    scene.write_text(TALL_D)
    obj = SceneTruth.load(scene).object()
    T, R = obj.pose, obj.pose.R
    # upright pad against the flat back side (x = -0.03 in the object), moving towards -y
    p = T.transform_point([-0.03, 0.02, 0.0])
    p[2] = 0.20
    x, z = R @ np.array([0.0, -1.0, 0.0]), R @ np.array([1.0, 0.0, 0.0])
    start = Pose(p - 0.015 * z, Rotation.from_matrix(np.column_stack([x, np.cross(z, x), z])).as_quat())
    # 11 cm of contour: a little further the upright pad is at the iiwa's reach and cannot back
    # off (the depart's IK does not converge there)
    tr = run_skill_on_scene("contour_follow", scene, {"max_length_m": 0.11}, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert [p["name"] for p in tr.values["phases"]] == ["approach", "align", "follow", "finish"]
    pts = np.array([T.inverse().transform_point(c.position_w)[:2] for c in tr.contacts])
    dist = np.asarray(obj.model.shape.profile().signed_distance(pts))
    assert np.all(np.abs(dist) < 0.002)                      # every contact on the outline
    on_back = pts[np.abs(pts[:, 0] + 0.03) < 0.002]
    on_bottom = pts[(np.abs(pts[:, 1] + 0.05) < 0.002) & (pts[:, 0] > -0.027)]
    assert on_back[:, 1].max() > 0.015 and on_back[:, 1].min() < -0.04   # along the back side
    assert len(on_bottom) >= 2                                         # and round the corner
    check_force(tr)


def test_contour_follow_tracks_the_top_edge_of_a_short_extruded_object(run_skill_on_scene) -> None:
    """Shipped scene ``table_extruded``: the D prism is 6 cm tall, too low for the iiwa to
    hold the pad upright beside it (link 5 meets the table), so the pad presses the top edge
    of the D's flat back side with its normal tilted 55 deg down towards the wall (10 deg off
    the edge's bisector), the edge on a taxel row (1.7 mm off the pad's centre line)."""
    obj = SceneTruth.load("table_extruded").object()
    T, R = obj.pose, obj.pose.R
    tilt = math.radians(55.0)
    x, wall_in = R @ np.array([0.0, -1.0, 0.0]), R @ np.array([1.0, 0.0, 0.0])
    z = math.cos(tilt) * wall_in - math.sin(tilt) * np.array([0.0, 0.0, 1.0])
    y = np.cross(z, x)
    edge_pt = T.transform_point([-0.03, 0.02, 0.03])  # top edge of the back side (object frame)
    start = Pose(edge_pt + 0.0017 * y - 0.015 * z, Rotation.from_matrix(np.column_stack([x, y, z])).as_quat())
    tr = run_skill_on_scene("contour_follow", "table_extruded", {"max_length_m": 0.04}, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert [p["name"] for p in tr.values["phases"]] == ["approach", "align", "follow", "finish"]
    assert len(tr.contacts) >= 6 and set(tr.contact_kinds) == {"TS"}
    pts = np.array([T.inverse().transform_point(c.position_w) for c in tr.contacts])
    dist = np.asarray(obj.model.shape.profile().signed_distance(pts[:, :2]))
    assert np.all(np.abs(dist) < 0.002)                     # on the D's outline ...
    assert np.all(np.abs(pts[:, 2] - 0.03) < 0.002)         # ... at its top
    assert np.all(np.abs(pts[:, 0] + 0.03) < 0.002)         # along the back side
    assert pts[:, 1].max() - pts[:, 1].min() > 0.03         # over more than 3 cm of it
    check_force(tr)


def test_discrete_edge_track_re_centres_after_a_contact_cut_off_by_the_taxel_array(run_skill_on_scene) -> None:
    # the edge lies 9.5 mm beside the pad's centre line: beyond the outermost taxel row
    # (8.5 mm), so the first imprint is cut off by the array's +y side and its CoP is
    # clamped there; the correction must move the pad onto the edge for the next contact.
    a, b, out = SceneTruth.load("box_edge_tilted").highest_long_edge()
    start = pose_over_edge(a, b, out, roll_deg=10.0)
    start = Pose(start.position - 0.0095 * start.R[:, 1], start.quat_xyzw)
    tr = run_skill_on_scene("discrete_edge_track", "box_edge_tilted",
                            {"sensors": "ts", "step_m": 0.03, "both_directions": False, "max_contacts": 3,
                             "partial_ok": True},
                            seed=1, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    first, second = tr.contacts[0], tr.contacts[1]
    assert first.features.get("border_bound") == "+y" and first.sigma_m > 0.004
    assert second.features.get("border_bound") is None
    assert abs(second.position_pad_m[1]) < 0.006     # located inside the array
    for c in tr.contacts:
        assert distance_to_segment(c.position_w, a, b) < 0.003
    check_force(tr)
