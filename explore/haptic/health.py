"""Sensor health: detect faulty tactile frames and F/T samples, and degrade gracefully.

The detectors see only what any :class:`~explore.robot.Robot` delivers (raw frames and
samples with their time stamps, the sensor specs, the robot clock); they cannot know that a
simulator injected anything. What they find:

- **tactile NaN**: non-finite taxels (the tactile perception already reads them as 0 Pa and
  sets ``fault``);
- **tactile dropout**: no new frame (sequence number) for more than ``stale_periods`` frame
  periods of robot time, once the stream has started;
- **stuck / dead taxels**: a taxel whose count has not changed for ``stuck_frames``
  frames in which the idle taxels show read-out noise (at least a quarter of them changed:
  a live taxel's noise changes its count every few frames, even at rest). "dead" when the value is
  at or below the threshold, "stuck" otherwise; a taxel at the ADC maximum is saturated, not
  stuck. With a noise-free sensor this detector cannot work and stays silent;
- **F/T non-finite** samples (the kinesthetic perception holds the last good estimate);
- **F/T saturation**: a raw axis at 99 % of the declared range (kinesthetic perception), or an
  axis whose raw value has not changed for ``ft_stuck_samples`` samples while at least three
  other axes jumped by a tenth of the declared noise (the sensor's noise) — a sensor that saturates below its declared range, or a frozen channel;
- **latency**: samples or frames older than ``latency_tolerance_s`` when they arrive (reported,
  but the data stay in use: late is not wrong).

Known-dead taxels: the ``dead_taxels`` a sensor file lists (found by ``explore calibrate``)
are bad from the first frame, before any evidence, and stay bad (reported once, as
``known_dead_taxels``; ``dead_taxels`` and ``stuck_taxels`` stay for those found at run time).

Degradation: stuck and dead taxels, once found, are *repaired* while they are few (at most
``max_bad_fraction`` of the array, a quarter): :meth:`SensorHealth.repair` replaces each by
the mean of its working neighbours (the defect-pixel correction of imaging sensors), so the
frame stays a tactile image and TS-contacts go on (12 dead taxels of 84 leave the imprint's
shape; blinding the whole array for them would throw away the sensor). More bad taxels than
that, a NaN frame or a dropout make the frame *blind*: while the tactile sensor is faulty
(and ``recovery_s`` after the last faulty frame) the layer hands out tactile features
without a contact and with ``fault`` set, so fusion makes FTS-contacts from the F/T sensor
instead and no skill acts on a stuck taxel. While the F/T sensor is saturated, frozen or
non-finite, FTS-contacts are withheld (their location comes from torques that are no longer
measured); TS-contacts stay, marked with ``ft_fault``. A drifting F/T force zero is found
and removed out of contact by :mod:`explore.haptic.ft_zero` (reported here as
``ft_bias_drift``); a moving object is not detectable here; the safety monitor still bounds
the measured force.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.ndimage import convolve

from explore.haptic.fusion import Contact, ContactKind
from explore.haptic.kinesthetic import KinestheticEstimate
from explore.haptic.tactile import TactileFeatures, TactilePerception
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import TactileFrame, Wrench

__all__ = ["SensorHealth"]

_AXES = ("fx", "fy", "fz", "mx", "my", "mz")
_MAX_EVENTS = 200  # events kept (the counters keep counting): a long run must not grow


class SensorHealth:
    """Per-tick fault detection for one tactile matrix and one F/T sensor."""

    def __init__(self, tactile_spec: TactileSensorSpec, ft_spec: ForceTorqueSensorSpec,
                 perception: TactilePerception, *, stale_periods: float = 3.0, stuck_frames: int = 50,
                 ft_stuck_samples: int = 10, latency_tolerance_s: float = 0.005,
                 recovery_s: float = 0.5, max_bad_fraction: float = 0.25) -> None:
        self.tactile_spec = tactile_spec
        self.ft_spec = ft_spec
        self.stale_s = stale_periods / tactile_spec.frame_rate_hz
        self.stuck_frames = int(stuck_frames)
        self.ft_stuck_samples = int(ft_stuck_samples)
        self.latency_tolerance_s = float(latency_tolerance_s)
        self.recovery_s = float(recovery_s)
        self.max_bad_fraction = float(max_bad_fraction)
        self._ft_period = 1.0 / ft_spec.rate_hz
        self._frame_period = 1.0 / tactile_spec.frame_rate_hz
        self._taxels_noisy = tactile_spec.noise_counts > 0
        self._ft_noisy = ft_spec.noise_force_n > 0 and ft_spec.noise_torque_nm > 0
        # a tenth of the noise std per axis: the step two successive noisy samples exceed
        # with probability ~0.94
        self._ft_noise_step = 0.1 * np.array([ft_spec.noise_force_n] * 3 + [ft_spec.noise_torque_nm] * 3)
        self._max_counts = tactile_spec.max_counts
        self._blind = perception.features(np.zeros((tactile_spec.rows, tactile_spec.cols)))
        self.events: list[dict[str, Any]] = []
        self.counts: dict[str, int] = {}
        self.reset()

    def reset(self) -> None:
        n = self.tactile_spec.rows * self.tactile_spec.cols
        self._prev_counts: np.ndarray | None = None
        self._same = np.zeros(n, dtype=np.int64)
        # the sensor file's dead taxels are bad from the start and stay bad
        self._known_dead = self.tactile_spec.dead_mask().reshape(-1)
        self._bad = self._known_dead.copy()  # stuck or dead taxels found (repaired while few)
        self._known_noted = False
        self._last_seq: int | None = None
        self._last_arrival = 0.0
        self._arrivals = 0
        self._ts_fault: str | None = None
        self._ts_fault_until = -math.inf
        self._prev_raw: np.ndarray | None = None
        self._ft_same = np.zeros(6, dtype=np.int64)
        self._ft_fault: str | None = None
        self._ft_nan_run = 0
        self._active: set[str] = set()

    # ------------------------------------------------------------------ reporting
    @property
    def tactile_fault(self) -> str | None:
        """Why the tactile sensor is not trusted now, or ``None``."""
        return self._ts_fault

    @property
    def ft_fault(self) -> str | None:
        """Why the F/T sensor's readings are not trusted now, or ``None``."""
        return self._ft_fault

    @property
    def ft_invalid_samples(self) -> int:
        """Consecutive non-finite F/T samples up to now."""
        return self._ft_nan_run

    def _note(self, kind: str, sensor: str, now: float, message: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind not in self._active:
            self._active.add(kind)
            if len(self.events) < _MAX_EVENTS:
                self.events.append({"time_s": float(now), "sensor": sensor, "fault": kind, "message": message})

    def _clear(self, kind: str) -> None:
        self._active.discard(kind)

    def summary(self) -> dict[str, Any]:
        """Detected fault kinds with the number of ticks/samples each was seen, and events."""
        return {"detected": dict(sorted(self.counts.items())), "events": list(self.events)}

    def note(self, kind: str, sensor: str, now: float, message: str) -> None:
        """Record a fault another detector found (``explore.haptic.ft_zero``): counted per
        call, one event when it starts."""
        self._note(kind, sensor, now, message)

    # ------------------------------------------------------------------ tactile
    @property
    def bad_taxels(self) -> np.ndarray:
        """Flat indices of the taxels found stuck or dead (as of the last frame)."""
        return np.flatnonzero(self._bad)

    def repair(self, frame: TactileFrame) -> TactileFrame:
        """``frame`` with every taxel found stuck or dead replaced by the mean of its working
        8-neighbours (0 where none works), while they are at most ``max_bad_fraction`` of the
        array; else, or with none found, ``frame`` itself (then :meth:`tactile` makes it blind)."""
        n_bad = int(self._bad.sum())
        if n_bad == 0 or n_bad > self.max_bad_fraction * self._bad.size:
            return frame
        c = np.asarray(frame.counts, dtype=float)
        bad = self._bad.reshape(c.shape)
        good = (~bad).astype(float)
        if not np.all(np.isfinite(c[~bad])):
            return frame  # a NaN frame: blind anyway
        ring = np.ones((3, 3))
        ring[1, 1] = 0.0
        total = convolve(np.where(bad, 0.0, c), ring, mode="constant")
        n = convolve(good, ring, mode="constant")
        fixed = c.copy()
        fixed[bad] = np.where(n[bad] > 0, np.rint(total[bad] / np.maximum(n[bad], 1.0)), 0.0)
        return TactileFrame(fixed.astype(np.asarray(frame.counts).dtype), frame.time_s, frame.spec, frame.sequence)

    def tactile(self, frame: TactileFrame, features: TactileFeatures, now: float) -> TactileFeatures:
        """The features to use this tick: ``features`` when the sensor is healthy, else blind
        features carrying the reason in ``fault``."""
        seq = frame.sequence
        fault: str | None = None
        if seq != self._last_seq:
            self._last_seq = seq
            self._last_arrival = now
            self._arrivals += 1
            fault = self._new_frame(frame, features, now)
        elif self._arrivals >= 2 and now - self._last_arrival > self.stale_s:  # stream running
            fault = f"no tactile frame for {1000 * (now - self._last_arrival):.0f} ms (dropout)"
            self._note("tactile_dropout", "tactile", now, fault)
        else:
            self._clear("tactile_dropout")
        if fault is not None:
            self._ts_fault = fault
            self._ts_fault_until = now + self.recovery_s
        elif self._ts_fault is not None and now >= self._ts_fault_until:
            self._ts_fault = None
        if self._ts_fault is None:
            return features
        blind = dataclasses.replace(self._blind, fault=self._ts_fault, time_s=features.time_s,
                                    sequence=features.sequence)
        return blind

    def _new_frame(self, frame: TactileFrame, features: TactileFeatures, now: float) -> str | None:
        fault = None
        age = now - frame.time_s
        if age > self._frame_period + self.latency_tolerance_s:
            self._note("tactile_latency", "tactile", now, f"tactile frames arrive {1000 * age:.0f} ms late")
        else:
            self._clear("tactile_latency")
        c = np.asarray(frame.counts).reshape(-1)
        if not self._known_noted and self._known_dead.any():
            self._known_noted = True
            self._note("known_dead_taxels", "tactile", now,
                       f"taxels {np.flatnonzero(self._known_dead).tolist()} dead (known from the sensor file)")
        if features.fault is not None or not np.all(np.isfinite(c)):
            fault = features.fault or "non-finite tactile frame"
            self._note("tactile_nan", "tactile", now, fault)
            return fault  # a NaN frame tells nothing about stuck taxels
        self._clear("tactile_nan")
        if self._taxels_noisy:
            prev = self._prev_counts
            if prev is not None:
                unchanged = c == prev
                # count only frames that show the read-out noise on the idle taxels (a
                # scripted, noise-free frame is no evidence against any taxel)
                idle = (c <= self.tactile_spec.threshold_counts) & (prev <= self.tactile_spec.threshold_counts)
                n_idle = int(idle.sum())
                noisy = n_idle >= 8 and (n_idle - int((unchanged & idle).sum())) >= 0.25 * n_idle
                if noisy:
                    self._same = np.where(unchanged & (c < self._max_counts), self._same + 1, 0)
                else:
                    self._same[~unchanged] = 0
                found = (self._same >= self.stuck_frames) & ~self._known_dead
                self._bad = found | self._known_dead
                if found.any():
                    idx = np.flatnonzero(found)
                    dead = idx[c[idx] <= self.tactile_spec.threshold_counts]
                    stuck = idx[c[idx] > self.tactile_spec.threshold_counts]
                    parts = []
                    many = int(self._bad.sum()) > self.max_bad_fraction * len(c)
                    how = (f"more than {self.max_bad_fraction:.0%} of the array: blind" if many
                           else "repaired from their neighbours")
                    if len(stuck):
                        parts.append(f"{len(stuck)} taxel(s) stuck")
                        self._note("stuck_taxels", "tactile", now, f"taxels {stuck.tolist()} stuck ({how})")
                    if len(dead):
                        parts.append(f"{len(dead)} taxel(s) dead")
                        self._note("dead_taxels", "tactile", now, f"taxels {dead.tolist()} dead ({how})")
                    if many:  # too few working taxels to repair them from
                        fault = ", ".join(parts) + f" (unchanged for {self.stuck_frames} frames)"
            self._prev_counts = c.copy()
        return fault

    # ------------------------------------------------------------------ F/T
    def wrench(self, raw: Wrench, kin: KinestheticEstimate, now: float) -> KinestheticEstimate:
        """``kin`` with ``fault`` set (and ``safe`` cleared) when the sample is not to be
        trusted; called once per new F/T sample."""
        age = now - raw.time_s
        if age > self._ft_period + self.latency_tolerance_s:
            self._note("ft_latency", "ft", now, f"F/T samples arrive {1000 * age:.0f} ms late")
        else:
            self._clear("ft_latency")
        a = np.concatenate((raw.force, raw.torque))
        fault = None
        if not np.all(np.isfinite(a)):
            self._ft_nan_run += 1
            fault = kin.fault or f"non-finite F/T reading at t = {raw.time_s} s"
            self._note("ft_nan", "ft", now, fault)
        else:
            self._ft_nan_run = 0
            self._clear("ft_nan")
            if self._ft_noisy:
                prev = self._prev_raw
                if prev is not None:
                    unchanged = a == prev
                    # frozen axes count only while at least three others jump by the sensor's
                    # noise (a smooth, noise-free wrench is no evidence)
                    if int((np.abs(a - prev) >= self._ft_noise_step).sum()) >= 3:
                        self._ft_same = np.where(unchanged, self._ft_same + 1, 0)
                    else:
                        self._ft_same[~unchanged] = 0
                    k = int(np.argmax(self._ft_same))
                    if self._ft_same[k] >= self.ft_stuck_samples:
                        fault = (f"F/T axis {_AXES[k]} frozen at {a[k]:.3g} for {int(self._ft_same[k])} "
                                 "samples (saturated below its range?)")
                        self._note("ft_saturation", "ft", now, fault)
                self._prev_raw = a
            if fault is None and kin.saturated:
                fault = "F/T reading at its range (saturated)"
                self._note("ft_saturation", "ft", now, fault)
            if fault is None:
                self._clear("ft_saturation")
        self._ft_fault = fault
        if fault is None:
            return kin
        return dataclasses.replace(kin, fault=fault, safe=False,
                                   saturated=kin.saturated or "saturated" in fault)

    def contact(self, contact: Contact | None) -> Contact | None:
        """Withhold FTS-contacts while the F/T sensor is faulty (they would be garbage)."""
        if contact is not None and self._ft_fault is not None and contact.kind is ContactKind.FTS:
            return None
        return contact
