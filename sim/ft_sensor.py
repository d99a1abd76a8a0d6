"""The simulated wrist force-torque sensor on the fixed ``ft_joint``.

PyBullet's joint sensor reports *minus* the total external wrench on the pad link, gravity
included, in the pad link axes about its centre-of-mass origin (platform notes). A real
sensor reports the wrench the tool exerts on it, so the raw reading here is the negative of
PyBullet's: a pad hanging in free space reads ``m * R_world_ft.T @ g`` (pointing down in
the world), and a contact adds the contact wrench acting on the pad. The pad's weight is
left in (compensation is the haptic layer's job); bias, white noise and saturation at the
sensor's range follow the :class:`~explore.specs.ForceTorqueSensorSpec`.
"""
from __future__ import annotations

import numpy as np
import pybullet as p

from explore.specs import ForceTorqueSensorSpec
from explore.types import Wrench

__all__ = ["ForceTorqueSensor"]

_NOISE_BLOCK = 1024  # readings per block of pre-drawn noise (~1 s at 1 kHz)


class ForceTorqueSensor:
    """Reads, corrupts and saturates the joint wrench like a 6-axis strain-gauge sensor."""

    def __init__(self, client: int, body: int, joint: int, spec: ForceTorqueSensorSpec,
                 rng: np.random.Generator) -> None:
        self.client = client
        self.body = body
        self.joint = joint
        self.spec = spec
        self.rng = rng
        self._range = spec.range
        self._bias = np.asarray(spec.bias, dtype=float)
        self._sigma = np.array([spec.noise_force_n] * 3 + [spec.noise_torque_nm] * 3)
        self._lo, self._hi = -self._range, self._range
        # Noise is drawn from ``rng`` in blocks of _NOISE_BLOCK readings (one generator call
        # instead of one per reading, ~0.6 µs each). The generator fills a block in the same
        # order as successive ``rng.normal(0, 1, 6)`` calls, so the stream is bit-identical;
        # only the generator's internal state runs ahead of the readings served.
        self._noise = np.empty((0, 6))
        self._noise_next = 0
        p.enableJointForceTorqueSensor(body, joint, True, physicsClientId=client)

    def true_wrench(self) -> np.ndarray:
        """Noise-free wrench as a real sensor reports it (pad weight + contact)."""
        w = p.getJointState(self.body, self.joint, physicsClientId=self.client)[2]
        return -np.asarray(w, dtype=float)

    def read(self, time_s: float) -> Wrench:
        k = self._noise_next
        if k == len(self._noise):
            self._noise = self.rng.normal(0.0, 1.0, (_NOISE_BLOCK, 6)) * self._sigma
            k = 0
        self._noise_next = k + 1
        # (-raw + bias) + noise * sigma, clipped, with in-place ufuncs on one array;
        # bias - raw is the same IEEE operation as -raw + bias (bit-identical, one call less)
        raw = p.getJointState(self.body, self.joint, physicsClientId=self.client)[2]
        w = np.subtract(self._bias, raw)
        w += self._noise[k]
        np.maximum(w, self._lo, out=w)
        np.minimum(w, self._hi, out=w)
        return Wrench._trusted(w[:3], w[3:], time_s, "ft")

    def saturated(self, w: Wrench) -> np.ndarray:
        """Which of the 6 axes sit at the sensor's range."""
        return np.abs(w.as_array()) >= self._range * 0.999
