"""Tactile perception: from one raw tactile frame to contact features in the pad frame.

Pipeline (one frame; what it computes and in which order is written out below in numpy and
Python scalars, the *reference*; the same computation runs as one compiled numba kernel call
per frame, see "Speed" at the end):

1. **Calibration** (seed 003, 3.1.1: "the voltage image has to be transferred to a pressure
   image ... characteristic curve"): counts → pressure (Pa) through
   :meth:`TactileSensorSpec.counts_to_pressure`; taxels below ``spec.threshold_counts`` read
   0 Pa. Integer frames go through a per-spec look-up table that also yields the binary
   contact mask and a saturation flag per taxel, so calibration is a single ``take``.
   Unintentional frames are dropped with the max/sum thresholds of seed 004's
   preprocessing (:func:`is_intentional`).
2. **Moments** (seed 003, eqs. 1-9): raw moments ``m_pq`` (eq. 1) of the pressure image
   ``f(x, y)``, centre of gravity ``x_c = m10/m00, y_c = m01/m00`` (eqs. 2-3; this is the
   centre of pressure, CoP), second-order central moments μ20, μ02, μ11 (eqs. 4-7),
   eccentricity ε (eq. 8) and orientation θ (eq. 9, the quality measure q1). All moments
   of the frame, and the per-region and per-side taxel counts, come out of **one** matrix
   product with a per-spec design matrix.
3. **Centring quality** q2 (eq. 11) and the **9-region vector** (seed 003, Fig. 5).
4. **CoC vs CoP and ZMP** (seed 001, ch. 2): the centre of contact (CoC) is the centroid of
   the binarised image, the centre of pressure (CoP) the pressure-weighted one; the ZMP
   features are their offset ``CoP − CoC``, proportional to the moment of force the load
   exerts about the in-plane axes through the CoC (Fig. 2.12, 2.20). PCA of the contact
   region (eigenvalues λ1 ≥ λ2 of the binary region's covariance, Fig. 2.10) separates
   point from edge contacts.
5. **Boundary edges** (seed 000, IV-A, Fig. 3/4 and Table I): boundary taxels of the contact
   region (image borders are not edges: the surface goes on beyond the pad), grouped by
   their outward normal into edges, each fitted with a line (and a circle for the
   curvature class of Table III), with the side of the edge the pressed surface lies on.
   Computed when the contact type needs it (thick regions touching the pad border) and
   otherwise on first access of :attr:`TactileFeatures.boundary_edges`. Each taxel's 3×3
   neighbourhood is a 9-bit code looked up in per-spec tables (boundary taxel? outward
   normal, its angle); the few tens of boundary taxels are then handled with small numpy
   calls or Python scalars, whichever costs less at that size (a numpy call costs about a
   microsecond whatever its size), with the same results to the bit.

Speed: the reference costs some 20 numpy calls per frame and as many again per boundary-edge
analysis, tens of microseconds of per-call overhead. :mod:`explore.haptic._tactile_kernels`
ports it line by line to numba (``njit(cache=True)``, no object mode): one call per integer
frame does calibration, moments, features, contact type and the boundary edges, and returns
one float array (plus the edge taxels) from which the result is built, its array fields being
views of that array, each its own slice; the :class:`BoundaryEdge` objects are built when
:attr:`TactileFeatures.boundary_edges` is first read. The results are the reference's to the
bit (same IEEE operations in the same order; where the reference's value comes from numpy's
BLAS or LAPACK the kernel reproduces their order and is checked against them, and the rare
decisions that hinge on numpy's own summation order within 1e-12 go back to the reference).
Float frames, pressure images and other integer dtypes take numpy's ``V.T @ B`` and then the
kernel. The first call compiles the kernels (some 12 s; cached in ``__pycache__``, later
processes load them in a fraction of a second); without numba, or with
``EXPLORE_TACTILE_JIT=0``, the reference runs.

Coordinates: metres in the pad surface frame (``docs/conventions.md``): taxel ``(i, j)``
(row i along y, column j along x) sits at :meth:`TactileSensorSpec.taxel_centres_m`.
Angles are radians in the pad x-y plane, counter-clockwise from +x.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy.special import erfcinv

from explore.errors import SensorError
from explore.specs import TactileSensorSpec
from explore.types import Pose, TactileFrame

__all__ = [
    "ContactType",
    "REGION_NAMES",
    "CORNER_REGIONS",
    "BORDER_REGIONS",
    "INTERIOR_REGION",
    "SIDE_NAMES",
    "CURVATURE_CLASSES_TABLE_III",
    "curvature_classes",
    "BoundaryEdge",
    "TactileFeatures",
    "WorldContact",
    "TactilePerception",
    "calibrate",
    "is_intentional",
    "extract_features",
    "features_from_pressure",
    "boundary_edges",
    "to_world",
    "truncated_side",
    "perception_for",
]

FloatArray = NDArray[np.float64]

TWO_PI = 2.0 * math.pi
INCH_M = 0.0254


class ContactType(str, Enum):
    """What the pad is pressed against, as far as one tactile image tells.

    - ``NONE``: no (intentional) contact on the active area;
    - ``POINT``: a compact contact, round or short (ε low; seed 001 point contact; also a
      vertex pressed by a tilted pad, which seed 003 notes "results to an eccentricity close
      to zero"), or any non-elongated contact lying wholly inside the active area;
    - ``EDGE``: an elongated imprint (seed 001 edge contact: PCA eigenvalue ratio small) or a
      pressed surface with one boundary edge across the pad (seed 000 *edge* feature);
    - ``CORNER``: the pressed surface is bounded by two straight, non-parallel boundary
      edges meeting on the pad (seed 000 *corner* feature: an object vertex under the pad);
    - ``SURFACE``: flush contact covering (nearly) the whole active area (seed 000 *surface*).
    """

    NONE = "none"
    POINT = "point"
    EDGE = "edge"
    CORNER = "corner"
    SURFACE = "surface"


# The 9 regions of the pad (seed 003, Fig. 5), row-major over a 3x3 grid of bands:
# index = 3 * iy + ix with iy, ix in {0: the -y (-x) border band, 1: middle, 2: +y (+x)}.
REGION_NAMES: tuple[str, ...] = (
    "corner_-x-y", "border_-y", "corner_+x-y",
    "border_-x", "interior", "border_+x",
    "corner_-x+y", "border_+y", "corner_+x+y",
)
CORNER_REGIONS: tuple[int, ...] = (0, 2, 6, 8)
BORDER_REGIONS: tuple[int, ...] = (1, 3, 5, 7)
INTERIOR_REGION: int = 4
# The four sides of the active area (outermost taxel column/row).
SIDE_NAMES: tuple[str, ...] = ("-x", "+x", "-y", "+y")

# Seed 000, Table III: curve type -> (min, max) radius of curvature, in the paper's length
# unit (the inch: its sensor is "about one square inch"). The ranges overlap on purpose
# ("some surfaces will have curvatures which could be detected as belonging to either of two
# categories"), so a radius maps to one or two classes.
CURVATURE_CLASSES_TABLE_III: tuple[tuple[int, float, float], ...] = (
    (0, 2.0, math.inf),  # r > 2.0 (straight within resolution); strict lower bound
    (1, 0.75, 2.2),
    (2, 0.5, 0.9),
    (3, 0.3, 0.6),
    (4, 0.0, 0.35),
)


def curvature_classes(radius_m: float, unit_m: float = INCH_M) -> tuple[int, ...]:
    """Curvature classes of seed 000's Table III for a radius of curvature (metres).

    ``unit_m`` is the length unit Table III is read in (default: inch, the paper's unit).
    ``math.inf`` (a straight edge or flat surface) is class 0. The table's ranges overlap,
    so one or two classes come back, in increasing order.
    """
    if not (radius_m >= 0.0):  # NaN or negative: treat as straight (never NaN out)
        return (0,)
    r = radius_m / unit_m
    out = []
    for cls, lo, hi in CURVATURE_CLASSES_TABLE_III:
        if cls == 0:
            if r > lo:
                out.append(0)
        elif lo <= r <= hi:
            out.append(cls)
    return tuple(out) or (0,)


# --------------------------------------------------------------------------------------
# Result types
# --------------------------------------------------------------------------------------


@dataclass(slots=True, eq=False)
class BoundaryEdge:
    """One edge of the contact region's boundary (seed 000, Table I), in the pad frame.

    - ``point_m``: centroid of the edge on the fitted line; ``start_m``/``end_m`` the extreme
      boundary taxels projected on the line. The line is offset from the boundary taxel
      centres along the outward normal by ``pitch/2 − e``: the binary region reaches about
      half a pitch beyond the last pressed taxel centre, and it overshoots the true edge by
      ``e``, how far the taxel's cell averaging and the foam's point spread carry a step of
      plateau pressure P above the threshold pressure p_t: ``e = pitch (1/2 − p_t/P)``
      without spread, ``e ≈ σ √2 erfcinv(2 p_t / P)`` with ``σ² = psf_sigma² + pitch²/12``
      (a Gaussian approximation). P is the frame's maximum pressure; without it (a bare
      mask) ``e = 0``.
    - ``direction``: unit vector along the edge, canonical: angle in (-π/2, π/2] (pointing
      towards +x, or +y when vertical); ``angle_rad`` its angle; ``start_m`` → ``end_m``
      runs along it.
    - ``surface_normal``: unit in-plane vector from the edge into the pressed surface;
      ``surface_side``: ``"left"`` when the surface lies to the left of ``direction``
      (counter-clockwise, +z up), else ``"right"`` (seed 000: "an edge may arise from the
      contacted surface being on the left or right side of the sensor").
    - ``straight``: the rms perpendicular residual of the taxels about the line is within
      tolerance; else ``radius_m`` is the circle fit (Kasa) and ``curvature_per_m`` its signed
      inverse (positive when the region is convex there, circle centre on the surface side).
    - ``curvature_classes``: Table III classes of ``radius_m`` (``(0,)`` for straight).
    - ``closed``: the boundary normals go all the way round (a blob's outline, not an edge).
    - ``taxels``: (k, 2) int array of the boundary taxels (row, column).
    """

    point_m: FloatArray
    direction: FloatArray
    angle_rad: float
    start_m: FloatArray
    end_m: FloatArray
    length_m: float
    surface_normal: FloatArray
    surface_side: Literal["left", "right"]
    straight: bool
    radius_m: float
    curvature_per_m: float
    curvature_classes: tuple[int, ...]
    rms_residual_m: float
    n_taxels: int
    closed: bool
    taxels: NDArray[np.int64]

    def as_dict(self) -> dict[str, Any]:
        return {
            "point_m": _fl(self.point_m),
            "direction": _fl(self.direction),
            "angle_rad": _f(self.angle_rad),
            "start_m": _fl(self.start_m),
            "end_m": _fl(self.end_m),
            "length_m": _f(self.length_m),
            "surface_normal": _fl(self.surface_normal),
            "surface_side": self.surface_side,
            "straight": bool(self.straight),
            "radius_m": _f(self.radius_m),
            "curvature_per_m": _f(self.curvature_per_m),
            "curvature_classes": list(self.curvature_classes),
            "rms_residual_m": _f(self.rms_residual_m),
            "n_taxels": int(self.n_taxels),
            "closed": bool(self.closed),
            "taxels": self.taxels.tolist(),
        }


@dataclass(slots=True, eq=False)
class TactileFeatures:
    """Features of one tactile frame. Positions in metres in the pad surface frame.

    Fields other modules rely on:

    - ``in_contact``: an intentional contact on the active area (at least
      ``min_active_taxels`` taxels above threshold and the max/sum thresholds met);
    - ``contact_type``: :class:`ContactType`;
    - ``contact_position_m`` (2,): the contact point (x, y) = the centre of pressure (CoP,
      eqs. 2-3); ``position_sigma_m`` its 1-σ uncertainty per axis (model in
      :class:`TactilePerception`);
    - ``total_force_n``: Σ taxel pressure × taxel area (≈ m00 × pitch², eq. 1);
    - ``theta_rad``: orientation of the principal axis, eq. 9 (q1), in (-π/2, π/2];
    - ``eccentricity``: ε of eq. 8, in [0, 1];
    - ``q2``: centring quality of eq. 11 in metres, ``sqrt(y_p² − y_c²)`` with ``y_p`` the
      pad half-width along y (``spec.pad_size_m[1] / 2``) and ``y_c`` the CoP's y measured
      from the pad centre; 0 when ``|y_c| ≥ y_p``; ``q2_norm = q2 / y_p`` ∈ [0, 1];
    - ``regions`` (9,) bool: the 9-region vector, order :data:`REGION_NAMES`;
    - ``coc_m`` (2,): centre of contact (centroid of the binarised image); ``cop_m`` (2,):
      centre of pressure; ``zmp`` (2,): ZMP features ``CoP − CoC`` in metres (seed 001);
      ``zmp_moment_nm`` (2,): the moments (Mx, My) of the normal load about the CoC,
      ``(−F·zmp_y, F·zmp_x)``, for a load pushing the pad along −z;
    - ``eigenvalues`` (2,): λ1 ≥ λ2 (m²) of the binary contact region's covariance (PCA);
      ``pressure_eigenvalues`` (2,) those of the pressure-weighted covariance (μ/m00);
    - ``edge_point_m`` (2,), ``edge_direction`` (2,) unit: the edge as a line in the pad frame
      for EDGE and CORNER contacts, else ``None``; the direction is canonical, angle in
      (−π/2, π/2]. For an elongated imprint (a line contact) it is the principal axis through
      the CoP (direction at θ); for a surface bounded by an edge it is that boundary edge
      (seed 000; the longest qualifying one), for a CORNER the longer of its two edges.
      ``edge_angle_rad`` is the direction's angle; ``edge_partial`` says the imprint reaches
      at most one side of the active area (an edge that ends on the pad, or presses on it
      only partly: seed 001's partial edge, see ``zmp``);
    - ``corner_m`` (2,): the vertex for CORNER contacts, else ``None``;
      ``edge_surface_normal`` (2,): when the edge line is a boundary edge, the unit in-plane
      vector from it into the pressed surface (seed 000: which side the surface lies on);
    - ``fault``: ``None``, or why the frame is suspect (non-finite taxels were read as 0 Pa).
      Features are always finite.

    Array fields may be views of one buffer (the kernel's output), each its own slice: writing
    into one never changes another.
    """

    in_contact: bool
    contact_type: ContactType
    contact_position_m: FloatArray
    position_sigma_m: float
    total_force_n: float
    theta_rad: float
    eccentricity: float
    q2: float
    regions: NDArray[np.bool_]
    coc_m: FloatArray
    cop_m: FloatArray
    zmp: FloatArray
    eigenvalues: FloatArray
    edge_point_m: FloatArray | None
    edge_direction: FloatArray | None
    fault: str | None = None
    # --- further features --------------------------------------------------------------
    q2_norm: float = 0.0
    zmp_moment_nm: FloatArray = field(default_factory=lambda: np.zeros(2))
    central_moments: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (μ20, μ11, μ02)/m00, m²
    pressure_eigenvalues: FloatArray = field(default_factory=lambda: np.zeros(2))
    edge_angle_rad: float | None = None
    edge_partial: bool = False
    corner_m: FloatArray | None = None
    edge_surface_normal: FloatArray | None = None
    n_active: int = 0
    active_fraction: float = 0.0
    max_pressure_pa: float = 0.0
    saturated_taxels: int = 0
    sides: tuple[bool, bool, bool, bool] = (False, False, False, False)  # SIDE_NAMES
    time_s: float = 0.0
    sequence: int = 0
    pressure_pa: FloatArray | None = None  # (rows, cols) calibrated image, for inspection
    _perception: "TactilePerception | None" = field(default=None, repr=False, compare=False)
    _edges: "list[BoundaryEdge] | None" = field(default=None, repr=False, compare=False)
    # the kernel's output (array, its list, taxels) the boundary edges are built from on access
    _packed: "tuple[Any, list[float], Any] | None" = field(default=None, repr=False, compare=False)

    @property
    def q1(self) -> float:
        """Seed 003 names the orientation θ of eq. 9 the quality measure q1."""
        return self.theta_rad

    @property
    def boundary_edges(self) -> list[BoundaryEdge]:
        """Boundary edges of the contact region (seed 000). The kernel computes them with the
        features; the objects are built on first access (the reference path computes them
        then)."""
        if self._edges is None:
            if self._packed is not None:  # computed with the features; only the objects are left
                out, o, rc = self._packed
                self._edges = _edges_from_packed(out, o, rc, self._perception.curvature_unit_m)
                self._packed = None
            elif self._perception is None or self.pressure_pa is None or not self.in_contact:
                self._edges = []
            else:
                tp = self._perception
                self._edges = tp._boundary_edges(self.pressure_pa.reshape(-1) > 0.0,
                                                 tp.edge_overshoot_m(self.max_pressure_pa))
        return self._edges

    def as_dict(self, *, include_edges: bool = False, include_image: bool = False) -> dict[str, Any]:
        """JSON-safe dict (lists, floats, bools, strings, ``None``; no NaN or infinity).

        ``include_edges`` adds the seed-000 boundary edges; ``include_image`` the pressure
        image. (The conversion to JSON-safe lists costs some 20-50 µs, more than the features.)"""
        d: dict[str, Any] = {
            "in_contact": bool(self.in_contact),
            "contact_type": self.contact_type.value,
            "contact_position_m": _fl(self.contact_position_m),
            "position_sigma_m": _f(self.position_sigma_m),
            "total_force_n": _f(self.total_force_n),
            "theta_rad": _f(self.theta_rad),
            "eccentricity": _f(self.eccentricity),
            "q2": _f(self.q2),
            "q2_norm": _f(self.q2_norm),
            "regions": [bool(r) for r in self.regions],
            "coc_m": _fl(self.coc_m),
            "cop_m": _fl(self.cop_m),
            "zmp": _fl(self.zmp),
            "zmp_moment_nm": _fl(self.zmp_moment_nm),
            "eigenvalues": _fl(self.eigenvalues),
            "central_moments": [_f(v) for v in self.central_moments],
            "pressure_eigenvalues": _fl(self.pressure_eigenvalues),
            "edge_point_m": _fl(self.edge_point_m),
            "edge_direction": _fl(self.edge_direction),
            "edge_angle_rad": _f(self.edge_angle_rad),
            "edge_partial": bool(self.edge_partial),
            "corner_m": _fl(self.corner_m),
            "edge_surface_normal": _fl(self.edge_surface_normal),
            "n_active": int(self.n_active),
            "active_fraction": _f(self.active_fraction),
            "max_pressure_pa": _f(self.max_pressure_pa),
            "saturated_taxels": int(self.saturated_taxels),
            "sides": [bool(s) for s in self.sides],
            "fault": self.fault,
            "time_s": _f(self.time_s),
            "sequence": int(self.sequence),
        }
        if include_edges:
            d["boundary_edges"] = [e.as_dict() for e in self.boundary_edges]
        if include_image and self.pressure_pa is not None:
            d["pressure_pa"] = np.where(np.isfinite(self.pressure_pa), self.pressure_pa, 0.0).tolist()
        return d


@dataclass(frozen=True, slots=True, eq=False)
class WorldContact:
    """A tactile contact in the world frame (see :func:`to_world`)."""

    position: FloatArray  # (3,) m
    normal: FloatArray  # (3,) unit: object surface normal, from the object towards the pad
    sigma_m: float  # in-plane 1-σ of the position (the pad-frame σ, rotation-invariant)
    edge_point: FloatArray | None = None  # (3,)
    edge_direction: FloatArray | None = None  # (3,) unit

    def as_dict(self) -> dict[str, Any]:
        return {"position": _fl(self.position), "normal": _fl(self.normal), "sigma_m": _f(self.sigma_m),
                "edge_point": _fl(self.edge_point), "edge_direction": _fl(self.edge_direction)}


def _f(v: float | None) -> float | None:
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _fl(a: NDArray | None) -> list[float | None] | None:
    if a is None:
        return None
    return [_f(v) for v in np.asarray(a, dtype=float).ravel()]


# --------------------------------------------------------------------------------------
# Per-spec precomputation
# --------------------------------------------------------------------------------------

# Columns of the design matrix: every linear statistic of a frame in one product.
_C1, _CX, _CY, _CXX, _CXY, _CYY = 0, 1, 2, 3, 4, 5
_CREG = 6  # 9 region indicators
_CSIDE = 15  # 4 side indicators (-x, +x, -y, +y)
_K = 19
_MIN_PRESSURE_PA = 1e-3  # a pressure image's floor: below it a taxel reads 0 Pa

# 8-neighbourhood offsets (dj, di): axial first (4-connectivity), then diagonal.
_NB = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class _Geometry:
    """What never changes for a spec: coordinates, design matrix, LUT, neighbour tables."""

    def __init__(self, spec: TactileSensorSpec, border_taxels: int | None) -> None:
        R, C = spec.rows, spec.cols
        self.spec = spec
        self.shape = (R, C)
        self.n = R * C
        self.pitch = float(spec.pitch_m)
        self.area = float(spec.taxel_area_m2)
        self.offset = (float(spec.active_offset_m[0]), float(spec.active_offset_m[1]))
        self.cj = (C - 1) / 2.0
        self.ci = (R - 1) / 2.0
        xy = spec.taxel_centres_m().reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
        ii, jj = np.divmod(np.arange(self.n), C)

        w = border_taxels if border_taxels is not None else max(1, min(R, C) // 3)
        self.border_taxels = int(w)

        def band(k: NDArray, n: int) -> NDArray:
            return np.where(k < w, 0, np.where(k >= n - w, 2, 1))

        region = 3 * band(ii, R) + band(jj, C)
        B = np.zeros((self.n, _K))
        B[:, _C1] = 1.0
        B[:, _CX] = x
        B[:, _CY] = y
        B[:, _CXX] = x * x
        B[:, _CXY] = x * y
        B[:, _CYY] = y * y
        B[np.arange(self.n), _CREG + region] = 1.0
        B[:, _CSIDE + 0] = jj == 0
        B[:, _CSIDE + 1] = jj == C - 1
        B[:, _CSIDE + 2] = ii == 0
        B[:, _CSIDE + 3] = ii == R - 1
        self.B = B
        self.region_of_taxel = region.reshape(R, C)

        # LUT: counts -> (pressure Pa, active 0/1, saturated 0/1); below threshold -> 0 Pa.
        cmax = spec.max_counts
        c = np.arange(cmax + 1)
        p = spec.counts_to_pressure(c)
        active = (c >= spec.threshold_counts) & (c > 0)
        p = np.where(active, p, 0.0)
        self.lut = np.ascontiguousarray(np.stack([p, active.astype(float), (c >= cmax).astype(float)], axis=1))
        self.threshold = int(spec.threshold_counts)

        # Boundary analysis tables (taxel units: u along columns, v along rows, centred).
        nb = np.empty((8, self.n), dtype=np.int64)
        for k, (dj, di) in enumerate(_NB):
            nj = np.clip(jj + dj, 0, C - 1)  # replicate: beyond the image = the taxel itself
            ni = np.clip(ii + di, 0, R - 1)
            nb[k] = ni * C + nj
        self.nb = nb
        wts = np.array([2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0])
        self.normal_w = np.stack([wts * np.array([o[0] for o in _NB]),
                                  wts * np.array([o[1] for o in _NB])])  # (2, 8)
        u = jj - self.cj
        v = ii - self.ci
        self.uv = np.stack([u, v], axis=1).astype(float)
        self.rc = np.stack([ii, jj], axis=1).astype(np.int64)
        self.poly = np.stack([np.ones(self.n), u, v, u * u, u * v, v * v,
                              u * u * u, u * u * v, u * v * v, v * v * v], axis=1)
        self.u_list = self.uv[:, 0].tolist()
        self.v_list = self.uv[:, 1].tolist()
        # Per-neighbourhood tables: a taxel's code has bit k set when its neighbour _NB[k] is
        # in the mask (k < 8) and bit 8 when the taxel itself is; nb9 gathers those 9 taxels.
        self.nb9 = np.ascontiguousarray(np.vstack([nb, np.arange(self.n)[None, :]]))
        self.code_w = (1 << np.arange(9)).astype(np.uint16)
        bits = (np.arange(512)[None, :] >> np.arange(9)[:, None]) & 1  # (9, 512)
        free_c = bits[:8] == 0
        n_c = self.normal_w @ free_c  # (2, 512) outward normals (Sobel weights)
        # a boundary taxel: in the mask, a free 4-neighbour, and an outward normal (a
        # 1-taxel-wide line has none)
        self.code_sel = (bits[8] == 1) & free_c[:4].any(axis=0) & (np.abs(n_c).sum(axis=0) > 0.5)
        self.code_ang = np.arctan2(n_c[1], n_c[0])
        # rows of power sums per boundary taxel: the taxel's polynomial terms (poly12) plus its
        # code's outward normal (code_N12) in the last two columns
        self.poly12 = np.hstack([self.poly, np.zeros((self.n, 2))])
        self.code_N12 = np.hstack([np.zeros((512, 10)), n_c.T])
        self._ktabs: NDArray | None = None
        self._k_layout: tuple[int, int, int, int, int] = (0, 0, 0, 0, 0)
        self._k_counts_ok: bool | None = None

    def kernel_tables(self, tp: "TactilePerception") -> NDArray:
        """The kernels' tables (layout ``_tactile_kernels.T_*``): per neighbourhood code the
        boundary flag, normal angle and normal; then the distinct pressures of the look-up
        table, sorted, and the edge overshoot of each (:meth:`TactilePerception.edge_overshoot_m`,
        which depends on the spec only), so an integer frame's overshoot is a look-up."""
        t = self._ktabs
        if t is None:
            pu = np.unique(self.lut[:, 0])
            ov = np.array([tp.edge_overshoot_m(x) for x in pu.tolist()])
            parts = [self.code_sel.astype(float), self.code_ang, self.code_N12[:, 10], self.code_N12[:, 11], pu, ov]
            tl3 = sum(a.size for a in parts)
            parts.append(self.lut.reshape(-1))  # the calibration table, (pressure, active, saturated) rows
            tb = tl3 + self.lut.size
            parts.append(np.ascontiguousarray(self.B[:, _CX:_CYY + 1]).reshape(-1))  # x, y, xx, xy, yy
            treg = tb + 5 * self.n
            parts.append(self.region_of_taxel.reshape(-1).astype(float))
            t = np.concatenate(parts)
            # P_NLUT, P_TL3, P_NCNT, P_TB, P_TREG of the kernels' parameter vector
            self._k_layout = (pu.size, tl3, self.lut.shape[0], tb, treg)
            self._ktabs = t
        return t

    def counts_kernel_ok(self, K: Any, tabs: NDArray, prm: NDArray) -> bool:
        """Whether the counts kernel's statistics equal numpy's ``V.T @ B`` to the bit here (its
        fused multiply-add chains are OpenBLAS's dgemm order for these shapes; a BLAS summing
        otherwise fails this and integer frames take numpy's product). The order depends on
        the shapes only, so random dense frames decide; checked once per spec."""
        ok = self._k_counts_ok
        if ok is None:
            rng = np.random.default_rng(20261213)
            ok = True
            for trial in range(8):
                c = rng.integers(-5, self.lut.shape[0] + 5, size=self.n)
                if trial % 2:
                    c[rng.uniform(size=self.n) < 0.5] = 0
                V = self.lut.take(c, axis=0, mode="clip")
                Vk, Sk = K.counts_stats(c, tabs, prm)
                used = tuple(np.array(K.SA_USED).T)  # the entries the features read
                if (V.T @ self.B)[used].tobytes() != Sk[used].tobytes() or V.tobytes() != Vk.tobytes():
                    ok = False
                    break
            self._k_counts_ok = ok
        return ok


# --------------------------------------------------------------------------------------
# The perception object
# --------------------------------------------------------------------------------------


class TactilePerception:
    """Tactile perception bound to one sensor spec: calibration + features of a frame.

    Thresholds and classifier parameters (all documented defaults):

    - ``max_threshold_pa``, ``sum_threshold_pa``: a frame whose maximum or sum of pressure is
      below these is unintentional (seed 004 preprocessing) → not in contact;
    - ``min_active_taxels``: fewer taxels above threshold → not in contact;
    - ``border_taxels``: width of the border bands of the 9 regions, in taxels (default
      ``max(1, min(rows, cols) // 3)``: 2 for 6×14, 5 for 16×16); corners are square;
    - ``sigma_floor_m``: floor of the position σ (default pitch / 10).

    Position uncertainty model: a single taxel localises a contact to its cell, a uniform
    error of one pitch, σ = pitch/√12 (seed 003 measured 0.2 cm at 0.6 cm cell distance,
    ≈ pitch/3). Averaging over N active taxels with independent quantisation errors shrinks
    it by √N; calibration, threshold and foam spread bound the gain, hence the floor:
    ``σ = max(pitch / √12 / √N, sigma_floor_m)``. With no contact σ is the spread of a point
    uniform over the pad rectangle, ``sqrt((l_x² + l_y²) / 12)``.

    Contact classification (binary contact region: N active taxels, area fraction a,
    PCA eigenvalues λ1 ≥ λ2, the sides of the active area it touches):

    1. N < ``min_active_taxels`` or unintentional → NONE;
    2. a ≥ ``surface_fraction`` → SURFACE;
    3. *elongated* (width² ≤ ``edge_ratio`` · length², with width √(12·(λ2' − σ²)) and length
       √(12·(λ1' − σ²)): λ' the eigenvalues of the pressure-weighted covariance, eqs. 5-7
       over m00, σ the foam's point spread; and a length of at least ``min_edge_length_taxels``
       pitches), *thin* (width ≤ ``edge_max_width_taxels`` pitches) and not
       lying along a side of the active area (a line imprint; a band along a side is a
       surface's edge) → EDGE along the principal axis through the CoP (θ);
    4. touching no side → EDGE along the principal axis if elongated, else POINT (a contact
       wholly on the pad);
    5. otherwise (a thick region reaching the pad border) the boundary edges decide. Unless
       the outline is round (three or more edges whose taxels lie on one circle of radius
       ≤ 2·``point_max_radius_m``): two straight edges at least ``min_edge_length_taxels``
       long, ≥ ``corner_min_angle_deg`` apart, meeting convexly on the pad → CORNER (vertex
       in ``corner_m``). Else a small region (equivalent radius, less the overshoot, ≤
       ``point_max_radius_m``, not elongated) → POINT; else a boundary edge (straight and
       long enough, or curved with a radius above 2·``point_max_radius_m``; longest first)
       → EDGE with that edge as the line; else EDGE along the principal axis if elongated;
       else POINT.

    Boundary edges (seed 000): boundary taxels are contact taxels with a free 4-neighbour
    inside the image; their outward normals come from a Sobel-weighted sum of the free
    8-neighbours; sorted by normal angle, a jump larger than ``normal_gap_deg`` starts a new
    edge; edges with fewer than ``min_edge_taxels`` taxels are dropped. An edge is straight
    when its rms residual about the fitted line is at most ``straight_tol_taxels`` pitches.
    Curvature classes (Table III) read the radius in ``curvature_unit_m`` (default inch).

    The object holds no per-frame state (one instance may serve several threads); a result
    caches its lazily computed boundary edges on itself.
    """

    def __init__(
        self,
        spec: TactileSensorSpec,
        *,
        max_threshold_pa: float = 0.0,
        sum_threshold_pa: float = 0.0,
        min_active_taxels: int = 1,
        border_taxels: int | None = None,
        surface_fraction: float = 0.85,
        edge_ratio: float = 0.2,
        edge_max_width_taxels: float = 2.5,
        point_max_radius_m: float = 0.006,
        sigma_floor_m: float | None = None,
        normal_gap_deg: float = 30.0,
        min_edge_taxels: int = 3,
        straight_tol_taxels: float = 0.45,
        corner_min_angle_deg: float = 20.0,
        min_edge_length_taxels: float = 3.0,
        round_tol_taxels: float = 0.35,
        arc_ratio: float = 1.2,
        curvature_unit_m: float = INCH_M,
    ) -> None:
        if not isinstance(spec, TactileSensorSpec):
            raise SensorError(f"expected a TactileSensorSpec, got {type(spec).__name__}")
        self.spec = spec
        self.geometry = _geometry_for(spec, border_taxels)
        g = self.geometry
        self.max_threshold_pa = float(max_threshold_pa)
        self.sum_threshold_pa = float(sum_threshold_pa)
        self.min_active_taxels = max(1, int(min_active_taxels))
        self.surface_fraction = float(surface_fraction)
        self.edge_ratio = float(edge_ratio)
        self.edge_max_width_taxels = float(edge_max_width_taxels)
        self.point_max_radius_m = float(point_max_radius_m)
        self.sigma_floor_m = float(sigma_floor_m) if sigma_floor_m is not None else g.pitch / 10.0
        self.normal_gap_rad = math.radians(normal_gap_deg)
        self.min_edge_taxels = max(2, int(min_edge_taxels))
        self.straight_tol_taxels = float(straight_tol_taxels)
        self.corner_min_angle_rad = math.radians(corner_min_angle_deg)
        self.curvature_unit_m = float(curvature_unit_m)
        self.min_edge_length_taxels = float(min_edge_length_taxels)
        self.round_tol_taxels = float(round_tol_taxels)
        self.arc_ratio = float(arc_ratio)
        positive = g.lut[:, 0][g.lut[:, 0] > 0.0]
        self._p_threshold_pa = float(positive.min()) if positive.size else 0.0
        lx, ly = spec.pad_size_m
        self.pad_half_width_m = ly / 2.0
        self.sigma_no_contact_m = math.sqrt((lx * lx + ly * ly) / 12.0)
        self._edge_max_width_m = self.edge_max_width_taxels * g.pitch
        self._psf_var = spec.psf_sigma_m ** 2
        self._min_length_m = self.min_edge_length_taxels * g.pitch
        self._sigma_single = g.pitch / math.sqrt(12.0)
        self._split_w: dict[int, NDArray] = {}  # _split_weights, per edge size
        self._kprm: NDArray | None = None  # the kernels' parameter vector (built on first use)

    def __setattr__(self, name: str, value: Any) -> None:
        # a changed parameter must reach the kernels: drop their packed parameter vector
        object.__setattr__(self, name, value)
        if name != "_kprm":
            object.__setattr__(self, "_kprm", None)

    # --- calibration -------------------------------------------------------------------

    def _check_shape(self, a: NDArray, what: str) -> None:
        if a.shape != self.geometry.shape:
            raise SensorError(
                f"tactile {what} shape {a.shape} does not match sensor '{self.spec.name}' "
                f"{self.geometry.shape}")

    def _calibrated(self, counts: object) -> tuple[NDArray, str | None]:
        """(n, 3) columns (pressure Pa, active, saturated) of a raw frame, and a fault."""
        c = counts if isinstance(counts, np.ndarray) else np.asarray(counts)
        self._check_shape(c, "frame")
        g = self.geometry
        if c.dtype.kind in "iu":
            return g.lut.take(c.reshape(-1), axis=0, mode="clip"), None
        try:
            cf = np.asarray(c, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise SensorError(f"tactile frame of dtype {c.dtype} is not numeric: {exc}") from None
        fault = None
        finite = np.isfinite(cf)
        if not finite.all():
            bad = int(cf.size - np.count_nonzero(finite))
            fault = f"{bad} of {cf.size} taxels non-finite (read as 0 Pa)"
            cf = np.where(finite, cf, 0.0)
        active = (cf >= g.threshold) & (cf > 0.0)
        p = np.where(active, self.spec.counts_to_pressure(cf), 0.0)
        sat = cf >= self.spec.max_counts
        return np.stack([p, active, sat], axis=1).astype(float), fault

    def calibrate(self, counts: object, *, nan_policy: Literal["raise", "zero"] = "raise") -> FloatArray:
        """Pressure image (rows, cols) in Pa of raw counts (see :func:`calibrate`)."""
        V, fault = self._calibrated(counts.counts if isinstance(counts, TactileFrame) else counts)
        if fault is not None and nan_policy == "raise":
            raise SensorError(f"tactile frame of '{self.spec.name}': {fault}")
        return V[:, 0].reshape(self.geometry.shape).copy()

    def is_intentional(self, pressure: NDArray) -> bool:
        return is_intentional(pressure, self.spec, self.max_threshold_pa, self.sum_threshold_pa)

    # --- features ----------------------------------------------------------------------

    def process(self, frame: TactileFrame) -> TactileFeatures:
        """Features of one raw frame (never raises for NaN: see ``fault``)."""
        spec = frame.spec
        if spec is not self.spec and spec != self.spec:
            raise SensorError(
                f"frame from sensor '{spec.name}' given to the perception of '{self.spec.name}'")
        c = frame.counts
        if isinstance(c, np.ndarray) and c.dtype.kind in "iu":  # the common case, inline
            self._check_shape(c, "frame")
            g = self.geometry
            K = _KERNELS if _KERNELS is not None else _kernels()
            # narrower integers (the simulator's int32 counts) widen to int64 exactly
            if K and (c.dtype is _INT64 or c.dtype == _INT64 or c.dtype.itemsize < 8):
                prm = self._kprm
                if prm is None:
                    prm = self._kernel_params()
                if g._k_counts_ok:  # calibration and statistics in the kernel too: one call
                    cf = c.reshape(-1)
                    fl = cf.flags
                    if cf.dtype != _INT64:
                        cf = cf.astype(_INT64)
                    elif not (fl.c_contiguous and fl.writeable):  # one kernel specialisation
                        cf = cf.copy()
                    out, rc = K.frame_features_counts(cf, g._ktabs, prm)
                    return self._from_kernel(out, rc, None, None, frame.time_s, frame.sequence, c)
            V = g.lut.take(c.reshape(-1), axis=0, mode="clip")
            return self._features(V, None, frame.time_s, frame.sequence)
        V, fault = self._calibrated(c)
        return self._features(V, fault, frame.time_s, frame.sequence, self._overshoot_of_image(V))

    def features(self, pressure: NDArray) -> TactileFeatures:
        """Features of a calibrated pressure image (Pa); non-finite taxels → 0 Pa + fault;
        pressures below 1 mPa (and negative ones) read as 0 Pa."""
        p = pressure if isinstance(pressure, np.ndarray) else np.asarray(pressure, dtype=float)
        self._check_shape(p, "pressure image")
        p = np.asarray(p, dtype=float).reshape(-1)
        fault = None
        finite = np.isfinite(p)
        if not finite.all():
            bad = int(p.size - np.count_nonzero(finite))
            fault = f"{bad} of {p.size} taxels non-finite (read as 0 Pa)"
            p = np.where(finite, p, 0.0)
        p = np.where(p >= _MIN_PRESSURE_PA, p, 0.0)
        active = p > 0.0
        sat = p >= self.spec.saturation_pressure_pa
        V = np.stack([p, active, sat], axis=1).astype(float)
        return self._features(V, fault, 0.0, 0, self._overshoot_of_image(V))

    def _overshoot_of_image(self, V: NDArray) -> float:
        """Edge overshoot for the maximum pressure of calibrated rows ``V`` that need not come
        from the look-up table (float frames and pressure images)."""
        return self.edge_overshoot_m(float(V[:, 0].max()))

    def _features(self, V: NDArray, fault: str | None, time_s: float, sequence: int,
                  overshoot: float = math.nan) -> TactileFeatures:
        """Features of calibrated rows ``V`` (n, 3): one numba kernel call
        (:func:`~explore.haptic._tactile_kernels.frame_features`) after the one product with
        the design matrix, or the Python reference :meth:`_features_py` (no numba, or a
        decision the kernel leaves to numpy). ``overshoot``: the edge overshoot for the
        frame's maximum pressure; NaN: look it up (the maximum is a table pressure)."""
        K = _kernels()
        if K is None:
            return self._features_py(V, fault, time_s, sequence)
        g = self.geometry
        Sa = V.T @ g.B
        prm = self._kprm
        if prm is None:
            prm = self._kernel_params()
        out, rc = K.frame_features(V, Sa, g.kernel_tables(self), prm, overshoot)
        return self._from_kernel(out, rc, V, fault, time_s, sequence, None)

    def _from_kernel(self, out: NDArray, rc: NDArray, V: NDArray | None, fault: str | None, time_s: float,
                     sequence: int, counts: NDArray | None) -> TactileFeatures:
        """The result of a kernel's output (layout ``_tactile_kernels.F_*``): array fields are
        views of ``out``, each its own slice; the boundary edges are built on first access.
        ``V``: the calibrated rows, or ``None`` when the kernel calibrated ``counts`` itself
        (the pressure image is then in ``out``)."""
        g = self.geometry
        if V is None:  # the pressure image closes the output
            img = out.size - g.n
            o = out[:img].tolist()
            pressure = out[img:].reshape(g.shape)
        else:
            o = out.tolist()
            pressure = V[:, 0].reshape(g.shape)
        status = o[0]
        if status == 2.0:  # a decision for numpy: the Python reference
            if V is None:
                V = g.lut.take(counts.reshape(-1), axis=0, mode="clip")
            return self._features_py(V, fault, time_s, sequence)
        if status == 0.0:
            return self._no_contact(pressure, fault, time_s, sequence, o[1], o[2], int(o[3]), int(o[4]))
        if o[39] != 0.0:  # an edge line
            ept, edir, eang = out[17:19], out[19:21], o[35]
        else:
            ept = edir = eang = None
        # positional, in field order (checked where the kernels are imported)
        return TactileFeatures(
            True, _CONTACT_TYPES[int(o[38])], out[5:7], o[27], o[1], o[28], o[29], o[30],
            out[48:57] != 0.0, out[9:11], out[7:9], out[11:13], out[13:15], ept, edir, fault,
            o[31], out[25:27], (o[32], o[33], o[34]), out[15:17], eang, o[36] != 0.0,
            out[21:23] if o[40] != 0.0 else None, out[23:25] if o[41] != 0.0 else None,
            int(o[3]), o[37], o[2], int(o[4]), (o[42] != 0.0, o[43] != 0.0, o[44] != 0.0, o[45] != 0.0),
            float(time_s), int(sequence), pressure, self, *((None, (out, o, rc)) if o[46] else ([], None)))

    def _kernel_params(self) -> NDArray:
        """The kernels' parameter vector (layout ``_tactile_kernels.P_*``)."""
        K = _kernels()
        g = self.geometry
        prm = np.zeros(K.N_PRM)
        prm[K.P_R], prm[K.P_C] = g.shape
        prm[K.P_PITCH] = g.pitch
        prm[K.P_AREA] = g.area
        prm[K.P_X0], prm[K.P_Y0] = g.offset
        prm[K.P_MAXTH] = self.max_threshold_pa
        prm[K.P_SUMTH] = self.sum_threshold_pa
        prm[K.P_MINACT] = min(self.min_active_taxels, g.n + 1)  # beyond n: the same decisions
        prm[K.P_SURF] = self.surface_fraction
        prm[K.P_ERATIO] = self.edge_ratio
        prm[K.P_EMAXW] = self._edge_max_width_m
        prm[K.P_PMAXR] = self.point_max_radius_m
        prm[K.P_SIGFLOOR] = self.sigma_floor_m
        prm[K.P_PSFVAR] = self._psf_var
        prm[K.P_MINLEN] = self._min_length_m
        prm[K.P_SIGSINGLE] = self._sigma_single
        prm[K.P_HALFW] = self.pad_half_width_m
        prm[K.P_GAP] = self.normal_gap_rad
        prm[K.P_MINEDGE] = min(self.min_edge_taxels, g.n + 1)
        prm[K.P_TOL] = self.straight_tol_taxels
        prm[K.P_TOL2] = self.straight_tol_taxels ** 2
        prm[K.P_MINEDGELEN] = self.min_edge_length_taxels
        prm[K.P_COSMAX] = math.cos(self.corner_min_angle_rad)
        prm[K.P_SINMIN] = math.sin(self.corner_min_angle_rad)
        prm[K.P_ARC2] = self.arc_ratio ** 2
        prm[K.P_ROUND2] = self.round_tol_taxels ** 2
        prm[K.P_TWO] = 2.0  # exponents read at run time (libm pow, as CPython's x ** 2)
        prm[K.P_THREE] = 3.0
        tabs = g.kernel_tables(self)
        prm[K.P_NLUT], prm[K.P_TL3], prm[K.P_NCNT], prm[K.P_TB], prm[K.P_TREG] = g._k_layout
        g.counts_kernel_ok(K, tabs, prm)
        self._kprm = prm
        return prm

    def _features_py(self, V: NDArray, fault: str | None, time_s: float, sequence: int) -> TactileFeatures:
        """The Python reference of :meth:`_features` (numpy and scalars)."""
        g = self.geometry
        Sa = V.T @ g.B
        S = Sa.tolist()  # [pressure row, mask row, saturated row]
        sp, sm = S[0], S[1]
        n_sat = int(round(S[2][_C1]))
        p = V[:, 0]
        pressure = p.reshape(g.shape)
        m00 = sp[_C1]
        n_act = int(round(sm[_C1]))
        pmax = float(p[p.argmax()]) if m00 > 0.0 else 0.0
        total_force = m00 * g.area
        intentional = pmax >= self.max_threshold_pa and m00 >= self.sum_threshold_pa
        if n_act < self.min_active_taxels or m00 <= 0.0 or not intentional:
            return self._no_contact(pressure, fault, time_s, sequence, total_force, pmax, n_act, n_sat)

        # eqs. 1-3: raw moments and centre of gravity (the CoP)
        xc = sp[_CX] / m00
        yc = sp[_CY] / m00
        # eqs. 5-7 expanded: μ20 = m20 − m00·xc², μ02 = m02 − m00·yc², μ11 = m11 − m00·xc·yc
        mu20 = max(sp[_CXX] - m00 * xc * xc, 0.0)
        mu02 = max(sp[_CYY] - m00 * yc * yc, 0.0)
        mu11 = sp[_CXY] - m00 * xc * yc
        den = mu20 + mu02
        # eq. 8: ε = ((μ20 − μ02)² + 4 μ11²) / (μ20 + μ02)²; 0 for a single-taxel contact
        den2 = den * den
        if den > 1e-30 * m00 and den2 > 0.0:
            ecc = ((mu20 - mu02) ** 2 + 4.0 * mu11 * mu11) / den2
            ecc = min(max(ecc, 0.0), 1.0)
        else:
            ecc = 0.0
        # eq. 9: θ = ½ atan(2μ11 / (μ20 − μ02)); atan2 picks the major axis' quadrant, so θ is
        # the principal axis angle in (−π/2, π/2] (equal to eq. 9 where μ20 > μ02).
        theta = 0.5 * math.atan2(2.0 * mu11, mu20 - mu02)
        if theta <= -math.pi / 2.0:
            theta += math.pi
        # eq. 11: q2 = sqrt(y_p² − |y_c − y_p|²) with y_p the pad half-width and y_c counted from
        # the pad's edge; here y_c is counted from the pad centre, so |y_c − y_p| → |y_c|.
        h = self.pad_half_width_m
        q2 = math.sqrt(h * h - yc * yc) if abs(yc) < h else 0.0

        # CoC: centroid of the binarised image; PCA of the binary region
        n = sm[_C1]
        cx = sm[_CX] / n
        cy = sm[_CY] / n
        a = max(sm[_CXX] / n - cx * cx, 0.0)
        c = max(sm[_CYY] / n - cy * cy, 0.0)
        b = sm[_CXY] / n - cx * cy
        half_tr = 0.5 * (a + c)
        rad = math.sqrt(0.25 * (a - c) ** 2 + b * b)
        lam1 = half_tr + rad
        lam2 = max(half_tr - rad, 0.0)
        dzx, dzy = xc - cx, yc - cy

        regions = Sa[1, _CREG:_CREG + 9] > 0.5
        sides = (sm[_CSIDE] > 0.5, sm[_CSIDE + 1] > 0.5, sm[_CSIDE + 2] > 0.5, sm[_CSIDE + 3] > 0.5)
        n_sides = sides[0] + sides[1] + sides[2] + sides[3]
        frac = n_act / g.n

        sigma = max(self._sigma_single / math.sqrt(n_act), self.sigma_floor_m)

        # --- contact type -----------------------------------------------------------------
        edges: list[BoundaryEdge] | None = None
        edge_pt: tuple[float, float] | None = None
        edge_dir: tuple[float, float] | None = None
        corner: tuple[float, float] | None = None
        surf_n: NDArray | None = None
        # shape of the imprint from the pressure-weighted covariance (eqs. 5-7 / m00) less the
        # foam's point spread: width and length of a uniform band with those variances
        pa, pb, pc = mu20 / m00, mu11 / m00, mu02 / m00
        prad = math.sqrt(0.25 * (pa - pc) ** 2 + pb * pb)
        plam1 = 0.5 * (pa + pc) + prad
        plam2 = max(0.5 * (pa + pc) - prad, 0.0)
        width = math.sqrt(12.0 * max(plam2 - self._psf_var, 0.0))
        length = math.sqrt(12.0 * max(plam1 - self._psf_var, 0.0))
        elongated = length >= self._min_length_m and width * width <= self.edge_ratio * length * length
        side_mean = [sp[_CSIDE + k] / sm[_CSIDE + k] if sides[k] else 0.0 for k in range(4)]
        thin = elongated and width <= self._edge_max_width_m and not self._along_side(
            side_mean, pmax, theta, cx, cy, lam2)
        if frac >= self.surface_fraction:
            ctype = ContactType.SURFACE
        elif thin:
            ctype = ContactType.EDGE
            edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))
        elif n_sides == 0:
            if elongated:
                ctype = ContactType.EDGE
                edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))
            else:
                ctype = ContactType.POINT
        else:
            overshoot = self.edge_overshoot_m(pmax)
            geo: list[tuple[float, ...]] = []
            edges = self._boundary_edges(p > 0.0, overshoot, geo)
            # equivalent radius of the region, less the overshoot of the binary outline
            r_eq = math.sqrt(n_act * g.area / math.pi) - overshoot + 0.5 * g.pitch
            small = r_eq <= self.point_max_radius_m and not elongated
            corner_info = e = None
            if not self._round_outline(edges, geo):
                corner_info = self._find_corner(edges, geo)
                if corner_info is None and not small:
                    e = self._edge_of(edges)
            if corner_info is None and (small or (e is None and not elongated)):
                ctype = ContactType.POINT
            elif corner_info is not None:
                ctype = ContactType.CORNER
                corner, e = corner_info
                edge_pt, edge_dir, surf_n = tuple(e.point_m), tuple(e.direction), e.surface_normal.copy()
            elif e is not None:
                ctype = ContactType.EDGE
                edge_pt, edge_dir, surf_n = tuple(e.point_m), tuple(e.direction), e.surface_normal.copy()
            else:
                ctype = ContactType.EDGE
                edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))

        edge_partial = False
        edge_angle = None
        if edge_dir is not None:
            edge_angle = math.atan2(edge_dir[1], edge_dir[0])
            edge_partial = n_sides <= 1

        cop = np.array((xc, yc))
        return TactileFeatures(
            in_contact=True,
            contact_type=ctype,
            contact_position_m=cop,
            position_sigma_m=sigma,
            total_force_n=total_force,
            theta_rad=theta,
            eccentricity=ecc,
            q2=q2,
            regions=regions,
            coc_m=np.array((cx, cy)),
            cop_m=cop.copy(),
            zmp=np.array((dzx, dzy)),
            eigenvalues=np.array((lam1, lam2)),
            pressure_eigenvalues=np.array((plam1, plam2)),
            edge_point_m=np.array(edge_pt) if edge_pt is not None else None,
            edge_direction=np.array(edge_dir) if edge_dir is not None else None,
            fault=fault,
            q2_norm=q2 / h if h > 0.0 else 0.0,
            zmp_moment_nm=np.array((-total_force * dzy, total_force * dzx)),
            central_moments=(mu20 / m00, mu11 / m00, mu02 / m00),
            edge_angle_rad=edge_angle,
            edge_partial=edge_partial,
            corner_m=np.array(corner) if corner is not None else None,
            edge_surface_normal=surf_n,
            n_active=n_act,
            active_fraction=frac,
            max_pressure_pa=pmax,
            saturated_taxels=n_sat,
            sides=sides,
            time_s=float(time_s),
            sequence=int(sequence),
            pressure_pa=pressure,
            _perception=self,
            _edges=edges,
        )

    def _along_side(self, side_mean: list[float], pmax: float, theta: float, cx: float, cy: float,
                    lam2: float) -> bool:
        """A band lying along a side of the active area: parallel to it within 15°, its CoC
        within half its width plus half a pitch of it, and pressed nearly as hard on that
        side as anywhere (mean active pressure there ≥ 0.7 × the maximum; a line passing near
        the side reaches it with the flank of the foam's spread only). That is a pressed
        surface whose edge is the band's far boundary, not a line imprint."""
        g = self.geometry
        reach = math.sqrt(3.0 * lam2) + 0.5 * g.pitch
        s, c = abs(math.sin(theta)), abs(math.cos(theta))
        lim = 0.2588  # sin 15°
        x0, y0 = g.offset
        hx, hy = g.shape[1] * g.pitch / 2.0, g.shape[0] * g.pitch / 2.0
        half = 0.7 * pmax
        if s < lim:  # along x: the ±y sides
            if side_mean[2] >= half and cy - (y0 - hy) <= reach:
                return True
            if side_mean[3] >= half and (y0 + hy) - cy <= reach:
                return True
        if c < lim:  # along y: the ±x sides
            if side_mean[0] >= half and cx - (x0 - hx) <= reach:
                return True
            if side_mean[1] >= half and (x0 + hx) - cx <= reach:
                return True
        return False

    def _no_contact(self, pressure: NDArray, fault: str | None, time_s: float, sequence: int,
                    total_force: float, pmax: float, n_act: int, n_sat: int) -> TactileFeatures:
        z = np.zeros(2)
        return TactileFeatures(
            in_contact=False,
            contact_type=ContactType.NONE,
            contact_position_m=z,
            position_sigma_m=self.sigma_no_contact_m,
            total_force_n=total_force,
            theta_rad=0.0,
            eccentricity=0.0,
            q2=0.0,
            regions=np.zeros(9, dtype=bool),
            coc_m=z.copy(),
            cop_m=z.copy(),
            zmp=z.copy(),
            eigenvalues=z.copy(),
            edge_point_m=None,
            edge_direction=None,
            fault=fault,
            n_active=n_act,
            active_fraction=n_act / self.geometry.n,
            max_pressure_pa=pmax,
            saturated_taxels=n_sat,
            time_s=float(time_s),
            sequence=int(sequence),
            pressure_pa=pressure,
            _perception=self,
            _edges=[],
        )

    # --- boundary edges (seed 000) -------------------------------------------------------

    def _split_bent(self, idx_o: NDArray, rows: NDArray, starts: list[int], sizes: list[int],
                    Pl: list[list[float]], fits: list[tuple[float, ...]]
                    ) -> tuple[list[int], list[int], list[list[float]], list[tuple[float, ...]]] | None:
        """Split bent edges that are two straight edges meeting at a corner whose corner
        taxels bridged the normal-angle gap.

        An edge is bent when it has at least ``2 · min_edge_taxels`` taxels and is not
        straight. Along a convex outline the taxels' normal-angle order is the contour order,
        up to staircase noise; their order of projection on the edge's principal axis is too,
        for a bend below 90°. In either order (the first that works; ``idx_o`` and ``rows``,
        the taxels and their power-sum rows, are reordered in place) a corner is a split point
        of the sequence: the split minimising the summed squared line residuals (all split
        points at once) is taken when both parts are straight, at least
        ``corner_min_angle_deg`` apart, and a circle does not fit the taxels about as well: an
        arc's two halves are straight too at this resolution, so the split needs the circle's
        rms residual to exceed ``arc_ratio`` × the two lines' rms residual. One split per
        edge: an edge bent twice stays one (curved) edge.

        Returns the new (starts, sizes, power sums, line fits) of the edges, or ``None`` when
        no edge was split. The power sums are exact (taxel coordinates are multiples of ½,
        normals small integers), so the sums of all split parts at once, one product with a
        0/1 matrix (:meth:`_split_weights`), equal direct sums.
        """
        g = self.geometry
        tol2 = self.straight_tol_taxels ** 2
        mn = self.min_edge_taxels
        cos_max = math.cos(self.corner_min_angle_rad)
        arc2 = self.arc_ratio ** 2
        out_st: list[int] = []
        out_sz: list[int] = []
        out_P: list[list[float]] = []
        out_f: list[tuple[float, ...]] = []
        split_any = False
        for s0, sz, P, f in zip(starts, sizes, Pl, fits):
            if sz < 2 * mn or not f[8] > tol2:
                out_st.append(s0)
                out_sz.append(sz)
                out_P.append(P)
                out_f.append(f)
                continue
            seg0 = idx_o[s0:s0 + sz]
            found = None
            for attempt in range(2):
                if attempt == 0:
                    perm = None
                    R = rows[s0:s0 + sz]
                else:
                    d = g.uv.take(seg0, axis=0) - (P[1] / sz, P[2] / sz)  # about the mean
                    _, V = np.linalg.eigh(d.T @ d)
                    perm = np.argsort(d @ V[:, 1], kind="stable")
                    R = rows[s0:s0 + sz].take(perm, axis=0)
                Z = self._split_weights(sz) @ R  # power sums of the first t taxels, then the rest
                j, la, lb, cost = _best_split(Z, sz - 2 * mn + 1)
                if la <= tol2 and lb <= tol2:
                    PA, PB = Z[j].tolist(), Z[sz - 2 * mn + 1 + j].tolist()
                    if _directions_cos(PA, PB, cos_max) <= cos_max:
                        found = (j + mn, perm, cost, PA, PB)
                        break
            if found is not None:
                fit_c = _line_fit(P)
                circle = _kasa(P, fit_c[1], fit_c[2], fit_c[3], fit_c[4], fit_c[5])
                # no split when a circle fits about as well (an arc); never for r = inf
                if math.isfinite(circle[0]) and self._circle_sq_le(seg0, circle, arc2 * found[2], True):
                    found = None
            if found is None:
                out_st.append(s0)
                out_sz.append(sz)
                out_P.append(P)
                out_f.append(f)
                continue
            tj, perm, _, PA, PB = found
            if perm is not None:
                idx_o[s0:s0 + sz] = seg0.take(perm)
                rows[s0:s0 + sz] = rows[s0:s0 + sz].take(perm, axis=0)
            out_st.extend((s0, s0 + tj))  # both parts are straight
            out_sz.extend((tj, sz - tj))
            out_P.extend((PA, PB))
            out_f.extend((_line_fit(PA), _line_fit(PB)))
            split_any = True
        if not split_any:
            return None
        return out_st, out_sz, out_P, out_f

    def _split_weights(self, sz: int) -> NDArray:
        """(2m, sz) 0/1 matrix for an edge of ``sz`` taxels and its m = sz − 2·min_edge_taxels
        + 1 split points t: row i selects the first t = min_edge_taxels + i taxels, row m + i
        the rest (cached per size)."""
        W = self._split_w.get(sz)
        if W is None:
            mn = self.min_edge_taxels
            t = np.arange(mn, sz - mn + 1)[:, None]
            first = (np.arange(sz)[None, :] < t).astype(float)
            W = np.ascontiguousarray(np.vstack([first, 1.0 - first]))
            self._split_w[sz] = W
        return W

    def _circle_sq_le(self, pix: NDArray, circle: tuple[float, float, float], bound: float,
                      mean_form: bool = False) -> bool:
        """Σ (|taxel − centre| − r)² over the taxels ``pix`` of the circle (r, centre u, v)
        (finite r) is at most ``bound``; with ``mean_form`` the sum is read as (Σ/k)·k.

        Up to 24 taxels the sum is taken in Python scalars (numpy's per-call overhead
        dominates there); within a bound of that sum's possible difference from numpy's
        (hypot and summation order: a few ulp of the coordinates per taxel) the decision is
        left to the vectorised sum, so the answer is always numpy's."""
        r, uc, vc = circle
        k = pix.size
        if k <= 24:
            g = self.geometry
            ul, vl = g.u_list, g.v_list
            acc = 0.0
            for i in pix.tolist():
                d = math.hypot(ul[i] - uc, vl[i] - vc) - r
                acc += d * d
            delta = 1e-15 * (r + abs(uc) + abs(vc) + g.n)  # per-taxel error of d, generous
            margin = 2.0 * delta * math.sqrt(k * acc) + k * delta * delta + 1e-9 * max(acc, abs(bound))
            if abs(acc - bound) > margin:
                return acc <= bound
        d = np.hypot.reduce(self.geometry.uv.take(pix, axis=0) - (uc, vc), axis=1) - r
        sq = float(d @ d)
        return (sq / k) * k <= bound if mean_form else sq <= bound

    def _circle_rms2(self, pix: NDArray, s: list[float] | None = None) -> float:
        """Mean squared distance of the taxels from their (Kasa) circle, taxels²; ``s`` their
        power sums if known."""
        g = self.geometry
        if s is None:
            s = g.poly.take(pix, axis=0).sum(axis=0).tolist()
        fit = _line_fit(s)
        r, uc, vc = _kasa(s, fit[1], fit[2], fit[3], fit[4], fit[5])
        if not math.isfinite(r):
            return math.inf
        d = np.hypot.reduce(g.uv.take(pix, axis=0) - (uc, vc), axis=1) - r
        return float(d @ d) / d.size

    def _on_circle(self, pix: NDArray, s: list[float] | None = None) -> bool:
        """The taxels lie on a circle no larger than ``2 · point_max_radius_m`` (rms within
        ``round_tol_taxels``); ``s`` their power sums if known."""
        g = self.geometry
        if s is None:
            s = g.poly.take(pix, axis=0).sum(axis=0).tolist()
        fit = _line_fit(s)
        circle = _kasa(s, fit[1], fit[2], fit[3], fit[4], fit[5])
        if not (circle[0] * g.pitch <= 2.0 * self.point_max_radius_m):  # also inf: a straight line
            return False
        return self._circle_sq_le(pix, circle, self.round_tol_taxels ** 2 * pix.size)

    def edge_overshoot_m(self, plateau_pa: float | None) -> float:
        """How far the binary region overshoots a pressure step of ``plateau_pa`` (see
        :class:`BoundaryEdge`), in metres; 0 without a plateau pressure."""
        g = self.geometry
        if plateau_pa is None or not (plateau_pa > 2.0 * self._p_threshold_pa):
            return 0.0
        ratio = self._p_threshold_pa / plateau_pa
        if self.spec.psf_sigma_m <= 0.0:
            return g.pitch * max(0.5 - ratio, 0.0)
        sigma = math.sqrt(self.spec.psf_sigma_m ** 2 + g.pitch ** 2 / 12.0)
        return sigma * math.sqrt(2.0) * float(erfcinv(2.0 * ratio))

    def boundary_edges(self, mask: NDArray, plateau_pa: float | None = None) -> list[BoundaryEdge]:
        """Edges of the boundary of a binary contact mask (rows, cols), seed 000 IV-A.

        ``plateau_pa`` (the pressure inside the region, e.g. the frame's maximum) lets the
        edge lines be corrected for the overshoot of the binary region (:class:`BoundaryEdge`).
        """
        m = np.asarray(mask, dtype=bool)
        self._check_shape(m, "mask")
        overshoot = self.edge_overshoot_m(plateau_pa)
        m = np.ascontiguousarray(m.reshape(-1))
        if not m.flags.writeable:  # one kernel specialisation
            m = m.copy()
        K = _kernels()
        if K is not None:
            prm = self._kprm
            if prm is None:
                prm = self._kernel_params()
            out, rc = K.mask_edges(m.view(np.uint8), self.geometry.kernel_tables(self), prm, overshoot)
            if out[0] != K.FALLBACK:
                return _edges_from_packed(out, out.tolist(), rc, self.curvature_unit_m)
        return self._boundary_edges(m, overshoot)

    def _boundary_edges(self, m: NDArray, overshoot_m: float,
                        geo: list[tuple[float, ...]] | None = None) -> list[BoundaryEdge]:
        """:meth:`boundary_edges` of a flat bool mask (n,), the overshoot known; ``geo``, if
        given, receives per edge the plain floats (start, direction, point, surface normal),
        its power sums and its taxels' flat indices.

        Each taxel's 3×3 neighbourhood is coded in 9 bits (one gather, one small integer
        product); per-code tables tell whether it is a boundary taxel with an outward normal,
        and give the normal (Sobel weights) and its angle, so no neighbour arithmetic is left
        per frame. The k boundary taxels get one row each of power sums (1, u, v, …, v³, and
        the normal), summed per edge in one call; fits and extents use Python scalars, where a
        handful of values does not pay numpy's per-call overhead.
        """
        g = self.geometry
        e_t = overshoot_m / g.pitch
        shift = min(max(0.5 - e_t, -1.0), 0.5)  # taxels, along the outward normal
        code = g.code_w @ m.view(np.uint8).take(g.nb9)  # (n,) 3x3 neighbourhood codes
        idx = g.code_sel.take(code).nonzero()[0]  # boundary taxels with an outward normal
        k = idx.size
        if k < self.min_edge_taxels:
            return []
        c = code.take(idx)
        ang = g.code_ang.take(c)
        order = ang.argsort(kind="stable")
        al = ang.take(order).tolist()
        gaps = [y - x for x, y in zip(al, al[1:])]  # gap t: sorted taxel t → t + 1 (Python:
        gaps.append(al[0] + TWO_PI - al[-1])  # k is tens; the last: round to the first)
        gmax = max(gaps)
        big = gaps.index(gmax)  # the largest gap (first of equals)
        thr = self.normal_gap_rad
        closed = gmax <= thr
        start = (big + 1) % k  # begin after the largest gap so no edge wraps round ±π
        if closed:
            starts = [0]
        else:  # a gap above the threshold starts an edge, counted from ``start``
            starts = sorted([(t + 1 - start) % k for t, gap in enumerate(gaps) if gap > thr])
        if start:
            order = np.concatenate((order[start:], order[:start]))
        idx_o = idx.take(order)
        # per taxel: [1, u, v, uu, uv, vv, uuu, uuv, uvv, vvv, normal u, normal v]
        rows = g.poly12.take(idx_o, axis=0)
        rows += g.code_N12.take(c.take(order), axis=0)
        sizes = [b - s for s, b in zip(starts, starts[1:] + [k])]
        Pl = np.add.reduceat(rows, starts, axis=0).tolist()  # power sums per edge
        fits = [_line_fit(s) for s in Pl]  # closed form, scalars; canonical direction
        mn = self.min_edge_taxels
        if not closed:
            mn2, tol2 = 2 * mn, self.straight_tol_taxels ** 2
            for sz, f in zip(sizes, fits):
                if sz >= mn2 and f[8] > tol2:  # a bent edge: maybe two meeting at a corner
                    split = self._split_bent(idx_o, rows, starts, sizes, Pl, fits)
                    if split is not None:
                        starts, sizes, Pl, fits = split
                    break
        if max(sizes) < mn:
            return []
        io = idx_o.tolist()
        ul, vl = g.u_list, g.v_list
        x0, y0 = g.offset
        pitch = g.pitch
        tol = self.straight_tol_taxels
        out: list[BoundaryEdge] = []
        for s0, sz, P, fit in zip(starts, sizes, Pl, fits):
            if sz < mn:
                continue
            n, cu, cv, suu, suv, svv, du, dv, lmin = fit
            seg = io[s0:s0 + sz]
            ts = [(ul[i] - cu) * du + (vl[i] - cv) * dv for i in seg]
            t0, t1 = min(ts), max(ts)
            pu, pv = -dv, du  # left of the direction
            s_left = P[10] * pu + P[11] * pv  # the summed outward normal of the taxels
            out_u, out_v = (pu, pv) if s_left > 0 else (-pu, -pv)  # outward, ⟂ to the edge
            # the true edge: pitch/2 − e beyond the boundary taxel centres (see BoundaryEdge)
            ou, ov = cu + shift * out_u, cv + shift * out_v
            rms = math.sqrt(lmin)
            straight = (rms <= tol) and not closed
            radius = math.inf
            curv = 0.0
            if not straight:
                r_t, ccu, ccv = _kasa(P, cu, cv, suu, suv, svv)
                if math.isfinite(r_t) and r_t > 0.0:
                    radius = r_t * pitch
                    # convex when the circle centre lies on the surface side of the edge
                    side = (ccu - cu) * (-out_u) + (ccv - cv) * (-out_v)
                    curv = (1.0 if side > 0 or closed else -1.0) / radius
                elif not closed:
                    straight = True
            px, py = x0 + ou * pitch, y0 + ov * pitch
            sx, sy = x0 + (ou + t0 * du) * pitch, y0 + (ov + t0 * dv) * pitch
            if geo is not None:
                geo.append((sx, sy, du, dv, px, py, -out_u, -out_v, P, idx_o[s0:s0 + sz]))
            out.append(BoundaryEdge(
                np.array((px, py)),  # point_m
                np.array((du, dv)),  # direction
                math.atan2(dv, du),  # angle_rad
                np.array((sx, sy)),  # start_m
                np.array((x0 + (ou + t1 * du) * pitch, y0 + (ov + t1 * dv) * pitch)),  # end_m
                (t1 - t0) * pitch,  # length_m
                np.array((-out_u, -out_v)),  # surface_normal
                "right" if s_left > 0 else "left",  # surface_side
                straight,
                radius,
                curv,
                (0,) if straight else curvature_classes(radius, self.curvature_unit_m),
                rms * pitch,  # rms_residual_m
                int(n),  # n_taxels
                closed,
                g.rc.take(idx_o[s0:s0 + sz], axis=0),  # taxels
            ))
        return out

    def _round_outline(self, edges: list[BoundaryEdge], geo: list[tuple] | None = None) -> bool:
        """Three or more boundary edges whose taxels (image borders excluded) lie on one
        circle of a radius below ``2 · point_max_radius_m``: the facets of a round contact's
        digitised outline (maybe cut by the pad border), not a polygon's edges. ``geo``: the
        edges' entries from :meth:`_boundary_edges` (taxel indices, power sums), if known."""
        if len(edges) < 3 and not (len(edges) == 1 and edges[0].closed):
            return False
        if geo is not None:
            if sum(e.n_taxels for e in edges) < 5:
                return False
            # the power sums are exact, so summing the edges' equals summing their taxels'
            return self._on_circle(np.concatenate([x[9] for x in geo]), list(map(sum, zip(*[x[8] for x in geo]))))
        g = self.geometry
        rc = np.concatenate([e.taxels for e in edges])
        if rc.shape[0] < 5:
            return False
        return self._on_circle(rc[:, 0] * g.shape[1] + rc[:, 1])

    def _edge_of(self, edges: list[BoundaryEdge]) -> BoundaryEdge | None:
        """The boundary edge that makes an EDGE contact: straight and at least
        ``min_edge_length_taxels`` long, or curved with a radius above
        ``2 · point_max_radius_m``; the longest (straight first)."""
        g = self.geometry
        lmin = (self.min_edge_length_taxels - 1.0) * g.pitch - 1e-9  # cells span one pitch more
        cands = [e for e in edges if not e.closed and e.length_m >= lmin
                 and (e.straight or e.radius_m > 2.0 * self.point_max_radius_m)]
        if not cands:
            return None
        return max(cands, key=lambda e: (e.straight, e.length_m, e.n_taxels))

    def _find_corner(self, edges: list[BoundaryEdge], geo: list[tuple[float, ...]] | None = None
                     ) -> tuple[tuple[float, float], BoundaryEdge] | None:
        """Vertex of two straight, non-parallel boundary edges meeting on the pad (seed 000).

        The two edges must intersect within ``tol`` taxels of the active area and of both
        edges' extents, and the corner must be convex (each edge lies on the surface side of
        the other): "concave corners will not produce corner features because of the planar
        surface of the sensor" (seed 000). Of several candidates, the pair with the most
        boundary taxels wins; the returned edge is the longer of the pair. ``geo``: the
        edges' (start, direction, point, surface normal) as plain floats, if known.
        """
        g = self.geometry
        lmin = (self.min_edge_length_taxels - 1.0) * g.pitch - 1e-9  # cells span one pitch more
        sel = [i for i, e in enumerate(edges) if e.straight and not e.closed and e.length_m >= lmin]
        if len(sel) < 2:
            return None
        straight = [edges[i] for i in sel]
        R, C = g.shape
        tol = 1.5 * g.pitch
        sin_min = math.sin(self.corner_min_angle_rad)
        best = None
        # plain floats: (start, direction, point, surface normal) per edge
        if geo is None:
            geo = [(*e.start_m.tolist(), *e.direction.tolist(), *e.point_m.tolist(), *e.surface_normal.tolist())
                   for e in straight]
        else:
            geo = [geo[i][:8] for i in sel]
        hx, hy = C * g.pitch / 2.0 + tol, R * g.pitch / 2.0 + tol
        for ia in range(len(straight)):
            ea = straight[ia]
            sax, say, dax, day, pax, pay, nax, nay = geo[ia]
            for ib in range(ia + 1, len(straight)):
                eb = straight[ib]
                sbx, sby, dbx, dby, pbx, pby, nbx, nby = geo[ib]
                cross = dax * dby - day * dbx
                if abs(cross) < sin_min:
                    continue
                wx, wy = sbx - sax, sby - say  # ea.start + s·da = eb.start + r·db
                s = (wx * dby - wy * dbx) / cross
                r = (wx * day - wy * dax) / cross
                # near the vertex of a wedge of angle α the region is too thin to show both
                # edges for about 1/tan(α/2) taxels: allow for that beyond the edges' extents
                alpha = math.asin(min(abs(cross), 1.0))
                reach = tol + g.pitch / math.tan(alpha / 2.0)
                if not (-reach <= s <= ea.length_m + reach and -reach <= r <= eb.length_m + reach):
                    continue
                vx, vy = sax + s * dax, say + s * day
                if abs(vx - g.offset[0]) > hx or abs(vy - g.offset[1]) > hy:
                    continue
                if (pbx - vx) * nax + (pby - vy) * nay <= 0.0:
                    continue
                if (pax - vx) * nbx + (pay - vy) * nby <= 0.0:
                    continue
                score = ea.n_taxels + eb.n_taxels
                if best is None or score > best[0]:
                    main = ea if ea.length_m >= eb.length_m else eb
                    best = (score, (vx, vy), main)
        if best is None:
            return None
        return best[1], best[2]


