"""The F/T sensor's force zero, found again out of contact (auto-zero of a drifting sensor).

A strain-gauge F/T sensor's zero wanders (temperature, creep): the compensated force of a pad
in free space is then no longer 0 N but the drift, which grows until it reads as a contact
(0.5 N: a guarded approach stops in the air) and then as a press (a press to 3 N stops
short). Real systems re-zero the sensor whenever they know it is unloaded. The haptic layer
takes the pad as unloaded, conservatively, only while the tactile sensor works and sees no
contact (nothing presses the sensing area), and then when

1. **at rest or moving, the force is small**: below the contact release threshold
   (``release_n``): a pad in free space reads its zero plus noise. The estimate follows such
   samples with a first-order filter (``time_constant_s``); a contact rising as the pad moves
   into it passes the threshold in milliseconds, far faster than the filter, and a contact
   held on the pad's blind border (an FTS-contact) above the threshold is never followed; or
2. **the force does not change while the pad moves**: the force (low-passed, 50 ms) stays
   within ``steady_n`` of where it was while the pad travels ``travel_m`` (5 mm): a force
   from a contact with an object as stiff as these (kN/m) changes by newtons over such a
   travel, unless the pad slides along a face at its blind border. Then that force is the
   zero: the drift gathered during a long press, which rule 1 cannot take once it is above
   the release threshold, is found as the pad departs (below ``max_residual_n``, 3 N).

Once the estimate is ``detect_n`` (0.2 N) or more off — the drift is real: on the shipped plans
without faults the estimate (read-out noise, the calibration error on the pad's weight, the
pad's inertia) stays below 0.08 N — it is *detected*, reported as
``ft_bias_drift``, and from then on subtracted from every sample
(:meth:`explore.haptic.kinesthetic.KinestheticPerception.correct_zero`). Until then nothing
is changed, so a sensor that does not drift reads as before, bit for bit.

Only the forces: the torque zero is left as it is (the ``ftc50_40_drift`` preset's torque
drift is the calibrated 6 mm FTS-contact error of seed 003, sec. 4.1). Not found: a zero that
drifts while the tactile sensor is blind (faulty) — nothing then says the pad is unloaded —
or during a contact (its drift is found after it). Taken for the zero by mistake: a light
contact (below 3 N) on the pad's blind border that slides 5 mm at a steady force.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explore.errors import ConfigError

__all__ = ["ForceZeroTracker"]


class ForceZeroTracker:
    """Estimates the F/T force zero while the pad is unloaded (module doc)."""

    def __init__(self, *, time_constant_s: float = 0.25, release_n: float = 0.4, max_residual_n: float = 3.0,
                 steady_n: float = 0.15, travel_m: float = 0.005, detect_n: float = 0.2,
                 low_pass_s: float = 0.05) -> None:
        for name, v in (("time_constant_s", time_constant_s), ("release_n", release_n),
                        ("max_residual_n", max_residual_n), ("steady_n", steady_n), ("travel_m", travel_m),
                        ("detect_n", detect_n), ("low_pass_s", low_pass_s)):
            if not (math.isfinite(v) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v}")
        if detect_n >= max_residual_n:
            raise ConfigError(f"detect_n {detect_n} must be below max_residual_n {max_residual_n}")
        self.time_constant_s = float(time_constant_s)
        self.release_n = float(release_n)
        self.max_residual_n = float(max_residual_n)
        self.steady_n = float(steady_n)
        self.travel_m = float(travel_m)
        self.detect_n = float(detect_n)
        self.low_pass_s = float(low_pass_s)
        self.reset()

    def reset(self) -> None:
        # plain floats: this runs on every F/T sample (1 kHz), where numpy's per-call cost shows
        self._estimate = [0.0, 0.0, 0.0]
        self._applied = [0.0, 0.0, 0.0]
        self._detected = False
        self._last_t: float | None = None
        self._lp: list[float] | None = None  # the low-passed force before the correction
        self._ref: tuple[float, float, float, float, float, float] | None = None  # rule 2: p, lp

    @property
    def estimate_n(self) -> NDArray[np.float64]:
        """The force zero as estimated so far (F/T axes, N)."""
        return np.array(self._estimate)

    @property
    def correction_n(self) -> NDArray[np.float64]:
        """What is subtracted from the force now: the estimate once detected, else zeros."""
        return np.array(self._applied)

    @property
    def detected(self) -> bool:
        """The zero was ``detect_n`` or more off at some time."""
        return self._detected

    def update(self, force_n: ArrayLike, time_s: float, tool_position_m: ArrayLike,
               tactile_clear: bool) -> bool:
        """One F/T sample: ``force_n`` the compensated force with :attr:`correction_n` already
        subtracted (F/T axes), the pad's position (world) and whether the tactile sensor works
        and sees nothing. Returns whether :attr:`correction_n` changed."""
        fx, fy, fz = _three(force_n)
        t = float(time_s)
        last_t, self._last_t = self._last_t, t
        if last_t is None or not math.isfinite(fx + fy + fz) or not t > last_t:
            return False
        residual = math.sqrt(fx * fx + fy * fy + fz * fz)
        if not tactile_clear or residual >= self.max_residual_n:
            self._lp = self._ref = None
            return False
        app, est = self._applied, self._estimate
        seen = (fx + app[0], fy + app[1], fz + app[2])  # the force before the correction
        dt = t - last_t
        lp = self._lp
        if lp is None:
            lp = self._lp = list(seen)
        else:
            a = min(1.0, dt / self.low_pass_s)
            for i in range(3):
                lp[i] += a * (seen[i] - lp[i])
        changed = False
        if residual < self.release_n:  # rule 1: small, so free space
            k = min(1.0, dt / self.time_constant_s)
            for i in range(3):
                est[i] += k * (seen[i] - est[i])
            changed = True
        px, py, pz = _three(tool_position_m)
        ref = self._ref
        if ref is None or math.dist(lp, ref[3:]) > self.steady_n:
            self._ref = (px, py, pz, lp[0], lp[1], lp[2])
        elif math.dist((px, py, pz), ref[:3]) >= self.travel_m:  # rule 2: steady while moving
            est[:] = lp
            self._ref = (px, py, pz, lp[0], lp[1], lp[2])
            changed = True
        if not changed:
            return False
        if not self._detected and math.sqrt(est[0] ** 2 + est[1] ** 2 + est[2] ** 2) >= self.detect_n:
            self._detected = True
        if self._detected:
            self._applied = list(est)
            return True
        return False


def _three(v: ArrayLike) -> tuple[float, float, float]:
    a = v if isinstance(v, np.ndarray) and v.dtype == np.float64 else np.asarray(v, dtype=float)
    x, y, z = a.reshape(3).tolist()
    return x, y, z
