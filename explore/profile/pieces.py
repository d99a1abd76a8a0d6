"""The pieces of a 2-D profile (:class:`Segment`, :class:`Arc`) and what queries on a profile
return (:class:`Surface`, :class:`Corner`, :class:`OutlineSample`), with the tolerances they
share. The conventions are in :mod:`explore.profile`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, Sequence, Union, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explore.errors import ExploreError

__all__ = [
    "ProfileError",
    "Segment",
    "Arc",
    "Piece",
    "Surface",
    "Corner",
    "OutlineSample",
    "DEFAULT_CHORD_TOL_M",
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


@overload
def wrap_angle(a: float) -> float: ...
@overload
def wrap_angle(a: ArrayLike) -> FloatArray | float: ...
def wrap_angle(a: ArrayLike) -> FloatArray | float:
    """Wrap angle(s) into (−π, π]."""
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), TWO_PI)
    return float(w) if np.ndim(w) == 0 else w


def _pt(p: ArrayLike) -> tuple[float, float]:
    a = np.asarray(p, dtype=float).reshape(-1)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ProfileError(f"a 2-D point needs two finite numbers, got {p!r}")
    return (float(a[0]), float(a[1]))


def _polar(p: Sequence[float] | NDArray) -> tuple[float, float]:
    x, y = float(p[0]), float(p[1])
    return (math.hypot(x, y), math.atan2(y, x))


def _fmt(p: Sequence[float] | NDArray) -> str:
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
        t = np.clip(((pts - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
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
        return cls(_pt(centre), radius, start_angle, TWO_PI)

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

    def heading_at(self, t: ArrayLike) -> FloatArray | float:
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

    def _in_range(self, ang: FloatArray) -> tuple[NDArray[np.bool_], FloatArray]:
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
