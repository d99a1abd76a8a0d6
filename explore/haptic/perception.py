"""The haptic layer as one object a skill ticks: robot readings in, fused contacts out.

Each :meth:`HapticLayer.update` reads the robot through the protocol (raw wrench, raw tactile
frame, poses), runs kinesthetic perception on every new F/T sample and tactile perception on
every new tactile frame, and applies the decision rule of seed 003 sec. 3 (TS-contact, else
FTS-contact). ``sensors`` restricts the rule for the paper's single-sensor experiments:
``"ts"`` keeps TS-contacts only, ``"fts"`` ignores the tactile matrix.

Every reading also passes the sensor-health detectors (:mod:`explore.haptic.health`): a
few stuck or dead taxels are repaired from their neighbours before the tactile perception
sees the frame; a faulty tactile frame (NaN, dropout, too many bad taxels) reads as blind, so
fusion falls back to FTS-contacts; a faulty F/T sample (saturated, frozen, NaN) gets
``fault`` set and yields no FTS-contact. The F/T force zero is followed while the pad is
unloaded and, once it has drifted, removed (:mod:`explore.haptic.ft_zero`). ``health`` holds
what was detected.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from explore.errors import ConfigError, did_you_mean
from explore.haptic.ft_zero import ForceZeroTracker
from explore.haptic.fusion import Contact, ContactKind, fuse
from explore.haptic.health import SensorHealth
from explore.haptic.kinesthetic import KinestheticEstimate, KinestheticPerception
from explore.haptic.tactile import TactileFeatures, TactilePerception
from explore.robot import Robot
from explore.types import Pose

__all__ = ["HapticLayer", "HapticState", "SensorMode"]

SensorMode = Literal["combined", "ts", "fts"]


@dataclass(frozen=True)
class HapticState:
    """What the haptic layer knows after one tick."""

    time_s: float
    tool_pose: Pose
    kinesthetic: KinestheticEstimate
    tactile: TactileFeatures
    contact: Contact | None

    @property
    def in_contact(self) -> bool:
        """Either sensor feels something (F/T above threshold or taxels active)."""
        return bool(self.kinesthetic.in_contact or self.tactile.in_contact)

    @property
    def normal_force_n(self) -> float:
        """Pressing force along the pad normal from the F/T sensor (≥ 0 while pressing)."""
        return max(float(-self.kinesthetic.contact_wrench.force[2]), 0.0)


class HapticLayer:
    """Tactile + kinesthetic perception and fusion for one robot."""

    def __init__(self, robot: Robot, sensors: SensorMode = "combined",
                 contact_threshold_n: float = 0.5,
                 tactile: TactilePerception | None = None,
                 kinesthetic: KinestheticPerception | None = None) -> None:
        if sensors not in ("combined", "ts", "fts"):
            raise ConfigError(f"unknown sensor mode {sensors!r}" + did_you_mean(sensors, ["combined", "ts", "fts"]))
        self.robot = robot
        self.sensors: SensorMode = sensors
        self.kinesthetic = kinesthetic or KinestheticPerception(
            robot.pad, robot.ft_spec, robot.gravity, contact_threshold_n=contact_threshold_n)
        self.tactile = tactile or TactilePerception(robot.tactile_spec)
        self.health = SensorHealth(robot.tactile_spec, robot.ft_spec, self.tactile)
        self.ft_zero = ForceZeroTracker(release_n=self.kinesthetic.release_threshold_n)
        self._last_wrench_t: float | None = None
        self._last_frame: tuple[float, int] | None = None
        self._kin: KinestheticEstimate | None = None
        self._tac: TactileFeatures | None = None
        self._state: HapticState | None = None

    @property
    def state(self) -> HapticState:
        if self._state is None:
            return self.update()
        return self._state

    def reset(self) -> None:
        self.kinesthetic.reset()
        self._last_wrench_t = None
        self._last_frame = None
        self._state = None
        self.health.reset()
        self.ft_zero.reset()
        self.kinesthetic.correct_zero((0.0, 0.0, 0.0))

    def update(self) -> HapticState:
        robot = self.robot
        tool = robot.tool_pose()
        raw = robot.raw_wrench()
        new_sample = self._kin is None or raw.time_s != self._last_wrench_t
        if new_sample:
            self._kin = self.health.wrench(raw, self.kinesthetic.process(raw, robot.ft_pose(), tool),
                                           robot.time_s())
            self._last_wrench_t = raw.time_s
        frame = robot.raw_tactile()
        key = (frame.time_s, frame.sequence)
        if self._tac is None or key != self._last_frame:
            self._tac = self.tactile.process(self.health.repair(frame))
            self._last_frame = key
        now = robot.time_s()
        tac = self.health.tactile(frame, self._tac, now)
        if new_sample and self.health.ft_fault is None:  # a NaN, saturated or frozen sample is no zero
            self._follow_ft_zero(tool, tac, now)
        tactile = None if self.sensors == "fts" else tac
        assert self._kin is not None  # set by the first sample (new_sample)
        contact = self.health.contact(fuse(tactile, self._kin, tool))
        if self.sensors == "ts" and contact is not None and contact.kind is ContactKind.FTS:
            contact = None
        self._state = HapticState(now, tool, self._kin, tac, contact)
        return self._state

    def _follow_ft_zero(self, tool: Pose, tac: TactileFeatures, now: float) -> None:
        """Feed the force-zero tracker; apply and report a drift it found."""
        kin = self._kin
        assert kin is not None
        clear = tac.fault is None and not tac.in_contact
        if self.ft_zero.update(kin.wrench_ft.force, kin.time_s, tool.position, clear):
            self.kinesthetic.correct_zero(self.ft_zero.correction_n)
        if self.ft_zero.detected:
            off = float(np.linalg.norm(self.ft_zero.correction_n))
            if off >= self.ft_zero.detect_n:
                self.health.note("ft_bias_drift", "ft", now,
                                 f"F/T force zero {off:.2f} N off out of contact: re-zeroed")
