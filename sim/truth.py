"""The scene's truth: exact world geometry of the objects of a scene file, for judging runs.

For tests and benches only — no skill, planner node or recognizer may import this module
(DESIGN.md: truth stays in the simulator). It reads the scene and object files
(:func:`sim.scene.placed_objects`), not PyBullet, so the numbers are the files' own:

- every **box** object (``shape: {type: box}``) as a :class:`TrueBox`: its 8 corners, its 12
  edges (:class:`TrueEdge`: start, end, length, direction and the outward normals of the two
  faces that meet there) and its 6 faces (:class:`TrueFace`: centre, outward normal, the four
  corners, the two side lengths);
- every **bar** object (``shape: {type: bar}``) as a :class:`TrueBar`: the polyline of its
  top edge (centre line lifted by half the section height);
- every other object by name, model and pose only (:class:`TrueObject`);
- the table's top height when the scene has a table.

:meth:`SceneTruth.ray_hit` casts a ray against the boxes and the table top (the truth a
region probe is judged by).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from explore.types import Pose

__all__ = [
    "TrueEdge",
    "TrueFace",
    "TrueBox",
    "TrueBar",
    "TrueObject",
    "SceneTruth",
    "box_truth",
    "distance_to_segment",
]

FloatArray = NDArray[np.float64]


def distance_to_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    """Distance (m) from point ``p`` to the segment ``a``–``b``."""
    p, a, b = (np.asarray(v, dtype=float) for v in (p, a, b))
    d = b - a
    dd = float(d @ d)
    t = 0.0 if dd == 0.0 else float(np.clip((p - a) @ d / dd, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


@dataclass(frozen=True)
class TrueEdge:
    """One straight edge of an object in the world (m); ``normals`` are the outward unit
    normals of the two faces that meet along it (rows)."""

    object: str
    index: int
    start: FloatArray
    end: FloatArray
    normals: FloatArray  # (2, 3)

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.end - self.start))

    @property
    def direction(self) -> FloatArray:
        """Unit vector from start to end."""
        return (self.end - self.start) / self.length

    @property
    def midpoint(self) -> FloatArray:
        return 0.5 * (self.start + self.end)

    @property
    def bisector(self) -> FloatArray:
        """Unit outward bisector of the two faces (the pad normal that straddles the edge
        symmetrically points against it)."""
        n = self.normals[0] + self.normals[1]
        return n / float(np.linalg.norm(n))

    @property
    def dihedral_deg(self) -> float:
        """The solid's interior angle between the two faces (90 for a box)."""
        c = float(np.clip(self.normals[0] @ self.normals[1], -1.0, 1.0))
        return 180.0 - math.degrees(math.acos(c))

    def distance(self, p: FloatArray) -> float:
        """Distance (m) from ``p`` to this edge (the segment)."""
        return distance_to_segment(p, self.start, self.end)

    def to_dict(self) -> dict[str, Any]:
        return {"object": self.object, "index": self.index, "start": self.start.tolist(),
                "end": self.end.tolist(), "length_m": self.length, "normals": self.normals.tolist()}


@dataclass(frozen=True)
class TrueFace:
    """One planar rectangular face in the world: centre, outward unit normal, corners
    (4, 3) in order around it, and its two side lengths (m)."""

    object: str
    index: int
    centre: FloatArray
    normal: FloatArray
    corners: FloatArray
    size: tuple[float, float]

    def signed_distance(self, p: FloatArray) -> float:
        """Distance of ``p`` from the face's plane, positive outside."""
        return float((np.asarray(p, dtype=float) - self.centre) @ self.normal)


