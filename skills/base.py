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
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from explore.haptic.fusion import AlignmentTracker, Contact
from explore.haptic.motion import ArmModel, CartesianController
from explore.haptic.perception import HapticLayer
from explore.robot import Robot

__all__ = ["SkillStatus", "SkillContext", "SkillOutputs", "SkillRunner", "ShapeEstimate", "StateTransition"]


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


@dataclass(frozen=True)
class StateTransition:
    """One step of a skill's state machine: a discrete skill's state, a continuous skill's
    phase. ``from_state`` is ``None`` when the skill starts; ``to_state`` is ``"success"`` or
    ``"failure"`` when it ends. ``reason`` says why, where there is a why: the transition's
    ``reason:`` in the skill file, the failure's reason (a halt, the force limit, a safety
    trip), a continuous phase's end (``aligned``, ``corner``, ...)."""

    from_state: str | None
    to_state: str
    time_s: float        # sim time
    reason: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"from": self.from_state, "to": self.to_state, "time_s": self.time_s, "reason": self.reason}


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
    transitions: list[StateTransition] = field(default_factory=list)  # in order, with their reasons

    def set_failure(self, reason: str) -> None:
        """Make ``reason`` why the skill failed: ``failure``, and the reason of the transition
        that ended it (a halt's ``halted`` gives way to the reason the halt had)."""
        self.failure = reason
        if self.transitions and self.transitions[-1].to_state == "failure":
            self.transitions[-1] = replace(self.transitions[-1], reason=reason)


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
