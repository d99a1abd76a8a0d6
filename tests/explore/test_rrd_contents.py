"""What a default-plan run's ``.rrd`` holds, read back with Rerun's own reader: every kind of
output at its entity path, with as many rows as the run made, and the same figures as
``result.json`` (edges, corners, contacts by kind, the tactile image, the wrench plots).
One headless run of the shipped ``default`` plan (about a minute of simulated time)."""
from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from explore.app.run import RunOptions, run_plan
from explore.app.tree_panel import transition_line
from sim.sensor_files import load_sensor_file
from tests.explore.rrd import read_rrd, rows, static_value

RATE_HZ = 30.0  # the recorder's default sampling rate (simulation time)
JOINTS = 7      # the iiwa's movable joints: one transform each per sample
Recorded = tuple[dict[str, Any], dict[str, list[Any]]]  # result.json, the .rrd by entity


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Recorded:
    out = tmp_path_factory.mktemp("rrd_default")
    run_plan("default", RunOptions(seed=0, out_dir=out, record=True, max_sim_time_s=150.0))
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "success", result.get("reason")
    return result, read_rrd(out / "run.rrd")


def samples(result: dict[str, Any]) -> float:
    return result["timings"]["sim_time_s"] * RATE_HZ


def test_every_kind_of_output_is_at_its_entity_path(recorded: Recorded) -> None:
    result, data = recorded
    expected = {
        "/world", "/world/robot/base", "/tf_static", "/world/robot/joint_transforms",
        "/world/pad", "/world/pad/outline", "/world/pad/active_area", "/world/pad/force",
        "/world/pad/tactile", "/plots/normal_force",
        "/world/contacts/ts", "/world/contacts/fts", "/world/contacts/unsafe",
        "/world/estimate/edges", "/world/estimate/corners", "/estimate/values", "/log",
        "/world/objects/box_edge/geometry",
        "/tree/status", "/tree/graph", "/tree/transitions", "/tree/skills",
    }
    expected |= {f"/plots/{q}/{a}" for q in ("force", "torque") for a in "xyz"}
    assert result["alignment"]  # the alignment scores, one plot each
    expected |= {f"/plots/scores/{name}" for name in result["alignment"]}
    missing = expected - set(data)
    assert not missing, f"missing entities: {sorted(missing)}"
    assert any(p.startswith("/world/robot/lbr_iiwa/visual_geometries/") for p in data)
    # the default plan neither classifies regions nor recognises objects nor fits a radius:
    # no empty entities for them
    assert not {"regions", "hypotheses", "radius_m"} & set(result["estimates"]["values"])
    for absent in ("/world/estimate/regions", "/world/estimate/hypotheses",
                   "/plots/estimate/radius_m"):
        assert absent not in data, absent


def test_one_sample_per_period_of_simulation_time(recorded: Recorded) -> None:
    result, data = recorded
    n = len(rows(data["/world/pad"], "Transform3D:translation"))
    assert abs(n - samples(result)) <= 2, (n, samples(result))
    for entity, column in (("/world/pad/force", "Arrows3D:vectors"),
                           ("/world/pad/tactile", "DepthImage:buffer"),
                           ("/plots/normal_force", "Scalars:scalars"),
                           *((f"/plots/{q}/{a}", "Scalars:scalars")
                             for q in ("force", "torque") for a in "xyz")):
        assert len(rows(data[entity], column)) == n, entity
    assert len(rows(data["/world/robot/joint_transforms"], "Transform3D:child_frame")) == JOINTS * n


def test_the_edges_are_the_result_edges_and_end_the_timeline(recorded: Recorded) -> None:
    result, data = recorded
    edges = result["estimates"]["edges"]
    assert len(edges) >= 1
    logged = rows(data["/world/estimate/edges"], "LineStrips3D:strips")
    assert logged, "no edge in the recording"
    t_last, strips = logged[-1]
    assert t_last == pytest.approx(result["timings"]["sim_time_s"], abs=1.0 / RATE_HZ)
    assert len(strips) == len(edges)
    for strip, edge in zip(strips, edges, strict=False):
        np.testing.assert_allclose(strip, [edge["start"], edge["end"]], atol=1e-6)
    labels = rows(data["/world/estimate/edges"], "LineStrips3D:labels")[-1][1]
    assert labels == [e["source"] for e in edges] == ["discrete_edge_track"] * len(edges)


