"""The safety monitor: limits checked below every skill, at the control rate.

:class:`SafetyMonitor` is owned by the control loop (``skills.runtime.Runtime``), which calls
:meth:`SafetyMonitor.check` after the haptic layer's update and before any skill ticks, and
:meth:`SafetyMonitor.enforce` after the skills commanded the controller and before the
controller sends its command. Skills never see it and cannot switch it off: its limits
(:class:`SafetyLimits`, frozen) only get tighter while a skill with a lower
``force_limit_n`` runs.

Checked every tick, against the measured state:

- **force**: the F/T contact force (filtered, compensated: what the haptic layer reports)
  against ``trip_fraction`` (default 90 %) of the tightest of the sensor's force range, the
  run's limit and the running skill's ``force_limit_n`` — tripping *below* the limit leaves
  room for the few milliseconds the filter and the retract need, so the force stays under it;
- **torque**: the F/T torques against ``trip_fraction`` of the sensor's torque range;
- **F/T health**: a saturated or frozen F/T axis, or ``ft_invalid_samples`` consecutive
  non-finite samples (``explore.haptic.health``): the force is then unknown;
- **joints**: position outside the URDF range (by more than ``joint_tolerance_rad``),
  ``|dq|`` above the velocity limit, ``|tau|`` at ``effort_fraction`` of the effort limit;
- **workspace**: the pad surface origin outside the robot file's box (robot base frame).

On a violation it stops the motion (the controller holds), retracts ``retract_m`` along the
last contact normal (the object's outward normal; the pad's own −z when there is none) at
``retract_speed_m_s`` if the pad is in contact, then holds for ``hold_s``. At a joint's
effort limit the commanded pose becomes the measured one instead (the servo gives way where
it pushed something it could not move: a link on the object, or the pad pressed through
it) and the arm holds there, without a retract, which may drive a link resting on the
object further into it. Every skill
running at the trip fails with the reason (the runtime's skill wrapper does that), and a
skill started meanwhile waits until the monitor is armed again. A violation that persists
trips again as soon as the monitor re-arms.
"""
from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numba
import numpy as np
from numpy.typing import NDArray

from explore.haptic.health import SensorHealth
from explore.haptic.motion import CartesianController
from explore.haptic.perception import HapticState
from explore.robot import Robot
from explore.types import Pose

__all__ = ["SafetyLimits", "SafetyMonitor", "Violation", "DEFAULT_WORKSPACE_M"]

log = logging.getLogger(__name__)

#: workspace box (min xyz, max xyz) in the robot base frame when the robot file gives none:
#: beyond the reach of a 7-dof arm of the iiwa/Panda class, above the base plane
DEFAULT_WORKSPACE_M: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (-1.3, -1.3, 0.0), (1.3, 1.3, 1.6))
_MAX_TRIPS_KEPT = 100
#: F/T samples older than this when they arrive are extrapolated at the force's rate (the
#: sensor's 1 ms period plus a tick: only a latency fault or a slow sensor reaches it)
LATE_SAMPLE_S = 0.003


@numba.njit(cache=True, nogil=True)
def _ratios(torque: NDArray, torque_range: NDArray, q: NDArray, dq: NDArray, tau: NDArray,
            lower: NDArray, upper: NDArray, ranged: NDArray, tol: float, vel: NDArray, eff: NDArray,
            p: NDArray, Rt: NDArray, t: NDArray, lo: NDArray, hi: NDArray) -> tuple:
    """One pass over the tick's readings (one compiled call instead of ~15 numpy calls):
    (torque ratio, its axis, dq ratio, its joint, tau ratio, its joint, first joint out of
    range or -1, workspace axis out or -1, pad position in the base frame)."""
    tr, ti = 0.0, 0
    for i in range(3):
        r = abs(torque[i]) / torque_range[i]
        if r > tr:
            tr, ti = r, i
    vr, vi, er, ei, jo = 0.0, 0, 0.0, 0, -1
    for j in range(q.shape[0]):
        r = abs(dq[j]) / vel[j]
        if r > vr:
            vr, vi = r, j
        r = abs(tau[j]) / eff[j]
        if r > er:
            er, ei = r, j
        if jo < 0 and ranged[j] and (q[j] < lower[j] - tol or q[j] > upper[j] + tol):
            jo = j
    pb = np.empty(3)
    wo, worst = -1, 0.0
    for i in range(3):
        pb[i] = Rt[i, 0] * (p[0] - t[0]) + Rt[i, 1] * (p[1] - t[1]) + Rt[i, 2] * (p[2] - t[2])
        d = max(lo[i] - pb[i], pb[i] - hi[i])
        if d > worst:
            wo, worst = i, d
    return tr, ti, vr, vi, er, ei, jo, wo, pb


