"""What both skill engines share: the run set-up, primitive calls, the force limit and the
retract, and the end of a run.

A :class:`RunnerBase` is one execution of a compiled skill with bound parameters (the
:class:`~skills.base.SkillRunner` protocol). Every tick it first checks the F/T force (the
magnitude of the filtered contact force) against the lower of its ``force_limit_n`` and the
context's: above it, the running primitive is stopped, the failure reason is kept and the
arm backs off along the pad normal (1 cm at 2 cm/s) before the skill reports FAILURE. The
skill's ``timeout_s`` (sim time) ends it the same way.

Every step of a run — the first state or phase, each one entered after it, the end — is kept
in ``outputs.transitions`` (:class:`~skills.base.StateTransition`: from, to, sim time, the
reason where there is one), for the run's recording and ``result.json``.
"""
from __future__ import annotations

import logging
from typing import Any, cast

import numpy as np
from pydantic import ValidationError

from explore.errors import ExploreError
from explore.expr import ExpressionError
from explore.haptic.fusion import AlignmentTracker, ContactKind
from skills.base import SkillContext, SkillOutputs, SkillStatus, StateTransition
from skills.expr import SkillRuntimeError, resolve
from skills.guards import OutsideContactGuard
from skills.primitives import Depart, DepartParams, Primitive, PrimitiveStatus, SkillRun, contact_view
from skills.spec import CallSpec, CompiledSkill

__all__ = ["RunnerBase", "CallRunner"]

log = logging.getLogger(__name__)

RETRACT_M = 0.01
RETRACT_SPEED_M_S = 0.02


class CallRunner:
    """Runs a list of primitive calls in order, one primitive instance at a time."""

    def __init__(self, calls: list[CallSpec]) -> None:
        self.calls = calls
        self.index = 0
        self.current: Primitive | None = None
        self.failure: str | None = None

    @property
    def done(self) -> bool:
        return self.failure is not None or self.index >= len(self.calls)

    def tick(self, ctx: SkillContext, run: SkillRun, names: Any) -> None:
        """Advance; zero-duration calls finish within the same tick (at most all of them)."""
        for _ in range(len(self.calls) + 1):
            if self.done:
                return
            if self.current is None:
                call = self.calls[self.index]
                ns = names()
                if call.guard is not None and not call.guard.evaluate(ns):
                    self.index += 1
                    continue
                try:
                    if call.static is not None:
                        prm = call.static
                    else:
                        prm = call.primitive.validate(resolve(call.args, ns, call.exprs))
                except ValidationError as exc:
                    err = exc.errors(include_url=False)[0]
                    where = ".".join(str(x) for x in err.get("loc", ()))
                    self.failure = f"{call.location}: '{call.primitive.name}' {where}: {err['msg']}"
                    return
                except (SkillRuntimeError, ExpressionError) as exc:
                    self.failure = str(exc)
                    return
                self.current = call.primitive.factory(prm)
                try:
                    self.current.start(ctx, run)
                except (ExploreError, ValueError) as exc:
                    self._finish(ctx, run)
                    self.failure = f"{call.location}: {call.primitive.name}: {exc}"
                    return
            try:
                status = self.current.tick(ctx, run)
            except (ExploreError, ValueError) as exc:
                status = PrimitiveStatus.FAILED
                self.current.failure = f"{self.current.name}: {exc}"
            if status is PrimitiveStatus.RUNNING:
                return
            if status is PrimitiveStatus.FAILED:
                self.failure = self.current.failure or f"{self.current.name} failed"
            self._finish(ctx, run)
            self.index += 1
            if status is PrimitiveStatus.FAILED:
                return

    def _finish(self, ctx: SkillContext, run: SkillRun) -> None:
        if self.current is not None:
            self.current.end(ctx, run)
            self.current = None

    def stop(self, ctx: SkillContext, run: SkillRun) -> None:
        if self.current is not None:
            self.current.stop(ctx, run)
            self._finish(ctx, run)
        self.index = len(self.calls)