def test_the_corners_are_the_result_corners(recorded: Recorded) -> None:
    result, data = recorded
    corners = result["estimates"]["corners"]
    assert len(corners) >= 2
    logged = rows(data["/world/estimate/corners"], "Points3D:positions")
    assert logged[-1][0] == pytest.approx(result["timings"]["sim_time_s"], abs=1.0 / RATE_HZ)
    np.testing.assert_allclose(logged[-1][1], corners, atol=1e-6)
    # each row holds the full set so far: it only grows
    assert [len(p) for _, p in logged] == sorted(len(p) for _, p in logged)


def test_the_contacts_by_kind_are_the_result_contacts(recorded: Recorded) -> None:
    result, data = recorded
    contacts = result["contacts"]
    assert {k.upper(): v for k, v in result["counts"].items()} == {
        kind: sum(c["kind"] == kind for c in contacts) for kind in ("TS", "FTS")}
    for kind in ("TS", "FTS"):
        mine = [c for c in contacts if c["kind"] == kind]
        logged = rows(data[f"/world/contacts/{kind.lower()}"], "Points3D:positions")
        assert len(logged) == len(mine) >= 1, kind  # one row per contact, at its time
        for c, (t, pos) in zip(mine, logged, strict=False):
            assert t == pytest.approx(c["time_s"], abs=1e-9)
            np.testing.assert_allclose(pos, [c["position_w"]], atol=1e-6)
    unsafe = [c for c in contacts if not c["safe"]]
    rings = rows(data["/world/contacts/unsafe"], "LineStrips3D:strips")
    assert [t for t, _ in rings] == pytest.approx([c["time_s"] for c in unsafe])


def test_the_tactile_image_shows_each_tactile_contact(recorded: Recorded) -> None:
    result, data = recorded
    spec = load_sensor_file("wts0614").tactile  # the iiwa's pad (sim/robots/iiwa.yaml)
    fmt = rows(data["/world/pad/tactile"], "DepthImage:format")[0][1][0]
    assert (fmt["height"], fmt["width"]) == (spec.rows, spec.cols) == (6, 14)
    frames = rows(data["/world/pad/tactile"], "DepthImage:buffer")
    t = np.array([tt for tt, _ in frames])

    def image(k: int) -> np.ndarray:
        return np.frombuffer(bytes(frames[k][1][0]), dtype=np.uint16).reshape(spec.rows, spec.cols)

    assert image(0).max() < spec.threshold_counts  # the pad in free air at the start
    for c in result["contacts"]:
        if c["kind"] != "TS":
            continue
        k = int(np.argmin(np.abs(t - c["time_s"])))
        assert abs(t[k] - c["time_s"]) <= 1.0 / RATE_HZ
        assert (image(k) >= spec.threshold_counts).any(), c["time_s"]


def test_the_wrench_plots_are_the_contact_wrench(recorded: Recorded) -> None:
    result, data = recorded
    force = [rows(data[f"/plots/force/{a}"], "Scalars:scalars") for a in "xyz"]
    torque = [rows(data[f"/plots/torque/{a}"], "Scalars:scalars") for a in "xyz"]
    t = np.array([tt for tt, _ in force[0]])
    f = np.array([[v[0] for _, v in axis] for axis in force]).T
    m = np.array([[v[0] for _, v in axis] for axis in torque]).T
    assert np.isfinite(f).all() and np.isfinite(m).all()
    norm = np.linalg.norm(f, axis=1)
    # no sample above the run's maximum contact force (result.json)
    assert norm.max() <= result["max_force_n"] + 1e-9
    normal = np.array([v[0] for _, v in rows(data["/plots/normal_force"], "Scalars:scalars")])
    assert np.nanmax(normal) <= result["extra"]["max_normal_force_n"] + 1e-9
    # at each contact the plotted force is the force it was made with (held steady while
    # the contact is taken; the nearest sample is at most half a period away)
    for c in result["contacts"]:
        k = int(np.argmin(np.abs(t - c["time_s"])))
        assert norm[k] == pytest.approx(c["force_n"], abs=1.0), c["time_s"]


