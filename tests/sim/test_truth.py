"""The scene's truth (sim.truth): a box's corners, edges and faces from the scene file."""
from __future__ import annotations

import numpy as np
import pytest

from sim.truth import SceneTruth


def test_default_scene_box_front_top_edge_is_where_the_scene_says():
    # default.yaml: the box's front top edge runs along y at x = 0.49 m, z = 0.25 m
    truth = SceneTruth.load("default")
    box = truth.box("box_edge")
    assert box.size == (0.12, 0.30, 0.15)
    front = [e for e in box.edges if abs(e.start[0] - 0.49) < 1e-9 and abs(e.end[0] - 0.49) < 1e-9
             and abs(e.start[2] - 0.25) < 1e-3 and abs(e.end[2] - 0.25) < 1e-3]
    assert len(front) == 1
    e = front[0]
    assert e.length == pytest.approx(0.30)
    assert sorted([e.start[1], e.end[1]]) == pytest.approx([-0.15, 0.15])
    # the faces meeting there: the front (-x) and the top (+z)
    assert sorted(map(tuple, np.round(e.normals, 9).tolist())) == [(-1.0, 0.0, 0.0), (0.0, 0.0, 1.0)]
    assert e.dihedral_deg == pytest.approx(90.0)
    assert truth.table_top_z == pytest.approx(0.10)


def test_a_tilted_box_has_12_edges_8_corners_6_faces_consistent_with_each_other():
    truth = SceneTruth.load("box_edge_tilted")
    box = truth.box()
    assert len(box.edges) == 12 and len(box.faces) == 6 and box.corners.shape == (8, 3)
    lengths = sorted(round(e.length, 9) for e in box.edges)
    assert lengths == [0.12] * 4 + [0.15] * 4 + [0.30] * 4
    corner_set = {tuple(np.round(c, 9)) for c in box.corners}
    for e in box.edges:
        assert tuple(np.round(e.start, 9)) in corner_set and tuple(np.round(e.end, 9)) in corner_set
        assert abs(float(e.normals[0] @ e.direction)) < 1e-9 and abs(float(e.normals[1] @ e.direction)) < 1e-9
        assert abs(float(e.normals[0] @ e.normals[1])) < 1e-9
        # both faces of an edge pass through it
        for n in e.normals:
            face = next(f for f in box.faces if np.allclose(f.normal, n))
            assert face.signed_distance(e.midpoint) == pytest.approx(0.0, abs=1e-9)
    for f in box.faces:  # outward normals, corners on the face's plane
        assert float((f.centre - box.pose.position) @ f.normal) > 0
        assert np.allclose((f.corners - f.centre) @ f.normal, 0.0, atol=1e-9)


def test_the_tilted_scene_highest_long_edge_matches_its_description():
    # box_edge_tilted.yaml: from about (0.585, -0.072, 0.279) to (0.459, 0.181, 0.380)
    e = SceneTruth.load("box_edge_tilted").highest_edge(min_length_m=0.2)
    ends = sorted([e.start, e.end], key=lambda p: p[2])
    assert ends[0] == pytest.approx([0.585, -0.072, 0.279], abs=2e-3)
    assert ends[1] == pytest.approx([0.459, 0.181, 0.380], abs=2e-3)


def test_overrides_move_the_truth_and_nearest_edge_finds_it():
    truth = SceneTruth.load("box_edge_tilted", overrides={"objects.0.pose.xyz": [0.4, -0.2, 0.3],
                                                           "objects.0.pose.rpy_deg": [0, 0, 0]})
    box = truth.box()
    assert box.pose.position == pytest.approx([0.4, -0.2, 0.3])
    edge, d = truth.nearest_edge(np.array([0.46 + 0.002, -0.2, 0.375]))  # 2 mm off the +x top edge
    assert d == pytest.approx(0.002, abs=1e-9)
    assert edge.direction == pytest.approx([0, 1, 0]) or edge.direction == pytest.approx([0, -1, 0])


def test_ray_hits_the_box_top_then_the_table():
    truth = SceneTruth.load("default")
    assert truth.ray_hit([0.55, 0.0, 0.30], [0, 0, -1]) == ("box_edge", pytest.approx(0.05, abs=2e-4))  # 0.1 mm table clearance
    assert truth.ray_hit([0.75, 0.0, 0.30], [0, 0, -1]) == ("table", pytest.approx(0.20))
    assert truth.ray_hit([1.5, 0.0, 0.30], [0, 0, -1]) is None


def test_a_bar_scene_gives_the_top_edge_polyline():
    truth = SceneTruth.load("bent_bar")
    bar = truth.bars[0]
    # bent_bar.yaml: top edge at z = 0.315 m, starts at (0.5, 0.2)
    assert np.allclose(bar.top_edge[:, 2], 0.315)
    assert bar.top_edge[0][:2] == pytest.approx([0.5, 0.2])
    assert bar.distance(np.array([0.5, 0.15, 0.32])) == pytest.approx(0.005, abs=1e-9)


def test_no_skill_planner_or_recognizer_reads_the_truth():
    # DESIGN.md: truth stays in the simulator; only tests and benches import sim.truth
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    readers = []
    for package in ("skills", "planner", "explore"):
        for path in (root / package).rglob("*.py"):
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                         else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
                if isinstance(node, ast.ImportFrom) and node.module == "sim":
                    names = [f"sim.{a.name}" for a in node.names]
                if any(n == "sim.truth" or n.startswith("sim.truth.") for n in names):
                    readers.append(str(path.relative_to(root)))
    assert readers == []