class RunnerBase:
    """Shared state and end-of-run handling of the discrete and continuous runners."""

    def __init__(self, skill: CompiledSkill, params: dict[str, Any]) -> None:
        self.skill = skill
        self.name = skill.name
        self.params = dict(params)
        self._outputs = SkillOutputs()
        self.status = SkillStatus.RUNNING
        self.run: SkillRun | None = None
        self._retract: Primitive | None = None
        self._pending_failure: str | None = None
        self._mode0: str | None = None
        self._started = False
        self._outside: OutsideContactGuard | None = None

    # -- protocol -------------------------------------------------------------------------
    @property
    def outputs(self) -> SkillOutputs:
        return self._outputs

    def start(self, ctx: SkillContext) -> None:
        t = ctx.time_s()
        self._outputs = SkillOutputs(start_time_s=t)
        tracker = AlignmentTracker(ctx.robot.pad.size_m, accept_unsafe=False)
        self._outputs.tracker = tracker
        pad_size = cast("tuple[float, float]", tuple(ctx.robot.pad.size_m))  # the pad's (l_x, l_y)
        self.run = SkillRun(self.name, self.params, self._outputs, tracker, pad_size, t, ctx=ctx)
        self.run.vars = self._initial_vars()
        self._mode0 = ctx.haptic.sensors
        self._outside = OutsideContactGuard(ctx.robot, ctx.model)
        self.run.scratch["outside_guard"] = self._outside
        self._started = True
        self.status = SkillStatus.RUNNING
        ctx.controller.hold()

    def halt(self, ctx: SkillContext) -> None:
        if self.status is SkillStatus.RUNNING and self._started:
            self._stop_motion(ctx)
            self._finish(ctx, SkillStatus.FAILURE, "halted")
        ctx.controller.hold()

    # -- helpers --------------------------------------------------------------------------
    def _initial_vars(self) -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in self.skill.spec.vars.items():
            e = self.skill.exprs.get(("vars", k))
            out[k] = e.evaluate(self.params) if e is not None else _copy(v)
        return out

    def _stop_motion(self, ctx: SkillContext) -> None:
        """Stop whatever primitive is running (engine specific)."""

    def _guard(self, ctx: SkillContext) -> SkillStatus | None:
        """Force limit, retract and timeout; a status when the tick ends here."""
        run = self.run
        assert run is not None
        s = ctx.haptic.state
        f = float(s.kinesthetic.force_n)
        self._outputs.max_force_n = max(self._outputs.max_force_n, f)
        if self._retract is not None:
            st = self._retract.tick(ctx, run)
            if st is PrimitiveStatus.RUNNING and ctx.time_s() - self._retract_t0 < 3.0:
                return SkillStatus.RUNNING
            self._retract.end(ctx, run)
            self._retract = None
            ctx.controller.hold()
            self._finish(ctx, SkillStatus.FAILURE, self._pending_failure)
            return self.status
        limit = min(float(self.params["force_limit_n"]), float(ctx.force_limit_n))
        if f > limit:
            self._stop_motion(ctx)
            where = f" in {run.state_name}" if run.state_name else ""
            self._begin_retract(ctx, f"force {f:.1f} N above the limit {limit:g} N{where}")
            return SkillStatus.RUNNING
        if self._outside is not None:
            R = s.tool_pose.R
            w = s.kinesthetic.contact_wrench
            why = self._outside.check(R @ np.asarray(w.force, float), R @ np.asarray(w.torque, float))
            if why is not None:
                self._stop_motion(ctx)
                where = f" in {run.state_name}" if run.state_name else ""
                self._begin_retract(ctx, why + where)
                return SkillStatus.RUNNING
        if ctx.time_s() - run.start_time_s > float(self.params["timeout_s"]):
            self._stop_motion(ctx)
            self._begin_retract(ctx, f"timed out after {self.params['timeout_s']:g} s{' in ' + run.state_name if run.state_name else ''}")
            return SkillStatus.RUNNING
        return None

    def _begin_retract(self, ctx: SkillContext, reason: str) -> None:
        """Back off along the pad normal, then fail with ``reason``."""
        log.info("%s: %s; retracting", self.name, reason)
        self._pending_failure = reason
        if not ctx.haptic.state.in_contact:
            ctx.controller.hold()
            self._finish(ctx, SkillStatus.FAILURE, reason)
            return
        ctx.controller.hold()
        self._retract = Depart(DepartParams(distance_m=RETRACT_M, speed_m_s=RETRACT_SPEED_M_S))
        self._retract.start(ctx, self.run)  # type: ignore[arg-type]
        self._retract_t0 = ctx.time_s()

    def _transition_to(self, ctx: SkillContext, state: str, reason: str | None = None) -> None:
        """Record the step from the current state (``None`` before the first) to ``state``."""
        run = self.run
        assert run is not None
        self._outputs.transitions.append(
            StateTransition(run.state_name or None, state, ctx.time_s(), reason))

    def _finish(self, ctx: SkillContext, status: SkillStatus, failure: str | None = None,
                reason: str | None = None) -> None:
        """End the run with ``status``; its last transition carries the failure (a failure)
        or ``reason`` (a success)."""
        run = self.run
        assert run is not None
        self.status = status
        out = self._outputs
        if status is SkillStatus.FAILURE:
            out.failure = failure or out.failure or "failed"
        self._transition_to(ctx, status.value.lower(), out.failure if status is SkillStatus.FAILURE else reason)
        out.end_time_s = ctx.time_s()
        for name in self.skill.spec.outputs:
            if name in run.vars:
                out.values[name] = _copy(run.vars[name])
        if self._mode0 is not None:
            ctx.haptic.sensors = self._mode0  # type: ignore[assignment]
        if self._outside is not None:
            log.info("%s: unexplained joint torque peaked at %.3f of the effort limit", self.name,
                     self._outside.peak_ratio)
        ctx.controller.hold()

    def _names(self, ctx: SkillContext) -> dict[str, Any]:
        """The expression namespace (discrete engine names, params, vars)."""
        run = self.run
        assert run is not None
        cs = run.outputs.contacts
        t = ctx.time_s()
        ev = run.events[-1] if run.events else ""
        ns: dict[str, Any] = dict(self.params)
        ns.update(
            event=ev, events=list(run.events), contact=contact_view(run.contact), found=run.last_found,
            travel_m=run.last_travel_m, corner=run.corner_found, n_contacts=len(cs),
            n_ts=sum(1 for c in cs if c.kind is ContactKind.TS), n_fts=sum(1 for c in cs if c.kind is ContactKind.FTS),
            n_corners=len(run.outputs.corners), travel_sign=run.direction, time_s=t - run.start_time_s,
            haptic_mode=ctx.haptic.sensors, scores=dict(ctx.estimate.scores),
            pad_length_m=float(run.pad_size_m[0]), pad_width_m=float(run.pad_size_m[1]),
        )
        ns.update(run.vars)
        return ns


def _copy(v: Any) -> Any:
    if isinstance(v, list):
        return [_copy(x) for x in v]
    if isinstance(v, dict):
        return {k: _copy(x) for k, x in v.items()}
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v
