"""PyBullet bodies from :class:`explore.profile.ObjectModel` s, and the table.

Collision geometry (``ObjectModel.collision``, resolved by ``collision_kind``):

- box / cylinder / sphere: PyBullet primitives (their collision margin lies inside).
- extruded profile, free (``convex``): the outline sampled to the shape's ``chord_tol_m``
  (vertices on the arcs, sagitta ≤ tolerance), cut into convex polygons (ear clipping +
  Hertel–Mehlhorn), each extruded to a convex prism. ``createCollisionShapeArray`` takes no
  vertex lists, so the prisms are written as the objects of one OBJ file (content-addressed,
  in ``<tmp>/explore-meshes``): PyBullet turns a multi-object OBJ into a compound of convex
  hulls, one rigid body. Convex hulls carry a collision margin *outside* the hull (1 mm by
  default); it is set to :data:`MESH_MARGIN_M`.
- extruded profile, fixed (``trimesh``, the default for fixed profiles): the same sampled
  solid as one triangle mesh (``GEOM_FORCE_CONCAVE_TRIMESH``; PyBullet moves no concave
  meshes, so fixed bodies only). Chosen because PyBullet's ray test is exact against
  triangles but not against convex shapes: a ray starting within ~1 mm of a convex surface
  (primitive boxes included) reports a hit at its start, and oblique rays can stop up to
  ~1 mm short — which the ray-cast tactile sensor would see. Any fixed box, cylinder or bar
  can ask for ``collision: trimesh`` too.
- bar: a chain of convex segments along the centre line (one per straight run, one per chord
  of a bend), mitred so neighbours share their end faces (:func:`mitred_bar_parts`), one
  convex hull per segment in one OBJ, one body.
- mesh: ``GEOM_MESH`` from the file, one convex hull per object in the file; ``concave:
  true`` uses the exact triangles (fixed bodies only; the model refuses ``mass_kg > 0``).

Every body goes in collision group ``sim.world.WORLD_GROUP`` with mask ``sim.world.WORLD_MASK``
(each other, the arm, and PyBullet's rays). Every call passes ``physicsClientId``.
"""
from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import pybullet as p
from pydantic import Field

from explore.config import StrictModel
from explore.errors import SimulationError
from explore.profile import (
    DEFAULT_CHORD_TOL_M,
    BarShape,
    BoxShape,
    CylinderShape,
    MeshShape,
    ObjectModel,
    ProfileShape,
    SphereShape,
)
from explore.types import Pose
from sim.world import ROBOT_GROUP, WORLD_GROUP, WORLD_MASK

__all__ = [
    "SimObject",
    "TableSpec",
    "build_object",
    "build_table",
    "prism_obj_file",
    "write_obj",
    "MESH_MARGIN_M",
    "WORLD_GROUP",
    "ROBOT_GROUP",
    "WORLD_MASK",
]

#: collision margin of convex-hull (profile and mesh) bodies; PyBullet's default is 1 mm
MESH_MARGIN_M = 1e-4


@dataclass(frozen=True, eq=False)
class SimObject:
    """A body built in a PyBullet client.

    ``pose`` is the object frame's pose at build time (the model's frame, see
    :mod:`explore.profile`); ``com_in_object`` is where PyBullet's base (centre-of-mass)
    frame sits in it, so :meth:`current_pose` can undo PyBullet's CoM convention.
    """

    body_id: int
    name: str
    model: ObjectModel | None
    pose: Pose
    client: int
    role: Literal["object", "table"] = "object"
    com_in_object: Pose = Pose()

    @property
    def fixed(self) -> bool:
        return self.model is None or self.model.fixed

    def current_pose(self) -> Pose:
        """The object frame's pose now (moves for free bodies)."""
        pos, quat = p.getBasePositionAndOrientation(self.body_id, physicsClientId=self.client)
        return Pose(np.array(pos), np.array(quat)) @ self.com_in_object.inverse()

    def velocity(self) -> tuple[np.ndarray, np.ndarray]:
        """(linear, angular) velocity of the base (CoM) in world axes."""
        v, w = p.getBaseVelocity(self.body_id, physicsClientId=self.client)
        return np.array(v), np.array(w)

    def remove(self) -> None:
        p.removeBody(self.body_id, physicsClientId=self.client)


