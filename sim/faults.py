"""Fault injection: corrupted sensor read-outs and a disturbed object, for robustness tests.

:class:`FaultyRobot` wraps a :class:`~sim.robot.SimRobot` and implements the same
:class:`~explore.robot.Robot` protocol; what it changes is only what a real arm's sensors
and surroundings could do (:class:`~explore.specs.FaultSpec`):

- **tactile**: frames lost (``tactile_dropout``: the previous frame is held, its sequence
  number does not advance), frames of NaN (``tactile_nan``), taxels stuck at a random
  reading (``stuck_taxels``) or reading 0 (``dead_taxels``);
- **F/T**: force axes saturating early (``ft_saturation_n``: clip at ±value, torques at the
  same fraction of their range), a force bias drifting at a constant rate in a random
  direction (``ft_bias_drift_n_per_s``), samples of NaN (``ft_nan``);
- **latency** (``latency_s``): F/T samples and tactile frames are delivered that much later,
  with the time stamps of their acquisition (as a real driver does);
- **the object moves** (``object_push_m``, ``object_rotate_deg``): ``disturb_delay_s`` after
  the pad first touches a scene object (not the table), the object is pushed sideways in a
  random horizontal direction and/or turned about the vertical through its base, at
  ``disturb_speed_m_s``, through the dynamics: every tick the object's base gets the velocity
  that takes it along the path to its pose at the next tick (closed loop, no drift), so the
  contact solver sees a moving surface instead of undoing a pose reset. PyBullet integrates the
  base velocity of a fixed (mass 0) body too, concave meshes included, so fixed bodies move
  (someone bumped the fixture); a constraint would not move them.

Everything random comes from the generator handed in (a child of the run's), in a fixed
order; times are simulation time: the same seed gives the same faults. The haptic layer is
not told: its detectors (``explore.haptic.health``) must find what they can on their own.
"""
from __future__ import annotations

import logging
import math
from collections import deque
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pybullet as p
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from explore.config import load_yaml
from explore.errors import ConfigError, did_you_mean
from explore.specs import FAULT_NAMES, FaultSpec
from explore.types import TactileFrame, Wrench
from sim.sensor_files import SENSOR_FILES, load_sensor_file

__all__ = ["FaultInjector", "FaultyRobot", "parse_fault_args", "faults_from_sensor_refs"]

log = logging.getLogger(__name__)


def parse_fault_args(items: Sequence[str], base: FaultSpec | None = None) -> FaultSpec:
    """``["tactile_dropout=0.3", ...]`` (``--fault NAME=VALUE``) laid over ``base``.

    Bad input is one :class:`~explore.errors.ConfigError` line naming the option, the fault
    and what was expected.
    """
    base = base or FaultSpec()
    update: dict[str, Any] = {}
    for item in items:
        name, sep, value = str(item).partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise ConfigError(f"--fault {item!r}: expected NAME=VALUE, e.g. tactile_dropout=0.3 "
                              f"(faults: {', '.join(FAULT_NAMES)})")
        if name not in FAULT_NAMES:
            raise ConfigError(f"--fault {item!r}: unknown fault {name!r}" + did_you_mean(name, FAULT_NAMES))
        v = value.strip()
        update[name] = None if v.lower() in ("none", "off") else v
    try:
        return FaultSpec.model_validate({**base.model_dump(exclude_unset=True), **update})
    except ValidationError as exc:
        err = exc.errors()[0]
        key = err["loc"][0] if err["loc"] else "?"
        field = FaultSpec.model_fields.get(str(key))
        what = (field.description or "") if field is not None else ""
        raise ConfigError(f"--fault {key}={update.get(str(key))}: {err['msg'].lower()}"
                          + (f" ({key}: {what})" if what else "")) from None


def faults_from_sensor_refs(refs: Iterable[Any], relative_to: Path | None = None) -> FaultSpec:
    """The ``faults:`` sections of the sensor files ``refs`` name (shipped names or paths;
    inline specs and ``None`` are skipped), merged in order."""
    out = FaultSpec()
    seen: set[Path] = set()
    for ref in refs:
        if not isinstance(ref, (str, Path)):
            continue
        path = SENSOR_FILES.resolve(ref, relative_to=relative_to) if relative_to else SENSOR_FILES.resolve(ref)
        if path in seen:
            continue
        seen.add(path)
        f = load_sensor_file(path)
        if f.faults is not None:
            out = out.merged(f.faults)
    return out


def robot_sensor_refs(robot_path: Path) -> tuple[Any, Any]:
    """The raw ``tactile`` / ``force_torque`` references of a robot file (a name, a path or
    an inline mapping)."""
    data = load_yaml(robot_path).data or {}
    return data.get("tactile", "wts0614"), data.get("force_torque", "ftc50_40")


