"""bench.judge: reported edges and contacts against the scene's truth."""
from __future__ import annotations

import numpy as np
import pytest

from bench.judge import judge_edge, judge_run
from explore.app.results import RunResult
from sim.truth import SceneTruth

TRUTH = SceneTruth.load("box_edge_tilted")
EDGE = TRUTH.highest_edge(min_length_m=0.2)


def contact(p):
    """A TS-contact at ``p`` as result.json holds it."""
    return {"time_s": 0.0, "kind": "TS", "position_w": list(map(float, p)), "normal_w": [0, 0, 1],
            "force_n": 8.0, "position_pad_m": [0.0, 0.0], "sigma_m": 0.002, "safe": True}


def result(status, edges, contacts=()):
    return RunResult(status=status, contacts=list(contacts), estimates={"edges": edges})


def test_a_run_result_and_its_result_json_are_judged_alike():
    """RunResult.contacts are Contact objects, result.json's are dicts: the same judgement."""
    mid = EDGE.midpoint + 0.02 * EDGE.bisector  # a face contact, 20 mm off the edge
    r = result("success", [{"start": EDGE.start.tolist(), "end": EDGE.end.tolist()}],
               [contact(EDGE.midpoint), contact(mid)])
    typed, as_json = judge_run(r, TRUTH), judge_run(r.to_dict(), TRUTH)
    assert typed == as_json
    assert typed["contacts"] == 2 and typed["face_contacts"] == 1
    assert typed["contact_edge_mm_max"] == pytest.approx(20.0, abs=1e-6)


def test_the_true_edge_is_judged_without_error_in_either_direction():
    for s, t in ((EDGE.start, EDGE.end), (EDGE.end, EDGE.start)):
        j = judge_edge({"start": s.tolist(), "end": t.tolist()}, TRUTH)
        assert j["direction_error_deg"] == pytest.approx(0.0, abs=1e-5)
        assert j["endpoint_error_mm"] == pytest.approx([0.0, 0.0], abs=1e-9)
        assert j["length_error_frac"] == pytest.approx(0.0, abs=1e-12)
        assert j["ok"] and j["true_edge"] == f"box_edge/{EDGE.index}"
    run = judge_run(result("success", [{"start": EDGE.start.tolist(), "end": EDGE.end.tolist()}],
                           [contact(EDGE.midpoint), contact(EDGE.start + 0.25 * (EDGE.end - EDGE.start))]),
                    TRUTH)
    assert not run["false_success"] and run["edge_ok"] and run["face_contacts"] == 0


def test_a_shifted_edge_is_judged_with_its_millimetres():
    off = 0.004 * EDGE.bisector  # 4 mm off the edge, outwards
    short = 0.006 * EDGE.direction  # and the far end 6 mm short
    j = judge_edge({"start": (EDGE.start + off).tolist(), "end": (EDGE.end + off - short).tolist()}, TRUTH)
    assert j["true_edge"] == f"box_edge/{EDGE.index}"
    assert j["endpoint_error_mm"][0] == pytest.approx(4.0, abs=1e-6)
    assert j["endpoint_error_mm"][1] == pytest.approx(np.hypot(4.0, 6.0), abs=1e-6)
    assert j["length_error_frac"] == pytest.approx(0.006 / EDGE.length, abs=1e-9)
    assert j["direction_error_deg"] == pytest.approx(0.0, abs=1e-5)
    assert j["ok"]
    far = judge_edge({"start": (EDGE.start + 3 * off).tolist(), "end": (EDGE.end + 3 * off).tolist()}, TRUTH)
    assert far["endpoint_error_max_mm"] == pytest.approx(12.0, abs=1e-6) and not far["ok"]


def test_a_turned_edge_is_judged_by_its_angle():
    mid, d = EDGE.midpoint, EDGE.direction
    n = EDGE.normals[0]
    turned = np.cos(np.radians(7.0)) * d + np.sin(np.radians(7.0)) * n
    half = 0.5 * EDGE.length
    j = judge_edge({"start": (mid - half * turned).tolist(), "end": (mid + half * turned).tolist()}, TRUTH)
    assert j["direction_error_deg"] == pytest.approx(7.0, abs=1e-6)
    assert not j["ok"]


def test_a_face_only_edge_is_a_false_success():
    # an "edge" fitted to contacts on the top face, 3 cm inside the edge
    face = next(f for f in TRUTH.box().faces if np.allclose(f.normal, EDGE.normals[0]))
    inward = np.cross(face.normal, EDGE.direction)
    if float((face.centre - EDGE.midpoint) @ inward) < 0:
        inward = -inward
    s, t = EDGE.start + 0.03 * inward, EDGE.end + 0.03 * inward
    contacts = [contact(s + k * (t - s)) for k in (0.3, 0.5, 0.7)]
    run = judge_run(result("success", [{"start": s.tolist(), "end": t.tolist()}], contacts), TRUTH)
    assert run["false_success"] and not run["edge_ok"]
    assert run["face_contacts"] == 3
    assert run["contact_edge_mm_median"] == pytest.approx(30.0, abs=1e-6)
    # the same run judged as a failure is no false success, and no edge at all is one
    assert not judge_run(result("failure", [{"start": s.tolist(), "end": t.tolist()}]), TRUTH)["false_success"]
    none = judge_run(result("success", []), TRUTH)
    assert none["false_success"] and none["answer"] is None and none["contact_edge_mm_median"] is None


def test_the_run_is_judged_by_its_last_edge_and_counts_wrong_ones():
    good = {"start": EDGE.start.tolist(), "end": EDGE.end.tolist()}
    bad = {"start": EDGE.start.tolist(), "end": (EDGE.start + 0.05 * EDGE.direction).tolist()}
    assert judge_run(result("success", [bad, good]), TRUTH)["wrong_edges"] == 1
    assert not judge_run(result("success", [bad, good]), TRUTH)["false_success"]
    assert judge_run(result("success", [good, bad]).to_dict(), TRUTH)["false_success"]