class TableSpec(StrictModel):
    """A fixed table: a top of ``size`` (x, y) and ``thickness`` whose upper surface is at
    ``height``, centred at ``xy`` and turned by ``yaw_deg``; four legs unless ``legs: false``."""

    model_config = {"title": "table"}

    height: Annotated[float, Field(ge=-2.0, le=2.0)]
    size: tuple[Annotated[float, Field(gt=0.0, le=10.0)], Annotated[float, Field(gt=0.0, le=10.0)]]
    xy: tuple[float, float] = (0.6, 0.0)
    yaw_deg: float = 0.0
    thickness: Annotated[float, Field(gt=0.0, le=0.5)] = 0.03
    friction: Annotated[float, Field(ge=0.0, le=10.0)] = 0.5
    legs: bool = True
    color: tuple[float, float, float, float] = (0.55, 0.42, 0.3, 1.0)

    @property
    def top_z(self) -> float:
        return float(self.height)


# --------------------------------------------------------------------------------------


def _world_filter(client: int, body: int) -> None:
    for link in range(-1, p.getNumJoints(body, physicsClientId=client)):
        p.setCollisionFilterGroupMask(body, link, WORLD_GROUP, WORLD_MASK, physicsClientId=client)


def read_obj_triangles(path: Path, scale: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """The triangles of an OBJ file: welded vertices (scaled, float64 ``(n, 3)``) and a flat
    index list (polygons fanned into triangles). Shared vertices let PyBullet find each
    triangle's neighbours (:data:`pybullet.GEOM_CONCAVE_INTERNAL_EDGE`)."""
    verts: list[list[float]] = []
    tris: list[int] = []
    for line in Path(path).read_text().splitlines():
        t = line.split()
        if not t:
            continue
        if t[0] == "v":
            verts.append([float(x) for x in t[1:4]])
        elif t[0] == "f":
            idx = [int(x.split("/")[0]) for x in t[1:]]
            idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
            for k in range(1, len(idx) - 1):
                tris += [idx[0], idx[k], idx[k + 1]]
    V = np.asarray(verts, dtype=float).reshape(-1, 3) * np.asarray(scale, dtype=float)
    V_u, inv = np.unique(np.round(V, 9), axis=0, return_inverse=True)
    return V_u, np.asarray(inv).reshape(-1)[tris].tolist() if tris else []


def _mesh_dir() -> Path:
    d = Path(tempfile.gettempdir()) / "explore-meshes"
    d.mkdir(parents=True, exist_ok=True)
    return d


MeshPart = tuple[np.ndarray, list[list[int]]]  # vertices (n, 3), faces (0-based, CCW from outside)


def write_obj(parts: list[MeshPart], comment: str = "") -> Path:
    """Write mesh parts as the objects of one OBJ file and return its path.

    The file name is a hash of the content, so repeated builds reuse it and concurrent
    writers cannot clash (write to a temporary name, then rename).
    """
    lines = [f"# explore: {comment}"] if comment else []
    base = 1
    for k, (V, faces) in enumerate(parts):
        lines.append(f"o part{k}")
        lines.extend(f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(V, dtype=float))
        lines.extend("f " + " ".join(str(base + i) for i in f) for f in faces)
        base += len(V)
    text = "\n".join(lines) + "\n"
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    path = _mesh_dir() / f"mesh_{digest}.obj"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return path


def _prism(P: np.ndarray, polys: list[list[int]], z0: float, z1: float) -> MeshPart:
    """One closed prism over polygon P (CCW) whose caps are cut into ``polys``."""
    n = len(P)
    V = np.vstack([np.c_[P, np.full(n, z0)], np.c_[P, np.full(n, z1)]])
    faces = [list(reversed(poly)) for poly in polys] + [[n + i for i in poly] for poly in polys]
    faces += [[i, (i + 1) % n, n + (i + 1) % n, n + i] for i in range(n)]
    return V, faces


def prism_parts(P: np.ndarray, polys: list[list[int]], z0: float, z1: float) -> list[MeshPart]:
    """One convex prism per polygon (for a compound of convex hulls)."""
    return [_prism(P[poly], [list(range(len(poly)))], z0, z1) for poly in polys]


_BOX_SIGNS = np.array([[sx, sy, sz] for sz in (-1, 1) for sy in (-1, 1) for sx in (-1, 1)], dtype=float)
_BOX_FACES = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]