class FaultInjector:
    """Corrupts F/T samples and tactile frames as ``spec`` says (pure, no PyBullet)."""

    def __init__(self, spec: FaultSpec, rng: np.random.Generator, tactile_spec: Any, ft_spec: Any) -> None:
        self.spec = spec
        self.rng = rng
        self.tactile_spec = tactile_spec
        self.ft_spec = ft_spec
        rows, cols = tactile_spec.rows, tactile_spec.cols
        n = rows * cols
        # draws in a fixed order: stuck taxels, their values, dead taxels, drift direction
        order = rng.permutation(n)
        n_stuck = min(spec.stuck_taxels, n)
        n_dead = min(spec.dead_taxels, n - n_stuck)
        self.stuck_index = np.sort(order[:n_stuck])
        lo = min(tactile_spec.max_counts - 1, 2 * tactile_spec.threshold_counts + 1)
        hi = max(lo + 1, tactile_spec.max_counts // 2)
        self.stuck_value = rng.integers(lo, hi, n_stuck)
        self.dead_index = np.sort(order[n_stuck:n_stuck + n_dead])
        d = rng.normal(size=3)
        self.drift_dir = d / max(float(np.linalg.norm(d)), 1e-12)
        self._shape = (rows, cols)
        if spec.ft_saturation_n is not None:
            frac = spec.ft_saturation_n / np.asarray(ft_spec.force_range_n, dtype=float)
            t_range = np.asarray(ft_spec.torque_range_nm, dtype=float) * float(np.min(frac))
            self._sat: np.ndarray | None = np.concatenate([np.full(3, spec.ft_saturation_n), t_range])
        else:
            self._sat = None
        self._last_frame: TactileFrame | None = None
        self.counts = {"ft_samples": 0, "ft_nan": 0, "ft_saturated": 0, "frames": 0,
                       "frames_dropped": 0, "frames_nan": 0}

    @property
    def tactile_faults(self) -> bool:
        s = self.spec
        return bool(s.tactile_dropout or s.tactile_nan or s.stuck_taxels or s.dead_taxels)

    @property
    def ft_faults(self) -> bool:
        s = self.spec
        return bool(s.ft_saturation_n is not None or s.ft_bias_drift_n_per_s or s.ft_nan)

    def wrench(self, w: Wrench) -> Wrench:
        """One F/T sample as the faulty sensor reports it."""
        s = self.spec
        t = w.time_s
        if t < s.onset_s or not self.ft_faults:
            return w
        self.counts["ft_samples"] += 1
        a = w.as_array()
        if s.ft_bias_drift_n_per_s:
            a[:3] += self.drift_dir * (s.ft_bias_drift_n_per_s * (t - s.onset_s))
        if self._sat is not None:
            clipped = np.clip(a, -self._sat, self._sat)
            if not np.array_equal(clipped, a):
                self.counts["ft_saturated"] += 1
            a = clipped
        if s.ft_nan and self.rng.random() < s.ft_nan:
            a[:] = np.nan
            self.counts["ft_nan"] += 1
        return Wrench(a[:3], a[3:], t, w.frame)

    def frame(self, f: TactileFrame) -> TactileFrame | None:
        """One tactile frame as the faulty sensor reports it; ``None`` when it is lost."""
        s = self.spec
        if f.time_s < s.onset_s or not self.tactile_faults:
            return f
        self.counts["frames"] += 1
        if s.tactile_dropout and self.rng.random() < s.tactile_dropout:
            self.counts["frames_dropped"] += 1
            return None
        if s.tactile_nan and self.rng.random() < s.tactile_nan:
            self.counts["frames_nan"] += 1
            return TactileFrame(np.full(self._shape, np.nan), f.time_s, f.spec, f.sequence)
        if len(self.stuck_index) or len(self.dead_index):
            c = np.array(f.counts, copy=True).reshape(-1)
            c[self.stuck_index] = self.stuck_value
            c[self.dead_index] = 0
            return TactileFrame(c.reshape(self._shape), f.time_s, f.spec, f.sequence)
        return f


class _Delay:
    """Serves items ``latency_s`` after their time stamp (the newest one that is due)."""

    def __init__(self, latency_s: float) -> None:
        self.latency_s = latency_s
        self.queue: deque = deque()
        self.current: Any = None

    def push(self, item: Any) -> None:
        self.queue.append(item)

    def serve(self, now: float) -> Any:
        q = self.queue
        while q and q[0].time_s + self.latency_s <= now + 1e-12:
            self.current = q.popleft()
        return self.current


class FaultyRobot:
    """A :class:`~sim.robot.SimRobot` whose sensors and scene misbehave as ``spec`` says.

    Everything not listed here is the wrapped robot's (``__getattr__``). ``objects`` are the
    scene's :class:`~sim.objects.SimObject` s (for the object disturbance). ``events`` lists
    what was injected and when (for reports).
    """

    def __init__(self, robot: Any, spec: FaultSpec, rng: np.random.Generator,
                 objects: Sequence[Any] = ()) -> None:
        self._robot = robot
        self.spec = spec
        self.injector = FaultInjector(spec, rng, robot.tactile_spec, robot.ft_spec)
        self._rng = rng
        self._objects = [o for o in objects if getattr(o, "role", "object") != "table"]
        self.events: list[dict[str, Any]] = []
        self._ft_delay = _Delay(spec.latency_s) if spec.latency_s > 0 else None
        self._tac_delay = _Delay(spec.latency_s) if spec.latency_s > 0 else None
        self._src_wrench: Wrench | None = None
        self._src_frame: TactileFrame | None = None
        self._wrench: Wrench = robot.raw_wrench()
        self._frame: TactileFrame = robot.raw_tactile()
        self._seq = int(self._frame.sequence)
        self._disturb = bool(spec.object_push_m or spec.object_rotate_deg) and bool(self._objects)
        self._touch_t: float | None = None
        self._touched: Any = None
        self._move: dict[str, Any] | None = None
        self._moved = False
        self._refresh()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    # --- Robot protocol: the read-outs that may be corrupted ------------------------
    def raw_wrench(self) -> Wrench:
        return self._wrench

    def raw_tactile(self) -> TactileFrame:
        return self._frame

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self._robot.step(1)
            self._refresh()
            if self._disturb:
                self._disturbance()

    # --- internals -------------------------------------------------------------------
    def _refresh(self) -> None:
        r, inj = self._robot, self.injector
        now = r.time_s()
        w = r.raw_wrench()
        if w is not self._src_wrench:
            self._src_wrench = w
            w2 = inj.wrench(w)
            if self._ft_delay is not None:
                self._ft_delay.push(w2)
            else:
                self._wrench = w2
        if self._ft_delay is not None:
            served = self._ft_delay.serve(now)
            if served is not None:
                self._wrench = served
        f = r.raw_tactile()
        if f is not self._src_frame:
            self._src_frame = f
            f2 = inj.frame(f)
            if f2 is not None:
                self._seq += 1
                f2 = TactileFrame._trusted(f2.counts, f2.time_s, f2.spec, self._seq)
                if self._tac_delay is not None:
                    self._tac_delay.push(f2)
                else:
                    self._frame = f2
        if self._tac_delay is not None:
            served = self._tac_delay.serve(now)
            if served is not None:
                self._frame = served

    def _disturbance(self) -> None:
        r = self._robot
        now = r.time_s()
        if self._moved:
            return
        if self._touch_t is None:
            if r.world.steps % 10:
                return
            for obj in self._objects:
                if p.getContactPoints(bodyA=r.body, bodyB=obj.body_id, physicsClientId=r.client):
                    self._touch_t, self._touched = now, obj
                    self.events.append({"time_s": now, "event": f"pad touches '{obj.name}'"})
                    break
            return
        s = self.spec
        if self._move is None:
            if now < self._touch_t + s.disturb_delay_s:
                return
            pos, quat = p.getBasePositionAndOrientation(self._touched.body_id, physicsClientId=r.client)
            a = self._rng.uniform(0.0, 2.0 * math.pi)
            push = s.object_push_m * np.array([math.cos(a), math.sin(a), 0.0])
            # the turn runs at disturb_speed at the object's rim (its bounding radius)
            lo, hi = p.getAABB(self._touched.body_id, physicsClientId=r.client)
            radius = max(0.5 * float(np.linalg.norm(np.subtract(hi, lo)[:2])), 1e-3)
            turn = math.radians(s.object_rotate_deg)
            dur = max(s.object_push_m / s.disturb_speed_m_s, abs(turn) * radius / s.disturb_speed_m_s, r.dt_s)
            self._move = {"t0": now, "dur": dur, "pos": np.asarray(pos), "quat": np.asarray(quat),
                          "push": push, "turn": turn}
            self.events.append({"time_s": now, "event": (
                f"'{self._touched.name}' pushed {s.object_push_m * 1000:.1f} mm towards "
                f"{math.degrees(a):.0f} deg and turned {s.object_rotate_deg:g} deg over {dur:.2f} s")})
        m = self._move
        body, c = self._touched.body_id, r.client
        # The object follows its path through the dynamics: each tick its base gets the
        # velocity that takes it to the path's pose at the next tick (closed loop, so no
        # drift). PyBullet integrates a fixed (mass 0) body's base velocity too, and the
        # contact solver sees the moving surface, instead of a pose reset it must undo.
        u_next = min((now + r.dt_s - m["t0"]) / m["dur"], 1.0)
        pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=c)
        goal_rot = Rotation.from_rotvec([0.0, 0.0, u_next * m["turn"]]) * Rotation.from_quat(m["quat"])
        goal_pos = m["pos"] + u_next * m["push"]
        v = (goal_pos - np.asarray(pos)) / r.dt_s
        w = (goal_rot * Rotation.from_quat(quat).inv()).as_rotvec() / r.dt_s
        if u_next >= 1.0 and now >= m["t0"] + m["dur"]:
            self._moved = True
            v, w = np.zeros(3), np.zeros(3)
        p.resetBaseVelocity(body, v.tolist(), w.tolist(), physicsClientId=c)

    def summary(self) -> dict[str, Any]:
        """What was injected: the active faults, counters and events (JSON-safe)."""
        inj = self.injector
        return {
            "active": self.spec.active,
            "spec": self.spec.model_dump(exclude_defaults=True),
            "counts": dict(inj.counts),
            "stuck_taxels": inj.stuck_index.tolist(),
            "dead_taxels": inj.dead_index.tolist(),
            "events": list(self.events),
        }
