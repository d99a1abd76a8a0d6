"""The Robot protocol: the one door to an arm.

Skills and the haptic layer talk to an arm only through this protocol. The PyBullet
simulator (``sim.SimRobot``) implements it; a real driver or a log player can implement it
later without touching a skill. Everything is in simulation (or robot) time, never wall time.
"""
from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

__all__ = ["Robot", "JointLimits"]


class JointLimits:
    """Per-joint limits in URDF joint order (rad, rad/s, N·m)."""

    def __init__(self, lower: NDArray, upper: NDArray, velocity: NDArray, effort: NDArray) -> None:
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.velocity = np.asarray(velocity, dtype=float)
        self.effort = np.asarray(effort, dtype=float)


@runtime_checkable
class Robot(Protocol):
    """An arm with a wrist F/T sensor and a tactile pad.

    Frames: ``world``; the F/T sensor frame ``ft`` (wrench readings are in its axes, about
    its origin); the pad surface frame ``tool`` (origin at the centre of the contact surface,
    z = outward normal, x = long side of the pad). ``urdf_path`` describes the arm *with*
    the pad, so a kinematics library can model it; ``tool_frame`` names the pad surface
    frame in that URDF.
    """

    urdf_path: Path
    tool_frame: str
    joint_names: tuple[str, ...]
    dt_s: float
    pad: PadGeometry
    tactile_spec: TactileSensorSpec
    ft_spec: ForceTorqueSensorSpec

    @property
    def n_joints(self) -> int: ...

    @property
    def gravity(self) -> NDArray:
        """World gravity vector, m/s²."""
        ...

    @property
    def joint_limits(self) -> JointLimits: ...

    def time_s(self) -> float:
        """Current simulation (or robot) time."""
        ...

    def joint_state(self) -> JointState: ...

    def tool_pose(self) -> Pose:
        """Pose of the pad surface frame in the world."""
        ...

    def ft_pose(self) -> Pose:
        """Pose of the F/T sensor frame in the world."""
        ...

    def raw_wrench(self) -> Wrench:
        """Raw F/T reading in the sensor frame: includes the pad's weight, bias and noise."""
        ...

    def raw_tactile(self) -> TactileFrame:
        """The latest tactile frame (sample-and-hold at the sensor's frame rate)."""
        ...

    def command_joint_positions(self, q: NDArray, dq: NDArray | None = None) -> None:
        """Position mode: track ``q`` (and feed-forward ``dq``) from the next step on."""
        ...

    def command_joint_torques(self, tau: NDArray) -> None:
        """Torque mode: apply ``tau`` (N·m) at the next step; gravity is *not* added."""
        ...

    def step(self, n: int = 1) -> None:
        """Advance the arm's clock by ``n`` control periods of ``dt_s``."""
        ...