def _box_part(centre: np.ndarray, R: np.ndarray, half: np.ndarray) -> MeshPart:
    return (centre + (_BOX_SIGNS * half) @ R.T, [list(f) for f in _BOX_FACES])


def prism_obj_file(polygons: list[np.ndarray], z0: float, z1: float) -> Path:
    """Convex polygons extruded from z0 to z1, one OBJ object (convex prism) each."""
    parts = [_prism(np.asarray(q, dtype=float), [list(range(len(q)))], z0, z1) for q in polygons]
    return write_obj(parts, "extruded profile, one convex prism per object")


def mitred_bar_parts(shape: BarShape) -> list[MeshPart]:
    """The bar as convex segments between successive centre-line points (one per straight
    run, one per chord of a bend), each cut square to its neighbours' bisector: adjacent
    segments share their end face, so the surface has creases but no steps. (Boxes laid on
    the chords and lengthened to close the outer side overlap on the inner side; the pad's
    rigid backing sliding along ``bent_bar`` stopped against such a joint, 102 N in one tick,
    and slides on over the mitred one.) The section is stretched by 1 / cos(half the turn)
    across a mitre, so every segment keeps the bar's width and height."""
    pts, frames = shape.centreline()
    w, h = shape.section
    n = len(pts)
    chords = np.diff(pts, axis=0)
    chords /= np.linalg.norm(chords, axis=1, keepdims=True)
    sections = []
    for j in range(n):
        d_in = chords[j - 1] if j > 0 else chords[0]
        d_out = chords[j] if j < n - 1 else chords[-1]
        t = d_in + d_out
        t /= np.linalg.norm(t)
        Y = frames[j][:, 1] - float(frames[j][:, 1] @ t) * t
        Y /= np.linalg.norm(Y)
        Z = np.cross(t, Y)
        bend = d_out - d_in
        nb = float(np.linalg.norm(bend))
        corners = []
        for sz in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                off = sy * (w / 2) * Y + sz * (h / 2) * Z
                if nb > 1e-12:
                    b = bend / nb
                    cos_half = float(np.clip(d_in @ t, 1e-6, 1.0))
                    off = off + (1.0 / cos_half - 1.0) * float(off @ b) * b
                corners.append(pts[j] + off)
        sections.append(corners)  # order: (sy, sz) = (-,-), (+,-), (-,+), (+,+)
    parts = []
    for k in range(n - 1):
        a, c = sections[k], sections[k + 1]
        # vertex order of _BOX_SIGNS: x fastest (a: -x, c: +x), then y, then z
        V = np.array([a[0], c[0], a[1], c[1], a[2], c[2], a[3], c[3]])
        parts.append((V, [list(f) for f in _BOX_FACES]))
    return parts


def _trimesh_parts(model: ObjectModel) -> list[MeshPart]:
    """A single closed triangle-mesh solid for a prism-like shape."""
    shape = model.shape
    if isinstance(shape, BarShape):
        boxes = shape.boxes()
        Vs, Fs, base = [], [], 0
        for b in boxes:
            V, F = _box_part(b.centre, b.R, b.half_extents)
            Vs.append(V)
            Fs.extend([[base + i for i in f] for f in F])
            base += len(V)
        return [(np.vstack(Vs), Fs)]
    prof = model.profile()
    assert prof is not None and prof.height is not None
    tol = getattr(shape, "chord_tol_m", DEFAULT_CHORD_TOL_M)
    P, polys = prof.convex_decomposition(tol)
    return [_prism(P, polys, -prof.height / 2, prof.height / 2)]


