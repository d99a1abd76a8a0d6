"""The control loop: one tick is ``haptic.update()`` → safety check → ``on_tick()`` →
safety enforcement → ``controller.update()`` → ``robot.step()``.

``on_tick`` is the planner's tree tick (which ticks the running skill) or, for tests and
benches, :meth:`Runtime.run_skill`'s own tick of one skill. The runtime owns the
:class:`~skills.base.SkillContext` (robot, haptic layer, Cartesian controller, arm model, the
run's generator, the shape estimate) and keeps the largest F/T force of the whole run and
the largest joint torque as a share of its effort limit (``max_joint_torque_ratio``).
Skills never step the robot: only :meth:`Runtime.tick` does.

The safety monitor (:class:`explore.haptic.safety.SafetyMonitor`) is part of every tick and
has no off switch: it checks the readings before any skill ticks and, after a violation,
commands the retract after the skills' tick. Every skill runner the runtime executes —
through :meth:`Runtime.run_skill` or a library wrapped by :meth:`Runtime.guard` (which
``explore.app.run`` hands to the planner) — is a :class:`MonitoredRunner`: a trip while it runs
halts it and makes it a FAILURE with the monitor's reason, which the planner sees like any
other skill failure; a skill started while the monitor retracts waits for it.
"""
from __future__ import annotations

import logging
from typing import Any, Callable, Sequence

import numpy as np

from explore.haptic.motion import ArmModel, CartesianController
from explore.haptic.perception import HapticLayer
from explore.haptic.safety import SafetyLimits, SafetyMonitor
from explore.robot import Robot
from explore.types import Pose
from skills.base import ShapeEstimate, SkillContext, SkillOutputs, SkillRunner, SkillStatus

__all__ = ["Runtime", "MonitoredRunner", "MonitoredLibrary"]

log = logging.getLogger(__name__)


