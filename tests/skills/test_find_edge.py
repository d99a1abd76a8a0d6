"""find_edge from a coarse region prior (from above, from the side, on a slanted face), judged
against the scene's truth, and the edge skills refusing face contacts as edge evidence."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from explore.types import Pose
from skills.base import SkillStatus

DOWN = Rotation.from_euler("x", math.pi)


def _scene(tmp_path: Path, xyz, rpy_deg, name: str = "scene") -> Path:
    p = tmp_path / f"{name}.yaml"
    p.write_text("kind: scene\ndescription: a box placed by the test\nobjects:\n"
                 f"  - model: box_edge\n    pose: {{xyz: {list(xyz)}, rpy_deg: {list(rpy_deg)}}}\n")
    return p


def _nearest_edge_error(truth, point, direction) -> tuple[float, float]:
    """(distance in mm of the point from the nearest true box edge segment's line, angle in deg)."""
    best = None
    P, D = np.asarray(point), np.asarray(direction)
    for a, b in truth.box_edges():
        u = (b - a) / np.linalg.norm(b - a)
        t = float(np.clip((P - a) @ u, 0.0, np.linalg.norm(b - a)))
        dist = float(np.linalg.norm(P - (a + t * u)))
        ang = math.degrees(math.acos(min(1.0, abs(float(u @ D)))))
        if best is None or dist < best[0]:
            best = (dist, ang)
    assert best is not None
    return best[0] * 1e3, best[1]


def _check_prior(trace, max_mm: float = 4.0, max_deg: float = 5.0) -> None:
    """The prior is a start for the edge skills (they align on their own contacts): within
    4 mm and 5 deg of a true edge."""
    assert trace.status is SkillStatus.SUCCESS, trace.failure
    prior = trace.values["edge_prior"]
    mm, deg = _nearest_edge_error(trace.truth, prior["point"], prior["direction"])
    assert mm < max_mm and deg < max_deg, (mm, deg, prior)
    assert trace.max_force_n < 20.0


def test_find_edge_from_above_on_the_default_box(run_skill_on_scene) -> None:
    """From the home pose, a region 3x the box: touches the top face, scans to its edge."""
    tr = run_skill_on_scene("find_edge", "default",
                            {"region_center": [0.57, 0.03, 0.2], "region_size": [0.45, 0.9, 0.45]})
    _check_prior(tr)
    scan = tr.values["scan"]
    assert scan[0]["type"] == "surface" and len(scan) >= 2
    assert tr.values["edge_prior"]["source"] == "imprint"


def test_find_edge_on_a_slanted_turned_box(run_skill_on_scene, tmp_path: Path) -> None:
    """The top face rolled 28 deg (beyond the critical angle for a flat pad) and turned 70 deg:
    levelled as touched (the contact force leans 24 deg from the pad normal: no turn)."""
    scene = _scene(tmp_path, [0.55, -0.05, 0.22], [28, 0, 70])
    tr = run_skill_on_scene("find_edge", scene,
                            {"region_center": [0.56, -0.04, 0.24], "region_size": [0.6, 0.6, 0.6]})
    _check_prior(tr)
    assert "turned" not in tr.values


def test_find_edge_from_the_side(run_skill_on_scene, tmp_path: Path) -> None:
    """Approaching horizontally onto the side face that faces the robot."""
    scene = _scene(tmp_path, [0.78, 0.0, 0.35], [0, 0, 0])
    tr = run_skill_on_scene("find_edge", scene, {"region_center": [0.76, 0.02, 0.36],
                                                 "region_size": [0.3, 0.6, 0.6], "approach": [1, 0, 0]})
    _check_prior(tr)
    assert abs(tr.values["edge_prior"]["face_normal"][0] + 1.0) < 0.05  # the face looks at the robot


def test_find_edge_steps_aside_where_the_sensor_housing_meets_the_face(run_skill_on_scene, tmp_path: Path) -> None:
    """The touch line 16 mm beyond the box's long top edge: the pad (short side across it)
    misses the face and the F/T sensor's housing, wider than the pad and behind it, comes down
    on the face. Under the position servo the arm drove into it at its effort limit (a safety
    trip: joint 1 at 300 N m); the compliant touch is blocked at a few N, tells the side the
    push came from, and touches again beside it: on the face."""
    scene = _scene(tmp_path, [0.6, 0.0, 0.075], [0, 0, 0])
    tr = run_skill_on_scene("find_edge", scene, {"region_center": [0.6, 0.166, 0.2], "region_size": [0.4, 0.9, 0.45]})
    _check_prior(tr)
    assert tr.values["sidesteps"] == 1
    blocked = tr.values["blocked"]
    assert 0.125 < blocked["position"][2] < 0.15  # the pad below the top face (z 0.15): the housing on it
    assert blocked["toward"][1] < -0.5  # the side the box is on
    assert np.linalg.norm(blocked["push_n"]) < 15.0
    assert tr.max_force_n < 10.0


def test_find_edge_turns_the_pad_end_on_to_a_face_sloping_across_it(run_skill_on_scene, tmp_path: Path) -> None:
    """The Panda's pad comes down with a long side on a face sloping 50 deg across it (a box
    of bench edge_anywhere's seed 0, pose 20): levelled so, the sensor housing, 15 mm wider
    than the pad's half-width, met the face under the position servo (246 N in one tick, a
    joint at its effort: a safety trip). turn_pad backs off and turns the pad a quarter
    round; it touches again end-on and levels about its short axis."""
    scene = tmp_path / "steep.yaml"
    scene.write_text("kind: scene\ndescription: a steep box face\nobjects:\n"
                     "  - name: box_edge\n    shape: {type: box, size: [0.237, 0.114, 0.343]}\n"
                     "    mass_kg: 0.0\n    friction: 0.5\n"
                     "    pose: {xyz: [-0.519, -0.0417, 0.411], rpy_deg: [44.6, -31.76, 303.76]}\n")
    tr = run_skill_on_scene("find_edge", scene, {"region_center": [-0.501, -0.060, 0.411],
                                                 "region_size": [1.28, 0.82, 1.2]}, robot="panda")
    _check_prior(tr)
    turned = tr.values["turned"]
    assert turned["lean_deg"] > 40.0 and abs(turned["across"][1]) > abs(turned["across"][0])
    assert abs(turned["turn_deg"]) == 90.0


def test_find_edge_fails_with_its_reason_when_the_region_is_empty(run_skill_on_scene) -> None:
    tr = run_skill_on_scene("find_edge", "default",
                            {"region_center": [0.45, -0.35, 0.3], "region_size": [0.1, 0.1, 0.2]})
    assert tr.status is SkillStatus.FAILURE
    assert tr.failure == "nothing in the region along the approach direction"
    assert tr.contacts == []


def test_an_unreachable_region_fails_before_motion_naming_the_target(run_skill_on_scene) -> None:
    tr = run_skill_on_scene("find_edge", "default",
                            {"region_center": [2.5, 0.0, 0.3], "region_size": [0.3, 0.3, 0.3]})
    assert tr.status is SkillStatus.FAILURE
    assert "IK" in tr.failure and "2.5" in tr.failure
    assert tr.sim_time_s < 0.1


def test_a_face_only_track_ends_failure_with_its_reason(run_skill_on_scene) -> None:
    """The old phantom: the pad flat on the box's top face, far from every edge. The
    tracking skill's contacts are face imprints: no edge evidence, so no edge and FAILURE."""
    start = Pose([0.55, 0.0, 0.265], DOWN.as_quat())
    tr = run_skill_on_scene("discrete_edge_track", "default", {"sensors": "combined"}, start_pose=start)
    assert tr.status is SkillStatus.FAILURE
    assert "face contact" in tr.failure
    assert tr.outputs.edges == []
    assert len(tr.contacts) >= 1
    assert all(c.features.get("evidence") == "face" for c in tr.contacts)


def test_a_face_only_continuous_follow_fits_no_edge(run_skill_on_scene) -> None:
    """The continuous skill on a face: whatever it samples, fit_edge refuses face imprints."""
    start = Pose([0.55, 0.0, 0.265], DOWN.as_quat())
    tr = run_skill_on_scene("continuous_edge_follow", "default", {"max_length_m": 0.05, "both_directions": False},
                            start_pose=start, timeout_s=60.0)
    assert tr.status is SkillStatus.FAILURE
    assert tr.outputs.edges == []


@pytest.mark.parametrize("typ,extra,expected", [
    ("surface", {}, "face"),
    ("edge", {"edge_direction": [1.0, 0.0], "edge_surface_normal": [0.0, 1.0]}, "face"),
    ("edge", {"edge_direction": [0.0, 1.0]}, "face"),       # a line across the pad
    ("edge", {"edge_direction": [0.995, 0.1]}, "edge"),     # a line along the pad
    ("point", {}, "edge"),
])
def test_edge_evidence_of_tactile_imprints(typ, extra, expected) -> None:
    from explore.haptic.fusion import Contact, ContactKind
    from skills.primitives import edge_evidence

    c = Contact(0.0, ContactKind.TS, np.zeros(3), np.array([0.0, 0.0, 1.0]), 5.0, np.zeros(2), 0.001, True,
                {"tactile": {"contact_type": typ, **extra}})
    assert edge_evidence(c) == expected


def test_a_pad_flat_on_the_face_beside_the_edge_turns_over_it(run_skill_on_scene) -> None:
    """The pad across the edge but turned 43 deg from the faces' bisector: 2 deg off the top
    face, so its press lies on the face beside the edge (an imprint bounded by the edge). That
    contact is a face contact, never an edge point; the skill turns the pad over the edge the
    imprint shows and the next touch meets the edge line."""
    from skills.testing import SceneTruth, distance_to_segment, pose_over_edge

    a, b, out = SceneTruth.load("box_edge_tilted").highest_long_edge()
    start = pose_over_edge(a, b, out, roll_deg=43.0)
    tr = run_skill_on_scene("discrete_edge_track", "box_edge_tilted",
                            {"sensors": "ts", "step_m": 0.03, "both_directions": False, "max_contacts": 4,
                             "partial_ok": True}, seed=1, start_pose=start)
    assert tr.status is SkillStatus.SUCCESS, tr.failure
    assert tr.state_sequence()[:3] == ["first_contact", "turn_over", "first_contact"]
    first, second = tr.contacts[0], tr.contacts[1]
    assert first.features.get("evidence") == "face"
    assert second.features.get("evidence") is None            # an edge point
    assert distance_to_segment(second.position_w, a, b) < 0.003
    edge = tr.outputs.edges[-1]
    d = (b - a) / np.linalg.norm(b - a)
    assert math.degrees(math.acos(min(1.0, abs(float(np.dot(edge["direction"], d)))))) < 3.0
    assert edge["evidence"]["face_contacts"] == 1 and edge["n_contacts"] <= len(tr.contacts) - 1
    assert tr.values["turned_over_edge_deg"] == pytest.approx(15.0)