def _box_inertia(mass: float, extent: np.ndarray) -> list[float]:
    dx, dy, dz = (float(v) for v in extent)
    return [mass / 12 * (dy * dy + dz * dz), mass / 12 * (dx * dx + dz * dz), mass / 12 * (dx * dx + dy * dy)]


def _shapes(client: int, model: ObjectModel, mass: float
            ) -> tuple[int, int, np.ndarray, list[float] | None, float | None]:
    """The collision and visual shapes of ``model`` (``-1``: PyBullet could not create one),
    its centre of mass in the object frame, its inertia diagonal (``None``: PyBullet's, from
    the collision shape) and collision margin (``None``: PyBullet's default)."""
    shape = model.shape
    rgba = list(model.color)
    col = vis = -1
    com = np.zeros(3)
    inertia: list[float] | None = None
    margin: float | None = None
    kind = model.collision_kind

    def mesh_shapes(path: Path, flags: int = 0, scale: list[float] | None = None) -> tuple[int, int]:
        kw = {"meshScale": scale} if scale is not None else {}
        c = p.createCollisionShape(p.GEOM_MESH, fileName=str(path), flags=flags, physicsClientId=client, **kw)
        v = p.createVisualShape(p.GEOM_MESH, fileName=str(path), rgbaColor=rgba, physicsClientId=client, **kw)
        return c, v

    if kind == "trimesh" and not isinstance(shape, MeshShape):
        path = write_obj(_trimesh_parts(model), f"{shape.type} as one triangle mesh")
        col, vis = mesh_shapes(path, p.GEOM_FORCE_CONCAVE_TRIMESH)
    elif isinstance(shape, BoxShape):
        h = [v / 2 for v in shape.size]
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=h, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=h, rgbaColor=rgba, physicsClientId=client)
    elif isinstance(shape, CylinderShape):
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=shape.radius, height=shape.height,
                                     physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_CYLINDER, radius=shape.radius, length=shape.height,
                                  rgbaColor=rgba, physicsClientId=client)
    elif isinstance(shape, SphereShape):
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=shape.radius, physicsClientId=client)
        vis = p.createVisualShape(p.GEOM_SPHERE, radius=shape.radius, rgbaColor=rgba, physicsClientId=client)
    elif isinstance(shape, ProfileShape):
        prof = shape.profile()
        P, polys = prof.convex_decomposition(shape.chord_tol_m)
        path = write_obj(prism_parts(P, polys, -shape.height / 2, shape.height / 2),
                         "extruded profile, one convex prism per object")
        col, vis = mesh_shapes(path)
        c = prof.centroid
        com = np.array([c[0], c[1], 0.0])
        lo, hi = shape.local_bounds()
        inertia = _box_inertia(mass, hi - lo)
        margin = MESH_MARGIN_M
    elif isinstance(shape, BarShape):
        boxes = shape.boxes()
        parts = mitred_bar_parts(shape)
        path = write_obj(parts, f"bar of {len(parts)} mitred segments, one convex segment per object")
        col, vis = mesh_shapes(path)
        margin = MESH_MARGIN_M
        pos = [b.centre.tolist() for b in boxes]
        vols = np.array([np.prod(b.half_extents) for b in boxes])
        com = (np.array(pos) * vols[:, None]).sum(axis=0) / vols.sum()
        lo, hi = shape.local_bounds()
        inertia = _box_inertia(mass, hi - lo)
    elif isinstance(shape, MeshShape):
        if shape.concave and Path(shape.file).suffix.lower() == ".obj":
            # from the welded triangles (a vertex list), with internal-edge information. Loaded
            # by file name, the pad pressed level on a bow_* relief (1.5 mm triangles) got
            # contacts at its borders with normals along the relief's top (along the pad's
            # sides) and 100-650 N for a tick or four: F/T saturation, 33.6 N filtered. The
            # same triangles as a vertex list (with or without the internal-edge flag) gave
            # <= 10 N sideways on the same presses (docs/safety.md)
            V, idx = read_obj_triangles(Path(shape.file), shape.scale3)
            col = p.createCollisionShape(p.GEOM_MESH, vertices=V.tolist(), indices=idx,
                                         flags=p.GEOM_FORCE_CONCAVE_TRIMESH | p.GEOM_CONCAVE_INTERNAL_EDGE,
                                         physicsClientId=client)
            vis = p.createVisualShape(p.GEOM_MESH, fileName=str(shape.file), rgbaColor=rgba,
                                      meshScale=shape.scale3.tolist(), physicsClientId=client)
        else:
            flags = p.GEOM_FORCE_CONCAVE_TRIMESH if shape.concave else 0
            col, vis = mesh_shapes(Path(shape.file), flags, shape.scale3.tolist())
        b = shape.local_bounds()
        if b is not None:
            com = 0.5 * (b[0] + b[1])
            inertia = _box_inertia(mass, b[1] - b[0])
    else:  # pragma: no cover - the model union is closed
        raise SimulationError(f"unsupported shape {type(shape).__name__}")
    return col, vis, com, inertia, margin


