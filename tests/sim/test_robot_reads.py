"""SimRobot's cached reads equal PyBullet's answers at every step, bit for bit."""
from __future__ import annotations

import numpy as np
import pybullet as p

from sim.robot import SimRobot
from sim.world import World


def _link_state(robot: SimRobot, link: int) -> tuple[np.ndarray, np.ndarray]:
    s = p.getLinkState(robot.body, link, computeForwardKinematics=True, physicsClientId=robot.client)
    q = np.asarray(s[5])
    return np.asarray(s[4]), q / float(np.linalg.norm(q))


def test_tool_and_ft_pose_follow_the_arm_step_by_step() -> None:
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")
        rng = np.random.default_rng(0)
        q0 = robot.q_home
        seen = set()
        for k in range(60):
            if k % 10 == 0:
                robot.command_joint_positions(q0 + rng.normal(scale=0.05, size=q0.shape))
            order = (robot.ft_pose, robot.tool_pose) if k % 2 else (robot.tool_pose, robot.ft_pose)
            first, _ = order[0](), order[1]()  # the other pose read in between
            again = order[0]()
            assert again == first and again is not first and again.position is not first.position
            for pose, link in ((robot.tool_pose(), robot.surface_link), (robot.ft_pose(), robot.ft_link)):
                pos, quat = _link_state(robot, link)
                assert np.array_equal(pose.position, pos) and np.array_equal(pose.quat_xyzw, quat)
            seen.add(tuple(first.position.round(6)))
            robot.step()
        assert len(seen) > 30  # the arm moved: the cache followed it
        # a reset teleports the arm without a step: the poses follow at once
        robot.reset(q0 + 0.2)
        pos, quat = _link_state(robot, robot.surface_link)
        assert np.array_equal(robot.tool_pose().position, pos)
        assert np.array_equal(robot.tool_pose().quat_xyzw, quat)
