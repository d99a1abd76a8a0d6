"""The simulated wrist force-torque sensor on the fixed ``ft_joint``.

PyBullet's joint sensor reports *minus* the total external wrench on the pad link, gravity
included, in the pad link axes about its centre-of-mass origin (platform notes). A real
sensor reports the wrench the tool exerts on it, so the raw reading here is the negative of
PyBullet's: a pad hanging in free space reads ``m * R_world_ft.T @ g`` (pointing down in
the world), and a contact adds the contact wrench acting on the pad. The pad's weight is
left in (compensation is the haptic layer's job); bias, white noise and saturation at the
sensor's range follow the :class:`~explore.specs.ForceTorqueSensorSpec`.

Calibration error (``calibration_error_fs``, the accuracy class of the datasheet): a real
strain-gauge sensor turns gauge signals into a wrench with a calibration matrix that is
only so good; its gain and cross-talk errors scale with the load. Each sensor instance
draws one matrix ``C = D (I + E) D⁻¹`` (``D`` = diag of the ranges, ``E_ij ~ N(0, (a/3)²)``
with ``a = calibration_error_fs``: at a full-scale load on axis j, axis i is off by up to
``a`` of its own full scale) from a child of its generator (the noise stream is unchanged);
the reading is ``C`` applied to the true wrench, then bias, noise and saturation.

Zero drift (``drift_force_n``, ``drift_torque_nm``, ``drift_time_s``; off by default): the
zero of a strain-gauge sensor wanders with temperature, creep and the hysteresis of the
previous loads, and no fixed bias removes it. Modelled as an Ornstein-Uhlenbeck offset per
axis with stationary standard deviation σ and correlation time τ, advanced once per reading
(``x ← a x + σ sqrt(1 − a²) ε``, ``a = exp(−Δt / τ)``, started from its stationary law),
drawn from its own child of the generator (the noise stream is unchanged). Within one press
(~0.1 s) it is almost constant; from one press to the next (seconds) it changes: the
press-to-press error of FTS-contacts that white noise, averaged by the filter, cannot give.

A reading is one PyBullet query and one compiled call (:func:`_reading`: negate, bias,
noise, clip) writing into a preallocated block of readings; the wrench's force and torque
are views of its row.
"""
from __future__ import annotations

import numba
import numpy as np
import pybullet as p

from explore.specs import ForceTorqueSensorSpec
from explore.types import Wrench

__all__ = ["ForceTorqueSensor"]

_NOISE_BLOCK = 1024  # readings per block of pre-drawn noise (~1 s at 1 kHz)


@numba.njit(cache=True, fastmath=False, nogil=True)
def _reading(raw: tuple, bias_lo_hi: np.ndarray, noise: np.ndarray, out: np.ndarray,
             k: int) -> None:
    """``out[k] = clip((bias - raw) + noise[k], lo, hi)``, element by element, with
    ``bias, lo, hi = bias_lo_hi`` (3, 6).

    ``bias - raw`` is the same IEEE operation as ``-raw + bias``, and the clip compares like
    ``np.maximum``/``np.minimum`` (a NaN passes through), so the reading is bit-identical to
    the numpy expression ``np.minimum(np.maximum(np.subtract(bias, raw) + noise[k], lo), hi)``.
    """
    for i in range(6):
        w = (bias_lo_hi[0, i] - raw[i]) + noise[k, i]
        if w < bias_lo_hi[1, i]:
            w = bias_lo_hi[1, i]
        if w > bias_lo_hi[2, i]:
            w = bias_lo_hi[2, i]
        out[k, i] = w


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
        self._bias_lo_hi = np.array([self._bias, self._lo, self._hi], dtype=float)
        self.calibration = self._calibration_matrix(spec, rng)
        self._drift_sigma = np.array([spec.drift_force_n] * 3 + [spec.drift_torque_nm] * 3)
        self._drift: np.ndarray | None = None
        if np.any(self._drift_sigma > 0):
            self._drift_rng = rng.spawn(1)[0]
            self._drift_a = float(np.exp(-1.0 / (spec.rate_hz * spec.drift_time_s)))
            self._drift_b = self._drift_sigma * float(np.sqrt(1.0 - self._drift_a ** 2))
            self._drift = self._drift_rng.normal(0.0, 1.0, 6) * self._drift_sigma
            self._drift_eps = np.empty((0, 6))
            self._drift_next = 0
        # Noise is drawn from ``rng`` in blocks of _NOISE_BLOCK readings (one generator call
        # instead of one per reading, ~0.6 µs each). The generator fills a block in the same
        # order as successive ``rng.normal(0, 1, 6)`` calls, so the stream is bit-identical;
        # only the generator's internal state runs ahead of the readings served. The
        # readings of a block go into one (_NOISE_BLOCK, 6) array allocated with it.
        self._noise = np.empty((0, 6))
        self._noise_next = 0
        self._block_len = 0
        self._out = self._force = self._torque = np.empty((0, 6))
        p.enableJointForceTorqueSensor(body, joint, True, physicsClientId=client)

    @staticmethod
    def _calibration_matrix(spec: ForceTorqueSensorSpec, rng: np.random.Generator) -> np.ndarray | None:
        """``D (I + E) D⁻¹`` for ``calibration_error_fs > 0`` (module docstring), else ``None``."""
        a = float(spec.calibration_error_fs)
        if a <= 0.0:
            return None
        e = rng.spawn(1)[0].normal(0.0, a / 3.0, (6, 6))
        d = spec.range
        return (np.eye(6) + e) * np.outer(d, 1.0 / d)

    def true_wrench(self) -> np.ndarray:
        """Noise-free wrench as a real sensor reports it (pad weight + contact)."""
        w = p.getJointState(self.body, self.joint, physicsClientId=self.client)[2]
        return -np.asarray(w, dtype=float)

    def read(self, time_s: float) -> Wrench:
        k = self._noise_next
        if k == self._block_len:
            self._noise = self.rng.normal(0.0, 1.0, (_NOISE_BLOCK, 6)) * self._sigma
            self._block_len = len(self._noise)
            # a fresh block for the readings: wrenches already served keep theirs
            self._out = np.empty((self._block_len, 6))
            self._force, self._torque = self._out[:, :3], self._out[:, 3:]
            k = 0
        self._noise_next = k + 1
        raw = p.getJointState(self.body, self.joint, self.client)[2]  # (client positional: faster)
        if self.calibration is not None:
            raw = tuple((self.calibration @ np.asarray(raw, dtype=float)).tolist())  # C(-w) = -(C w)
        if self._drift is not None:
            raw = tuple((np.asarray(raw, dtype=float) - self._advance_drift()).tolist())  # reading += x
        _reading(raw, self._bias_lo_hi, self._noise, self._out, k)
        return Wrench._trusted(self._force[k], self._torque[k], time_s, "ft")

    @property
    def drift(self) -> np.ndarray:
        """The zero-drift offset of the last reading (zeros when drift is off)."""
        return np.zeros(6) if self._drift is None else self._drift.copy()

    def _advance_drift(self) -> np.ndarray:
        j = self._drift_next
        if j == len(self._drift_eps):
            self._drift_eps = self._drift_rng.normal(0.0, 1.0, (_NOISE_BLOCK, 6))
            j = 0
        self._drift_next = j + 1
        x = self._drift
        assert x is not None  # called only with a drift (reading())
        x *= self._drift_a
        x += self._drift_b * self._drift_eps[j]
        return x

    def saturated(self, w: Wrench) -> np.ndarray:
        """Which of the 6 axes sit at the sensor's range."""
        return np.abs(w.as_array()) >= self._range * 0.999