_FEATURE_FIELDS = (
    "in_contact", "contact_type", "contact_position_m", "position_sigma_m", "total_force_n", "theta_rad",
    "eccentricity", "q2", "regions", "coc_m", "cop_m", "zmp", "eigenvalues", "edge_point_m", "edge_direction",
    "fault", "q2_norm", "zmp_moment_nm", "central_moments", "pressure_eigenvalues", "edge_angle_rad",
    "edge_partial", "corner_m", "edge_surface_normal", "n_active", "active_fraction", "max_pressure_pa",
    "saturated_taxels", "sides", "time_s", "sequence", "pressure_pa", "_perception", "_edges", "_packed")
_CONTACT_TYPES = (ContactType.NONE, ContactType.POINT, ContactType.EDGE, ContactType.CORNER, ContactType.SURFACE)
_KERNELS: Any = None  # the kernel module once imported; False: not available or disabled
_INT64 = np.dtype(np.int64)


def _kernels() -> Any:
    """The numba kernels (:mod:`explore.haptic._tactile_kernels`), imported on first use, or
    ``None`` without numba or with ``EXPLORE_TACTILE_JIT=0`` (then the Python reference runs)."""
    global _KERNELS
    if _KERNELS is None:
        import os

        if os.environ.get("EXPLORE_TACTILE_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
            _KERNELS = False
        else:
            try:
                from explore.haptic import _tactile_kernels
            except ImportError:  # numba missing: the Python path
                _KERNELS = False
            else:
                _check_kernel_layout(_tactile_kernels)
                _KERNELS = _tactile_kernels
    return _KERNELS or None


def _check_kernel_layout(K: Any) -> None:
    """The output layout the result builders read by number, and the result's field order
    (:meth:`TactilePerception._from_kernel` passes the fields by position)."""
    frame = (K.F_FORCE, K.F_PMAX, K.F_NACT, K.F_NSAT, K.F_COP, K.F_COP2, K.F_COC, K.F_ZMP, K.F_EIG, K.F_PEIG,
             K.F_EPT, K.F_EDIR, K.F_CORNER, K.F_SURFN, K.F_ZMPM, K.F_SIGMA, K.F_THETA, K.F_ECC, K.F_Q2, K.F_Q2N,
             K.F_CM, K.F_EANG, K.F_EPART, K.F_FRAC, K.F_CTYPE, K.F_HAS_EDGE, K.F_HAS_CORNER, K.F_HAS_SURFN,
             K.F_SIDES, K.F_NEDGES, K.F_IMG, K.F_REG, K.F_EDGES)
    edge = (K.E_PT, K.E_DIR, K.E_START, K.E_END, K.E_SURFN, K.E_ANG, K.E_LEN, K.E_RIGHT, K.E_STRAIGHT,
            K.E_RADIUS, K.E_CURV, K.E_RMS, K.E_N, K.E_CLOSED, K.E_S0, K.E_SZ, K.EW)
    if (frame != (1, 2, 3, 4, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 28, 29, 30, 31, 32, 35, 36, 37, 38,
                  39, 40, 41, 42, 46, 47, 48, 57)
            or edge != (0, 2, 4, 6, 8, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21)
            or (K.NO_CONTACT, K.CONTACT, K.FALLBACK) != (0, 1, 2)
            or tuple(TactileFeatures.__dataclass_fields__) != _FEATURE_FIELDS):
        raise RuntimeError("explore.haptic._tactile_kernels: output layout out of step with tactile.py")


def _edges_from_packed(out: NDArray, o: list[float], rc: NDArray, unit_m: float) -> list[BoundaryEdge]:
    """The :class:`BoundaryEdge` objects of a kernel's output (``o`` = ``out.tolist()``):
    array fields are views of ``out`` (each its own slice), ``taxels`` of ``rc``."""
    b = 57  # _tactile_kernels.F_EDGES; EW = 21 values per edge
    edges = []
    for _ in range(int(o[46])):
        straight = o[b + 13] != 0.0
        radius = o[b + 14]
        s0 = int(o[b + 19])
        edges.append(BoundaryEdge(
            out[b:b + 2], out[b + 2:b + 4], o[b + 10], out[b + 4:b + 6], out[b + 6:b + 8], o[b + 11],
            out[b + 8:b + 10], "right" if o[b + 12] != 0.0 else "left", straight, radius, o[b + 15],
            (0,) if straight else curvature_classes(radius, unit_m), o[b + 16], int(o[b + 17]),
            o[b + 18] != 0.0, rc[s0:s0 + int(o[b + 20])]))
        b += 21
    return edges


def _canonical(du: float, dv: float) -> tuple[float, float]:
    """Direction with angle in (−π/2, π/2]."""
    if du < 0.0 or (du == 0.0 and dv < 0.0):
        return (-du, -dv)
    return (du, dv)




def _line_fit(s: list[float]) -> tuple[float, ...]:
    """(n, mean u, mean v, var u, cov uv, var v, direction u, direction v, residual
    variance) of power sums [n, Σu, Σv, Σuu, Σuv, Σvv, ...]; direction canonical."""
    n = s[0]
    cu, cv = s[1] / n, s[2] / n
    suu = s[3] / n - cu * cu
    suv = s[4] / n - cu * cv
    svv = s[5] / n - cv * cv
    phi = 0.5 * math.atan2(2.0 * suv, suu - svv)
    du, dv = _canonical(math.cos(phi), math.sin(phi))
    rad = math.sqrt(0.25 * (suu - svv) ** 2 + suv * suv)
    lmin = max(0.5 * (suu + svv) - rad, 0.0)
    return (n, cu, cv, suu, suv, svv, du, dv, lmin)


# _best_split, vectorised: the second moments (a, b, c) = (Σuu/n − ū², Σuv/n − ū·v̄, Σvv/n − v̄²)
# from the means (ū, v̄, Σuu/n, Σuv/n, Σvv/n), then (h, b, t) = ((a − c)/2, b, (a + c)/2) in one
# product: its weights are 0 and ±½, so each entry takes one rounding, as the scalar expressions.
_MEAN_I0 = np.array([0, 0, 1])
_MEAN_I1 = np.array([0, 1, 1])
_HBT = np.array([[0.5, 0.0, 0.5], [0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]])


def _lmin_1(s: list[float]) -> float:
    """Residual variance about the best line (the smaller covariance eigenvalue) of power sums
    [n, Σu, Σv, Σuu, Σuv, Σvv, ...], in Python scalars; the same operations, so the same
    value to the bit, as the vectorised branch of :func:`_best_split`."""
    n = s[0]
    mu, mv = s[1] / n, s[2] / n
    a = s[3] / n - mu * mu
    b = s[4] / n - mu * mv
    c = s[5] / n - mv * mv
    h = 0.5 * (a - c)
    return max(0.5 * (a + c) - math.sqrt(h * h + b * b), 0.0)


def _best_split(Z: NDArray, nsp: int) -> tuple[int, float, float, float]:
    """The split point j minimising ``t·l_a + (n − t)·l_b`` over rows j (the first t taxels)
    and nsp + j (the rest) of the power sums Z, first of equals: (j, l_a, l_b, cost), with l
    the residual variance about the best line. A few split points take Python scalars (numpy's
    per-call overhead dominates there), more are vectorised; both give the same values."""
    if nsp <= 4:
        Zl = Z.tolist()
        best = None
        for j in range(nsp):
            za, zb = Zl[j], Zl[nsp + j]
            la, lb = _lmin_1(za), _lmin_1(zb)
            cost = za[0] * la + zb[0] * lb
            if best is None or cost < best[3]:
                best = (j, la, lb, cost)
        return best
    cnt = Z[:, :1]  # the taxel counts t and n − t
    M = Z[:, 1:6] / cnt  # means of u, v, uu, uv, vv
    H = (M[:, 2:] - M.take(_MEAN_I0, axis=1) * M.take(_MEAN_I1, axis=1)) @ _HBT
    hb = H[:, :2]
    lab = np.maximum(H[:, 2] - np.sqrt((hb * hb).sum(axis=1)), 0.0)
    cost = (cnt[:, 0] * lab).reshape(2, nsp).sum(axis=0)  # t·l_a + (n − t)·l_b, one rounding each
    j = int(cost.argmin())
    return j, float(lab[j]), float(lab[nsp + j]), float(cost[j])


def _directions_cos(sa: list[float], sb: list[float], near: float) -> float:
    """|cos| of the angle between the best lines through two sets of power sums
    [n, Σu, Σv, Σuu, Σuv, Σvv, ...]. In Python scalars; within 1e-12 of ``near`` (the
    threshold it is compared with) numpy's vectorised formula decides, whose last bit may
    differ (its arctan2 is not libm's)."""
    out = []
    for s in (sa, sb):
        n = s[0]
        mu, mv = s[1] / n, s[2] / n
        a = s[3] / n - mu * mu
        b = s[4] / n - mu * mv
        c = s[5] / n - mv * mv
        phi = 0.5 * math.atan2(b, 0.5 * (a - c))
        out.append((math.cos(phi), math.sin(phi)))
    (xa, ya), (xb, yb) = out
    cos_ab = abs(xa * xb + ya * yb)
    if abs(cos_ab - near) > 1e-12:
        return cos_ab
    S = np.array([sa[:6], sb[:6]])
    M = S[:, 1:6] / S[:, :1]
    a = M[:, 2] - M[:, 0] * M[:, 0]
    b = M[:, 3] - M[:, 0] * M[:, 1]
    c = M[:, 4] - M[:, 1] * M[:, 1]
    phi = 0.5 * np.arctan2(b, 0.5 * (a - c))
    D = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return abs(float(D[0] @ D[1]))


def _kasa(s: NDArray, cu: float, cv: float, suu: float, suv: float, svv: float) -> tuple[float, float, float]:
    """Algebraic (Kasa) circle fit from raw power sums; (radius, centre u, centre v), taxels.

    Minimises Σ (u² + v² + D u + E v + F)² in coordinates centred on the taxels' mean, which
    needs the centred moments up to third order, derived from the raw sums.
    """
    n = s[0]
    ex3 = s[6] / n
    ex2y = s[7] / n
    exy2 = s[8] / n
    ey3 = s[9] / n
    exx, exy, eyy = s[3] / n, s[4] / n, s[5] / n
    a, b = cu, cv
    u3 = ex3 - 3 * a * exx + 2 * a ** 3
    v3 = ey3 - 3 * b * eyy + 2 * b ** 3
    u2v = ex2y - b * exx - 2 * a * exy + 2 * a * a * b
    uv2 = exy2 - a * eyy - 2 * b * exy + 2 * a * b * b
    tu = u3 + uv2
    tv = u2v + v3
    det = suu * svv - suv * suv
    if det <= 1e-12 * max(suu * svv, 1e-30):
        return math.inf, 0.0, 0.0
    D = -(svv * tu - suv * tv) / det
    E = -(suu * tv - suv * tu) / det
    F = -(suu + svv)
    uc, vc = -D / 2.0, -E / 2.0
    r2 = uc * uc + vc * vc - F
    if r2 <= 0.0:
        return math.inf, 0.0, 0.0
    return math.sqrt(r2), cu + uc, cv + vc


# --------------------------------------------------------------------------------------
# Module-level API (cached perception per spec)
# --------------------------------------------------------------------------------------

_GEOMETRY_CACHE: dict[tuple[TactileSensorSpec, int | None], _Geometry] = {}
_PERCEPTION_BY_ID: dict[int, tuple[TactileSensorSpec, TactilePerception]] = {}
_CACHE_MAX = 32


def _geometry_for(spec: TactileSensorSpec, border_taxels: int | None) -> _Geometry:
    key = (spec, border_taxels)
    geo = _GEOMETRY_CACHE.get(key)
    if geo is None:
        if len(_GEOMETRY_CACHE) >= _CACHE_MAX:
            _GEOMETRY_CACHE.pop(next(iter(_GEOMETRY_CACHE)))
        geo = _Geometry(spec, border_taxels)
        _GEOMETRY_CACHE[key] = geo
    return geo


def perception_for(spec: TactileSensorSpec) -> TactilePerception:
    """The default :class:`TactilePerception` of a spec (cached; identity lookup first)."""
    hit = _PERCEPTION_BY_ID.get(id(spec))
    if hit is not None and hit[0] is spec:
        return hit[1]
    if len(_PERCEPTION_BY_ID) >= _CACHE_MAX:
        _PERCEPTION_BY_ID.pop(next(iter(_PERCEPTION_BY_ID)))
    tp = TactilePerception(spec)
    _PERCEPTION_BY_ID[id(spec)] = (spec, tp)  # holding spec keeps its id from being reused
    return tp


def calibrate(frame: TactileFrame, *, nan_policy: Literal["raise", "zero"] = "raise") -> FloatArray:
    """Pressure image (rows, cols) in Pa of a raw frame: characteristic curve + threshold.

    ``spec.counts_to_pressure`` inverts the sensor's characteristic curve (seed 003, 3.1.1);
    taxels below ``spec.threshold_counts`` read 0 Pa; counts beyond the ADC range are clipped
    (negative → 0, above the maximum → saturation pressure). A wrong shape raises
    :class:`~explore.errors.SensorError`; non-finite taxels raise it too unless
    ``nan_policy="zero"``, which reads them as 0 Pa.
    """
    return perception_for(frame.spec).calibrate(frame.counts, nan_policy=nan_policy)


def is_intentional(pressure: NDArray, spec: TactileSensorSpec, max_threshold_pa: float,
                   sum_threshold_pa: float) -> bool:
    """Seed 004's preprocessing: a frame whose maximum *or* sum of pressure is below the
    thresholds "is considered to be collected unintentionally" (False). Non-finite taxels
    count as 0 Pa; a wrong shape raises :class:`~explore.errors.SensorError`."""
    p = np.asarray(pressure, dtype=float)
    if p.shape != (spec.rows, spec.cols):
        raise SensorError(f"pressure image shape {p.shape} does not match sensor '{spec.name}' "
                          f"({spec.rows}, {spec.cols})")
    p = np.where(np.isfinite(p), p, 0.0)
    if not p.any():
        return False
    return bool(p.max() >= max_threshold_pa and p.sum() >= sum_threshold_pa)


def extract_features(frame: TactileFrame) -> TactileFeatures:
    """Features of one raw frame with the spec's default :class:`TactilePerception`."""
    return perception_for(frame.spec).process(frame)


def features_from_pressure(pressure: NDArray, spec: TactileSensorSpec) -> TactileFeatures:
    """Features of a calibrated pressure image (Pa) with the spec's default perception."""
    return perception_for(spec).features(pressure)


def boundary_edges(mask: NDArray, spec: TactileSensorSpec) -> list[BoundaryEdge]:
    """Seed-000 boundary edges of a binary contact mask (rows, cols)."""
    return perception_for(spec).boundary_edges(mask)


def truncated_side(features: TactileFeatures, spec: TactileSensorSpec) -> str | None:
    """``"+y"`` / ``"-y"`` when the imprint is cut off by that long side of the taxel array,
    else ``None``.

    A contact can only be seen on the active area: an edge under the outermost taxel row,
    under the blind pad border beyond it, or a face pressed by the pad's long border all
    leave an imprint on that row, with the centre of pressure pulled onto it. Such a centre
    is a bound (the object touches at or beyond the outermost row), not a position. Cut off:
    the imprint touches the outermost row on that side (``sides``, seed 003 Fig. 5's border
    band at its outer edge) and not the opposite one, and its CoP lies on that row, beyond
    the row's inner boundary (``(rows/2 − 1)·pitch`` from the array's centre line). An edge
    crossing the array obliquely touches a side with its end only and keeps its CoP inside;
    it is not cut off. The ±x sides (the ends along the edge) are not checked: there the
    edge runs on beyond the pad as a rule (:func:`skills.geometry.imprint_end` looks at them).
    """
    if not features.in_contact or spec.rows < 2:
        return None
    lo, hi = bool(features.sides[2]), bool(features.sides[3])
    if lo == hi:
        return None
    y = float(features.contact_position_m[1]) - float(spec.active_offset_m[1])
    inner = (spec.rows / 2.0 - 1.0) * spec.pitch_m
    if hi and y >= inner:
        return "+y"
    if lo and y <= -inner:
        return "-y"
    return None


def to_world(features: TactileFeatures, tool_pose: Pose, depth_m: float = 0.0) -> WorldContact:
    """The contact of ``features`` in the world, given ``tool_pose`` = T_world_tool.

    - position: the CoP ``(x, y, −depth_m)`` of the pad surface frame mapped to the world.
      ``depth_m`` is how far the object is pressed into the foam (0: on the undeformed
      surface; the foam indentation biases the point along the normal by at most the foam
      thickness);
    - normal: the object's surface normal at the contact, pointing **from the object towards
      the pad**: the pad surface frame's z points from the arm to the object, so a flush
      contact has the object normal ``−z_tool`` in the world, ``R_world_tool · (0, 0, −1)``.
      (A tactile image cannot tell the surface's tilt relative to the pad; below the critical
      angle the two are close, which is why the pad normal is the estimate.)
    - the edge line (if any) mapped likewise (point and unit direction).
    """
    R = tool_pose.R
    p = np.array([features.contact_position_m[0], features.contact_position_m[1], -float(depth_m)])
    position = tool_pose.transform_point(p)
    normal = -R[:, 2]
    ep = ed = None
    if features.edge_point_m is not None and features.edge_direction is not None:
        ep = tool_pose.transform_point(np.array([features.edge_point_m[0], features.edge_point_m[1], -float(depth_m)]))
        ed = R @ np.array([features.edge_direction[0], features.edge_direction[1], 0.0])
    return WorldContact(position=position, normal=normal, sigma_m=float(features.position_sigma_m),
                        edge_point=ep, edge_direction=ed)
