"""Object models: closed 2-D profiles of lines and circular arcs, and the object YAML.

The objects of the recognition experiments are uniform cross-section prisms standing on a
table (seed 000, sec. IV): a closed outline made of planar and curved sides, extruded along
z. :class:`Profile` is that outline as a first-class value shared by the simulator (which
builds collision bodies from it) and the recognizer (which needs, for every side, the data of
seed 000's Table IV: end-points in polar form, entrance/exit angles, curvature, length,
orientation). This module imports no simulator.

Geometry conventions
--------------------
- Profile coordinates are the object's own frame (metres); the reference point for polar
  coordinates is the origin. ``home`` is the pose ``(x, y, phi)`` of that frame on the table
  in the model's home placement (seed 000: "usually at the origin"); queries never apply it,
  :meth:`Profile.at_home` does.
- Outlines are counter-clockwise (interior on the left). A clockwise input is reversed when
  ``normalise=True`` (the default), otherwise it is an error.
- A heading is the direction of travel along the outline, ``atan2(dy, dx)``. The outward
  normal is the heading minus 90°.
- Curvature is signed: ``+1/r`` for a convex arc (turning left, counter-clockwise), ``-1/r``
  for a concave one, 0 for a line. A corner's *turn* is the signed exterior angle
  (heading out − heading in, in (−π, π)); positive turns are convex corners.
- Signed distance is negative inside, positive outside.
- Sampling an arc puts the polyline vertices *on* the arc, with at most ``chord_tol`` between
  each chord and the arc (sagitta) and at most 90° per chord; so a sampled convex arc lies
  inside the true one by ≤ ``chord_tol``, a concave arc outside by ≤ ``chord_tol``.

The object YAML (``kind: object``) is :class:`ObjectModel`; its ``shape`` is a
discriminated union on ``type``: ``box``, ``cylinder``, ``sphere``, ``profile``, ``bar``,
``mesh``. Every shape's frame has z = 0 at mid-height (box, cylinder and extruded profile
span ``[-h/2, h/2]``; a bar's centre line lies in z = 0); meshes keep their file's frame.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Annotated, Iterable, Literal, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import Field, PrivateAttr, ValidationInfo, field_validator, model_validator

from explore.config import StrictModel
from explore.errors import ExploreError

__all__ = [
    "ProfileError",
    "Segment",
    "Arc",
    "Piece",
    "Surface",
    "Corner",
    "OutlineSample",
    "Profile",
    "DEFAULT_CHORD_TOL_M",
    # YAML models
    "LinePiece",
    "ArcPiece",
    "BoxShape",
    "CylinderShape",
    "SphereShape",
    "ProfileShape",
    "StraightRun",
    "Bend",
    "BarShape",
    "BarBox",
    "MeshShape",
    "Shape",
    "ObjectModel",
    "wrap_angle",
]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi

#: default chord tolerance for sampling arcs (sagitta, metres)
DEFAULT_CHORD_TOL_M = 5e-4
#: largest angle one chord may span when sampling an arc
MAX_CHORD_ANGLE = math.pi / 2
#: end points closer than this are the same point (continuity, closure)
GAP_TOL_M = 1e-6
#: a piece shorter than this is degenerate
MIN_LENGTH_M = 1e-6
#: default turn below which a junction is smooth (not a corner)
CORNER_TOL_RAD = math.radians(0.5)


class ProfileError(ExploreError, ValueError):
    """A profile's geometry is invalid (open, self-intersecting, degenerate ...).

    An :class:`~explore.errors.ExploreError`, and a ``ValueError`` for the callers that catch that.
    """


def wrap_angle(a: ArrayLike) -> FloatArray | float:
    """Wrap angle(s) into (−π, π]."""
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), TWO_PI)
    return float(w) if np.ndim(w) == 0 else w


def _pt(p: ArrayLike) -> tuple[float, float]:
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ProfileError(f"a 2-D point needs two finite numbers, got {p!r}")
    return (float(a[0]), float(a[1]))


def _polar(p: ArrayLike) -> tuple[float, float]:
    x, y = float(p[0]), float(p[1])
    return (math.hypot(x, y), math.atan2(y, x))


def _fmt(p: ArrayLike) -> str:
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"


def _rot2(phi: float) -> FloatArray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


# --------------------------------------------------------------------------------------
# pieces
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Segment:
    """A straight side from ``start`` to ``end``."""

    start_xy: tuple[float, float]
    end_xy: tuple[float, float]

    kind = "line"

    def __post_init__(self) -> None:
        object.__setattr__(self, "start_xy", _pt(self.start_xy))
        object.__setattr__(self, "end_xy", _pt(self.end_xy))

    @property
    def start(self) -> FloatArray:
        return np.array(self.start_xy)

    @property
    def end(self) -> FloatArray:
        return np.array(self.end_xy)

    @property
    def length(self) -> float:
        return float(math.dist(self.start_xy, self.end_xy))

    @property
    def heading(self) -> float:
        d = self.end - self.start
        return math.atan2(d[1], d[0])

    @property
    def heading_in(self) -> float:
        return self.heading

    @property
    def heading_out(self) -> float:
        return self.heading

    @property
    def curvature(self) -> float:
        return 0.0

    @property
    def sweep(self) -> float:
        return 0.0

    @property
    def radius(self) -> float:
        return math.inf

    def point_at(self, t: ArrayLike) -> FloatArray:
        """Point(s) at fraction ``t`` ∈ [0, 1] of the length."""
        t = np.asarray(t, dtype=float)
        return self.start + t[..., None] * (self.end - self.start)

    def heading_at(self, t: ArrayLike) -> FloatArray:
        return np.full(np.shape(t), self.heading)

    def sample_t(self, chord_tol: float) -> FloatArray:
        return np.array([0.0])

    def reversed(self) -> "Segment":
        return Segment(self.end_xy, self.start_xy)

    def transformed(self, x: float, y: float, phi: float) -> "Segment":
        R, d = _rot2(phi), np.array([x, y])
        return Segment(R @ self.start + d, R @ self.end + d)

    def closest(self, pts: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(distance, closest point, t) for points (N, 2)."""
        a, b = self.start, self.end
        ab = b - a
        t = np.clip(((pts - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
        q = a + t[:, None] * ab
        return np.linalg.norm(pts - q, axis=1), q, t

    def bbox(self) -> tuple[FloatArray, FloatArray]:
        p = np.array([self.start_xy, self.end_xy])
        return p.min(axis=0), p.max(axis=0)

    # Green's-theorem integrals over this piece
    def _green(self) -> tuple[float, float, float]:
        (x1, y1), (x2, y2) = self.start_xy, self.end_xy
        dx, dy = x2 - x1, y2 - y1
        a2 = x1 * y2 - x2 * y1  # ∮ x dy − y dx
        mx = 0.5 * dy * (x1 * x1 + x1 * dx + dx * dx / 3.0)  # ∮ x²/2 dy
        my = -0.5 * dx * (y1 * y1 + y1 * dy + dy * dy / 3.0)  # −∮ y²/2 dx
        return a2, mx, my


@dataclass(frozen=True)
class Arc:
    """A circular arc: ``centre``, ``radius``, angle of the start point about the centre
    (``start_angle``, rad) and signed ``sweep`` (rad, > 0 counter-clockwise), 0 < |sweep| ≤ 2π.

    Build it with :meth:`from_sweep`, :meth:`from_centre` or :meth:`from_radius`.
    """

    centre_xy: tuple[float, float]
    radius: float
    start_angle: float
    sweep: float

    kind = "arc"

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre_xy", _pt(self.centre_xy))
        r, s = float(self.radius), float(self.sweep)
        if not (math.isfinite(r) and r > 0):
            raise ProfileError(f"arc radius must be positive, got {r}")
        if not (math.isfinite(s) and 0 < abs(s) <= TWO_PI + 1e-12):
            raise ProfileError(f"arc sweep must be in (0, 360] degrees in magnitude, got {math.degrees(s):.6g}")
        object.__setattr__(self, "radius", r)
        object.__setattr__(self, "sweep", max(-TWO_PI, min(TWO_PI, s)))
        object.__setattr__(self, "start_angle", float(wrap_angle(self.start_angle)))

    # -- constructors --------------------------------------------------------------
    @classmethod
    def from_sweep(cls, start: ArrayLike, end: ArrayLike, sweep: float) -> "Arc":
        """Arc from ``start`` to ``end`` turning by ``sweep`` rad (> 0: counter-clockwise)."""
        a, b = np.array(_pt(start)), np.array(_pt(end))
        s = float(sweep)
        chord = b - a
        c = float(np.linalg.norm(chord))
        if not 0 < abs(s) < TWO_PI:
            raise ProfileError(
                f"an arc given by its end points needs 0 < |angle| < 360 degrees, got {math.degrees(s):.6g}"
                " (give a full circle by its centre)"
            )
        if c < MIN_LENGTH_M:
            raise ProfileError(f"arc from {_fmt(a)} to {_fmt(b)}: start and end coincide")
        r = c / (2.0 * abs(math.sin(s / 2.0)))
        left = np.array([-chord[1], chord[0]]) / c
        h = c / (2.0 * math.tan(s / 2.0))
        centre = 0.5 * (a + b) + h * left
        d = a - centre
        return cls(tuple(centre), r, math.atan2(d[1], d[0]), s)

    @classmethod
    def from_centre(cls, start: ArrayLike, end: ArrayLike, centre: ArrayLike, ccw: bool = True,
                    tol: float = 1e-4) -> "Arc":
        """Arc about ``centre`` from ``start`` to ``end`` (equal ends: a full circle).

        ``end`` may be up to ``tol`` off the circle through ``start``; it is moved onto it.
        """
        a, b, o = np.array(_pt(start)), np.array(_pt(end)), np.array(_pt(centre))
        r = float(np.linalg.norm(a - o))
        if r < MIN_LENGTH_M:
            raise ProfileError(f"arc start {_fmt(a)} is at its centre")
        rb = float(np.linalg.norm(b - o))
        if abs(rb - r) > tol:
            raise ProfileError(
                f"arc end {_fmt(b)} is {abs(rb - r) * 1e3:.3g} mm off the circle of radius "
                f"{r:.6g} about {_fmt(o)} through the start {_fmt(a)}"
            )
        a0 = math.atan2(a[1] - o[1], a[0] - o[0])
        a1 = math.atan2(b[1] - o[1], b[0] - o[0])
        if np.linalg.norm(a - b) < GAP_TOL_M:
            s = TWO_PI
        else:
            s = float(np.mod(a1 - a0, TWO_PI))
            if s <= 0:
                s = TWO_PI
        if not ccw:
            s = s - TWO_PI if s < TWO_PI else -TWO_PI
        return cls(tuple(o), r, a0, s)

    @classmethod
    def from_radius(cls, start: ArrayLike, end: ArrayLike, radius: float, large: bool = False) -> "Arc":
        """Arc of signed ``radius`` (> 0: counter-clockwise) between two points; the minor
        arc unless ``large``."""
        a, b = np.array(_pt(start)), np.array(_pt(end))
        c = float(np.linalg.norm(b - a))
        r = abs(float(radius))
        if r <= 0 or not math.isfinite(r):
            raise ProfileError(f"arc radius must be non-zero, got {radius}")
        if c > 2 * r * (1 + 1e-9):
            raise ProfileError(
                f"arc radius {r:.6g} is too small to join {_fmt(a)} and {_fmt(b)} ({c:.6g} apart)"
            )
        half = math.asin(min(1.0, c / (2 * r)))
        s = 2 * half if not large else TWO_PI - 2 * half
        return cls.from_sweep(a, b, math.copysign(s, radius))

    @classmethod
    def from_bulge(cls, start: ArrayLike, end: ArrayLike, bulge: float) -> "Arc":
        """Arc with DXF bulge ``tan(sweep / 4)`` (> 0 counter-clockwise)."""
        return cls.from_sweep(start, end, 4.0 * math.atan(float(bulge)))

    @classmethod
    def circle(cls, centre: ArrayLike, radius: float, start_angle: float = 0.0) -> "Arc":
        return cls(tuple(_pt(centre)), radius, start_angle, TWO_PI)

    # -- geometry ------------------------------------------------------------------
    @property
    def centre(self) -> FloatArray:
        return np.array(self.centre_xy)

    @property
    def ccw(self) -> bool:
        return self.sweep > 0

    @property
    def end_angle(self) -> float:
        return self.start_angle + self.sweep

    @property
    def start(self) -> FloatArray:
        return self.point_at(0.0)

    @property
    def end(self) -> FloatArray:
        return self.point_at(1.0)

    @property
    def length(self) -> float:
        return self.radius * abs(self.sweep)

    @property
    def curvature(self) -> float:
        return math.copysign(1.0 / self.radius, self.sweep)

    @property
    def heading_in(self) -> float:
        return float(wrap_angle(self.start_angle + math.copysign(math.pi / 2, self.sweep)))

    @property
    def heading_out(self) -> float:
        return float(wrap_angle(self.heading_in + self.sweep))

    def point_at(self, t: ArrayLike) -> FloatArray:
        ang = self.start_angle + np.asarray(t, dtype=float) * self.sweep
        return self.centre + self.radius * np.stack([np.cos(ang), np.sin(ang)], axis=-1)

    def heading_at(self, t: ArrayLike) -> FloatArray:
        return wrap_angle(self.heading_in + np.asarray(t, dtype=float) * self.sweep)

    def n_chords(self, chord_tol: float) -> int:
        tol = max(float(chord_tol), 1e-12)
        if tol >= self.radius:
            dth = MAX_CHORD_ANGLE
        else:
            dth = min(MAX_CHORD_ANGLE, 2.0 * math.acos(1.0 - tol / self.radius))
        return max(1, int(math.ceil(abs(self.sweep) / dth - 1e-9)))

    def sample_t(self, chord_tol: float) -> FloatArray:
        n = self.n_chords(chord_tol)
        return np.arange(n) / n

    def reversed(self) -> "Arc":
        return Arc(self.centre_xy, self.radius, self.start_angle + self.sweep, -self.sweep)

    def transformed(self, x: float, y: float, phi: float) -> "Arc":
        c = _rot2(phi) @ self.centre + np.array([x, y])
        return Arc(tuple(c), self.radius, self.start_angle + phi, self.sweep)

    def _in_range(self, ang: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(is the polar angle within the arc, fraction t along it)."""
        if self.sweep > 0:
            rel = np.mod(ang - self.start_angle, TWO_PI)
        else:
            rel = np.mod(self.start_angle - ang, TWO_PI)
        span = abs(self.sweep)
        inside = rel <= span + 1e-12
        return inside, np.clip(rel / span, 0.0, 1.0)

    def closest(self, pts: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = pts - self.centre
        rho = np.linalg.norm(d, axis=1)
        ang = np.arctan2(d[:, 1], d[:, 0])
        inside, t = self._in_range(ang)
        safe = np.where(rho > 1e-300, rho, 1.0)
        on_arc = self.centre + d / safe[:, None] * self.radius
        on_arc[rho <= 1e-300] = self.start
        a, b = self.start, self.end
        da = np.linalg.norm(pts - a, axis=1)
        db = np.linalg.norm(pts - b, axis=1)
        use_a = da <= db
        q_end = np.where(use_a[:, None], a, b)
        t_end = np.where(use_a, 0.0, 1.0)
        q = np.where(inside[:, None], on_arc, q_end)
        t = np.where(inside, t, t_end)
        dist = np.where(inside, np.abs(rho - self.radius), np.minimum(da, db))
        return dist, q, t

    def bbox(self) -> tuple[FloatArray, FloatArray]:
        pts = [self.start, self.end]
        for k in range(-8, 9):
            ang = k * math.pi / 2
            inside, _ = self._in_range(np.array([ang]))
            if inside[0]:
                pts.append(self.centre + self.radius * np.array([math.cos(ang), math.sin(ang)]))
        p = np.array(pts)
        return p.min(axis=0), p.max(axis=0)

    def _green(self) -> tuple[float, float, float]:
        cx, cy = self.centre_xy
        r, t1 = self.radius, self.start_angle
        t2 = t1 + self.sweep

        def F(t: float) -> float:  # ∫ (cx + r cos)² cos dθ
            return cx * cx * math.sin(t) + 2 * cx * r * (t / 2 + math.sin(2 * t) / 4) + r * r * (
                math.sin(t) - math.sin(t) ** 3 / 3)

        def G(t: float) -> float:  # ∫ (cy + r sin)² sin dθ
            return -cy * cy * math.cos(t) + 2 * cy * r * (t / 2 - math.sin(2 * t) / 4) + r * r * (
                -math.cos(t) + math.cos(t) ** 3 / 3)

        a2 = r * r * self.sweep + r * (cx * (math.sin(t2) - math.sin(t1)) - cy * (math.cos(t2) - math.cos(t1)))
        mx = 0.5 * r * (F(t2) - F(t1))
        my = 0.5 * r * (G(t2) - G(t1))
        return a2, mx, my


Piece = Union[Segment, Arc]


# --------------------------------------------------------------------------------------
# query results
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Surface:
    """One side of a profile, with the data seed 000's Table IV keeps per surface.

    All angles are radians in the profile frame; polar coordinates are about the profile
    origin (the model's reference point).
    """

    index: int
    piece: Piece
    #: "planar" (a line) or "curved" (an arc)
    kind: Literal["planar", "curved"]
    length: float
    #: signed 1/r: > 0 convex, < 0 concave, 0 planar
    curvature: float
    #: |r|, ``inf`` for a planar side
    radius: float
    #: total signed turn of the tangent along the side (= curvature × length)
    sweep: float
    start: FloatArray
    end: FloatArray
    #: (ρ1, θ1), (ρ2, θ2): polar end points
    start_polar: tuple[float, float]
    end_polar: tuple[float, float]
    #: tangent headings where the outline enters and leaves the side (α_i, α_e)
    entrance_angle: float
    exit_angle: float
    #: heading of the chord start→end (the tangent at the mid-point of an arc): φ_s
    orientation: float
    #: outward normal at the mid-point (orientation − π/2)
    normal_angle: float
    #: signed turns of the corners at the start and at the end (0 where the join is smooth)
    corner_in: float
    corner_out: float

    @property
    def planar(self) -> bool:
        return self.kind == "planar"

    @property
    def convex(self) -> bool:
        return self.curvature >= 0

    @property
    def midpoint(self) -> FloatArray:
        return self.piece.point_at(0.5)


@dataclass(frozen=True, eq=False)
class Corner:
    """A vertex where the tangent turns: between surface ``index − 1`` and ``index``."""

    index: int
    point: FloatArray
    polar: tuple[float, float]
    #: signed exterior angle (heading out − heading in), > 0 convex
    turn: float
    heading_in: float
    heading_out: float

    @property
    def convex(self) -> bool:
        return self.turn > 0

    @property
    def interior_angle(self) -> float:
        """Angle inside the material at the vertex: π − turn (< π for a convex corner)."""
        return math.pi - self.turn

    @property
    def bisector(self) -> float:
        """Outward direction halving the corner (heading of the outward bisector)."""
        return float(wrap_angle(self.heading_in + self.turn / 2 - math.pi / 2))


@dataclass(frozen=True, eq=False)
class OutlineSample:
    """A sampled outline: ``points`` (N, 2) counter-clockwise, not repeating the first;
    ``normals`` (N, 2) outward unit normals of the piece each point starts (so at a corner,
    the normal of the side after it); ``piece`` (N,) piece index; ``s`` (N,) arc length."""

    points: FloatArray
    normals: FloatArray
    piece: NDArray[np.int64]
    s: FloatArray


# --------------------------------------------------------------------------------------
# the profile
# --------------------------------------------------------------------------------------


def _segments_intersect(P: FloatArray, Q: FloatArray, eps: float) -> tuple[FloatArray, FloatArray]:
    """Pairwise test of edges P[i] = (a, b) against Q[j]; returns (hit matrix, point matrix)."""
    a, b = P[:, None, 0, :], P[:, None, 1, :]
    c, d = Q[None, :, 0, :], Q[None, :, 1, :]
    r, s = b - a, d - c
    qp = c - a
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    cr = qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]
    cs = qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]
    lr = np.linalg.norm(r, axis=-1)
    ls = np.linalg.norm(s, axis=-1)
    parallel = np.abs(denom) <= 1e-12 * lr * ls + 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(parallel, 0.0, cs / np.where(parallel, 1.0, denom))
        u = np.where(parallel, 0.0, cr / np.where(parallel, 1.0, denom))
    tt, uu = eps / np.maximum(lr, 1e-300), eps / np.maximum(ls, 1e-300)
    proper = (~parallel) & (t >= -tt) & (t <= 1 + tt) & (u >= -uu) & (u <= 1 + uu)
    # collinear overlap
    dist_line = np.abs(cr) / np.maximum(lr, 1e-300)
    rr = np.maximum((r * r).sum(-1), 1e-300)
    t0 = (qp * r).sum(-1) / rr
    t1 = ((d - a) * r).sum(-1) / rr
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    overlap = parallel & (dist_line <= eps) & (hi >= -tt) & (lo <= 1 + tt)
    hit = proper | overlap
    pt = a + np.where(parallel, np.clip(lo, 0, 1), t)[..., None] * r
    return hit, pt


class Profile:
    """A closed, simple, counter-clockwise outline of :class:`Segment` and :class:`Arc`
    pieces, optionally with an extrusion ``height`` and a ``home`` pose ``(x, y, phi)``.

    Construction checks that consecutive pieces join, that the outline closes and does not
    cross itself, reverses a clockwise outline (``normalise=True``) and merges consecutive
    collinear lines and co-circular arcs (``merge=True``) so that each side is one piece.
    Raises :class:`ProfileError`.
    """

    def __init__(self, pieces: Iterable[Piece], height: float | None = None,
                 home: tuple[float, float, float] = (0.0, 0.0, 0.0), *, name: str = "",
                 normalise: bool = True, merge: bool = True) -> None:
        ps = list(pieces)
        if not ps:
            raise ProfileError("a profile needs at least one piece")
        for i, pc in enumerate(ps):
            if not isinstance(pc, (Segment, Arc)):
                raise ProfileError(f"piece {i} is a {type(pc).__name__}, not a Segment or Arc")
            if pc.length < MIN_LENGTH_M:
                raise ProfileError(f"piece {i} ({pc.kind} from {_fmt(pc.start)}) has zero length")
        for i, pc in enumerate(ps):
            nxt = ps[(i + 1) % len(ps)]
            gap = float(np.linalg.norm(pc.end - nxt.start))
            if gap > GAP_TOL_M:
                if i == len(ps) - 1:
                    raise ProfileError(
                        f"the outline is not closed: the last piece ends at {_fmt(pc.end)}, "
                        f"{gap * 1e3:.4g} mm from the start {_fmt(nxt.start)}"
                    )
                raise ProfileError(
                    f"piece {i} ends at {_fmt(pc.end)} but piece {i + 1} starts at "
                    f"{_fmt(nxt.start)} ({gap * 1e3:.4g} mm apart)"
                )
        if height is not None and not (math.isfinite(height) and height > 0):
            raise ProfileError(f"extrusion height must be positive, got {height}")
        self.height = None if height is None else float(height)
        self.home = tuple(float(v) for v in home)
        if len(self.home) != 3:
            raise ProfileError(f"home must be (x, y, phi), got {home!r}")
        self.name = name
        self._pieces: tuple[Piece, ...] = tuple(ps)
        self._check_simple()
        if self._signed_area() < 0:
            if not normalise:
                raise ProfileError("the outline runs clockwise; profiles must be counter-clockwise")
            self._pieces = tuple(pc.reversed() for pc in reversed(self._pieces))
        if merge:
            self._pieces = _merge(self._pieces)
        self._clear_cache()

    def _clear_cache(self) -> None:
        for k in ("_surfaces", "_chords", "_scale", "_diag"):
            self.__dict__.pop(k, None)

    # -- constructors --------------------------------------------------------------
    @classmethod
    def polygon(cls, vertices: ArrayLike, fillets: float | Sequence[float] = 0.0,
                height: float | None = None, **kw: object) -> "Profile":
        """A polygon, with an optional fillet radius at each vertex (scalar: all)."""
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ProfileError(f"a polygon needs at least 3 vertices (x, y), got shape {v.shape}")
        n = len(v)
        f = np.broadcast_to(np.asarray(fillets, dtype=float), (n,)) if np.ndim(fillets) == 0 else np.asarray(fillets, dtype=float)
        if f.shape != (n,):
            raise ProfileError(f"{len(f)} fillet radii for {n} vertices")
        if np.any(f < 0):
            raise ProfileError("fillet radii must be ≥ 0")
        # tangent distance from each vertex
        cut = np.zeros(n)
        turns = np.zeros(n)
        for i in range(n):
            din = v[i] - v[i - 1]
            dout = v[(i + 1) % n] - v[i]
            if np.linalg.norm(din) < MIN_LENGTH_M or np.linalg.norm(dout) < MIN_LENGTH_M:
                raise ProfileError(f"vertex {i} {_fmt(v[i])} repeats its neighbour")
            turns[i] = wrap_angle(math.atan2(dout[1], dout[0]) - math.atan2(din[1], din[0]))
            if abs(abs(turns[i]) - math.pi) < 1e-9:
                raise ProfileError(f"the outline folds back on itself at vertex {i} {_fmt(v[i])}")
            cut[i] = f[i] * math.tan(abs(turns[i]) / 2)
        pieces: list[Piece] = []
        for i in range(n):
            j = (i + 1) % n
            d = v[j] - v[i]
            L = float(np.linalg.norm(d))
            u = d / L
            if cut[i] + cut[j] > L * (1 + 1e-9):
                raise ProfileError(
                    f"fillets at vertices {i} and {j} need {(cut[i] + cut[j]) * 1e3:.4g} mm of the "
                    f"{L * 1e3:.4g} mm side between them"
                )
            a = v[i] + u * cut[i]
            b = v[j] - u * cut[j]
            if np.linalg.norm(b - a) > MIN_LENGTH_M:
                pieces.append(Segment(a, b))
            if cut[j] > 0 and abs(turns[j]) > 1e-12:
                nxt = v[(j + 1) % n] - v[j]
                p2 = v[j] + nxt / np.linalg.norm(nxt) * cut[j]
                pieces.append(Arc.from_sweep(b, p2, turns[j]))
        # rotate so the outline starts at vertex 0's outgoing side
        return cls(pieces, height=height, **kw)  # type: ignore[arg-type]

    @classmethod
    def rectangle(cls, width: float, depth: float, centre: ArrayLike = (0.0, 0.0),
                  height: float | None = None, **kw: object) -> "Profile":
        cx, cy = _pt(centre)
        w, d = width / 2, depth / 2
        return cls.polygon([[cx - w, cy - d], [cx + w, cy - d], [cx + w, cy + d], [cx - w, cy + d]],
                           height=height, **kw)

    @classmethod
    def circle(cls, radius: float, centre: ArrayLike = (0.0, 0.0), height: float | None = None,
               **kw: object) -> "Profile":
        return cls([Arc.circle(centre, radius, -math.pi / 2)], height=height, **kw)  # type: ignore[arg-type]

    # -- basic properties ----------------------------------------------------------
    @property
    def pieces(self) -> tuple[Piece, ...]:
        return self._pieces

    def __len__(self) -> int:
        return len(self._pieces)

    def __repr__(self) -> str:
        kinds = "".join("L" if isinstance(p, Segment) else "A" for p in self._pieces)
        h = f", height={self.height:g}" if self.height is not None else ""
        nm = f"{self.name!r}, " if self.name else ""
        return f"Profile({nm}{kinds}, area={self.area:.6g}{h})"

    @property
    def perimeter(self) -> float:
        return float(sum(p.length for p in self._pieces))

    def _signed_area(self) -> float:
        return 0.5 * sum(p._green()[0] for p in self._pieces)

    @property
    def area(self) -> float:
        return abs(self._signed_area())

    @property
    def centroid(self) -> FloatArray:
        a2 = mx = my = 0.0
        for p in self._pieces:
            g = p._green()
            a2, mx, my = a2 + g[0], mx + g[1], my + g[2]
        A = 0.5 * a2
        return np.array([mx / A, my / A])

    def bbox(self) -> tuple[FloatArray, FloatArray]:
        """Exact axis-aligned bounds ``(min_xy, max_xy)``."""
        bs = [p.bbox() for p in self._pieces]
        return np.min([b[0] for b in bs], axis=0), np.max([b[1] for b in bs], axis=0)

    @cached_property
    def _diag(self) -> float:
        lo, hi = self.bbox()
        return float(np.linalg.norm(hi - lo))

    # -- transforms ----------------------------------------------------------------
    def transformed(self, x: float, y: float, phi: float) -> "Profile":
        """This profile moved by the planar pose (x, y, phi); ``home`` is kept."""
        return Profile([p.transformed(x, y, phi) for p in self._pieces], self.height, self.home,
                       name=self.name, merge=False)

    def at_home(self) -> "Profile":
        """The profile in table coordinates at its home placement (home becomes zero)."""
        q = self.transformed(*self.home)
        q.home = (0.0, 0.0, 0.0)
        return q

    def with_height(self, height: float | None) -> "Profile":
        return Profile(self._pieces, height, self.home, name=self.name, merge=False)

    # -- sampling ------------------------------------------------------------------
    def sample(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> OutlineSample:
        pts, nrm, idx, ss = [], [], [], []
        s0 = 0.0
        for i, pc in enumerate(self._pieces):
            t = pc.sample_t(chord_tol)
            pts.append(pc.point_at(t))
            h = pc.heading_at(t)
            nrm.append(np.stack([np.sin(h), -np.cos(h)], axis=-1))
            idx.append(np.full(len(t), i))
            ss.append(s0 + t * pc.length)
            s0 += pc.length
        return OutlineSample(np.concatenate(pts), np.concatenate(nrm), np.concatenate(idx), np.concatenate(ss))

    def outline(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> FloatArray:
        """Polyline (N, 2) of the outline, counter-clockwise, first point not repeated."""
        return self.sample(chord_tol).points

    def point_at(self, s: ArrayLike) -> FloatArray:
        """Point(s) at arc length ``s`` from the start (wraps around the perimeter)."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        out = np.empty(s.shape + (2,))
        cum = np.cumsum([0.0] + [p.length for p in self._pieces])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(self._pieces) - 1)
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                out[m] = pc.point_at((s[m] - cum[i]) / pc.length)
        return out

    def normal_at(self, s: ArrayLike) -> FloatArray:
        """Outward unit normal(s) at arc length ``s``."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        cum = np.cumsum([0.0] + [p.length for p in self._pieces])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(self._pieces) - 1)
        h = np.empty(s.shape)
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                h[m] = pc.heading_at((s[m] - cum[i]) / pc.length)
        return np.stack([np.sin(h), -np.cos(h)], axis=-1)

    # -- point queries (vectorised) ------------------------------------------------
    def closest(self, points: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """For points (N, 2): (unsigned distance, closest outline point (N, 2), outward
        normal there (N, 2), piece index). At a vertex the normal is the corner bisector."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        best = np.full(len(P), np.inf)
        q = np.zeros((len(P), 2))
        tt = np.zeros(len(P))
        k = np.zeros(len(P), dtype=np.int64)
        for i, pc in enumerate(self._pieces):
            d, qi, ti = pc.closest(P)
            m = d < best
            best[m], q[m], tt[m], k[m] = d[m], qi[m], ti[m], i
        h = np.empty(len(P))
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                h[m] = pc.heading_at(tt[m])
        n = np.stack([np.sin(h), -np.cos(h)], axis=-1)
        # at a vertex: bisect the two sides' normals
        n_sides = len(self._pieces)
        at_end = tt >= 1.0
        at_start = tt <= 0.0
        for i, pc in enumerate(self._pieces):
            prv = self._pieces[i - 1]
            nxt = self._pieces[(i + 1) % n_sides]
            for m, ha, hb in (((k == i) & at_start, prv.heading_out, pc.heading_in),
                              ((k == i) & at_end, pc.heading_out, nxt.heading_in)):
                if np.any(m):
                    v = np.array([math.sin(ha) + math.sin(hb), -math.cos(ha) - math.cos(hb)])
                    nv = np.linalg.norm(v)
                    if nv > 1e-12:
                        n[m] = v / nv
        return best, q, n, k

    def distance(self, points: ArrayLike) -> FloatArray:
        """Unsigned distance from point(s) to the outline."""
        return self.closest(points)[0]

    @cached_property
    def _chords(self) -> tuple[FloatArray, list[tuple[FloatArray, float, FloatArray, FloatArray, float]]]:
        """Coarse chord polygon (arcs cut at ≤ 90°) and its circular segments."""
        verts: list[FloatArray] = []
        segs: list[tuple[FloatArray, float, FloatArray, FloatArray, float]] = []
        for pc in self._pieces:
            if isinstance(pc, Segment):
                verts.append(pc.start)
                continue
            n = pc.n_chords(math.inf)
            t = np.arange(n + 1) / n
            p = pc.point_at(t)
            verts.extend(p[:-1])
            for j in range(n):
                segs.append((pc.centre, pc.radius, p[j], p[j + 1], 1.0 if pc.sweep > 0 else -1.0))
        return np.array(verts), segs

    def winding(self, points: ArrayLike) -> FloatArray:
        """Winding number of the outline about point(s): 1 inside, 0 outside (exact)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        V, segs = self._chords
        a = V[None, :, :]
        b = np.roll(V, -1, axis=0)[None, :, :]
        x, y = P[:, None, 0], P[:, None, 1]
        is_left = (b[..., 0] - a[..., 0]) * (y - a[..., 1]) - (x - a[..., 0]) * (b[..., 1] - a[..., 1])
        up = (a[..., 1] <= y) & (b[..., 1] > y) & (is_left > 0)
        down = (a[..., 1] > y) & (b[..., 1] <= y) & (is_left < 0)
        w = up.sum(axis=1).astype(float) - down.sum(axis=1)
        for c, r, A, B, sgn in segs:
            inside_circle = np.linalg.norm(P - c, axis=1) < r
            ab = B - A
            side_p = ab[0] * (P[:, 1] - A[1]) - ab[1] * (P[:, 0] - A[0])
            side_c = ab[0] * (c[1] - A[1]) - ab[1] * (c[0] - A[0])
            w += sgn * (inside_circle & (side_p * side_c < 0))
        return w

    def ray_cast(self, origins: ArrayLike, directions: ArrayLike) -> tuple[FloatArray, NDArray[np.int64]]:
        """Exact first crossings of rays with the outline.

        ``origins`` and ``directions`` are (N, 2) (directions need not be unit). Returns the
        distance along each unit direction to the first hit at ``t > 1e-12`` (``inf`` if
        the ray misses) and the piece hit (−1 if none).
        """
        O = np.atleast_2d(np.asarray(origins, dtype=float))
        D = np.atleast_2d(np.asarray(directions, dtype=float))
        O, D = np.broadcast_arrays(O, D)
        D = D / np.linalg.norm(D, axis=1, keepdims=True)
        best = np.full(len(O), np.inf)
        k = np.full(len(O), -1, dtype=np.int64)
        eps = 1e-12
        for i, pc in enumerate(self._pieces):
            if isinstance(pc, Segment):
                a, ab = pc.start, pc.end - pc.start
                den = D[:, 0] * ab[1] - D[:, 1] * ab[0]
                ao = a - O
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (ao[:, 0] * ab[1] - ao[:, 1] * ab[0]) / den
                    u = (ao[:, 0] * D[:, 1] - ao[:, 1] * D[:, 0]) / den
                ok = (np.abs(den) > 1e-15) & (t > eps) & (u >= -1e-12) & (u <= 1 + 1e-12)
                cands = [np.where(ok, t, np.inf)]
            else:
                oc = O - pc.centre
                b = (oc * D).sum(1)
                cc = (oc * oc).sum(1) - pc.radius ** 2
                disc = b * b - cc
                sq = np.sqrt(np.maximum(disc, 0.0))
                cands = []
                for t in (-b - sq, -b + sq):
                    pts = O + t[:, None] * D
                    d = pts - pc.centre
                    inside, _ = pc._in_range(np.arctan2(d[:, 1], d[:, 0]))
                    cands.append(np.where((disc >= 0) & (t > eps) & inside, t, np.inf))
            for t in cands:
                m = t < best
                best[m], k[m] = t[m], i
        return best, k

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True for points strictly inside (points on the outline may go either way)."""
        return self.winding(points) > 0.5

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Distance to the outline, negative inside, positive outside (exact, vectorised)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        d = self.distance(P)
        return np.where(self.contains(P), -d, d)

    # -- sides and corners ---------------------------------------------------------
    @cached_property
    def _surfaces(self) -> list[Surface]:
        out = []
        n = len(self._pieces)
        for i, pc in enumerate(self._pieces):
            prv, nxt = self._pieces[i - 1], self._pieces[(i + 1) % n]
            if n == 1:  # a full circle
                cin = cout = 0.0
            else:
                cin = float(wrap_angle(pc.heading_in - prv.heading_out))
                cout = float(wrap_angle(nxt.heading_in - pc.heading_out))
            a, b = pc.start, pc.end
            if isinstance(pc, Arc):
                orient = float(wrap_angle(pc.heading_in + pc.sweep / 2))
            else:
                orient = pc.heading
            out.append(Surface(
                index=i, piece=pc, kind="planar" if isinstance(pc, Segment) else "curved",
                length=pc.length, curvature=pc.curvature, radius=pc.radius, sweep=pc.sweep,
                start=a, end=b, start_polar=_polar(a), end_polar=_polar(b),
                entrance_angle=float(pc.heading_in), exit_angle=float(pc.heading_out),
                orientation=orient, normal_angle=float(wrap_angle(orient - math.pi / 2)),
                corner_in=cin, corner_out=cout,
            ))
        return out

    def surfaces(self) -> list[Surface]:
        """One :class:`Surface` per side, counter-clockwise from the first piece."""
        return list(self._surfaces)

    def corners(self, min_turn: float = CORNER_TOL_RAD, convex_only: bool = False) -> list[Corner]:
        """Vertices where the tangent turns by more than ``min_turn`` rad; ``Corner.index``
        is the side that starts there."""
        out = []
        for s in self._surfaces:
            if abs(s.corner_in) > min_turn and (s.corner_in > 0 or not convex_only):
                prv = self._surfaces[s.index - 1]
                out.append(Corner(s.index, s.start, _polar(s.start), s.corner_in,
                                  prv.exit_angle, s.entrance_angle))
        return out

    def convex_corners(self, min_turn: float = CORNER_TOL_RAD) -> list[Corner]:
        return self.corners(min_turn, convex_only=True)

    # -- decomposition -------------------------------------------------------------
    def convex_decomposition(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> tuple[FloatArray, list[list[int]]]:
        """The sampled outline (collinear vertices dropped) and convex polygons cut from it,
        as lists of indices into it, counter-clockwise: ear-clipping triangulation, then
        Hertel–Mehlhorn merging of triangles."""
        P = _drop_collinear(self.outline(chord_tol))
        return P, _merge_convex(P, _ear_clip(P))

    def convex_pieces(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> list[FloatArray]:
        """The sampled outline cut into convex polygons (each (M, 2), counter-clockwise)."""
        P, polys = self.convex_decomposition(chord_tol)
        return [P[idx] for idx in polys]

    # -- checks --------------------------------------------------------------------
    def _check_simple(self) -> None:
        diag = float(np.linalg.norm(np.ptp(np.concatenate([p.point_at(np.linspace(0, 1, 5)) for p in self._pieces]), axis=0)))
        tol = max(diag * 2e-3, 1e-6)
        smp = self.sample(tol)
        P = smp.points
        n = len(P)
        if n < 3:
            if n == 1 and isinstance(self._pieces[0], Arc):
                return
            if n < 2:
                raise ProfileError("the outline encloses no area")
        E = np.stack([P, np.roll(P, -1, axis=0)], axis=1)
        # fold-backs between consecutive edges
        d1 = E[:, 1] - E[:, 0]
        d2 = np.roll(d1, -1, axis=0)
        cosang = (d1 * d2).sum(1) / (np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1))
        bad = np.nonzero(cosang < -1 + 1e-9)[0]
        if len(bad):
            j = (bad[0] + 1) % n
            raise ProfileError(f"the outline folds back on itself at {_fmt(P[j])} (piece {smp.piece[j]})")
        hit, pt = _segments_intersect(E, E, eps=1e-9 * max(diag, 1.0))
        i_idx, j_idx = np.triu_indices(n, k=2)
        keep = ~((i_idx == 0) & (j_idx == n - 1))
        i_idx, j_idx = i_idx[keep], j_idx[keep]
        sel = hit[i_idx, j_idx]
        if np.any(sel):
            k = int(np.argmax(sel))
            i, j = int(i_idx[k]), int(j_idx[k])
            pi, pj = int(smp.piece[i]), int(smp.piece[j])
            where = _fmt(pt[i, j])
            if pi == pj:
                raise ProfileError(f"the outline crosses itself near {where} (within piece {pi})")
            raise ProfileError(f"the outline crosses itself: pieces {min(pi, pj)} and {max(pi, pj)} meet near {where}")
        if abs(self._signed_area()) < 1e-12:
            raise ProfileError("the outline encloses no area")


def _merge(pieces: tuple[Piece, ...]) -> tuple[Piece, ...]:
    """Merge consecutive collinear segments and co-circular same-direction arcs."""

    def joinable(a: Piece, b: Piece) -> Piece | None:
        if isinstance(a, Segment) and isinstance(b, Segment):
            if abs(wrap_angle(b.heading - a.heading)) < 1e-9:
                return Segment(a.start, b.end)
        if isinstance(a, Arc) and isinstance(b, Arc):
            if (a.sweep > 0) == (b.sweep > 0) and abs(a.radius - b.radius) <= 1e-9 * max(a.radius, 1e-3) \
                    and np.linalg.norm(a.centre - b.centre) <= 1e-9 * max(a.radius, 1e-3):
                s = a.sweep + b.sweep
                if abs(s) <= TWO_PI + 1e-9:
                    return Arc(a.centre_xy, a.radius, a.start_angle, s)
        return None

    ps = list(pieces)
    changed = True
    while changed and len(ps) > 1:
        changed = False
        for i in range(len(ps)):
            j = (i + 1) % len(ps)
            m = joinable(ps[i], ps[j])
            if m is not None:
                if j == 0:
                    ps = [m] + ps[1:-1]
                else:
                    ps[i:j + 1] = [m]
                changed = True
                break
    return tuple(ps)


def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _drop_collinear(P: FloatArray, eps: float = 1e-12) -> FloatArray:
    keep = np.abs(_cross(np.roll(P, 1, axis=0), P, np.roll(P, -1, axis=0))) > eps
    return P[keep] if keep.sum() >= 3 else P


def _ear_clip(P: FloatArray) -> list[tuple[int, int, int]]:
    """Triangulate a simple counter-clockwise polygon by ear clipping (O(n²))."""
    idx = list(range(len(P)))
    tris: list[tuple[int, int, int]] = []
    scale = float(np.ptp(P, axis=0).max()) or 1.0
    eps = 1e-12 * scale * scale
    guard = 0
    while len(idx) > 3:
        n = len(idx)
        found = False
        Q = P[idx]
        prev, nxt = np.roll(Q, 1, axis=0), np.roll(Q, -1, axis=0)
        convex = _cross(prev, Q, nxt) > eps
        reflex_ids = np.nonzero(~convex)[0]
        for k in range(n):
            if not convex[k]:
                continue
            a, b, c = prev[k], Q[k], nxt[k]
            others = reflex_ids[(reflex_ids != (k - 1) % n) & (reflex_ids != k) & (reflex_ids != (k + 1) % n)]
            if len(others):
                R = Q[others]
                inside = (_cross(a, b, R) >= -eps) & (_cross(b, c, R) >= -eps) & (_cross(c, a, R) >= -eps)
                # points coinciding with the triangle's corners do not block it
                same = (np.linalg.norm(R - a, axis=1) < 1e-12) | (np.linalg.norm(R - c, axis=1) < 1e-12)
                if np.any(inside & ~same):
                    continue
            tris.append((idx[(k - 1) % n], idx[k], idx[(k + 1) % n]))
            del idx[k]
            found = True
            break
        if not found:  # numerically degenerate: clip the most convex vertex
            k = int(np.argmax(_cross(prev, Q, nxt)))
            tris.append((idx[(k - 1) % n], idx[k], idx[(k + 1) % n]))
            del idx[k]
        guard += 1
        if guard > 10 * len(P):
            raise ProfileError("triangulation failed")
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def _is_convex(P: FloatArray, poly: list[int]) -> bool:
    Q = P[poly]
    c = _cross(np.roll(Q, 1, axis=0), Q, np.roll(Q, -1, axis=0))
    scale = float(np.ptp(P, axis=0).max()) or 1.0
    return bool(np.all(c >= -1e-12 * scale * scale))


def _merge_convex(P: FloatArray, tris: list[tuple[int, int, int]]) -> list[list[int]]:
    """Hertel–Mehlhorn: drop diagonals whose removal keeps both sides convex."""
    polys: list[list[int]] = [list(t) for t in tris]
    changed = True
    while changed:
        changed = False
        edge_owner: dict[tuple[int, int], int] = {}
        for pi, poly in enumerate(polys):
            for k in range(len(poly)):
                edge_owner[(poly[k], poly[(k + 1) % len(poly)])] = pi
        for (u, v), pi in edge_owner.items():
            pj = edge_owner.get((v, u))
            if pj is None or pj == pi:
                continue
            A, B = polys[pi], polys[pj]
            # A contains u→v, B contains v→u; splice B into A
            ia = A.index(u)
            A_rot = A[ia + 1:] + A[:ia + 1]  # starts at v, ends at u
            ib = B.index(v)
            B_rot = B[ib + 1:] + B[:ib + 1]  # starts at u, ends at v
            merged = A_rot + B_rot[1:-1]
            if _is_convex(P, merged):
                polys[pi] = merged
                del polys[pj]
                changed = True
                break
    return polys


# --------------------------------------------------------------------------------------
# YAML models
# --------------------------------------------------------------------------------------

PosFloat = Annotated[float, Field(gt=0.0, allow_inf_nan=False)]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class LinePiece(StrictModel):
    """A straight side to the point ``to``."""

    model_config = {"title": "line piece"}
    type: Literal["line"]
    to: Vec2


class ArcPiece(StrictModel):
    """A circular side to ``to``, given by exactly one of ``angle_deg`` (signed sweep,
    > 0 counter-clockwise = bulging outwards on a counter-clockwise outline), ``centre``
    (with ``ccw``) or ``radius`` (signed like the sweep; the minor arc unless ``large``)."""

    model_config = {"title": "arc piece"}
    type: Literal["arc"]
    to: Vec2
    angle_deg: float | None = None
    centre: Vec2 | None = None
    ccw: bool | None = None
    radius: float | None = None
    large: bool | None = None

    @model_validator(mode="after")
    def _one_form(self) -> "ArcPiece":
        given = [k for k in ("angle_deg", "centre", "radius") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("an arc needs exactly one of 'angle_deg', 'centre' or 'radius'"
                             + (f" (got {', '.join(given)})" if given else ""))
        if self.ccw is not None and self.centre is None:
            raise ValueError("'ccw' goes with 'centre'")
        if self.large is not None and self.radius is None:
            raise ValueError("'large' goes with 'radius'")
        return self

    def build(self, start: ArrayLike) -> Arc:
        if self.angle_deg is not None:
            return Arc.from_sweep(start, self.to, math.radians(self.angle_deg))
        if self.centre is not None:
            return Arc.from_centre(start, self.to, self.centre, ccw=True if self.ccw is None else self.ccw)
        return Arc.from_radius(start, self.to, float(self.radius), large=bool(self.large))  # type: ignore[arg-type]


PathPiece = Annotated[Union[LinePiece, ArcPiece], Field(discriminator="type")]


class Home2D(StrictModel):
    """The model's home placement on the table."""

    model_config = {"title": "home pose"}
    xy: Vec2 = (0.0, 0.0)
    yaw_deg: float = 0.0


class BoxShape(StrictModel):
    """A box of ``size`` (x, y, z) metres, centred on its frame."""

    model_config = {"title": "box shape"}
    type: Literal["box"]
    size: tuple[PosFloat, PosFloat, PosFloat]

    def local_bounds(self) -> tuple[FloatArray, FloatArray]:
        h = np.array(self.size) / 2
        return -h, h

    def profile(self) -> Profile:
        return Profile.rectangle(self.size[0], self.size[1], height=self.size[2])


class CylinderShape(StrictModel):
    """A cylinder along z, centred on its frame."""

    model_config = {"title": "cylinder shape"}
    type: Literal["cylinder"]
    radius: PosFloat
    height: PosFloat

    def local_bounds(self) -> tuple[FloatArray, FloatArray]:
        h = np.array([self.radius, self.radius, self.height / 2])
        return -h, h

    def profile(self) -> Profile:
        return Profile.circle(self.radius, height=self.height)


class SphereShape(StrictModel):
    """A sphere centred on its frame."""

    model_config = {"title": "sphere shape"}
    type: Literal["sphere"]
    radius: PosFloat

    def local_bounds(self) -> tuple[FloatArray, FloatArray]:
        h = np.full(3, self.radius)
        return -h, h


class ProfileShape(StrictModel):
    """A closed outline in the xy plane extruded by ``height`` (z from −h/2 to h/2).

    Either ``start`` + ``path`` (line and arc pieces; the last must end at ``start``) or
    ``vertices`` (a polygon) with optional ``fillet`` radii (one for all, or one per vertex).
    Clockwise outlines are reversed. ``chord_tol_m`` is the sagitta used to build the
    simulator's collision body.
    """

    model_config = {"title": "profile shape"}
    type: Literal["profile"]
    height: PosFloat
    start: Vec2 | None = None
    path: list[PathPiece] | None = None
    vertices: list[Vec2] | None = None
    fillet: Annotated[float, Field(ge=0.0)] | list[Annotated[float, Field(ge=0.0)]] = 0.0
    home: Home2D = Home2D()
    chord_tol_m: Annotated[float, Field(gt=0.0, le=0.01)] = DEFAULT_CHORD_TOL_M
    _profile: Profile | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _build(self) -> "ProfileShape":
        home = (self.home.xy[0], self.home.xy[1], math.radians(self.home.yaw_deg))
        if self.vertices is not None:
            if self.start is not None or self.path is not None:
                raise ValueError("give either 'vertices' or 'start' + 'path', not both")
            try:
                prof = Profile.polygon(self.vertices, self.fillet, height=self.height, home=home)
            except ProfileError as exc:
                raise ValueError(str(exc)) from None
        else:
            if self.start is None or not self.path:
                raise ValueError("a profile needs 'start' and a non-empty 'path' (or 'vertices')")
            if self.fillet != 0.0:
                raise ValueError("'fillet' goes with 'vertices'")
            pieces: list[Piece] = []
            cur = np.array(self.start, dtype=float)
            for i, pc in enumerate(self.path):
                try:
                    if isinstance(pc, LinePiece):
                        piece: Piece = Segment(cur, pc.to)
                    else:
                        piece = pc.build(cur)
                except ProfileError as exc:
                    raise ValueError(f"path[{i}]: {exc}") from None
                if piece.length < MIN_LENGTH_M:
                    raise ValueError(f"path[{i}] has zero length (it ends where it starts)")
                pieces.append(piece)
                cur = np.array(pc.to, dtype=float)
            try:
                prof = Profile(pieces, height=self.height, home=home)
            except ProfileError as exc:
                raise ValueError(_index_paths(str(exc))) from None
        self._profile = prof
        return self

    def profile(self) -> Profile:
        assert self._profile is not None
        return self._profile

    def local_bounds(self) -> tuple[FloatArray, FloatArray]:
        lo, hi = self.profile().bbox()
        return np.array([lo[0], lo[1], -self.height / 2]), np.array([hi[0], hi[1], self.height / 2])


def _index_paths(msg: str) -> str:
    """'piece 3' → 'path[3]', 'pieces 1 and 4' → 'path[1] and path[4]' in profile errors."""
    msg = re.sub(r"pieces (\d+) and (\d+)", r"path[\1] and path[\2]", msg)
    return re.sub(r"piece (\d+)", r"path[\1]", msg)


class StraightRun(StrictModel):
    """A straight stretch of a bar."""

    model_config = {"title": "straight bar piece"}
    type: Literal["straight"]
    length: PosFloat


class Bend(StrictModel):
    """A circular bend of the bar's centre line: ``radius`` of the centre line, ``angle_deg``
    turned (> 0 toward +y for ``plane: xy``, toward +z for ``plane: xz``), in the bar's
    current local frame (x along the bar, y across its width, z across its height)."""

    model_config = {"title": "bend"}
    type: Literal["bend"]
    radius: PosFloat
    angle_deg: Annotated[float, Field(ge=-180.0, le=180.0)]
    plane: Literal["xy", "xz"]

    @field_validator("angle_deg")
    @classmethod
    def _nonzero(cls, v: float) -> float:
        if v == 0:
            raise ValueError("a bend needs a non-zero angle")
        return v


BarPiece = Annotated[Union[StraightRun, Bend], Field(discriminator="type")]


@dataclass(frozen=True, eq=False)
class BarBox:
    """One box of a bar's chain: centre, rotation matrix (columns: local x, y, z), half
    extents (along the bar, width, height)."""

    centre: FloatArray
    R: FloatArray
    half_extents: FloatArray


class BarShape(StrictModel):
    """A bar of rectangular ``section`` (width along local y, height along local z) whose
    centre line starts at the frame origin heading +x. Straight: ``length``. Bent: ``path``,
    a sequence of ``straight`` runs and ``bend`` s (each bend in the bar's own xy or xz
    plane, so a sequence of bends can leave any plane)."""

    model_config = {"title": "bar shape"}
    type: Literal["bar"]
    section: tuple[PosFloat, PosFloat]
    length: PosFloat | None = None
    path: list[BarPiece] | None = None
    chord_tol_m: Annotated[float, Field(gt=0.0, le=0.01)] = DEFAULT_CHORD_TOL_M

    @model_validator(mode="after")
    def _one(self) -> "BarShape":
        if (self.length is None) == (self.path is None):
            raise ValueError("a bar needs exactly one of 'length' (straight) or 'path'")
        if self.path is not None and not self.path:
            raise ValueError("a bar's 'path' must not be empty")
        return self

    @property
    def pieces(self) -> list[StraightRun | Bend]:
        if self.path is not None:
            return list(self.path)
        return [StraightRun(type="straight", length=float(self.length))]  # type: ignore[arg-type]

    def centreline(self, chord_tol: float | None = None) -> tuple[FloatArray, FloatArray]:
        """Points (N, 3) along the centre line and frames (N, 3, 3) there (columns x, y, z)."""
        tol = self.chord_tol_m if chord_tol is None else chord_tol
        p = np.zeros(3)
        R = np.eye(3)
        pts, frames = [p.copy()], [R.copy()]
        for pc in self.pieces:
            if isinstance(pc, StraightRun):
                p = p + R[:, 0] * pc.length
                pts.append(p.copy())
                frames.append(R.copy())
                continue
            a = math.radians(pc.angle_deg)
            n = Arc((0.0, 0.0), pc.radius, 0.0, abs(a)).n_chords(tol)
            for k in range(1, n + 1):
                th = abs(a) * k / n
                side = math.copysign(pc.radius * (1 - math.cos(th)), a)
                local = np.array([pc.radius * math.sin(th), 0.0, 0.0])
                local[1 if pc.plane == "xy" else 2] = side
                pts.append(p + R @ local)
                frames.append(R @ _bend_rotation(pc.plane, math.copysign(th, a)))
            p = pts[-1].copy()
            R = frames[-1].copy()
        return np.array(pts), np.array(frames)

    def boxes(self, chord_tol: float | None = None) -> list[BarBox]:
        """The chain of boxes that approximates the bar: one per straight run, one per chord
        of a bend. A bend's boxes sit on the chord (≤ ``chord_tol`` from the true centre
        line) and are lengthened so their outer faces meet without a gap."""
        tol = self.chord_tol_m if chord_tol is None else chord_tol
        w, h = self.section
        out: list[BarBox] = []
        p = np.zeros(3)
        R = np.eye(3)
        for pc in self.pieces:
            if isinstance(pc, StraightRun):
                out.append(BarBox(p + R[:, 0] * pc.length / 2, R.copy(), np.array([pc.length / 2, w / 2, h / 2])))
                p = p + R[:, 0] * pc.length
                continue
            a = math.radians(pc.angle_deg)
            n = Arc((0.0, 0.0), pc.radius, 0.0, abs(a)).n_chords(tol)
            dth = abs(a) / n
            e = (w if pc.plane == "xy" else h) / 2  # half extent in the bend direction
            half_len = (pc.radius * math.cos(dth / 2) + e) * math.tan(dth / 2)
            ax = 1 if pc.plane == "xy" else 2
            for k in range(n):
                th0, th1 = dth * k, dth * (k + 1)
                l0 = np.array([pc.radius * math.sin(th0), 0.0, 0.0])
                l0[ax] = math.copysign(pc.radius * (1 - math.cos(th0)), a)
                l1 = np.array([pc.radius * math.sin(th1), 0.0, 0.0])
                l1[ax] = math.copysign(pc.radius * (1 - math.cos(th1)), a)
                Rk = R @ _bend_rotation(pc.plane, math.copysign((th0 + th1) / 2, a))
                out.append(BarBox(p + R @ (0.5 * (l0 + l1)), Rk, np.array([half_len, w / 2, h / 2])))
            lend = np.array([pc.radius * math.sin(abs(a)), 0.0, 0.0])
            lend[ax] = math.copysign(pc.radius * (1 - math.cos(abs(a))), a)
            p = p + R @ lend
            R = R @ _bend_rotation(pc.plane, a)
        return out

    def local_bounds(self) -> tuple[FloatArray, FloatArray]:
        corners = []
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        for b in self.boxes():
            corners.append(b.centre + (signs * b.half_extents) @ b.R.T)
        c = np.concatenate(corners)
        return c.min(axis=0), c.max(axis=0)

    @property
    def centreline_length(self) -> float:
        return float(sum(pc.length if isinstance(pc, StraightRun) else pc.radius * math.radians(abs(pc.angle_deg))
                         for pc in self.pieces))


def _bend_rotation(plane: str, angle: float) -> FloatArray:
    """Rotation of the bar frame after bending by ``angle`` (> 0 toward +y or +z)."""
    c, s = math.cos(angle), math.sin(angle)
    if plane == "xy":  # about +z
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    # toward +z: about −y
    return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])


_PYBULLET_DATA_PREFIX = "pybullet_data:"


class MeshShape(StrictModel):
    """A mesh file (OBJ, STL, ...) in its own frame, scaled by ``scale``. The path is relative
    to the YAML file; ``pybullet_data:NAME`` names a file shipped with PyBullet. Collision is
    the convex hull of each object in the file, or the exact triangles with ``concave: true``
    (fixed bodies only: PyBullet cannot move concave triangle meshes)."""

    model_config = {"title": "mesh shape"}
    type: Literal["mesh"]
    file: str
    scale: PosFloat | tuple[PosFloat, PosFloat, PosFloat] = 1.0
    concave: bool = False

    @field_validator("file")
    @classmethod
    def _resolve(cls, v: str, info: ValidationInfo) -> str:
        if v.startswith(_PYBULLET_DATA_PREFIX):
            try:
                import pybullet_data
            except ImportError:  # pragma: no cover
                raise ValueError("'pybullet_data:' needs pybullet installed") from None
            p = Path(pybullet_data.getDataPath()) / v[len(_PYBULLET_DATA_PREFIX):]
        else:
            p = Path(v).expanduser()
            if not p.is_absolute():
                base = Path((info.context or {}).get("dir", "."))
                p = base / p
        if not p.is_file():
            raise ValueError(f"mesh file '{v}' not found (looked for {p})")
        return str(p.resolve())

    @property
    def scale3(self) -> FloatArray:
        return np.broadcast_to(np.asarray(self.scale, dtype=float), (3,)).copy()

    def vertices(self) -> FloatArray:
        """Scaled vertices of an OBJ file (``v`` lines); empty for other formats."""
        if not self.file.lower().endswith(".obj"):
            return np.zeros((0, 3))
        vs = []
        with open(self.file, encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.startswith("v "):
                    parts = line.split()
                    vs.append([float(parts[1]), float(parts[2]), float(parts[3])])
        return np.array(vs).reshape(-1, 3) * self.scale3

    def local_bounds(self) -> tuple[FloatArray, FloatArray] | None:
        v = self.vertices()
        if len(v) == 0:
            return None
        return v.min(axis=0), v.max(axis=0)


Shape = Annotated[
    Union[BoxShape, CylinderShape, SphereShape, ProfileShape, BarShape, MeshShape],
    Field(discriminator="type"),
]

Unit = Annotated[float, Field(ge=0.0, le=1.0)]


Collision = Literal["auto", "primitive", "convex", "trimesh"]


class ObjectModel(StrictModel):
    """An object YAML file (``kind: object``): a shape plus its physical properties.

    ``mass_kg: 0`` makes a fixed (static) body. ``friction`` is the lateral (Coulomb)
    friction coefficient; ``color`` is RGBA in [0, 1].

    ``collision`` chooses the simulator's collision geometry:

    - ``primitive``: PyBullet boxes/cylinders/spheres (box, cylinder, sphere; a bar's boxes);
    - ``convex``: a compound of convex prisms (profile);
    - ``trimesh``: the exact triangle mesh of the (sampled) solid, fixed bodies only
      (box, cylinder, profile, bar). PyBullet's ray test is exact against triangle meshes
      but not against convex shapes (a ray starting within ~1 mm of a convex surface
      reports a hit at its start; oblique rays can stop up to ~1 mm short), which matters
      to the ray-cast tactile sensor;
    - ``auto`` (default): ``trimesh`` for a fixed profile, ``convex`` for a free one,
      ``primitive`` for the other shapes.
    """

    model_config = {"title": "object"}

    kind: Literal["object"] = "object"
    name: str = ""
    description: str = ""
    shape: Shape
    mass_kg: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] = 0.0
    friction: Annotated[float, Field(ge=0.0, le=10.0)] = 0.5
    color: tuple[Unit, Unit, Unit, Unit] = (0.7, 0.7, 0.7, 1.0)
    collision: Collision = "auto"

    # field validators (not a model validator) so errors point at the offending key;
    # fields are validated in declaration order, so shape and mass_kg are known here
    @field_validator("mass_kg")
    @classmethod
    def _mass_fits_shape(cls, v: float, info: ValidationInfo) -> float:
        shape = info.data.get("shape")
        if isinstance(shape, MeshShape) and shape.concave and v > 0:
            raise ValueError("a concave mesh can only be a fixed body: set mass_kg: 0 or concave: false")
        return v

    @field_validator("collision")
    @classmethod
    def _collision_fits_shape(cls, v: str, info: ValidationInfo) -> str:
        shape = info.data.get("shape")
        if shape is None or v == "auto":
            return v
        if isinstance(shape, MeshShape):
            raise ValueError("a mesh's collision comes from its file; use the shape's 'concave' instead")
        allowed = {
            "box": ("primitive", "trimesh"), "cylinder": ("primitive", "trimesh"), "sphere": ("primitive",),
            "profile": ("convex", "trimesh"), "bar": ("primitive", "trimesh"),
        }[shape.type]
        if v not in allowed:
            raise ValueError(f"collision '{v}' does not apply to a {shape.type} (use auto, {', '.join(allowed)})")
        if v == "trimesh" and info.data.get("mass_kg", 0.0) > 0:
            raise ValueError("collision 'trimesh' is for fixed bodies only: set mass_kg: 0 or another collision")
        return v

    @property
    def collision_kind(self) -> str:
        """The collision geometry ``auto`` resolves to."""
        if self.collision != "auto":
            return self.collision
        if isinstance(self.shape, MeshShape):
            return "trimesh" if self.shape.concave else "convex"
        if isinstance(self.shape, ProfileShape):
            return "trimesh" if self.fixed else "convex"
        return "primitive"

    @property
    def fixed(self) -> bool:
        return self.mass_kg == 0.0

    def profile(self) -> Profile | None:
        """The cross-section in the object's xy plane for prisms (box, cylinder, profile),
        with the extrusion height; ``None`` for other shapes."""
        shape = self.shape
        if isinstance(shape, (BoxShape, CylinderShape, ProfileShape)):
            prof = shape.profile()
            prof.name = self.name
            return prof
        return None

    def local_bounds(self) -> tuple[FloatArray, FloatArray] | None:
        """Axis-aligned bounds of the shape in its own frame (``None`` if unknown)."""
        return self.shape.local_bounds()
