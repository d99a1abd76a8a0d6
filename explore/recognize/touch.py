"""A geometric model of one touch in the table plane: what feature a flat pad reports when
it is moved along a straight line against a placed profile.

Used to generate the features of the recognition benchmark (with the haptic layer's noise
added) and, noise-free, by active touch selection to predict what each hypothesis would
produce. It is deliberately simple and deterministic:

- the pad is a segment of ``pad_width_m`` perpendicular to the approach direction d,
  centred on the approach line, moving along d; the first contact is exact (the lower
  envelope over the pad's strip is reached at a pad end or at a profile vertex or an arc's
  support point);
- a compliant wrist lets the pad turn by up to ``compliance_rad`` about the first contact:
  a pad end meeting a planar side within that angle comes to lie flush on it; a vertex
  met within that angle of one of its sides lets the pad fall flush onto that side with the
  vertex on the pad (an *edge*); otherwise a vertex gives a *corner*, an arc a *curved
  surface* (the pad is tangent);
- a flush pad wholly on one side is a *surface* feature; one that overhangs a side's end at
  a convex corner is an *edge* (surface left or right of the edge point);
- a pad end on an arc or pressing a side at a larger angle, a final pad that would cut
  into the object, and a miss give no feature (``None``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from explore.profile import Arc, Profile, Segment, wrap_angle
from explore.recognize.features import FeatureKind, TactileFeature
from explore.recognize.models import classify_radius

__all__ = ["TouchModel", "Touch", "touch_feature", "touch_result", "touch_placed", "touches_placed"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TouchModel:
    pad_width_m: float = 14 * 0.0034
    compliance_rad: float = math.radians(20.0)
    edge_min_turn_rad: float = math.radians(20.0)
    #: smallest visible overhang of the pad beyond an edge point (else it reads as flush)
    min_overhang_m: float = 0.004
    #: the final pad may dent the object this much
    clearance_m: float = 5e-4


@dataclass(frozen=True)
class Touch:
    """An approach: from ``origin`` (table xy) along unit ``direction``."""

    origin: FloatArray
    direction: FloatArray

    @classmethod
    def towards(cls, target: FloatArray, angle: float, standoff_m: float, lateral_m: float = 0.0) -> "Touch":
        d = np.array([math.cos(angle), math.sin(angle)])
        u = np.array([d[1], -d[0]])
        return cls(np.asarray(target, float) - standoff_m * d + lateral_m * u, d)


_VERTEX_CACHE: "dict[int, tuple[Profile, FloatArray, FloatArray, FloatArray]]" = {}


def _vertex_table(prof: Profile) -> tuple[FloatArray, FloatArray, FloatArray]:
    hit = _VERTEX_CACHE.get(id(prof))
    if hit is not None and hit[0] is prof:
        return hit[1], hit[2], hit[3]
    pcs = prof.pieces
    pts = np.array([pc.start for pc in pcs])
    h_in = np.array([pcs[i - 1].heading_out for i in range(len(pcs))])
    h_out = np.array([pc.heading_in for pc in pcs])
    if len(_VERTEX_CACHE) > 256:
        _VERTEX_CACHE.clear()
    _VERTEX_CACHE[id(prof)] = (prof, pts, h_in, h_out)
    return pts, h_in, h_out


def touch_placed(home: Profile, pose: "tuple[float, float, float] | FloatArray", touch: Touch,
                 model: TouchModel = TouchModel()) -> tuple[TactileFeature | None, float]:
    """:func:`touch_result` on ``home`` placed at ``pose`` (θ, x, y), computed in the
    model frame (no placed copy of the profile is built)."""
    th, x, y = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    o = np.asarray(touch.origin, float) - (x, y)
    d = np.asarray(touch.direction, float)
    Rt = np.array([[c, s], [-s, c]])
    f, D = _touch(home, Touch(Rt @ o, Rt @ d), model)
    if f is None:
        return None, D
    p = np.array([c * f.x_p - s * f.y_p + x, s * f.x_p + c * f.y_p + y])
    return replace(f, phi_p=float(wrap_angle(f.phi_p + th)), x_p=float(p[0]), y_p=float(p[1])), D


def touch_feature(prof: Profile, touch: Touch, model: TouchModel = TouchModel()) -> TactileFeature | None:
    """The noise-free feature of ``touch`` on the placed profile ``prof`` (or ``None``),
    carrying its approach (origin, heading, travel to the first contact)."""
    f, D = touch_result(prof, touch, model)
    if f is None:
        return None
    d = np.asarray(touch.direction, float)
    return replace(f, approach=(float(touch.origin[0]), float(touch.origin[1]), math.atan2(d[1], d[0]), D))


def touch_result(prof: Profile, touch: Touch, model: TouchModel = TouchModel()) -> tuple[TactileFeature | None, float]:
    """(feature or ``None``, travel to the first contact: ``inf`` for a miss)."""
    f, D = _touch(prof, touch, model)
    return f, D


def touches_placed(home: Profile, pose: "tuple[float, float, float] | FloatArray", touches: "list[Touch]",
                   model: TouchModel = TouchModel()) -> list[tuple[TactileFeature | None, float]]:
    """:func:`touch_placed` for many touches at once (one batched ray cast)."""
    th, x, y = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    Rt = np.array([[c, s], [-s, c]])
    O = (np.array([t.origin for t in touches], float) - (x, y)) @ Rt.T
    Dd = np.array([t.direction for t in touches], float) @ Rt.T
    Dd = Dd / np.linalg.norm(Dd, axis=1, keepdims=True)
    U = np.stack([Dd[:, 1], -Dd[:, 0]], axis=1)
    W = model.pad_width_m
    ends = np.concatenate([O - 0.5 * W * U, O + 0.5 * W * U])
    dist, k = home.ray_cast(ends, np.concatenate([Dd, Dd]))
    n = len(touches)
    out: list[tuple[TactileFeature | None, float]] = []
    for i in range(n):
        f, D = _touch(home, Touch(O[i], Dd[i]), model, ((dist[i], k[i]), (dist[n + i], k[n + i])))
        if f is not None:
            p = np.array([c * f.x_p - s * f.y_p + x, s * f.x_p + c * f.y_p + y])
            f = replace(f, phi_p=float(wrap_angle(f.phi_p + th)), x_p=float(p[0]), y_p=float(p[1]))
        out.append((f, D))
    return out


def _touch(prof: Profile, touch: Touch, model: TouchModel,
           end_hits: "tuple[tuple[float, int], tuple[float, int]] | None" = None) -> tuple[TactileFeature | None, float]:
    """The first contact of the pad moved along ``touch`` with the profile: (the tactile
    feature it sees or ``None``, travel to it: ``inf`` for a miss). ``end_hits``: the ray
    casts of the pad's two ends when :func:`touches_placed` did them batched.

    Long because the candidates (the pad's ends, the profile's vertices and arc support
    points in its strip) and the pivot onto a side are one geometric case analysis read top
    to bottom, on the same strip and nearest-contact state."""
    d = np.asarray(touch.direction, float)
    d = d / np.linalg.norm(d)
    u = np.array([d[1], -d[0]])  # pad heading: object (ahead, +d) on its left
    a = np.asarray(touch.origin, float)
    W = model.pad_width_m
    hp = math.atan2(u[1], u[0])
    pcs = prof.pieces
    best = (math.inf, "", -1, 0.0)  # distance, kind, index, s along pad
    # (1) pad ends
    if end_hits is None:
        ends = np.array([a - 0.5 * W * u, a + 0.5 * W * u])
        dist, k = prof.ray_cast(ends, np.stack([d, d]))
    else:
        dist = np.array([end_hits[0][0], end_hits[1][0]])
        k = np.array([end_hits[0][1], end_hits[1][1]])
    for j in range(2):
        if math.isfinite(dist[j]) and dist[j] < best[0]:
            best = (float(dist[j]), "end", int(k[j]), (-0.5, 0.5)[j] * W)
    # (2) profile vertices and arc support points inside the strip
    V, h_in, h_out = _vertex_table(prof)
    rel = V - a
    s = rel @ u
    h = rel @ d
    for iv in np.nonzero((np.abs(s) <= 0.5 * W) & (h >= 0))[0]:
        turn = wrap_angle(h_out[iv] - h_in[iv])
        if turn <= 1e-9:
            continue  # smooth or concave joins are never first contacts
        if h[iv] < best[0] - 1e-12:
            best = (float(h[iv]), "vertex", int(iv), float(s[iv]))
    for i, pc in enumerate(pcs):
        if isinstance(pc, Arc) and pc.sweep > 0:
            q = pc.centre - pc.radius * d  # outward normal −d
            inside, _ = pc._in_range(np.array([math.atan2(-d[1], -d[0])]))
            if inside[0]:
                r = q - a
                if abs(r @ u) <= 0.5 * W and r @ d >= 0 and r @ d < best[0] - 1e-12:
                    best = (float(r @ d), "arc", i, float(r @ u))
    D, kind, idx, s_c = best
    if not math.isfinite(D):
        return None, math.inf
    c = a + D * d + s_c * u
    if kind == "arc":
        pc = pcs[idx]
        return _checked(prof, model, hp, c, 0.0, TactileFeature(
            FeatureKind.SURFACE, hp, c[0], c[1], 0.0, classify_radius(pc.radius))), D
    if kind == "end":
        pc = pcs[idx]
        if not isinstance(pc, Segment):
            return None, D
        if abs(wrap_angle(pc.heading - hp)) > model.compliance_rad:
            return None, D
        # pivot flush onto the side about c; the pad extends from c towards its centre
        uf = (pc.end - pc.start) / pc.length
        lam_c = float((c - pc.start) @ uf)
        lo, hi = (lam_c - W, lam_c) if s_c > 0 else (lam_c, lam_c + W)
        return _flush(prof, model, idx, lo, hi), D
    # vertex
    i = idx
    din = float(wrap_angle(hp - h_in[i]))
    dout = float(wrap_angle(h_out[i] - hp))
    if min(din, dout) > model.compliance_rad:
        return _checked(prof, model, hp, c, 0.0, TactileFeature(FeatureKind.CORNER, hp, c[0], c[1], 0.0, None)), D
    if din <= dout:  # falls onto the side ending at the vertex
        side = (i - 1) % len(pcs)
        pc = pcs[side]
        if not isinstance(pc, Segment):
            return None, D
        uf = (pc.end - pc.start) / pc.length
        lam_v = pc.length
    else:
        side = i
        pc = pcs[side]
        if not isinstance(pc, Segment):
            return None, D
        uf = (pc.end - pc.start) / pc.length
        lam_v = 0.0
    # the vertex keeps its place on the pad (offset s_c from the centre)
    lo, hi = lam_v - s_c - 0.5 * W, lam_v - s_c + 0.5 * W
    return _flush(prof, model, side, lo, hi), D


def _flush(prof: Profile, model: TouchModel, side: int, lo: float, hi: float) -> TactileFeature | None:
    """The pad flush on planar ``side`` over [lo, hi] (side coordinate from its start)."""
    pcs = prof.pieces
    pc = pcs[side]
    assert isinstance(pc, Segment)
    L = pc.length
    uf = (pc.end - pc.start) / L
    hp = pc.heading
    n = len(pcs)
    turn_out = float(wrap_angle(pcs[(side + 1) % n].heading_in - pc.heading_out))
    turn_in = float(wrap_angle(pc.heading_in - pcs[side - 1].heading_out))
    over_hi = hi - L
    over_lo = -lo
    centre = pc.start + 0.5 * (lo + hi) * uf
    if over_hi < model.min_overhang_m and over_lo < model.min_overhang_m:
        c = centre
        return _checked(prof, model, hp, c, 0.0, TactileFeature(FeatureKind.SURFACE, hp, c[0], c[1],
                                                               model.pad_width_m, 0))
    if over_hi >= over_lo:
        if turn_out < model.edge_min_turn_rad:
            return None
        e = pc.end
        width = min(L, L - lo)
        f = TactileFeature(FeatureKind.EDGE, hp, e[0], e[1], width, 0, side="left")
    else:
        if turn_in < model.edge_min_turn_rad:
            return None
        e = pc.start
        width = min(L, hi)
        f = TactileFeature(FeatureKind.EDGE, hp, e[0], e[1], width, 0, side="right")
    off = float((centre - e) @ uf)
    return _checked(prof, model, hp, e, off, f)


def _checked(prof: Profile, model: TouchModel, hp: float, p: FloatArray, centre_off: float,
             f: TactileFeature) -> TactileFeature | None:
    """``f`` unless the final pad (heading hp, centre p + centre_off·u) cuts into the object."""
    u = np.array([math.cos(hp), math.sin(hp)])
    n_out = np.array([math.sin(hp), -math.cos(hp)])
    s = np.linspace(-0.5, 0.5, 15) * model.pad_width_m + centre_off
    pts = p[None, :] + s[:, None] * u[None, :] + model.clearance_m * n_out[None, :]
    if prof.contains(pts).any():
        return None
    return f