def test_the_log_tells_the_run(recorded: Recorded) -> None:
    result, data = recorded
    log = rows(data["/log"], "TextLog:text")
    assert log[0][1] == ["plan 'default' seed 0"]
    assert log[-1][1] == ["run success"]
    assert log[-1][0] == pytest.approx(result["timings"]["sim_time_s"])


#: the root's status when the run ends with this result status (explore.app.run)
ROOT_STATUS = {"success": "SUCCESS", "degraded": "SUCCESS", "failure": "FAILURE"}


def test_the_tree_panel_shows_the_tree_as_it_changed(recorded: Recorded) -> None:
    result, data = recorded
    docs = rows(data["/tree/status"], "TextDocument:text")
    times = [t for t, _ in docs]
    assert len(docs) >= 2 and len(set(times)) == len(times)
    # the tick the root ended in: the run's end, less the step that follows the tick (1 ms)
    assert times[-1] == pytest.approx(result["timings"]["sim_time_s"] - 0.001, abs=1e-6)
    root = ROOT_STATUS[result["status"]]
    first, last = docs[0][1][0].splitlines(), docs[-1][1][0].splitlines()
    assert first[0].startswith("**plan default: 300 s limit**: **RUNNING** at 0.000 s")
    assert last[0].startswith(f"**plan default: 300 s limit**: **{root}**")
    nodes = [line.split(" — ")[0] for line in last if line.lstrip().startswith("- ")]
    assert nodes == [f"- `-^-` plan default: 300 s limit: **{root}**",
                     f"  - `{{-}}` explore edge: **{root}**",
                     "    - `-->` find\\_edge: **SUCCESS**",
                     "    - `-->` discrete\\_edge\\_track: **SUCCESS**",
                     "    - `-->` edge found?: **SUCCESS**"]
    # the same tree in the graph, a row at the same times, the root first
    labels = rows(data["/tree/graph"], "GraphNodes:labels")
    assert [t for t, _ in labels] == times
    assert labels[-1][1][0] == f"plan default: 300 s limit: {root}"
    assert len(static_value(data["/tree/graph"], "GraphEdges:edges")) == len(labels[-1][1]) - 1


def test_the_transitions_log_has_a_row_per_skill_state_transition(recorded: Recorded) -> None:
    result, data = recorded
    transitions = result["extra"]["transitions"]
    logged = rows(data["/tree/transitions"], "TextLog:text")
    assert len(logged) == len(transitions) >= 4
    assert [text[0] for _, text in logged] == [transition_line(r) for r in transitions]
    assert [t for t, _ in logged] == pytest.approx([r["time_s"] for r in transitions])
    # each execution a chain from its start to its end: find_edge, then the tracking
    runs: list[list[dict[str, Any]]] = []
    for r in transitions:
        if r["from"] is None:
            runs.append([])
        else:
            assert r["from"] == runs[-1][-1]["to"], r
        runs[-1].append(r)
    assert [(run[0]["skill"], run[-1]["to"]) for run in runs] == [
        ("find_edge", "success"), ("discrete_edge_track", "success")]
    ends = rows(data["/tree/skills"], "TextLog:text")
    assert [text[0] for _, text in ends] == ["find_edge SUCCESS", "discrete_edge_track SUCCESS"]
    assert [t for t, _ in ends] == pytest.approx([run[-1]["time_s"] for run in runs], abs=0.002)


def test_the_viewer_layout_shows_the_tree_panel(recorded: Recorded) -> None:
    result, _ = recorded
    reader = RrdReader(result["extra"]["rrd"])
    views = set()
    for chunk in reader.stream(store=reader.blueprints()[0]).to_chunks():
        rb = chunk.to_record_batch()
        if "ViewBlueprint:class_identifier" in rb.schema.names and "ViewBlueprint:space_origin" in rb.schema.names:
            views |= {(kind[0], origin[0]) for kind, origin in zip(
                rb.column("ViewBlueprint:class_identifier").to_pylist(),
                rb.column("ViewBlueprint:space_origin").to_pylist(), strict=False)}
    assert {("TextDocument", "/tree/status"), ("Graph", "/tree/graph"), ("TextLog", "/tree")} <= views