@dataclass(frozen=True)
class TrueBox:
    """A box object: ``size`` (x, y, z, m) about the frame ``pose``; corners (8, 3),
    12 edges, 6 faces, all in the world."""

    name: str
    pose: Pose
    size: tuple[float, float, float]
    corners: FloatArray
    edges: tuple[TrueEdge, ...]
    faces: tuple[TrueFace, ...]

    def contains(self, p: FloatArray, margin_m: float = 0.0) -> bool:
        """Whether ``p`` lies inside the box grown by ``margin_m`` on every side."""
        local = self.pose.R.T @ (np.asarray(p, dtype=float) - self.pose.position)
        return bool(np.all(np.abs(local) <= np.asarray(self.size) / 2 + margin_m))

    def distance_to_surface(self, p: FloatArray) -> float:
        """Unsigned distance (m) from ``p`` to the box's surface."""
        local = self.pose.R.T @ (np.asarray(p, dtype=float) - self.pose.position)
        h = np.asarray(self.size) / 2
        q = np.abs(local) - h
        outside = float(np.linalg.norm(np.maximum(q, 0.0)))
        inside = min(float(np.max(q)), 0.0)
        return abs(outside + inside)

    def ray_hit(self, origin: FloatArray, direction: FloatArray) -> float | None:
        """Distance along the unit ``direction`` from ``origin`` to the box (slab test), or
        ``None`` when the ray misses it (or starts inside)."""
        R, c = self.pose.R, self.pose.position
        o = R.T @ (np.asarray(origin, dtype=float) - c)
        d = R.T @ np.asarray(direction, dtype=float)
        h = np.asarray(self.size) / 2
        t0, t1 = -math.inf, math.inf
        for k in range(3):
            if abs(d[k]) < 1e-12:
                if abs(o[k]) > h[k]:
                    return None
                continue
            a, b = (-h[k] - o[k]) / d[k], (h[k] - o[k]) / d[k]
            t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
        if t0 > t1 or t0 < 0.0:
            return None
        return float(t0)


@dataclass(frozen=True)
class TrueBar:
    """A bar object: ``top_edge`` (N, 3), the polyline of its top edge in the world."""

    name: str
    pose: Pose
    top_edge: FloatArray

    def distance(self, p: FloatArray) -> float:
        """Distance (m) from ``p`` to the top-edge polyline."""
        pts = self.top_edge
        return min(distance_to_segment(p, pts[i], pts[i + 1]) for i in range(len(pts) - 1))


@dataclass(frozen=True)
class TrueObject:
    """Any object of the scene: its unique name, model name, shape type and world pose."""

    name: str
    model: str
    shape: str
    pose: Pose