@dataclass(frozen=True)
class Violation:
    """One trip of the monitor."""

    time_s: float
    kind: str      # force | torque | ft_fault | joint_position | joint_velocity | joint_torque | workspace
    reason: str
    value: float
    limit: float

    def to_dict(self) -> dict[str, Any]:
        return {"time_s": self.time_s, "kind": self.kind, "reason": self.reason,
                "value": _finite(self.value), "limit": _finite(self.limit)}


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _arr(x: Sequence[float] | NDArray) -> NDArray:
    a = np.array(x, dtype=float, copy=True)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class SafetyLimits:
    """The limits of one run (read-only)."""

    force_n: float
    torque_nm: NDArray
    joint_lower: NDArray
    joint_upper: NDArray
    joint_velocity: NDArray
    joint_effort: NDArray
    workspace_min_m: NDArray
    workspace_max_m: NDArray
    base: Pose = field(default_factory=Pose.identity)
    trip_fraction: float = 0.9
    joint_tolerance_rad: float = 0.005
    velocity_fraction: float = 1.0
    effort_fraction: float = 0.99
    ft_invalid_samples: int = 20

    def __post_init__(self) -> None:
        if not (self.force_n > 0 and math.isfinite(self.force_n)):
            raise ValueError(f"force limit must be positive and finite, got {self.force_n}")
        if not 0 < self.trip_fraction <= 1:
            raise ValueError(f"trip_fraction must be in (0, 1], got {self.trip_fraction}")
        for name in ("torque_nm", "joint_lower", "joint_upper", "joint_velocity", "joint_effort",
                     "workspace_min_m", "workspace_max_m"):
            object.__setattr__(self, name, _arr(getattr(self, name)))
        if np.any(self.workspace_min_m >= self.workspace_max_m):
            raise ValueError(f"workspace min {self.workspace_min_m.tolist()} must be below max "
                             f"{self.workspace_max_m.tolist()} on every axis")

    @classmethod
    def for_robot(cls, robot: Robot, force_limit_n: float,
                  workspace_m: tuple[Sequence[float], Sequence[float]] | None = None,
                  base: Pose | None = None, **kw: Any) -> "SafetyLimits":
        """Limits from the robot: joint limits of its URDF, the F/T range of its sensor spec,
        ``force_limit_n`` (the tighter of it and the sensor's force range wins) and the
        workspace box (robot base frame; default :data:`DEFAULT_WORKSPACE_M`)."""
        ft = robot.ft_spec
        jl = robot.joint_limits
        ws = workspace_m if workspace_m is not None else DEFAULT_WORKSPACE_M
        return cls(force_n=min(float(force_limit_n), float(min(ft.force_range_n))),
                   torque_nm=np.asarray(ft.torque_range_nm, dtype=float),
                   joint_lower=jl.lower, joint_upper=jl.upper, joint_velocity=jl.velocity,
                   joint_effort=jl.effort, workspace_min_m=_arr(ws[0]), workspace_max_m=_arr(ws[1]),
                   base=base if base is not None else Pose.identity(), **kw)


