"""Judge a run's estimates against the scene's truth (:mod:`sim.truth`).

:func:`judge_edge` compares one reported edge (``{"start": [x,y,z], "end": [x,y,z]}``, world,
m; ``result.estimates["edges"]``) with the true edge nearest to it: the box edge with the
smallest ``mean distance of the reported start, middle and end from the true segment (mm) +
direction error (deg)``. It gives ``direction_error_deg`` (angle between the lines),
``endpoint_error_mm`` (both ends, the reported ends matched to the true ones in the better
order), ``length_error_frac`` (``|L − L_true| / L_true``) and ``ok`` (direction within
:data:`MAX_DIRECTION_DEG`, both ends within :data:`MAX_ENDPOINT_MM`, length within
:data:`MAX_LENGTH_FRAC`).

:func:`judge_run` judges a whole :class:`~explore.app.results.RunResult` (or its ``result.json``
dict): every reported edge, the run's answer (its *last* edge, what the plan ended with),
``false_success`` = the run says ``success`` and its answer is missing or not ``ok``, and the
contacts' distances from the nearest true edge (``face_contacts``: farther than
:data:`FACE_CONTACT_MM`, a contact on a face, not on an edge). On a scene with a bar (no
box), reported ends and contacts are measured against the bar's top-edge polyline and no
direction or length is judged (the bar bends).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sim.truth import SceneTruth, TrueEdge

__all__ = [
    "judge_edge",
    "judge_run",
    "MAX_DIRECTION_DEG",
    "MAX_ENDPOINT_MM",
    "MAX_LENGTH_FRAC",
    "FACE_CONTACT_MM",
]

#: a reported edge more than this off the true direction is wrong (issue 15)
MAX_DIRECTION_DEG = 5.0
#: a reported end more than this from the true end is wrong
MAX_ENDPOINT_MM = 10.0
#: a reported length off by more than this fraction is wrong
MAX_LENGTH_FRAC = 0.10
#: a contact farther than this from every true edge is a face contact
FACE_CONTACT_MM = 3.0


def _vec(v: Any) -> np.ndarray:
    return np.asarray(v, dtype=float).reshape(3)


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    """Angle between two lines (direction sign ignored), degrees."""
    c = abs(float(u @ v)) / (float(np.linalg.norm(u)) * float(np.linalg.norm(v)))
    return math.degrees(math.acos(min(1.0, c)))


def judge_edge(edge: Mapping[str, Any], truth: SceneTruth) -> dict[str, Any]:
    """The errors of one reported edge against its nearest true edge (module doc)."""
    s, t = _vec(edge["start"]), _vec(edge["end"])
    length = float(np.linalg.norm(t - s))
    if not truth.boxes and truth.bars:
        bar = truth.bars[0]
        ends = [1e3 * bar.distance(s), 1e3 * bar.distance(t)]
        return {"true_edge": f"{bar.name} top edge", "direction_error_deg": None,
                "endpoint_error_mm": ends, "endpoint_error_max_mm": max(ends),
                "length_m": length, "true_length_m": None, "length_error_frac": None,
                "ok": max(ends) <= MAX_ENDPOINT_MM}
    if length == 0.0:
        return {"true_edge": None, "direction_error_deg": None, "endpoint_error_mm": None,
                "endpoint_error_max_mm": None, "length_m": 0.0, "true_length_m": None,
                "length_error_frac": None, "ok": False}

    def score(e: TrueEdge) -> float:
        mid = 0.5 * (s + t)
        return 1e3 * (e.distance(s) + e.distance(mid) + e.distance(t)) / 3 + _angle_deg(t - s, e.direction)

    best = min(truth.edges, key=score)
    a, b = best.start, best.end
    straight = [float(np.linalg.norm(s - a)), float(np.linalg.norm(t - b))]
    swapped = [float(np.linalg.norm(s - b)), float(np.linalg.norm(t - a))]
    ends = [1e3 * x for x in (straight if sum(straight) <= sum(swapped) else swapped)]
    direction = _angle_deg(t - s, best.direction)
    frac = abs(length - best.length) / best.length
    return {"true_edge": f"{best.object}/{best.index}", "direction_error_deg": direction,
            "endpoint_error_mm": ends, "endpoint_error_max_mm": max(ends), "length_m": length,
            "true_length_m": best.length, "length_error_frac": frac,
            "ok": direction <= MAX_DIRECTION_DEG and max(ends) <= MAX_ENDPOINT_MM and frac <= MAX_LENGTH_FRAC}


def _field(result: Any, name: str, default: Any = None) -> Any:
    if isinstance(result, Mapping):
        return result.get(name, default)
    return getattr(result, name, default)


def _contact_position(c: Any) -> Any:
    """A contact's ``position_w``: a :class:`~explore.haptic.fusion.Contact` (a
    ``RunResult``'s) or its dict (a ``result.json``'s)."""
    return c.get("position_w") if isinstance(c, Mapping) else getattr(c, "position_w", None)


def judge_run(result: Any, truth: SceneTruth) -> dict[str, Any]:
    """Judge a :class:`~explore.app.results.RunResult` or a ``result.json`` dict (module doc).

    Keys: ``status``, ``edges`` (one :func:`judge_edge` per reported edge), ``answer`` (the
    last edge's judgement or ``None``), ``edge_ok``, ``false_success``, ``wrong_edges``
    (reported edges not ``ok``), ``contacts``, ``face_contacts``, ``contact_edge_mm_median``
    and ``contact_edge_mm_max`` (``None`` without contacts or true edges).
    """
    status = str(_field(result, "status"))
    estimates = _field(result, "estimates", {}) or {}
    edges = [judge_edge(e, truth) for e in (estimates.get("edges") or [])]
    answer = edges[-1] if edges else None
    edge_ok = bool(answer is not None and answer["ok"])
    positions = [_vec(p) for p in map(_contact_position, _field(result, "contacts", []) or [])
                 if p is not None]
    if truth.boxes:
        dists = [1e3 * truth.nearest_edge(p)[1] for p in positions]
    elif truth.bars:
        dists = [1e3 * truth.bars[0].distance(p) for p in positions]
    else:
        dists = []
    return {
        "status": status,
        "edges": edges,
        "answer": answer,
        "edge_ok": edge_ok,
        "false_success": status == "success" and not edge_ok,
        "wrong_edges": sum(1 for e in edges if not e["ok"]),
        "contacts": len(positions),
        "face_contacts": sum(1 for d in dists if d > FACE_CONTACT_MM),
        "contact_edge_mm_median": float(np.median(dists)) if dists else None,
        "contact_edge_mm_max": float(max(dists)) if dists else None,
    }
