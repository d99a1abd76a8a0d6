"""What tactile perception reports: the contact type, the boundary edges and the features of
one frame in the pad frame (:class:`TactileFeatures`), and a contact mapped to the world.

Also the constants the features are read with: the 9 regions of the pad (seed 003, Fig. 5),
the four sides of the active area, and seed 000's curvature classes (Table III).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from explore.specs import TactileSensorSpec
from explore.types import Pose

if TYPE_CHECKING:
    from explore.haptic.tactile.perception import TactilePerception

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
    "to_world",
    "truncated_side",
]

FloatArray = NDArray[np.float64]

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
            tp = self._perception
            if tp is not None and (self._packed is not None or (self.pressure_pa is not None and self.in_contact)):
                self._edges = tp._edges_of(self)
                self._packed = None
            else:
                self._edges = []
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
