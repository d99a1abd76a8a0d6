"""Cartesian moves on the PyBullet arm reach their targets within 0.5 mm / 0.5°."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.types import Pose
from sim.robot import SimRobot
from sim.world import World

MOVES = [
    (np.array([0.10, 0.0, 0.0]), np.zeros(3)),
    (np.array([0.0, -0.08, 0.05]), np.array([0.0, 0.0, 20.0])),
    (np.array([-0.05, 0.05, -0.05]), np.array([15.0, -10.0, 0.0])),
]


@pytest.mark.parametrize("arm", ["iiwa", "panda"])
@pytest.mark.parametrize("frame", ["world", "tool"])
def test_position_mode_reaches_targets(arm: str, frame: str) -> None:
    with World(seed=0) as world:
        robot = SimRobot(world, arm)
        model = ArmModel.from_robot(robot)
        ctrl = CartesianController(robot, model, mode="position", max_linear_speed_m_s=0.15)
        for dp, drpy in MOVES:
            start = robot.tool_pose()
            delta = Pose.from_rotation(dp, Rotation.from_euler("xyz", np.deg2rad(drpy)))
            target = start @ delta if frame == "tool" else Pose(start.position + dp,
                                                                 (delta.rotation * start.rotation).as_quat())
            assert move_to(robot, ctrl, target, timeout_s=6.0)
            robot.step(200)  # settle, then measure the real (not commanded) pose
            err_m, err_rad = robot.tool_pose().distance_to(target)
            assert err_m < 5e-4, f"{arm}: {err_m * 1e3:.3f} mm"
            assert np.rad2deg(err_rad) < 0.5, f"{arm}: {np.rad2deg(err_rad):.3f} deg"


def test_twist_in_tool_frame_moves_along_the_pad_normal() -> None:
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")
        ctrl = CartesianController(robot, ArmModel.from_robot(robot))
        start = robot.tool_pose()
        ctrl.set_twist([0.0, 0.0, 0.02], frame="tool")  # 2 cm/s along +z_tool (down here)
        for _ in range(1000):
            ctrl.update()
            robot.step()
        ctrl.hold()
        for _ in range(300):
            ctrl.update()
            robot.step()
        moved = robot.tool_pose().position - start.position
        along = moved @ start.R[:, 2]
        assert along == pytest.approx(0.02, abs=2e-3)
        assert np.linalg.norm(moved - along * start.R[:, 2]) < 1e-3


def test_impedance_mode_holds_near_target() -> None:
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")
        ctrl = CartesianController(robot, ArmModel.from_robot(robot), mode="impedance")
        start = robot.tool_pose()
        target = Pose(start.position + np.array([0.03, 0.0, 0.02]), start.quat_xyzw)
        ctrl.set_target_pose(target)
        for _ in range(2500):
            ctrl.update()
            robot.step()
        err_m, err_rad = robot.tool_pose().distance_to(target)
        assert err_m < 3e-3 and np.rad2deg(err_rad) < 1.0
