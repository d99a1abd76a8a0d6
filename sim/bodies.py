"""What the scene's bodies look like, as plain data for drawing them (the recorder's scene).

:func:`body_shapes` reads each body's PyBullet collision shapes (and, for a concave mesh,
its visual shape's file) and returns one description per shape, so that the application
draws the scene without calling PyBullet itself.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pybullet as p

from explore.types import Pose

__all__ = ["body_shapes"]


def body_shapes(client: int, objects: Sequence[Any]) -> list[dict[str, Any]]:
    """One ``{"name", "pose", "kind", ...}`` per collision shape of ``objects`` (anything
    with ``name`` and ``body_id``, e.g. :func:`sim.scene.build_scene`'s bodies): ``kind``
    ``"box"`` with ``size`` (half extents, m), ``"sphere"`` with ``radius``, ``"cylinder"``
    with ``height`` and ``radius``, ``"mesh"`` with ``path`` and ``scale``; ``pose`` is the
    shape's world pose. A body of several shapes names them ``name/k``; other shape kinds,
    and a mesh whose file is unknown, are left out."""
    out: list[dict[str, Any]] = []
    for obj in objects:
        pos, quat = p.getBasePositionAndOrientation(obj.body_id, physicsClientId=client)
        base = Pose(np.asarray(pos), np.asarray(quat))
        shapes = p.getCollisionShapeData(obj.body_id, -1, physicsClientId=client)
        for k, s in enumerate(shapes):
            kind, dims, fname = s[2], s[3], s[4]
            local = Pose(np.asarray(s[5]), np.asarray(s[6]))
            name = obj.name if len(shapes) == 1 else f"{obj.name}/{k}"
            entry: dict[str, Any] = {"name": name, "pose": base @ local}
            if kind == p.GEOM_BOX:
                entry.update(kind="box", size=list(dims))
            elif kind == p.GEOM_SPHERE:
                entry.update(kind="sphere", radius=float(dims[0]))
            elif kind == p.GEOM_CYLINDER:
                entry.update(kind="cylinder", height=float(dims[0]), radius=float(dims[1]))
            elif kind == p.GEOM_MESH and fname:
                path = fname.decode() if isinstance(fname, bytes) else str(fname)
                if not Path(path).is_file():
                    # a concave trimesh's collision shape forgets its file ('unknown_file');
                    # the body's visual shape, made from the same file, remembers it
                    path = _visual_mesh_file(client, obj.body_id) or ""
                if not path:
                    continue
                entry.update(kind="mesh", path=path, scale=list(dims))
            else:
                continue
            out.append(entry)
    return out


def _visual_mesh_file(client: int, body: int) -> str | None:
    """The mesh file of a body's base visual shape, when it has exactly one that exists."""
    files = []
    for v in p.getVisualShapeData(body, physicsClientId=client):
        if v[1] == -1 and v[2] == p.GEOM_MESH:
            name = v[4].decode() if isinstance(v[4], bytes) else str(v[4])
            if Path(name).is_file():
                files.append(name)
    return files[0] if len(files) == 1 else None