class Runtime:
    """One run's control loop around a robot.

    ``haptic``, ``controller`` and ``model`` are built for ``robot`` when not given
    (position-mode Cartesian control). ``rng`` is the run's generator (default: seed 0).
    ``force_limit_n`` is the context's limit, the default skills are bound against, and the
    safety monitor's (with the F/T range, the tighter wins). ``workspace_m`` is the box
    (min xyz, max xyz) in the robot base frame (``base``) the pad must stay in (default
    :data:`explore.haptic.safety.DEFAULT_WORKSPACE_M`).
    """

    def __init__(self, robot: Robot, haptic: HapticLayer | None = None,
                 controller: CartesianController | None = None, model: ArmModel | None = None,
                 rng: np.random.Generator | None = None, force_limit_n: float = 20.0,
                 estimate: ShapeEstimate | None = None,
                 workspace_m: tuple[Sequence[float], Sequence[float]] | None = None,
                 base: Pose | None = None) -> None:
        if not force_limit_n > 0:
            raise ValueError(f"force_limit_n must be positive, got {force_limit_n}")
        self.robot = robot
        self.model = model if model is not None else (controller.model if controller is not None
                                                      else ArmModel.from_robot(robot))
        self.controller = controller if controller is not None else CartesianController(robot, self.model)
        self.haptic = haptic if haptic is not None else HapticLayer(robot)
        self.rng = rng if rng is not None else np.random.default_rng(0)
        self.ctx = SkillContext(robot, self.haptic, self.controller, self.model, self.rng,
                                estimate if estimate is not None else ShapeEstimate(), float(force_limit_n))
        self.ticks = 0
        self.max_force_n = 0.0
        self.max_normal_force_n = 0.0
        #: largest |tau_j| / effort_j over every joint and tick (joints without an effort limit left out)
        self.max_joint_torque_ratio = 0.0
        effort = np.asarray(robot.joint_limits.effort, dtype=float)
        self._inv_effort = np.where(effort > 0, 1.0 / np.where(effort > 0, effort, 1.0), 0.0)
        #: every safety trip that ended a skill: {skill, primitive, state, time_s, kind, reason}
        self.trips: list[dict[str, Any]] = []
        limits = SafetyLimits.for_robot(robot, float(force_limit_n), workspace_m, base)
        self._safety = SafetyMonitor(robot, self.controller, limits, self.haptic.health)

    @property
    def safety(self) -> SafetyMonitor:
        """The run's safety monitor (for reports; it cannot be replaced or switched off)."""
        return self._safety

    def guard(self, library: Any) -> "MonitoredLibrary":
        """``library`` whose runners all pass through this runtime's safety monitor."""
        return MonitoredLibrary(library, self._safety, self.trips)

    def time_s(self) -> float:
        return self.robot.time_s()

    def tick(self, on_tick: Callable[[], None] | None = None) -> None:
        """One control tick (the only place the robot is stepped)."""
        s = self.haptic.update()
        f = float(s.kinesthetic.force_n)
        if f > self.max_force_n:
            self.max_force_n = f
        fn = s.normal_force_n
        if fn > self.max_normal_force_n:
            self.max_normal_force_n = fn
        safety = self._safety
        trips = safety.trip_count
        safety.check(s)
        if safety.trip_count > trips:
            self.controller.stop()  # a trip stops short; hand-overs brake (controller.hold)
        if on_tick is not None:
            on_tick()
        safety.enforce()
        self.controller.update()
        self.robot.step()
        self.ticks += 1
        r = float(np.max(np.abs(self.robot.joint_state().tau) * self._inv_effort, initial=0.0))
        if r > self.max_joint_torque_ratio:
            self.max_joint_torque_ratio = r

    def settle(self, duration_s: float) -> None:
        """Tick with nothing but the controller holding its pose (set-up, between skills)."""
        self.controller.hold()
        n = int(round(duration_s / self.robot.dt_s))
        for _ in range(n):
            self.tick()

    def run_skill(self, runner: SkillRunner, timeout_s: float = 600.0) -> tuple[SkillStatus, SkillOutputs]:
        """Start ``runner`` and tick it until it ends or ``timeout_s`` of sim time pass
        (then it is halted and reported as a FAILURE). The runner passes through the safety
        monitor (:class:`MonitoredRunner`)."""
        if not isinstance(runner, MonitoredRunner):
            runner = MonitoredRunner(runner, self._safety, self.trips)
        runner.start(self.ctx)
        status: list[SkillStatus] = [SkillStatus.RUNNING]

        def on_tick() -> None:
            status[0] = runner.tick(self.ctx)

        t_end = self.time_s() + timeout_s
        while status[0] is SkillStatus.RUNNING:
            if self.time_s() >= t_end:
                runner.halt(self.ctx)
                out = runner.outputs
                out.set_failure(f"run_skill timed out after {timeout_s:g} s")
                self._finish_retract()
                return SkillStatus.FAILURE, out
            self.tick(on_tick)
        self._finish_retract()
        return status[0], runner.outputs

    def _finish_retract(self) -> None:
        """Tick until the monitor is armed again (a trip's retract and hold take < 1.5 s)."""
        m = self._safety
        t_end = self.time_s() + m.retract_timeout_s + m.hold_s + 0.5
        while not m.armed and self.time_s() < t_end:
            self.tick()


