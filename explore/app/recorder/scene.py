"""The static scene of a recording: the arm's base pose, the pad's outline and active area
(their colours), and the scene objects (``/world/objects/<name>``: ``Transform3D`` + geometry,
``.../outline`` when outline points are given)."""
from __future__ import annotations

import warnings
from typing import TYPE_CHECKING, Any, Mapping

import numpy as np
import rerun as rr

from explore.haptic.motion import ArmModel
from explore.types import Pose

if TYPE_CHECKING:  # pragma: no cover
    from explore.robot import Robot

PAD_COLOR = (200, 200, 200, 255)
ACTIVE_COLOR = (80, 160, 255, 255)
OBJECT_COLOR = (170, 170, 190, 255)


def _pose(p: Any) -> Pose:
    if p is None:
        return Pose.identity()
    if isinstance(p, Pose):
        return p
    if isinstance(p, Mapping):
        return Pose(p.get("position", (0.0, 0.0, 0.0)), p.get("quat_xyzw", (0.0, 0.0, 0.0, 1.0)))
    a = np.asarray(p, dtype=float)
    if a.shape == (4, 4):
        return Pose.from_matrix(a)
    if a.shape == (7,):
        return Pose(a[:3], a[3:])
    if a.shape == (3,):
        return Pose(a)
    raise ValueError(f"cannot read a pose from {p!r}")


def _rect(half_x: float, half_y: float, cx: float = 0.0, cy: float = 0.0, z: float = 0.0) -> np.ndarray:
    return np.array([
        [cx - half_x, cy - half_y, z], [cx + half_x, cy - half_y, z],
        [cx + half_x, cy + half_y, z], [cx - half_x, cy + half_y, z],
        [cx - half_x, cy - half_y, z],
    ])


def base_pose(robot: "Robot") -> Pose:
    """The URDF root's pose in the world: ``tool_pose · fk_tool(q)⁻¹`` (identity on failure)."""
    bp = getattr(robot, "base_pose", None)
    if isinstance(bp, Pose):
        return bp
    try:
        arm = ArmModel(robot.urdf_path, robot.tool_frame, tuple(robot.joint_names))
        q = robot.joint_state().q
        return robot.tool_pose() @ arm.fk(q).inverse()
    except Exception as exc:  # pragma: no cover - kinematics unavailable
        warnings.warn(f"recorder: cannot compute the arm's base pose ({exc}); using identity",
                      stacklevel=3)
        return Pose.identity()


def log_object(rec: rr.RecordingStream, obj: Mapping[str, Any]) -> None:
    """Draw the scene object ``obj`` (static, at ``/world/objects/<name>``)."""
    name = str(obj.get("name", "object")).replace("/", "_") or "object"
    kind = str(obj.get("kind", "")).lower()
    ent = f"world/objects/{name}"
    pose = _pose(obj.get("pose"))
    color = tuple(obj.get("color", OBJECT_COLOR))
    rec.log(ent, rr.Transform3D(translation=pose.position,
                                quaternion=rr.Quaternion(xyzw=pose.quat_xyzw)), static=True)
    params = dict(obj.get("params") or {})
    params.update({k: v for k, v in obj.items() if k not in ("params",)})
    if kind == "box":
        size = params.get("size")
        half = (np.asarray(size, dtype=float) / 2 if size is not None
                else np.asarray(params["half_sizes"], dtype=float))
        rec.log(f"{ent}/geometry", rr.Boxes3D(half_sizes=[half], colors=[color],
                                              fill_mode="solid"), static=True)
    elif kind == "cylinder":
        r = float(params["radius"])
        h = float(params.get("height", params.get("length", 0.0)))
        rec.log(f"{ent}/geometry", rr.Cylinders3D(lengths=[h], radii=[r], colors=[color],
                                                  fill_mode="solid"), static=True)
    elif kind == "sphere":
        r = float(params["radius"])
        rec.log(f"{ent}/geometry", rr.Ellipsoids3D(half_sizes=[[r, r, r]], colors=[color],
                                                   fill_mode="solid"), static=True)
    elif kind == "mesh":
        mesh = params.get("path") or params.get("file")
        if mesh is not None:
            rec.log(f"{ent}/geometry", rr.Asset3D(path=str(mesh), albedo_factor=color),
                    static=True)
        elif "vertices" in params:
            rec.log(f"{ent}/geometry", rr.Mesh3D(
                vertex_positions=np.asarray(params["vertices"], dtype=float),
                triangle_indices=np.asarray(params.get("triangles", params.get("faces")),
                                            dtype=np.uint32),
                albedo_factor=color), static=True)
    elif kind == "profile":
        pass  # drawn from its outline below (top and bottom loops + vertical edges)
    elif kind:
        warnings.warn(f"recorder: unknown scene object kind {kind!r}; drawing its outline only",
                      stacklevel=3)
    outline = obj.get("outline")
    if outline is not None:
        pts = np.asarray(outline, dtype=float)
        if pts.ndim == 2 and pts.shape[1] == 2:
            h = float(params.get("height", 0.0))
            loop = np.vstack([pts, pts[:1]])
            if h > 0:
                top = np.column_stack([loop, np.full(len(loop), 0.5 * h)])
                bot = np.column_stack([loop, np.full(len(loop), -0.5 * h)])
                strips = [top, bot] + [np.array([bot[i], top[i]]) for i in range(len(pts))]
            else:
                strips = [np.column_stack([loop, np.zeros(len(loop))])]
        else:
            strips = [pts.reshape(-1, 3)]
        rec.log(f"{ent}/outline", rr.LineStrips3D(strips, colors=[(40, 40, 40, 255)],
                                                  radii=0.0005), static=True)
