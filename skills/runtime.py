"""The control loop: one tick is ``haptic.update()`` → ``on_tick()`` → ``controller.update()``
→ ``robot.step()``.

``on_tick`` is the planner's tree tick (which ticks the running skill) or, for tests and
benches, :meth:`Runtime.run_skill`'s own tick of one skill. The runtime owns the
:class:`~skills.base.SkillContext` (robot, haptic layer, Cartesian controller, arm model, the
run's generator, the shape estimate) and keeps the largest F/T force of the whole run.
Skills never step the robot: only :meth:`Runtime.tick` does.
"""
from __future__ import annotations

import logging
from typing import Callable

import numpy as np

from explore.haptic.motion import ArmModel, CartesianController
from explore.haptic.perception import HapticLayer
from explore.robot import Robot
from skills.base import ShapeEstimate, SkillContext, SkillOutputs, SkillRunner, SkillStatus

__all__ = ["Runtime"]

log = logging.getLogger(__name__)


class Runtime:
    """One run's control loop around a robot.

    ``haptic``, ``controller`` and ``model`` are built for ``robot`` when not given
    (position-mode Cartesian control). ``rng`` is the run's generator (default: seed 0).
    ``force_limit_n`` is the context's limit, the default skills are bound against.
    """

    def __init__(self, robot: Robot, haptic: HapticLayer | None = None,
                 controller: CartesianController | None = None, model: ArmModel | None = None,
                 rng: np.random.Generator | None = None, force_limit_n: float = 20.0,
                 estimate: ShapeEstimate | None = None) -> None:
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
        if on_tick is not None:
            on_tick()
        self.controller.update()
        self.robot.step()
        self.ticks += 1

    def settle(self, duration_s: float) -> None:
        """Tick with nothing but the controller holding its pose (set-up, between skills)."""
        self.controller.hold()
        n = int(round(duration_s / self.robot.dt_s))
        for _ in range(n):
            self.tick()

    def run_skill(self, runner: SkillRunner, timeout_s: float = 600.0) -> tuple[SkillStatus, SkillOutputs]:
        """Start ``runner`` and tick it until it ends or ``timeout_s`` of sim time pass
        (then it is halted and reported as a FAILURE)."""
        runner.start(self.ctx)
        status: list[SkillStatus] = [SkillStatus.RUNNING]

        def on_tick() -> None:
            status[0] = runner.tick(self.ctx)

        t_end = self.time_s() + timeout_s
        while status[0] is SkillStatus.RUNNING:
            if self.time_s() >= t_end:
                runner.halt(self.ctx)
                out = runner.outputs
                out.failure = f"run_skill timed out after {timeout_s:g} s"
                return SkillStatus.FAILURE, out
            self.tick(on_tick)
        return status[0], runner.outputs
