"""What of the shape estimate a recording draws, and how: the contacts (a point per contact,
coloured by kind and safety, a red ring around each unsafe one), the estimate's sets (edges,
corners, regions, hypotheses, the radius, a recognizer's class probabilities) with the keys
that tell a changed set apart, and the named values as JSON text. When they are logged is
:class:`explore.app.recorder.recording.Recorder`'s."""
from __future__ import annotations

import json
import math
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np
import rerun as rr

from explore.app.recorder.timeline import _durations
from explore.io import to_jsonable

if TYPE_CHECKING:  # pragma: no cover
    from skills.base import ShapeEstimate

#: RGBA per (kind, safe)
CONTACT_COLORS: dict[tuple[str, bool], tuple[int, int, int, int]] = {
    ("TS", True): (40, 200, 40, 255),
    ("TS", False): (20, 100, 20, 255),
    ("FTS", True): (255, 140, 0, 255),
    ("FTS", False): (140, 70, 0, 255),
}
UNSAFE_RING_COLOR = (230, 30, 30, 255)
EDGE_COLOR = (30, 120, 255, 255)
CORNER_COLOR = (255, 0, 255, 255)
#: RGBA per region class (``classify_region``)
REGION_COLORS: dict[str, tuple[int, int, int, int]] = {
    "surface": (60, 160, 255, 255),
    "hole": (20, 20, 20, 255),
    "cavity": (160, 60, 200, 255),
}
CONTACT_RADIUS_M = 0.0015
RING_RADIUS_M = 0.004


