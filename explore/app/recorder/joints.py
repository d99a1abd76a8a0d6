"""The arm's motion in the recording: the movable joints of its URDF in ``Robot.joint_names``
order, and per sample one ``Transform3D(translation, quaternion, parent_frame=<parent link>,
child_frame=<child link>)`` per joint, computed here (vectorised) as
``origin(xyz, rpy) · motion(axis, q)`` — the same as ``rerun.urdf.UrdfJoint.compute_transform``
— which overrides the rest pose of Rerun's URDF loader (``/tf_static``, at q = 0)."""
from __future__ import annotations

import math
import warnings
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import rerun as rr


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) xyzw quaternions."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _quat_from_rpy(rpy: Sequence[float]) -> np.ndarray:
    """URDF rpy (fixed axes x, then y, then z) as an xyzw quaternion."""
    r, p, y = (0.5 * float(v) for v in rpy)
    qx = np.array([math.sin(r), 0.0, 0.0, math.cos(r)])
    qy = np.array([0.0, math.sin(p), 0.0, math.cos(p)])
    qz = np.array([0.0, 0.0, math.sin(y), math.cos(y)])
    return _quat_mul(qz, _quat_mul(qy, qx))


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector v (3,) by unit quaternion q (4,)."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


class _JointModel:
    """The movable joints of a URDF in ``Robot.joint_names`` order, for vectorised transforms."""

    def __init__(self, tree: Any, joint_names: Sequence[str]) -> None:
        self.parent: list[str] = []
        self.child: list[str] = []
        self.index: list[int] = []  # column in q
        origin_t: list[np.ndarray] = []
        origin_q: list[np.ndarray] = []
        axes: list[np.ndarray] = []
        prismatic: list[bool] = []
        missing: list[str] = []
        for k, name in enumerate(joint_names):
            j = tree.get_joint_by_name(name)
            if j is None:
                missing.append(name)
                continue
            if j.joint_type not in ("revolute", "continuous", "prismatic"):
                continue
            self.parent.append(j.parent_link)
            self.child.append(j.child_link)
            self.index.append(k)
            origin_t.append(np.asarray(j.origin_xyz, dtype=float))
            origin_q.append(_quat_from_rpy(j.origin_rpy))
            a = np.asarray(j.axis, dtype=float)
            n = float(np.linalg.norm(a))
            axes.append(a / n if n > 0 else np.array([0.0, 0.0, 1.0]))
            prismatic.append(j.joint_type == "prismatic")
        if missing:
            warnings.warn(f"recorder: joints {missing} not found in the URDF; they will not move",
                          stacklevel=3)
        self.n = len(self.index)
        self.origin_t = np.array(origin_t).reshape(self.n, 3)
        self.origin_q = np.array(origin_q).reshape(self.n, 4)
        self.axis = np.array(axes).reshape(self.n, 3)
        self.prismatic = np.array(prismatic, dtype=bool)
        # translation offset direction of prismatic joints, in the parent frame
        self.slide = np.array([_rotate(q, a) for q, a in zip(self.origin_q, self.axis, strict=False)]).reshape(
            self.n, 3)

    def transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, n_joints) positions → translations (K·m, 3), quaternions (K·m, 4), row-major."""
        v = np.asarray(q, dtype=float)[:, self.index]  # (K, m)
        angle = np.where(self.prismatic, 0.0, v)
        half = 0.5 * angle
        s, c = np.sin(half), np.cos(half)
        q_axis = np.concatenate([self.axis[None] * s[..., None], c[..., None]], axis=-1)
        quat = _quat_mul(np.broadcast_to(self.origin_q, q_axis.shape), q_axis)
        trans = self.origin_t[None] + np.where(self.prismatic, v, 0.0)[..., None] * self.slide[None]
        return trans.reshape(-1, 3), quat.reshape(-1, 4)


def joint_transforms(urdf_path: str | Path, joint_names: Sequence[str],
                     q: Sequence[float]) -> list[rr.Transform3D]:
    """The ``Transform3D`` the recorder logs for joint positions ``q`` (for tests and tools)."""
    jm = _JointModel(rr.urdf.UrdfTree.from_file_path(str(urdf_path)), joint_names)
    t, quat = jm.transforms(np.asarray(q, dtype=float).reshape(1, -1))
    return [
        rr.Transform3D(translation=t[i], quaternion=rr.Quaternion(xyzw=quat[i]),
                       parent_frame=jm.parent[i], child_frame=jm.child[i])
        for i in range(jm.n)
    ]

