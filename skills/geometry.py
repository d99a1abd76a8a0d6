"""Geometry the edge and contour skills share: pad frames aligned with an edge, line and
circle fits to contact points, and the tactile corner test.

Everything is plain numpy on world or pad-frame coordinates (``docs/conventions.md``): the
pad (``tool``) frame has x along the pad's long side, z the outward normal from the arm
towards the object; the tactile image has row i along y and column j along x.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from explore.specs import TactileSensorSpec
from explore.types import Pose

__all__ = [
    "unit",
    "aligned_rotation",
    "tilt_about_y",
    "pad_pose_touching",
    "fit_line",
    "segment_on_line",
    "fit_circle",
    "ImprintEnd",
    "imprint_end",
]

FloatArray = NDArray[np.float64]


def unit(v: ArrayLike, what: str = "vector") -> FloatArray:
    a = np.asarray(v, dtype=float).reshape(3)
    n = float(np.linalg.norm(a))
    if not math.isfinite(n) or n < 1e-12:
        raise ValueError(f"{what} {a.tolist()} has no direction")
    return a / n


def aligned_rotation(edge_dir_w: ArrayLike, approach_w: ArrayLike, x_hint_w: ArrayLike | None = None) -> FloatArray:
    """Rotation of a pad whose long side (x) lies along the edge and whose normal (z, towards
    the object) is the approach direction made perpendicular to the edge.

    ``x_hint_w`` picks the sign of x (the one closer to it, e.g. the current pad x) so that a
    re-alignment never turns the pad round by 180°.
    """
    d = unit(edge_dir_w, "edge direction")
    n = np.asarray(approach_w, dtype=float).reshape(3)
    z = n - float(n @ d) * d
    if float(np.linalg.norm(z)) < 1e-6:
        raise ValueError("the approach direction is parallel to the edge")
    z = z / float(np.linalg.norm(z))
    x = d
    if x_hint_w is not None and float(np.asarray(x_hint_w, dtype=float) @ x) < 0:
        x = -x
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def tilt_about_y(R: ArrayLike, tilt_rad: float) -> FloatArray:
    """``R · R_y(tilt)``: a positive tilt brings the pad's −x end towards the object (+z)."""
    c, s = math.cos(tilt_rad), math.sin(tilt_rad)
    Ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return np.asarray(R, dtype=float) @ Ry


def pad_pose_touching(R: ArrayLike, pad_point_m: Sequence[float] | NDArray, world_point: ArrayLike,
                      clearance_m: float) -> Pose:
    """Pad pose with rotation ``R`` whose surface point ``pad_point_m`` (x, y in the pad
    frame) sits ``clearance_m`` before ``world_point`` along the pad normal."""
    Rm = np.asarray(R, dtype=float)
    q = np.array([float(pad_point_m[0]), float(pad_point_m[1]), 0.0])
    target = np.asarray(world_point, dtype=float) - clearance_m * Rm[:, 2]

    return Pose(target - Rm @ q, Rotation.from_matrix(Rm).as_quat())


def fit_line(points: ArrayLike, weights: ArrayLike | None = None) -> tuple[FloatArray, FloatArray] | None:
    """Weighted least-squares (PCA) line ``(centre, unit direction)`` through ≥ 2 points,
    the direction pointing from the first point towards the last; ``None`` if degenerate."""
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if P.shape[0] < 2 or float(np.ptp(P, axis=0).max()) < 1e-6:
        return None
    w = np.ones(P.shape[0]) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    w = w / w.sum()
    c = w @ P
    D = P - c
    cov = (D * w[:, None]).T @ D
    _, V = np.linalg.eigh(cov)
    d = V[:, -1]
    if float(d @ (P[-1] - P[0])) < 0:
        d = -d
    return c, d / float(np.linalg.norm(d))


def segment_on_line(centre: ArrayLike, direction: ArrayLike, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The extreme projections of ``points`` on the line: (start, end) along ``direction``."""
    c = np.asarray(centre, dtype=float)
    d = np.asarray(direction, dtype=float)
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    t = (P - c) @ d
    return c + float(t.min()) * d, c + float(t.max()) * d


def fit_circle(points: ArrayLike) -> tuple[FloatArray, float, FloatArray] | None:
    """Circle through 3-D points: the best plane (PCA), then the algebraic (Kåsa) fit in it.

    Returns ``(centre, radius, plane normal)`` or ``None`` for fewer than 3 points or a
    straight run (radius above 1 km).
    """
    P = np.asarray(points, dtype=float).reshape(-1, 3)
    if P.shape[0] < 3:
        return None
    c = P.mean(axis=0)
    _, _, Vt = np.linalg.svd(P - c)
    e1, e2, n = Vt[0], Vt[1], Vt[2]
    u = (P - c) @ e1
    v = (P - c) @ e2
    A = np.column_stack([u, v, np.ones_like(u)])
    b = -(u * u + v * v)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    D, E, F = sol
    uc, vc = -D / 2.0, -E / 2.0
    r2 = uc * uc + vc * vc - F
    if not r2 > 0:
        return None
    r = math.sqrt(r2)
    if r > 1e3:
        return None
    return c + uc * e1 + vc * e2, r, n


@dataclass(frozen=True)
class ImprintEnd:
    """Where a line imprint along the pad's x axis ends, seen from the tactile image.

    ``reaches_trailing`` / ``reaches_leading``: the imprint covers the outermost column on
    the side behind / ahead of the travel direction; ``end_x_m``: the imprint's leading end
    in the pad frame (its length from the trailing side of the active area, taken as the sum
    of the column loads over the plateau load of a fully covered column: the foam's spread
    conserves load, so a partly covered column counts by its covered fraction);
    ``y_m``: the CoP's y; ``columns``: columns carrying at least half the plateau load;
    ``leading_frac``: the outermost leading column's load over the plateau load.
    """

    reaches_trailing: bool
    reaches_leading: bool
    end_x_m: float
    y_m: float
    columns: int
    length_m: float
    leading_frac: float


def imprint_end(pressure_pa: ArrayLike, spec: TactileSensorSpec, lead_sign: float,
                y_m: float = 0.0) -> ImprintEnd | None:
    """The leading end of a line imprint along x for travel towards ``lead_sign`` · x."""
    P = np.asarray(pressure_pa, dtype=float)
    if P.shape != (spec.rows, spec.cols) or not np.any(P > 0):
        return None
    cols = P.sum(axis=0)
    if lead_sign < 0:
        cols = cols[::-1]  # index 0 = trailing side
    trailing = cols[: min(3, cols.size)]
    plateau = float(np.max(trailing)) if np.any(trailing > 0) else float(np.max(cols))
    if plateau <= 0:
        return None
    frac = np.clip(cols / plateau, 0.0, 1.0)
    pitch = spec.pitch_m
    length = float(frac.sum()) * pitch
    half = spec.cols * pitch / 2.0
    end_local = -half + length  # measured along the travel direction from the pad centre
    s = 1.0 if lead_sign >= 0 else -1.0
    return ImprintEnd(
        reaches_trailing=bool(frac[0] >= 0.5),
        reaches_leading=bool(frac[-1] >= 0.5),
        end_x_m=spec.active_offset_m[0] + s * end_local,
        y_m=float(y_m),
        columns=int(np.count_nonzero(frac >= 0.5)),
        length_m=length,
        leading_frac=float(frac[-1]),
    )
