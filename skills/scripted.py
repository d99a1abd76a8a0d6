"""The one scripted-skill fake: a :class:`~skills.base.SkillRunner` that plays a script
(statuses per tick, contacts, edges, corners, values, scores), for tests of the planner, the
runtime and the safety monitor without a simulator. :mod:`skills.testing` and
:mod:`planner.testing` re-export it.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from explore.haptic.fusion import Contact
from explore.types import Pose
from skills.base import SkillContext, SkillOutputs, SkillStatus

__all__ = ["FixedScores", "ScriptedRun", "ScriptedSkill"]


class FixedScores:
    """Stands in for an :class:`~explore.haptic.fusion.AlignmentTracker` with set scores."""

    def __init__(self, scores: Mapping[str, float | None]) -> None:
        self._scores = dict(scores)

    def scores(self, tool_pose: Pose) -> dict[str, float | None]:
        return dict(self._scores)


@dataclass
class ScriptedRun:
    """What one execution of a scripted skill does.

    ``statuses``: the status of each tick (the last one must end the run). ``contacts``:
    contact ``k`` is added on tick ``k`` (extra contacts all on the last tick).
    ``edges``/``corners``/``values``/``scores`` are added when the run ends; ``scores`` sets a
    :class:`FixedScores` tracker, ``tracker`` a real one (contacts are added to it).
    """

    statuses: Sequence[SkillStatus | str] = ("RUNNING", "SUCCESS")
    contacts: Sequence[Contact] = ()
    edges: Sequence[Mapping[str, Any]] = ()
    corners: Sequence[Sequence[float]] = ()
    values: Mapping[str, Any] = field(default_factory=dict)
    scores: Mapping[str, float | None] | None = None
    tracker: Any = None
    failure: str = "scripted failure"

    def __post_init__(self) -> None:
        self.statuses = tuple(SkillStatus(s) for s in self.statuses)
        if not self.statuses:
            raise ValueError("a scripted run needs at least one status")
        for s in self.statuses[:-1]:
            if s != SkillStatus.RUNNING:
                raise ValueError(f"only the last scripted status may end the run, got {list(self.statuses)}")

    @classmethod
    def forever(cls, **kw: Any) -> "ScriptedRun":
        """A run that stays RUNNING until halted."""
        return cls(statuses=("RUNNING",), **kw)


class ScriptedSkill:
    """A :class:`~skills.base.SkillRunner` playing a :class:`ScriptedRun` (or just
    ``statuses``, one per tick: ``ScriptedSkill(statuses=["RUNNING", "SUCCESS"])``).

    After the scripted statuses the last one repeats (a run scripted ``("RUNNING",)`` runs
    until halted). Ticking after the run ended or after ``halt`` raises ``RuntimeError``:
    the planner must start a fresh runner instead.
    """

    def __init__(self, name: str = "scripted", run: ScriptedRun | None = None,
                 params: Mapping[str, Any] | None = None, *,
                 statuses: Sequence[SkillStatus | str] | None = None) -> None:
        if statuses is not None and run is not None:
            raise ValueError("give a ScriptedSkill its run or its statuses, not both")
        self.name = name
        self.run = ScriptedRun(statuses=statuses) if statuses is not None else (run or ScriptedRun())
        self.params = dict(params or {})
        self.events: list[str] = []
        self.ticks = 0
        self.halts = 0
        self.started = False
        self.finished: SkillStatus | None = None
        self._outputs = SkillOutputs()

    @property
    def outputs(self) -> SkillOutputs:
        return self._outputs

    @property
    def halted(self) -> bool:
        return self.halts > 0

    def start(self, ctx: SkillContext) -> None:
        if self.started:
            raise RuntimeError(f"ScriptedSkill {self.name!r} started twice")
        self.started = True
        self.events.append("start")
        self._outputs.start_time_s = _time(ctx)
        self._outputs.states.append("start")
        if self.run.tracker is not None:
            self._outputs.tracker = self.run.tracker

    def tick(self, ctx: SkillContext) -> SkillStatus:
        if not self.started:
            raise RuntimeError(f"ScriptedSkill {self.name!r} ticked before start")
        if self.halted:
            raise RuntimeError(f"ScriptedSkill {self.name!r} ticked after it was halted")
        if self.finished is not None:
            raise RuntimeError(f"ScriptedSkill {self.name!r} ticked after it ended ({self.finished.value})")
        k = self.ticks
        self.ticks += 1
        statuses = self.run.statuses
        status = SkillStatus(statuses[min(k, len(statuses) - 1)])
        ending = status != SkillStatus.RUNNING
        new = list(self.run.contacts[k:k + 1])
        if ending:
            new += list(self.run.contacts[k + 1:])
        for c in new:
            self._outputs.contacts.append(c)
            self._outputs.max_force_n = max(self._outputs.max_force_n, c.force_n)
            if self.run.tracker is not None:
                self.run.tracker.add(c)
        self.events.append(f"tick:{status.value}")
        if ending:
            self._finish(ctx, status)
        return status

    def halt(self, ctx: SkillContext) -> None:
        self.halts += 1
        self.events.append("halt")
        self._outputs.end_time_s = _time(ctx)

    def _finish(self, ctx: SkillContext, status: SkillStatus) -> None:
        self.finished = status
        out = self._outputs
        out.edges.extend(dict(e) for e in self.run.edges)
        out.corners.extend([float(x) for x in c] for c in self.run.corners)
        out.values.update(self.run.values)
        if self.run.scores is not None:
            out.tracker = FixedScores(self.run.scores)  # type: ignore[assignment]
        if status == SkillStatus.FAILURE:
            out.failure = self.run.failure
        out.end_time_s = _time(ctx)
        out.states.append(status.value.lower())


def _time(ctx: Any) -> float | None:
    try:
        return float(ctx.time_s())
    except Exception:  # a bare stand-in context without a robot
        return None
