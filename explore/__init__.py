"""explore: autonomous haptic exploration of objects with a robot arm.

Layers (top to bottom): ``explore.cli``/``explore.run`` → ``planner`` → ``skills`` →
``explore.haptic`` → ``explore.recognize`` → ``explore.robot``/``explore.types``; the PyBullet
simulator ``sim`` implements :class:`explore.robot.Robot`.
"""
from explore.errors import ConfigError, ExploreError
from explore.robot import Robot
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

__all__ = [
    "ConfigError",
    "ExploreError",
    "JointState",
    "PadGeometry",
    "Pose",
    "Robot",
    "TactileFrame",
    "Wrench",
]
__version__ = "0.1.0"
