"""The simulated world: one PyBullet client, one simulation clock, one seeded RNG.

Physics runs at ``physics_hz`` (1 kHz by default). Time is simulation time only; nothing in
the control path reads the wall clock. The world owns the client: close it (or use it as a
context manager) to free PyBullet's resources.
"""
from __future__ import annotations

import logging

import numpy as np
import pybullet as p
import pybullet_data

from explore.errors import SimulationError

__all__ = ["World", "WORLD_GROUP", "ROBOT_GROUP", "RAY_GROUP", "WORLD_MASK", "GRAVITY"]

log = logging.getLogger(__name__)

# Collision groups. PyBullet's rays carry the fixed group 0x1 and are narrow-phase tested
# against every body whose *mask* has 0x1, before their own collisionFilterMask drops the
# hit: so only world bodies have 0x1 in their mask, and the arm (link 7 is a big mesh) is
# never ray-tested. Measured: 1.1 ms → 0.09 ms per tactile frame on the iiwa.
RAY_GROUP = 0x1  # what rayTestBatch uses, fixed by PyBullet
ROBOT_GROUP = 0x2  # every arm link, pad included; mask WORLD_GROUP: no self-collision
WORLD_GROUP = 0x4  # table and objects
WORLD_MASK = WORLD_GROUP | ROBOT_GROUP | RAY_GROUP  # world bodies meet each other, the arm, rays
GRAVITY = (0.0, 0.0, -9.81)


class World:
    """A PyBullet physics client with a simulation clock and the run's random generator."""

    def __init__(self, physics_hz: float = 1000.0, seed: int = 0, gui: bool = False,
                 gravity: tuple[float, float, float] = GRAVITY) -> None:
        if physics_hz <= 0 or physics_hz > 20_000:
            raise SimulationError(f"physics_hz {physics_hz} is outside (0, 20000]")
        self.physics_hz = float(physics_hz)
        self.dt_s = 1.0 / self.physics_hz
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.gravity = np.asarray(gravity, dtype=float)
        mode = p.GUI if gui else p.DIRECT
        self.client = p.connect(mode)
        if self.client < 0:
            raise SimulationError("could not connect to PyBullet" + (" (no display for --gui?)" if gui else ""))
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=self.client)
        p.setGravity(*self.gravity, physicsClientId=self.client)
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt_s, physicsClientId=self.client)
        p.setTimeStep(self.dt_s, physicsClientId=self.client)
        self._steps = 0
        self._closed = False

    @property
    def time_s(self) -> float:
        """Simulation time: steps × dt (exact multiples, no drift from summing floats)."""
        return self._steps * self.dt_s

    @property
    def steps(self) -> int:
        return self._steps

    def step(self) -> None:
        p.stepSimulation(physicsClientId=self.client)
        self._steps += 1

    def spawn_rng(self) -> np.random.Generator:
        """A child generator for one component; call in a fixed order for determinism."""
        return self.rng.spawn(1)[0]

    def close(self) -> None:
        if not self._closed:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:  # already gone
                pass
            self._closed = True

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass
