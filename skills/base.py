"""The contract between skills, the control loop and the planner.

A skill is a non-blocking state machine or controller. The control loop (``skills.runtime``)
calls, once per control tick and in this order: ``haptic.update()`` → the planner's tick
(which ticks the running skill's :meth:`SkillRunner.tick`) → ``controller.update()`` →
``robot.step()``. A skill never steps the robot, never sleeps and never reads the wall
clock: it reads ``ctx.haptic.state`` and the robot through the protocol, and commands
``ctx.controller``. ``halt()`` stops the arm safely (hold the current pose).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from explore.haptic.fusion import AlignmentTracker, Contact
from explore.haptic.motion import ArmModel, CartesianController
from explore.haptic.perception import HapticLayer
from explore.robot import Robot

__all__ = ["SkillStatus", "SkillContext", "SkillOutputs", "SkillRunner", "ShapeEstimate"]


class SkillStatus(str, enum.Enum):
    RUNNING = "RUNNING"
    SUCCESS = "SUCCESS"
    FAILURE = "FAILURE"


@dataclass
class ShapeEstimate:
    """What exploration has found so far: the planner keeps one per run on its blackboard."""

    contacts: list[Contact] = field(default_factory=list)
    edges: list[dict[str, Any]] = field(default_factory=list)     # {"start": [x,y,z], "end": [...], "source": skill}
    corners: list[list[float]] = field(default_factory=list)      # world points
    scores: dict[str, float | None] = field(default_factory=dict)  # latest alignment scores
    values: dict[str, Any] = field(default_factory=dict)          # named estimates (radius_m, region_class, ...)

    def to_dict(self) -> dict[str, Any]:
        return {
            "contacts": [c.to_dict() for c in self.contacts],
            "edges": self.edges,
            "corners": self.corners,
            "scores": self.scores,
            "values": self.values,
        }


@dataclass
class SkillContext:
    """Everything a skill may touch; made once per run and shared by every skill."""

    robot: Robot
    haptic: HapticLayer
    controller: CartesianController
    model: ArmModel
    rng: np.random.Generator
    estimate: ShapeEstimate = field(default_factory=ShapeEstimate)
    force_limit_n: float = 20.0

    def time_s(self) -> float:
        return self.robot.time_s()


@dataclass
class SkillOutputs:
    """What one execution of a skill produced (also its trace for tests)."""

    contacts: list[Contact] = field(default_factory=list)
    edges: list[dict[str, Any]] = field(default_factory=list)
    corners: list[list[float]] = field(default_factory=list)
    values: dict[str, Any] = field(default_factory=dict)
    states: list[str] = field(default_factory=list)   # states visited, in order
    failure: str | None = None                         # why it failed, when it did
    max_force_n: float = 0.0
    start_time_s: float | None = None
    end_time_s: float | None = None
    tracker: AlignmentTracker | None = None


@runtime_checkable
class SkillRunner(Protocol):
    """One execution of a skill with bound parameters."""

    name: str

    def start(self, ctx: SkillContext) -> None:
        """Called once before the first tick."""

    def tick(self, ctx: SkillContext) -> SkillStatus:
        """One control tick; must not block."""

    def halt(self, ctx: SkillContext) -> None:
        """Stop safely (hold the pose); called when the planner pre-empts the skill."""

    @property
    def outputs(self) -> SkillOutputs: ...
