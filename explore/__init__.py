"""explore: autonomous haptic exploration of objects with a robot arm.

Floors (top to bottom; an import only points down, ``tests/test_layering.py`` checks it):
``explore.app`` (CLI, run wiring, recorder, results, batch, dataset collection) → ``planner``
→ ``skills`` → the ground floor: this package without ``explore.app`` (``explore.haptic``,
``explore.recognize``, ``explore.robot``, ``explore.types``, ``explore.config``,
``explore.io``, ...). Beside them the PyBullet simulator ``sim`` implements
:class:`explore.robot.Robot` on the ground floor alone. See ``docs/architecture.md``.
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
