"""Tactile features for model-based recognition (seed 000, sec. IV-A, Table II).

A :class:`TactileFeature` is one sparse observation: its type — a flush **surface** (with a
curvature class of Table III), an **edge** (the surface to the left or right of the sensor,
with its curvature class) or a **corner** — the sensor pose (φ_p, x_p, y_p) in the table
frame and the contact width s_p (seed 000's five-tuple (i_p, s_p, φ_p, x_p, y_p)), plus the
1-σ uncertainties the interpreter turns into its tolerances.

Pose convention (see :mod:`explore.recognize.models`): φ_p is the heading along the pad with
the object on its left (the object's outward normal at the contact is φ_p − 90°); (x_p, y_p)
is the contact point — the middle of a flush contact, the tangent point of a curved one, the
edge point where the surface ends for an edge, the vertex for a corner. "Left"/"right" are
as seen facing the object: a *left* edge has the surface on the −φ_p side of the edge point.

:func:`feature_from_contact` reads a haptic-layer :class:`~explore.haptic.fusion.Contact`
(a TS contact from a pad pressed horizontally against the side of an upright prism) into a
feature; the table frame is the world's x-y plane.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import Any, Literal, Mapping

import numpy as np

from explore.errors import ExploreError

__all__ = ["FeatureKind", "TactileFeature", "feature_from_contact", "FeatureError"]


class FeatureError(ExploreError, ValueError):
    """A contact cannot be read as a recognition feature (and why); an ExploreError and a ValueError."""


class FeatureKind(str, Enum):
    SURFACE = "surface"
    EDGE = "edge"
    CORNER = "corner"


@dataclass(frozen=True)
class TactileFeature:
    kind: FeatureKind
    phi_p: float
    x_p: float
    y_p: float
    #: contact width s_p along the pad, m (flush: the pad's active length)
    width_m: float = 0.0
    #: Table III class (surfaces and edges); ``None`` for corners
    curvature_class: int | None = 0
    #: "left" / "right" for edges
    side: Literal["left", "right"] | None = None
    #: 1-σ of the contact point (per axis), m, and of φ_p, rad
    sigma_m: float = 1e-3
    sigma_angle_rad: float = math.radians(2.0)
    name: str = ""
    #: the pad's straight approach before the contact, (x0, y0, heading_rad, travel_m): the
    #: pad strip swept over it was free of the object (free space, Gaston & Lozano-Pérez)
    approach: tuple[float, float, float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FeatureKind(self.kind))
        if self.kind is FeatureKind.EDGE and self.side not in ("left", "right"):
            raise FeatureError(f"an edge feature needs side 'left' or 'right', got {self.side!r}")
        if self.kind is not FeatureKind.EDGE and self.side is not None:
            raise FeatureError(f"a {self.kind.value} feature has no side (got {self.side!r})")
        if self.kind is FeatureKind.CORNER:
            object.__setattr__(self, "curvature_class", None)
        elif self.curvature_class is None or not 0 <= int(self.curvature_class) <= 4:
            raise FeatureError(f"curvature class must be 0..4, got {self.curvature_class!r}")
        for k in ("phi_p", "x_p", "y_p", "width_m", "sigma_m", "sigma_angle_rad"):
            v = float(getattr(self, k))
            if not math.isfinite(v):
                raise FeatureError(f"feature {k} must be finite, got {v}")
            object.__setattr__(self, k, v)
        if self.sigma_m <= 0 or self.sigma_angle_rad <= 0:
            raise FeatureError("feature uncertainties must be positive")

    @property
    def key(self) -> str:
        """The template this feature selects: surface, edge_left, edge_right, corner."""
        if self.kind is FeatureKind.EDGE:
            return f"edge_{self.side}"
        return self.kind.value

    @property
    def type_label(self) -> str:
        """Seed 000 Table VI style: ``flush-0``, ``rightedge-0``, ``corner``."""
        if self.kind is FeatureKind.SURFACE:
            return f"flush-{self.curvature_class}"
        if self.kind is FeatureKind.EDGE:
            return f"{self.side}edge-{self.curvature_class}"
        return "corner"

    @property
    def point(self) -> np.ndarray:
        return np.array([self.x_p, self.y_p])

    def with_name(self, name: str) -> "TactileFeature":
        return replace(self, name=name)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "type": self.type_label, "kind": self.kind.value, "side": self.side,
                "curvature_class": self.curvature_class, "phi_p": self.phi_p, "x_p": self.x_p,
                "y_p": self.y_p, "width_m": self.width_m, "sigma_m": self.sigma_m,
                "sigma_angle_rad": self.sigma_angle_rad,
                "approach": list(self.approach) if self.approach is not None else None}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TactileFeature":
        return cls(kind=FeatureKind(d["kind"]), phi_p=d["phi_p"], x_p=d["x_p"], y_p=d["y_p"],
                   width_m=d.get("width_m", 0.0), curvature_class=d.get("curvature_class", 0),
                   side=d.get("side"), sigma_m=d.get("sigma_m", 1e-3),
                   sigma_angle_rad=d.get("sigma_angle_rad", math.radians(2.0)), name=d.get("name", ""),
                   approach=tuple(d["approach"]) if d.get("approach") is not None else None)


#: 1-σ floor of an edge point read from the tactile boundary (measured on the sim: ~0.5 mm)
_EDGE_SIGMA_M = 1.0e-3
#: a pad normal more than this far from horizontal is not a side touch of an upright prism
_MAX_TILT_RAD = math.radians(20.0)


def feature_from_contact(contact: Any, pad_width_m: float, sigma_angle_rad: float = math.radians(2.0),
                         name: str = "", plane: Any = None) -> TactileFeature:
    """Read a haptic-layer ``Contact`` (TS, pad pressed against a side, its normal in the
    recognition plane) as a feature. ``plane`` is the pose of the recognition plane's frame
    in the world (its x-y plane holds the profiles; default: the world, i.e. the table
    plane for upright prisms). The tactile image's contact type decides the kind:

    - ``surface`` (the whole active area pressed) → flush surface, class 0, at the contact;
    - ``edge`` with a boundary edge and a surface side (``edge_surface_normal``) → an edge;
      its point is where the boundary line crosses the pad's long (horizontal) axis; the
      side is where the surface lies along the pad x axis;
    - ``edge`` without a surface side (a line imprint across the pad) or ``corner`` →
      corner at the line's crossing of the pad axis (a vertical prism edge pressed at an
      angle);
    - anything else (``point``, no tactile reading, an FTS contact) → :class:`FeatureError`.

    The curvature class of a curved side is not estimated from the image here: flush
    contacts read as class 0 (a limitation: the geometric feature generator of the
    benchmark carries the class).
    """
    tool = contact.tool_pose
    position = np.asarray(contact.position_w, float)
    if plane is not None:
        tool = plane.inverse() @ tool
        position = plane.inverse().transform_point(position)
    R = tool.R
    z = R[:, 2]  # pad outward normal: from the arm towards the object
    if abs(float(z[2])) > math.sin(_MAX_TILT_RAD):
        raise FeatureError(f"pad normal {np.round(z, 3).tolist()} is not in the recognition plane: not a side touch")
    if getattr(contact.kind, "value", contact.kind) != "TS":
        raise FeatureError(f"a {getattr(contact.kind, 'value', contact.kind)} contact has no tactile image")
    tac = (contact.features or {}).get("tactile") or {}
    ctype = tac.get("contact_type")
    # pad heading: along the pad with the object on the left; the object lies along +z
    d = np.array([z[0], z[1]]) / math.hypot(z[0], z[1])
    u = np.array([d[1], -d[0]])
    phi_p = math.atan2(u[1], u[0])
    # unit of the pad's x axis projected on the table plane, and its sign against u
    x_axis = R[:2, 0]
    sx = 1.0 if float(x_axis @ u) >= 0 else -1.0
    sig = float(contact.sigma_m) if math.isfinite(contact.sigma_m) and contact.sigma_m > 0 else 1e-3
    if ctype == "surface":
        p = position
        return TactileFeature(FeatureKind.SURFACE, phi_p, float(p[0]), float(p[1]), pad_width_m, 0,
                              sigma_m=sig, sigma_angle_rad=sigma_angle_rad, name=name)
    if ctype in ("edge", "corner"):
        # an edge line from the tactile boundary is good to about half a taxel pitch
        sig = max(sig, _EDGE_SIGMA_M)
        pt = tac.get("edge_point_m")
        dr = tac.get("edge_direction")
        if pt is None or dr is None:
            raise FeatureError(f"tactile contact '{ctype}' carries no edge line")
        pt, dr = np.asarray(pt, float), np.asarray(dr, float)
        if abs(dr[1]) < 1e-6:
            raise FeatureError("the edge line runs along the pad's long axis: not a vertical prism edge")
        # crossing of the edge line with the pad x axis (y = 0)
        s = -pt[1] / dr[1]
        x_cross = float(pt[0] + s * dr[0])
        w = tool.transform_point([x_cross, 0.0, 0.0])
        nrm = tac.get("edge_surface_normal")
        if ctype == "edge" and nrm is not None:
            along = sx * float(nrm[0])  # surface side along +u (right) or −u (left)
            side: Literal["left", "right"] = "right" if along > 0 else "left"
            half = 0.5 * pad_width_m
            width = half - sx * x_cross if side == "right" else half + sx * x_cross
            return TactileFeature(FeatureKind.EDGE, phi_p, float(w[0]), float(w[1]), max(width, 0.0), 0,
                                  side=side, sigma_m=sig, sigma_angle_rad=sigma_angle_rad, name=name)
        return TactileFeature(FeatureKind.CORNER, phi_p, float(w[0]), float(w[1]), 0.0, None,
                              sigma_m=sig, sigma_angle_rad=sigma_angle_rad, name=name)
    raise FeatureError(f"tactile contact type {ctype!r} is not a recognition feature")