def box_truth(name: str, size: Sequence[float], pose: Pose) -> TrueBox:
    """The corners, edges and faces of a box of ``size`` at ``pose`` (world)."""
    h = np.asarray(size, dtype=float) / 2
    R, c = pose.R, pose.position
    signs = [(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    corner: dict[tuple[int, ...], NDArray] = {s: c + R @ (np.array(s) * h) for s in signs}
    edges: list[TrueEdge] = []
    for axis in range(3):  # edges along local axis, at the 4 sign pairs of the other two
        o1, o2 = [k for k in range(3) if k != axis]
        for s1 in (-1, 1):
            for s2 in (-1, 1):
                a, b = [0, 0, 0], [0, 0, 0]
                a[axis], b[axis] = -1, 1
                a[o1] = b[o1] = s1
                a[o2] = b[o2] = s2
                n1, n2 = np.zeros(3), np.zeros(3)
                n1[o1], n2[o2] = s1, s2
                edges.append(TrueEdge(name, len(edges), corner[tuple(a)], corner[tuple(b)],
                                      np.stack([R @ n1, R @ n2])))
    faces: list[TrueFace] = []
    for axis in range(3):
        o1, o2 = [k for k in range(3) if k != axis]
        for s in (-1, 1):
            n = np.zeros(3)
            n[axis] = s
            ring = []
            for u, v in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                key = [0, 0, 0]
                key[axis], key[o1], key[o2] = s, u, v
                ring.append(corner[tuple(key)])
            faces.append(TrueFace(name, len(faces), c + R @ (n * h), R @ n, np.array(ring),
                                  (float(size[o1]), float(size[o2]))))
    return TrueBox(name, pose, (float(size[0]), float(size[1]), float(size[2])),
                   np.array([corner[s] for s in signs]), tuple(edges), tuple(faces))


@dataclass
class SceneTruth:
    """The truth of one scene file (see the module doc)."""

    scene: Any  # sim.scene.SceneFile
    objects: list[TrueObject] = field(default_factory=list)
    boxes: list[TrueBox] = field(default_factory=list)
    bars: list[TrueBar] = field(default_factory=list)
    table_top_z: float | None = None

    @classmethod
    def from_scene(cls, scene: Any) -> "SceneTruth":
        """The truth of a loaded :class:`sim.scene.SceneFile`."""
        # deferred: sim.scene loads PyBullet; the truth of a scene needs none (bench workers, judges)
        from sim.scene import placed_objects

        truth = cls(scene=scene, table_top_z=scene.table.top_z if scene.table is not None else None)
        for name, model, pose in placed_objects(scene):
            shape = model.shape
            truth.objects.append(TrueObject(name, model.name, shape.type, pose))
            if shape.type == "box":
                truth.boxes.append(box_truth(name, tuple(shape.size), pose))
            elif shape.type == "bar":
                pts, frames = shape.centreline()
                local = pts + frames[:, :, 2] * (float(shape.section[1]) / 2.0)
                truth.bars.append(TrueBar(name, pose, np.array([pose.transform_point(p) for p in local])))
        return truth

    @classmethod
    def load(cls, scene: str | Path, overrides: Mapping[str, Any] | None = None) -> "SceneTruth":
        """The truth of a shipped scene (name) or scene file, with ``load_scene`` overrides."""
        # deferred: sim.scene loads PyBullet; the truth of a scene needs none (bench workers, judges)
        from sim.scene import load_scene

        return cls.from_scene(load_scene(scene, overrides=overrides))

    @property
    def edges(self) -> list[TrueEdge]:
        """Every straight edge of every box."""
        return [e for b in self.boxes for e in b.edges]

    def box(self, name: str | None = None) -> TrueBox:
        """The box called ``name`` (default: the first one)."""
        for b in self.boxes:
            if name is None or b.name == name:
                return b
        raise KeyError(f"no box '{name}' in the scene (boxes: {[b.name for b in self.boxes]})")

    def nearest_edge(self, p: FloatArray) -> tuple[TrueEdge, float]:
        """The box edge nearest ``p`` and its distance (m)."""
        if not self.boxes:
            raise ValueError("the scene has no box, hence no straight edges")
        return min(((e, e.distance(p)) for e in self.edges), key=lambda x: x[1])

    def highest_edge(self, name: str | None = None, min_length_m: float = 0.0) -> TrueEdge:
        """The edge of a box with the highest midpoint (among those at least ``min_length_m``)."""
        cands = [e for e in self.box(name).edges if e.length >= min_length_m]
        return max(cands, key=lambda e: float(e.midpoint[2]))

    def ray_hit(self, origin: FloatArray, direction: FloatArray) -> tuple[str, float] | None:
        """(what, distance) of the first box or the table top hit by the ray from ``origin``
        along ``direction`` (normalised here), or ``None``."""
        d = np.asarray(direction, dtype=float)
        d = d / float(np.linalg.norm(d))
        o = np.asarray(origin, dtype=float)
        hits = [(b.name, t) for b in self.boxes if (t := b.ray_hit(o, d)) is not None]
        tab = self.scene.table if self.scene is not None else None
        if tab is not None and d[2] < 0 and o[2] > tab.top_z:
            t = (o[2] - tab.top_z) / -d[2]
            x, y = o[0] + t * d[0], o[1] + t * d[1]
            cy, sy = math.cos(math.radians(tab.yaw_deg)), math.sin(math.radians(tab.yaw_deg))
            lx = cy * (x - tab.xy[0]) + sy * (y - tab.xy[1])
            ly = -sy * (x - tab.xy[0]) + cy * (y - tab.xy[1])
            if abs(lx) <= tab.size[0] / 2 and abs(ly) <= tab.size[1] / 2:
                hits.append(("table", float(t)))
        return min(hits, key=lambda h: h[1]) if hits else None
