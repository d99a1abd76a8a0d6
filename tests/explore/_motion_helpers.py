"""The robot, poses and tick loops shared by the motion tests (``test_motion*.py``; the
``padded`` fixture is in ``conftest.py``).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet_data
from scipy.spatial.transform import Rotation

from explore.haptic.motion import CartesianController
from explore.testing import KinematicRobot
from explore.types import PadGeometry, Pose

DATA = Path(pybullet_data.getDataPath())
IIWA = DATA / "kuka_iiwa" / "model.urdf"
HOME = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])  # pad facing down, 0.64 m out
TOL_M = 5e-4
TOL_RAD = float(np.deg2rad(0.5))


def make_robot(padded: tuple[Path, PadGeometry], **kwargs: object) -> KinematicRobot:
    urdf, pad = padded
    kwargs.setdefault("q0", HOME)
    return KinematicRobot(urdf, "pad_surface", pad, **kwargs)  # type: ignore[arg-type]


def offset(pose: Pose, dp: tuple[float, float, float], axis: str, deg: float) -> Pose:
    """``pose`` moved by ``dp`` (world) and turned by ``deg`` about its own ``axis``."""
    rot = pose.rotation * Rotation.from_euler(axis, deg, degrees=True)
    return Pose(pose.position + np.asarray(dp), rot.as_quat())


def _run(robot: KinematicRobot, ctrl: CartesianController, seconds: float) -> list[Pose]:
    poses = []
    for _ in range(int(round(seconds / robot.dt_s))):
        ctrl.update()
        robot.step()
        poses.append(robot.tool_pose())
    return poses


def _joint_accel_trace(robot, ctrl, script) -> tuple[np.ndarray, np.ndarray]:
    """Run ``script`` (a list of (seconds, action or None)) tick by tick; return the
    commanded joint velocities and the commanded tool twists of every tick."""
    dq, tw = [], []
    for duration, action in script:
        if action is not None:
            action()
        for _ in range(int(round(duration / robot.dt_s))):
            ctrl.update()
            robot.step()
            dq.append(ctrl._dq_cmd.copy())
            tw.append(ctrl.commanded_twist)
    return np.asarray(dq), np.asarray(tw)
