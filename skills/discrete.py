"""The discrete engine: a skill as a state machine over primitive calls (seed 003, 2.2.1).

Each visit of a state runs its calls in order (non-blocking, one primitive per tick at
most), then applies its ``set``, then takes the first transition whose ``when`` holds. A
failed primitive skips the rest of the visit (``failed`` / ``failure`` tell the
transitions); a visit longer than the state's ``timeout_s`` is stopped and raises
``timeout``. When no transition holds the skill fails, naming the state. At most one
transition is taken per tick, so a state machine can never spin inside one tick.
"""
from __future__ import annotations

import logging
from typing import Any

from skills.base import SkillContext, SkillStatus
from skills.engine import CallRunner, RunnerBase, _copy
from skills.spec import CompiledSkill

__all__ = ["DiscreteRunner"]

log = logging.getLogger(__name__)


class DiscreteRunner(RunnerBase):
    """One execution of a discrete skill (a :class:`~skills.base.SkillRunner`)."""

    def __init__(self, skill: CompiledSkill, params: dict[str, Any]) -> None:
        super().__init__(skill, params)
        self.state: str = ""
        self._calls: CallRunner | None = None
        self._visit_t0 = 0.0
        self._visits: dict[str, int] = {}
        self._failure: str | None = None

    def start(self, ctx: SkillContext) -> None:
        super().start(ctx)
        spec = self.skill.spec
        assert spec.states is not None
        self._visits = {}
        self._enter(ctx, spec.initial or next(iter(spec.states)))

    def _enter(self, ctx: SkillContext, state: str, reason: str | None = None) -> None:
        run = self.run
        assert run is not None
        self._transition_to(ctx, state, reason)
        self.state = state
        run.state_name = state
        run.events = []
        run.contact = None
        run.corner_found = False
        self._failure = None
        self._visits[state] = self._visits.get(state, 0) + 1
        self._outputs.states.append(state)
        self._visit_t0 = ctx.time_s()
        self._calls = CallRunner(self.skill.calls[("states", state)])
        t = self.skill.exprs.get(("states", state, "timeout_s"))
        self._timeout = float(t.evaluate(self._names(ctx))) if t is not None else None

    def _stop_motion(self, ctx: SkillContext) -> None:
        if self._calls is not None and self.run is not None:
            self._calls.stop(ctx, self.run)

    def _names(self, ctx: SkillContext) -> dict[str, Any]:
        ns = super()._names(ctx)
        ns["state_time_s"] = ctx.time_s() - self._visit_t0
        ns["visits"] = self._visits.get(self.state, 0)
        ns["failed"] = self._failure is not None
        ns["failure"] = self._failure or ""
        return ns

    def tick(self, ctx: SkillContext) -> SkillStatus:
        if self.status is not SkillStatus.RUNNING or self.run is None:
            return self.status
        st = self._guard(ctx)
        if st is not None:
            return st
        run = self.run
        calls = self._calls
        assert calls is not None
        if not calls.done:
            if self._timeout is not None and ctx.time_s() - self._visit_t0 > self._timeout:
                calls.stop(ctx, run)
                run.raise_event("timeout")
            else:
                calls.tick(ctx, run, lambda: self._names(ctx))
                if not calls.done:
                    return SkillStatus.RUNNING
        if calls.failure is not None:
            self._failure = calls.failure
            log.debug("%s/%s: %s", self.name, self.state, calls.failure)
        return self._transition(ctx)

    def _transition(self, ctx: SkillContext) -> SkillStatus:
        run = self.run
        assert run is not None and self.skill.spec.states is not None
        base = ("states", self.state)
        ex = self.skill.exprs
        state = self.skill.spec.states[self.state]
        for var in state.set:
            run.vars[var] = _copy(ex[base + ("set", var)].evaluate(self._names(ctx)))
        for i, tr in enumerate(state.transitions):
            key = base + ("transitions", i)
            when = ex.get(key + ("when",))
            ns = self._names(ctx)
            if when is not None and not when.evaluate(ns):
                continue
            for var in tr.set:
                run.vars[var] = _copy(ex[key + ("set", var)].evaluate(ns))
            if tr.goto == "success":
                self._outputs.states.append("success")
                self._finish(ctx, SkillStatus.SUCCESS, reason=tr.reason)
            elif tr.goto == "failure":
                self._outputs.states.append("failure")
                reason = tr.reason or self._failure or f"state '{self.state}' went to failure"
                self._finish(ctx, SkillStatus.FAILURE, reason)
            else:
                self._enter(ctx, tr.goto, tr.reason)
            return self.status
        reason = self._failure or f"no transition of state '{self.state}' holds (events {run.events})"
        self._outputs.states.append("failure")
        self._finish(ctx, SkillStatus.FAILURE, reason)
        return self.status