def _rings(centres: np.ndarray, normals: np.ndarray, radius: float, n: int = 16) -> np.ndarray:
    """(N, n+1, 3) closed circles around ``centres`` in the planes normal to ``normals``."""
    nrm = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    ref = np.where(np.abs(nrm[:, [0]]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    u = np.cross(nrm, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(nrm, u)
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return (centres[:, None, :] + radius * (np.cos(a)[None, :, None] * u[:, None, :]
                                            + np.sin(a)[None, :, None] * v[:, None, :]))


def _values_text(values: Mapping[str, Any]) -> str:
    return "```json\n" + json.dumps(to_jsonable(values), indent=2, sort_keys=True) + "\n```\n"


def _hypotheses_key(hyps: Any) -> Any:
    if not hyps:
        return ()
    return tuple((h.get("object"), round(float(h.get("theta", 0.0)), 4), round(float(h.get("x", 0.0)), 5),
                  round(float(h.get("y", 0.0)), 5), h.get("probability")) for h in hyps)


def _hypothesis_label(h: Mapping[str, Any]) -> str:
    p = h.get("probability")
    return f"{h.get('object')}" + (f" p={float(p):.2f}" if p is not None else "")


def _hypotheses_strips(hyps: Sequence[Mapping[str, Any]]) -> rr.LineStrips3D:
    """Recognition hypotheses (``estimate.values["hypotheses"]``, best first) as ghost
    outlines: closed world polylines, the best one brighter."""
    strips, colors, labels = [], [], []
    for k, h in enumerate(hyps):
        pts = np.asarray(h.get("outline_w") or [], dtype=float).reshape(-1, 3)
        if len(pts) < 2:
            continue
        strips.append(np.vstack([pts, pts[:1]]))
        colors.append((80, 220, 120, 230) if k == 0 else (200, 200, 200, 110))
        labels.append(_hypothesis_label(h))
    return rr.LineStrips3D(strips, colors=colors, radii=0.0008 if strips else None,
                           labels=labels or None, show_labels=False)


def _edges_strips(edges: Sequence[Mapping[str, Any]]) -> rr.LineStrips3D:
    """The estimate's edges: a curve (``model: curve``) through its ``points``, a line from
    ``start`` to ``end``."""
    strips = []
    for e in edges:
        pts = e.get("points")
        if pts is not None and len(pts) >= 2:
            strips.append(np.asarray(pts, dtype=float).reshape(-1, 3))
        else:
            strips.append(np.array([e["start"], e["end"]], dtype=float))
    return rr.LineStrips3D(strips, colors=[EDGE_COLOR] * len(strips), radii=0.001,
                           labels=[str(e.get("source", "")) for e in edges], show_labels=False)


def _regions_points(regions: Sequence[Mapping[str, Any]]) -> rr.Points3D:
    """Classified regions with a probed point, coloured by class (see :data:`REGION_COLORS`)."""
    placed = [r for r in regions if r.get("point") is not None]
    pts = np.array([r["point"] for r in placed], dtype=float).reshape(-1, 3)
    return rr.Points3D(pts, colors=[REGION_COLORS.get(str(r.get("class")), (128, 128, 128, 255))
                                    for r in placed],
                       radii=0.003, labels=[str(r.get("class")) for r in placed])


def _set_key(items: Sequence[Any]) -> Any:
    """What tells a grown or changed set apart: its length and its last item (sets grow by
    appending)."""
    return (len(items), repr(items[-1])) if items else ()


def estimate_sets(est: "ShapeEstimate") -> tuple[tuple[str, Any, Callable[[], Any]], ...]:
    """The estimate's (small) sets as ``(entity, key, archetype)``: edges, corners, regions,
    hypotheses, the radius and a recognizer's class probabilities, each with the key that
    tells it changed and a function that makes its archetype."""
    values = est.values or {}
    regions = values.get("regions") or []
    hyps = values.get("hypotheses") or []
    radius = values.get("radius_m")
    if not isinstance(radius, (int, float)) or isinstance(radius, bool):
        radius = None
    sets: tuple[tuple[str, Any, Any], ...] = (
        ("world/estimate/edges", _set_key(est.edges), lambda: _edges_strips(est.edges)),
        ("world/estimate/corners", _set_key(est.corners), lambda: rr.Points3D(
            np.asarray(est.corners, dtype=float).reshape(-1, 3),
            colors=[CORNER_COLOR] * len(est.corners), radii=0.003)),
        ("world/estimate/regions", _set_key(regions), lambda: _regions_points(regions)),
        ("world/estimate/hypotheses", _hypotheses_key(hyps), lambda: _hypotheses_strips(hyps)),
        ("plots/estimate/radius_m", () if radius is None else float(radius),
         lambda: rr.Scalars(math.nan if radius is None else float(radius))),
    )
    # a recognizer's class probabilities (bag of words: values.recognition), one plot each
    recognition = values.get("recognition")
    probs = recognition.get("probabilities") if isinstance(recognition, Mapping) else None
    if isinstance(probs, Mapping):
        sets += tuple((f"plots/recognition/{name}", float(p), lambda p=float(p): rr.Scalars(p))
                      for name, p in probs.items() if isinstance(p, (int, float)) and not isinstance(p, bool))
    return sets


def log_contacts(rec: rr.RecordingStream, contacts: Sequence[Any]) -> None:
    """Send ``contacts`` (new ones only), one row per contact at its ``time_s``."""
    groups: dict[str, list[Any]] = {"TS": [], "FTS": []}
    unsafe: list[Any] = []
    for c in contacts:
        p = c.position_w
        if not np.all(np.isfinite(p)):
            continue
        kind = getattr(c.kind, "value", str(c.kind))
        groups.setdefault(kind, []).append(c)
        if not c.safe:
            unsafe.append(c)
    for kind, cs in groups.items():
        if not cs:
            continue
        pos = np.array([c.position_w for c in cs], dtype=float)
        col = np.array([CONTACT_COLORS.get((kind, bool(c.safe)), (128, 128, 128, 255))
                        for c in cs], dtype=np.uint8)
        rec.send_columns(
            f"world/contacts/{kind.lower()}",
            indexes=[_durations([c.time_s for c in cs])],
            columns=rr.Points3D.columns(
                positions=pos, colors=col,
                radii=np.full(len(cs), CONTACT_RADIUS_M, dtype=np.float32)).partition(
                np.ones(len(cs), dtype=np.int32)),
        )
    if unsafe:
        centres = np.array([c.position_w for c in unsafe], dtype=float)
        normals = np.array([c.normal_w for c in unsafe], dtype=float)
        rings = _rings(centres, normals, RING_RADIUS_M)
        rec.send_columns(
            "world/contacts/unsafe",
            indexes=[_durations([c.time_s for c in unsafe])],
            columns=rr.LineStrips3D.columns(
                strips=list(rings), colors=np.tile(np.array(UNSAFE_RING_COLOR, np.uint8),
                                                   (len(unsafe), 1)),
                radii=np.full(len(unsafe), 0.0005, dtype=np.float32)).partition(
                np.ones(len(unsafe), dtype=np.int32)),
        )