class SafetyMonitor:
    """Checks :class:`SafetyLimits` every tick and takes over the arm on a violation."""

    ARMED, RETRACTING, HOLDING = "armed", "retracting", "holding"

    def __init__(self, robot: Robot, controller: CartesianController, limits: SafetyLimits,
                 health: SensorHealth | None = None, *, retract_m: float = 0.005,
                 retract_speed_m_s: float = 0.05, retract_timeout_s: float = 1.0,
                 hold_s: float = 0.1, normal_memory_s: float = 1.0) -> None:
        self._robot = robot
        self._controller = controller
        self._limits = limits
        self._health = health
        self.retract_m = float(retract_m)
        self.retract_speed_m_s = float(retract_speed_m_s)
        self.retract_timeout_s = float(retract_timeout_s)
        self.hold_s = float(hold_s)
        self.normal_memory_s = float(normal_memory_s)
        L = limits
        # joints with a real range (continuous joints have lower >= upper in a URDF)
        self._ranged = np.ascontiguousarray(L.joint_upper > L.joint_lower)
        self._vel = np.where(L.joint_velocity > 0, L.joint_velocity * L.velocity_fraction, np.inf)
        self._eff = np.where(L.joint_effort > 0, L.joint_effort * L.effort_fraction, np.inf)
        self._Rt = np.ascontiguousarray(L.base.R.T)
        self._t = np.asarray(L.base.position, dtype=float).copy()
        self._skill_limits: dict[int, float] = {}
        self._state = self.ARMED
        self._t_state = 0.0
        self._dir = np.zeros(3)
        self._p0 = np.zeros(3)
        self._p_now = np.zeros(3)
        self._last_normal: tuple[float, NDArray] | None = None
        # (time, force) of the last ticks: the force's rate, to extrapolate late samples
        self._force_hist: collections.deque[tuple[float, float]] = collections.deque(maxlen=6)
        self.trip_count = 0
        self.trips: list[Violation] = []
        self.peaks: dict[str, float] = {"force": 0.0, "torque": 0.0, "joint_velocity": 0.0,
                                        "joint_torque": 0.0}
        #: when each peak came (s) and, for the joint ones, on which joint
        self.peak_at: dict[str, dict[str, Any]] = {}

    # ------------------------------------------------------------------ read-only views
    @property
    def limits(self) -> SafetyLimits:
        return self._limits

    @property
    def state(self) -> str:
        return self._state

    @property
    def armed(self) -> bool:
        return self._state == self.ARMED

    @property
    def last_violation(self) -> Violation | None:
        return self.trips[-1] if self.trips else None

    @property
    def force_limit_n(self) -> float:
        """The force limit now: the run's, or a running skill's when that is lower."""
        lim = self._limits.force_n
        for v in self._skill_limits.values():
            if v < lim:
                lim = v
        return lim

    def set_skill_limit(self, key: int, force_limit_n: float | None) -> None:
        """A running skill's ``force_limit_n`` (it can only tighten the run's limit)."""
        if force_limit_n is not None and math.isfinite(float(force_limit_n)) and force_limit_n > 0:
            self._skill_limits[key] = float(force_limit_n)

    def clear_skill_limit(self, key: int) -> None:
        self._skill_limits.pop(key, None)

    def summary(self) -> dict[str, Any]:
        """JSON-safe report: trips, their kinds, and the peak ratios to each limit."""
        kinds: dict[str, int] = {}
        for v in self.trips:
            kinds[v.kind] = kinds.get(v.kind, 0) + 1
        return {"trips": self.trip_count, "trip_kinds": kinds,
                "violations": [v.to_dict() for v in self.trips[:20]],
                "peak_ratio": {k: round(v, 4) for k, v in self.peaks.items()},
                "peak_at": {k: dict(v) for k, v in self.peak_at.items()},
                "force_limit_n": self._limits.force_n, "trip_fraction": self._limits.trip_fraction}

    # ------------------------------------------------------------------ the tick
    def check(self, state: HapticState) -> Violation | None:
        """Check every limit on this tick's readings; trips (and returns the violation)
        when one is broken while armed."""
        now = state.time_s
        L = self._limits
        kin = state.kinesthetic
        self._p_now = state.tool_pose.position
        if state.contact is not None:
            self._last_normal = (now, state.contact.normal_w)
        limit = self.force_limit_n
        f = float(kin.force_n)
        peaks = self.peaks
        if f / limit > peaks["force"]:
            peaks["force"] = f / limit
            self.peak_at["force"] = {"t_s": round(now, 3)}
        js = self._robot.joint_state()
        torque = kin.wrench_ft.torque
        tr, ti, vr, vi, er, ei, jo, wo, pb = _ratios(
            torque, L.torque_nm, js.q, js.dq, js.tau, L.joint_lower, L.joint_upper, self._ranged,
            L.joint_tolerance_rad, self._vel, self._eff, self._p_now, self._Rt, self._t,
            L.workspace_min_m, L.workspace_max_m)
        if tr > peaks["torque"]:
            peaks["torque"] = tr
            self.peak_at["torque"] = {"t_s": round(now, 3)}
        if vr > peaks["joint_velocity"]:
            peaks["joint_velocity"] = vr
            self.peak_at["joint_velocity"] = {"t_s": round(now, 3), "joint": int(vi)}
        if er > peaks["joint_torque"]:
            peaks["joint_torque"] = er
            self.peak_at["joint_torque"] = {"t_s": round(now, 3), "joint": int(ei)}

        v: Violation | None = None
        frac = L.trip_fraction
        # a sample that arrives late (F/T latency) shows the force of ``age`` ago: while the
        # force rises, judge what it is now, the reading extrapolated at its rate over the age
        hist = self._force_hist
        hist.append((now, f))
        age = now - float(kin.time_s)
        f_now = f
        if age > LATE_SAMPLE_S and len(hist) == hist.maxlen and now > hist[0][0]:
            rate = (f - hist[0][1]) / (now - hist[0][0])
            if rate > 0.0:
                f_now = f + rate * age
        if f >= frac * limit:
            v = Violation(now, "force", f"F/T force {f:.1f} N reached {frac:.0%} of the limit {limit:g} N",
                          f, limit)
        elif f_now >= frac * limit:
            v = Violation(now, "force", f"F/T force {f:.1f} N, {f_now:.1f} N now at its rate (samples "
                          f"{1e3 * age:.0f} ms late), reached {frac:.0%} of the limit {limit:g} N", f_now, limit)
        elif tr >= frac:
            v = Violation(now, "torque", f"F/T torque {'xyz'[ti]} {torque[ti]:.2f} N·m reached "
                          f"{frac:.0%} of the range {L.torque_nm[ti]:g} N·m", float(abs(torque[ti])),
                          float(L.torque_nm[ti]))
        elif self._health is not None and (self._health.ft_fault is not None or self._health.ft_invalid_samples):
            v = self._ft_health(now)
        if v is None and jo >= 0:
            q = js.q
            v = Violation(now, "joint_position", f"joint {jo} at {q[jo]:.3f} rad outside "
                          f"[{L.joint_lower[jo]:.3f}, {L.joint_upper[jo]:.3f}]", float(q[jo]),
                          float(L.joint_upper[jo] if q[jo] > L.joint_upper[jo] else L.joint_lower[jo]))
        elif v is None and vr > 1.0:
            v = Violation(now, "joint_velocity", f"joint {vi} velocity {js.dq[vi]:.2f} rad/s above "
                          f"{self._vel[vi]:.2f} rad/s", float(abs(js.dq[vi])), float(self._vel[vi]))
        elif v is None and er >= 1.0:
            v = Violation(now, "joint_torque", f"joint {ei} torque {js.tau[ei]:.1f} N·m at "
                          f"{L.effort_fraction:.0%} of its limit", float(abs(js.tau[ei])), float(self._eff[ei]))
        elif v is None and wo >= 0:
            lo, hi = L.workspace_min_m, L.workspace_max_m
            v = Violation(now, "workspace", f"pad at {np.round(pb, 3).tolist()} m (robot base frame) "
                          f"outside the workspace {'xyz'[wo]} in [{lo[wo]:g}, {hi[wo]:g}] m",
                          float(pb[wo]), float(hi[wo] if pb[wo] > hi[wo] else lo[wo]))
        if self._state == self.ARMED:
            if v is not None:
                self._trip(v, state)
                return v
        elif self._state == self.RETRACTING and v is not None and v.kind in ("workspace", "joint_position"):
            self._enter_hold(now)  # the retract itself must not make things worse
        return None

    def _ft_health(self, now: float) -> Violation | None:
        h = self._health
        if h is None:
            return None
        if h.ft_invalid_samples >= self._limits.ft_invalid_samples:
            return Violation(now, "ft_fault", f"F/T readings invalid for {h.ft_invalid_samples} samples: "
                             "force unknown", float(h.ft_invalid_samples), float(self._limits.ft_invalid_samples))
        fault = h.ft_fault
        if fault is not None and ("saturated" in fault or "frozen" in fault):
            return Violation(now, "ft_fault", f"{fault}: force unknown", math.nan, math.nan)
        return None

    def _trip(self, v: Violation, state: HapticState) -> None:
        self.trip_count += 1
        if len(self.trips) < _MAX_TRIPS_KEPT:
            self.trips.append(v)
        else:
            self.trips[-1] = v
        log.warning("safety monitor tripped at t = %.3f s: %s", v.time_s, v.reason)
        ctrl = self._controller
        now = state.time_s
        if v.kind == "joint_torque":
            # a joint at its effort limit: the servo drives the arm against something it
            # cannot move (a link resting on the object, the pad pressed past a limit). The
            # commanded pose becomes the measured one, so the servo gives way, and no
            # retract: held, the torque stayed at the limit, and a retract along the pad's
            # normal drove an iiwa elbow resting on a box back into it, tripping again each
            # time the monitor re-armed (12 trips a second)
            ctrl.reset()
            self._enter_hold(now)
            return
        ctrl.hold()
        in_contact = state.in_contact or v.kind in ("force", "torque", "ft_fault")
        if not in_contact:
            self._enter_hold(now)
            return
        normal = None
        if self._last_normal is not None and now - self._last_normal[0] <= self.normal_memory_s:
            normal = self._last_normal[1]
        elif state.kinesthetic.in_contact and state.kinesthetic.normal_w is not None \
                and np.all(np.isfinite(state.kinesthetic.normal_w)):
            normal = state.kinesthetic.normal_w
        if normal is None:
            normal = -state.tool_pose.R[:, 2]  # back off against the pad's outward normal
        n = np.asarray(normal, dtype=float)
        self._dir = n / max(float(np.linalg.norm(n)), 1e-12)
        self._p0 = self._p_now.copy()
        self._state, self._t_state = self.RETRACTING, now

    def _enter_hold(self, now: float) -> None:
        self._controller.hold()
        self._state, self._t_state = self.HOLDING, now

    def enforce(self) -> None:
        """After the skills' tick: while retracting or holding, the monitor commands the arm."""
        st = self._state
        if st == self.ARMED:
            return
        now = self._robot.time_s()
        if st == self.RETRACTING:
            moved = float((self._p_now - self._p0) @ self._dir)
            if moved >= self.retract_m or now - self._t_state >= self.retract_timeout_s:
                self._enter_hold(now)
            else:
                self._controller.set_twist(self._dir * self.retract_speed_m_s)
            return
        if now - self._t_state >= self.hold_s:
            self._state = self.ARMED
        else:
            self._controller.hold()