def build_object(client: int, model: ObjectModel, pose: Pose, name: str | None = None) -> SimObject:
    """Create ``model`` as a body at ``pose`` (pose of the object frame in world)."""
    mass = float(model.mass_kg)
    col, vis, com, inertia, margin = _shapes(client, model, mass)
    if col < 0:
        raise SimulationError(f"PyBullet could not create the collision shape of '{name or model.name}'")

    com_pose = Pose(com if mass > 0 else np.zeros(3))
    body = p.createMultiBody(
        baseMass=mass,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=pose.position.tolist(),
        baseOrientation=pose.quat_xyzw.tolist(),
        baseInertialFramePosition=com_pose.position.tolist(),
        physicsClientId=client,
    )
    if body < 0:
        raise SimulationError(f"PyBullet could not create the body '{name or model.name}'")
    dyn: dict = {"lateralFriction": float(model.friction)}
    if margin is not None:
        dyn["collisionMargin"] = margin
    if mass > 0 and inertia is not None:
        dyn["localInertiaDiagonal"] = inertia
    p.changeDynamics(body, -1, physicsClientId=client, **dyn)
    _world_filter(client, body)
    return SimObject(body, name or model.name or f"object{body}", model, pose, client, "object", com_pose)


def build_table(client: int, table: TableSpec, name: str = "table") -> SimObject:
    """A fixed table: the top box and, if ``legs``, four legs down to the floor (z = 0)."""
    sx, sy = table.size
    t = table.thickness
    he = [[sx / 2, sy / 2, t / 2]]
    pos = [[0.0, 0.0, -t / 2]]
    leg_len = table.height - t
    if table.legs and leg_len > 0.01:
        leg = min(0.04, sx / 6, sy / 6)
        for ix in (-1, 1):
            for iy in (-1, 1):
                he.append([leg / 2, leg / 2, leg_len / 2])
                pos.append([ix * (sx / 2 - leg), iy * (sy / 2 - leg), -t - leg_len / 2])
    n = len(he)
    orn = [[0.0, 0.0, 0.0, 1.0]] * n
    col = p.createCollisionShapeArray([p.GEOM_BOX] * n, halfExtents=he, collisionFramePositions=pos,
                                      collisionFrameOrientations=orn, physicsClientId=client)
    vis = p.createVisualShapeArray([p.GEOM_BOX] * n, halfExtents=he, visualFramePositions=pos,
                                   visualFrameOrientations=orn, rgbaColors=[list(table.color)] * n,
                                   physicsClientId=client)
    pose = Pose.from_xyz_rpy([table.xy[0], table.xy[1], table.height], [0.0, 0.0, math.radians(table.yaw_deg)])
    body = p.createMultiBody(0.0, col, vis, basePosition=pose.position.tolist(),
                             baseOrientation=pose.quat_xyzw.tolist(), physicsClientId=client)
    if body < 0:
        raise SimulationError("PyBullet could not create the table")
    p.changeDynamics(body, -1, lateralFriction=float(table.friction), physicsClientId=client)
    _world_filter(client, body)
    return SimObject(body, name, None, pose, client, "table")
