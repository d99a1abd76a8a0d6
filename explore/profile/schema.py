"""The object YAML (``kind: object``): :class:`ObjectModel` and its ``shape``, a discriminated
union on ``type`` (``box``, ``cylinder``, ``sphere``, ``profile``, ``bar``, ``mesh``). The
frames are described in :mod:`explore.profile`.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal, Union, cast

import numpy as np
from numpy.typing import ArrayLike
from pydantic import Field, PrivateAttr, ValidationInfo, field_validator, model_validator

from explore.config import StrictModel
from explore.profile.geometry import Profile
from explore.profile.pieces import DEFAULT_CHORD_TOL_M, MIN_LENGTH_M, Arc, FloatArray, Piece, ProfileError, Segment

__all__ = [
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
    "Collision",
    "ObjectModel",
]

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
                        # Segment's __post_init__ turns the array into its (x, y) tuple
                        piece: Piece = Segment(cast("tuple[float, float]", cur), pc.to)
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
                # deferred: PyBullet's data folder, only for a 'pybullet_data:' path (explore validate imports this module)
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