class MonitoredRunner:
    """A skill runner under the safety monitor.

    ``start`` starts the skill at once when the monitor is armed, else on the first tick
    after it re-armed (the skill waits out a retract). From then on, a trip of the monitor
    halts the skill and ends it as a FAILURE whose ``outputs.failure`` is
    ``"safety monitor: <reason>"`` (and the skill's state, when it has one). While it runs,
    its ``force_limit_n`` parameter (if lower) tightens the monitor's force limit. A trip that
    ends the skill is appended to ``trips`` (the runtime's list, when given) as ``{skill,
    primitive, state, time_s, kind, reason}``.
    """

    def __init__(self, inner: SkillRunner, monitor: SafetyMonitor,
                 trips: list[dict[str, Any]] | None = None) -> None:
        self.inner = inner
        self.name = inner.name
        self._monitor = monitor
        self._ctx: SkillContext | None = None
        self._started = False
        self._done = False
        self._trips0 = 0
        self._own = SkillOutputs()
        self._trips = trips
        params = getattr(inner, "params", None)
        self._limit = params.get("force_limit_n") if isinstance(params, dict) else None

    @property
    def outputs(self) -> SkillOutputs:
        return self.inner.outputs if self._started else self._own

    def start(self, ctx: SkillContext) -> None:
        self._ctx = ctx
        self._own = SkillOutputs(start_time_s=ctx.time_s())
        if self._monitor.armed:
            self._start(ctx)

    def _start(self, ctx: SkillContext) -> None:
        self._started = True
        self._trips0 = self._monitor.trip_count
        self._monitor.set_skill_limit(id(self), self._limit)
        self.inner.start(ctx)

    def tick(self, ctx: SkillContext) -> SkillStatus:
        if self._done:
            return SkillStatus.FAILURE
        m = self._monitor
        if not self._started:
            if not m.armed:
                return SkillStatus.RUNNING
            self._start(ctx)
        if m.trip_count > self._trips0:
            return self._fail(ctx)
        status = SkillStatus(self.inner.tick(ctx))
        if status is not SkillStatus.RUNNING:
            m.clear_skill_limit(id(self))
        return status

    def _fail(self, ctx: SkillContext) -> SkillStatus:
        m = self._monitor
        v = m.last_violation
        state = getattr(getattr(self.inner, "run", None), "state_name", None)
        reason = "safety monitor: " + (v.reason if v is not None else "tripped") + (f" in {state}" if state else "")
        if self._trips is not None:
            self._trips.append({"skill": self.name, "primitive": _active_primitive(self.inner),
                                "state": state or None, "time_s": v.time_s if v is not None else ctx.time_s(),
                                "kind": v.kind if v is not None else None,
                                "reason": v.reason if v is not None else "tripped"})
        self.inner.halt(ctx)
        out = self.inner.outputs
        out.set_failure(reason)  # also the reason of the halt's transition
        if out.end_time_s is None:
            out.end_time_s = ctx.time_s()
        m.clear_skill_limit(id(self))
        self._done = True
        log.info("%s: %s", self.name, reason)
        return SkillStatus.FAILURE

    def halt(self, ctx: SkillContext) -> None:
        self._monitor.clear_skill_limit(id(self))
        if self._started and not self._done:
            self.inner.halt(ctx)
        elif not self._started:
            self._own.failure = self._own.failure or "halted before it started (safety monitor holding)"
            self._own.end_time_s = ctx.time_s()


def _active_primitive(runner: Any) -> str | None:
    """The name of the primitive a skill engine's runner (:mod:`skills.engine`) is running:
    its force-limit retract, else the current call of its state or phase (``None`` when it
    runs none or is not an engine runner)."""
    retract = getattr(runner, "_retract", None)
    if retract is not None:
        return getattr(retract, "name", None)
    current = getattr(getattr(runner, "_calls", None), "current", None)
    return getattr(current, "name", None) if current is not None else None


class MonitoredLibrary:
    """A skill library whose :meth:`create` wraps every runner in a :class:`MonitoredRunner`
    (trips go to ``trips``); everything else is the wrapped library's."""

    def __init__(self, library: Any, monitor: SafetyMonitor,
                 trips: list[dict[str, Any]] | None = None) -> None:
        self._library = library
        self._monitor = monitor
        self._trips = trips

    def create(self, name: str, bound_params: dict[str, Any]) -> MonitoredRunner:
        return MonitoredRunner(self._library.create(name, bound_params), self._monitor, self._trips)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._library, name)
