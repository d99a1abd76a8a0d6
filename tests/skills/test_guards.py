"""skills.guards: the arm pushing on something outside the pad shows in the joint torques."""
from __future__ import annotations

import numpy as np
import pytest

from explore.haptic.motion import CartesianController
from explore.testing import KinematicRobot, padded_urdf
from explore.types import Pose, Wrench
from skills.guards import OUTSIDE_CONTACT_FRACTION, OutsideContactGuard

HOME = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
PRESS_N = 10.0


class _Pushed(KinematicRobot):
    """A KinematicRobot whose measured joint torques carry an extra load from ``t_on`` on
    (something pushing on a link, felt by no sensor)."""

    extra = np.zeros(7)
    t_on = np.inf

    def joint_state(self):  # type: ignore[no-untyped-def]
        js = super().joint_state()
        if self.time_s() >= self.t_on:
            return type(js)(js.q, js.dq, js.tau + self.extra, js.time_s)
        return js


def _press(t: float, tool: Pose) -> Wrench:
    return Wrench(np.array([0.0, 0.0, PRESS_N]), np.zeros(3), frame="world")  # the object pushes up


@pytest.mark.parametrize("arm", ["iiwa", "panda"])
def test_a_press_on_the_pad_while_moving_is_explained_and_a_push_on_a_link_is_not(arm: str) -> None:
    urdf, pad = padded_urdf(arm)
    q0 = HOME if arm == "iiwa" else np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785])
    robot = _Pushed(urdf, "pad_surface", pad, q0=q0, external_wrench=_press)
    ctrl = CartesianController(robot)
    guard = OutsideContactGuard(robot, robot.arm)
    start = robot.tool_pose()
    ctrl.set_target_pose(Pose(start.position + np.array([0.05, 0.03, -0.02]), start.quat_xyzw))
    f_w, m_w = np.array([0.0, 0.0, PRESS_N]), np.zeros(3)
    for _ in range(800):  # moving and pressing: the pad's wrench explains the torques
        ctrl.update()
        robot.step()
        assert guard.check(f_w, m_w) is None
    assert guard.peak_ratio < 0.01
    # without the pad's wrench the same torques are unexplained (the check uses it)
    ctrl.update()
    robot.step()
    r = guard.unexplained(np.zeros(3), np.zeros(3))
    assert r is not None and np.abs(r).max() > 0.5
    # a push on the elbow worth 1.5x the threshold, felt by no sensor: stops after hold_s
    effort = robot.joint_limits.effort
    robot.extra = np.zeros(robot.n_joints)
    robot.extra[3] = 1.5 * OUTSIDE_CONTACT_FRACTION * effort[3]
    robot.t_on = robot.time_s() + robot.dt_s
    why = None
    ticks = 0
    while why is None and ticks < 50:
        ctrl.update()
        robot.step()
        ticks += 1
        why = guard.check(f_w, m_w)
    assert why is not None and "joint 3" in why and "outside the pad" in why
    assert ticks * robot.dt_s >= guard.hold_s  # not on the first tick
    assert ticks * robot.dt_s <= guard.hold_s + 3 * robot.dt_s


@pytest.mark.parametrize("arm", ["iiwa", "panda"])
def test_under_impedance_control_free_motion_is_explained(arm: str) -> None:
    """The outside-pad check on the simulated arm in the controller's impedance mode: the
    joint torques it applies are the ones measured (sim.robot), so a free motion leaves
    nothing unexplained (it drifted to 10 % of the iiwa's joint 1 effort in 13 s while the
    reading was PyBullet's disabled velocity motor's)."""
    from explore.haptic.motion import ArmModel
    from sim.robot import SimRobot
    from sim.world import World

    with World(seed=0) as world:
        robot = SimRobot(world, arm)
        model = ArmModel.from_robot(robot)
        ctrl = CartesianController(robot, model)
        guard = OutsideContactGuard(robot, model)
        ctrl.set_mode("impedance")
        ctrl.set_twist([0.0, 0.015, -0.015])
        start = robot.tool_pose().position
        for _ in range(3000):
            ctrl.update()
            robot.step()
            assert guard.check(np.zeros(3), np.zeros(3)) is None
        assert guard.peak_ratio < 0.02, guard.peak_ratio
        assert np.linalg.norm(robot.tool_pose().position - start) > 0.05  # it moved
