"""``explore replay``: the haptic layer over a raw log, offline, tick by tick.

A :class:`~explore.app.rawlog.reader.ReplayRobot` plays the log; a
:class:`~explore.haptic.perception.HapticLayer` is built for it as
:class:`skills.runtime.Runtime` builds one for a live robot and is updated once per logged
tick, so it sees at each tick what the live layer saw: the same raw wrench, tactile frame,
tool and F/T poses, the same time (the log's clock record makes the times the simulator's
floats). Its output — the fused contact of each tick, the tactile features, the sensor
health — is therefore the live run's, bit for bit, for a log ``explore run --log`` wrote.

Which contacts go into the estimate. A live run's skills decide when a contact is *taken*
(``record_contact`` after a guarded stop, a press, a step along the edge); a log from a real
robot has no skill events. Replay takes them with a **press detector** (:class:`PressRule`):
a press starts when the fused contact exists with a normal force of at least
``min_force_n``; its contact is the fused contact of the first tick at which pad and force are
steady (over the last ``steady_s``, 40 ms, the pad moved slower than ``max_speed_m_s``, 2 mm/s,
on average and the normal force's trend is below ``max_force_rate_n_s``, 5 N/s; with
``settle_s`` > 0, steady that much longer); the press ends when the normal force falls below
``release_n`` (or the fused contact is gone), and the next press may start. One contact per
press. Compared with the live run: a skill takes its contact at its own moment (after
``settle_frames`` tactile frames, at the target force), the detector once pad and force are
steady; on the default plan's log the detector found 20 presses and 20 of the skills' 21
contacts lie within 0.05 mm of one of them (taken within 60 ms of the skill's, at the same pad
pose; the other is a palpation during which the pad never let go: one press, two contacts).
It may also take presses a skill did not record, and skips sliding contacts (continuous edge
following records them in motion). ``explore bench replay`` reports how the two compare; the
tick-by-tick haptic output is what is bit-identical.

From the taken contacts: the alignment scores (:class:`explore.haptic.fusion.AlignmentTracker`
over the safe ones, as an edge-tracking skill keeps them), and an edge when at least two
contacts are edge evidence (:func:`skills.primitives.edge_evidence`: a line imprint along the
pad, a point; face contacts are not): the weighted line through them, from the first to the
last projected. The recognizers need a model set and a scene (the interpretation of seed 000)
or a trained vocabulary (bag of words): replay does not run them (``recognition`` is ``{}``).

Output: ``OUT/result.json`` (:mod:`explore.app.results`; status ``success`` when the whole log
was replayed, ``extra.replay`` says what was read and the press rule) and ``OUT/replay.rrd``
(:class:`explore.app.recorder.Recorder`). Bad input is a :class:`~explore.errors.ConfigError`
raised before anything is written; nothing half-written is left.
"""
from __future__ import annotations

import logging
import math
import tempfile
import time
import warnings
from collections import deque
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from explore.app.rawlog.reader import RawLog, ReplayRobot, read_log, replay_setup
from explore.app.rawlog.topics import TopicMap, load_topic_map
from explore.app.recorder import Recorder
from explore.app.results import RunResult, write_result_json
from explore.haptic.fusion import AlignmentTracker, Contact
from explore.haptic.perception import HapticLayer, HapticState
from explore.io import file_sha256
from sim.sensor_files import load_sensor_file
from skills.base import ShapeEstimate
from skills.primitives import edge_evidence, weighted_line

__all__ = ["PressRule", "PressDetector", "ReplayOutcome", "replay_log", "REPLAY_RRD"]

log = logging.getLogger(__name__)

#: the recording's file name in the output folder
REPLAY_RRD = "replay.rrd"


@dataclass(frozen=True)
class PressRule:
    """When the press detector takes a contact (module docstring)."""

    min_force_n: float = 1.0          # normal force that starts a press, N
    release_n: float = 0.5            # below this the press is over, N
    max_speed_m_s: float = 0.002      # steady: the pad moved slower than this on average …
    max_force_rate_n_s: float = 5.0   # … and the normal force's trend is slower than this …
    steady_s: float = 0.04            # … over this window
    settle_s: float = 0.0             # steady this much longer before the contact is taken


class PressDetector:
    """One contact per press (:class:`PressRule`), fed one haptic state per tick.

    The force trend is the difference of the mean normal force of the window's two halves over
    the time between their mean times: robust to the F/T noise (≈ 0.15 N per sample after the
    haptic layer's filter) where a first-to-last difference is not."""

    def __init__(self, rule: PressRule | None = None) -> None:
        self.rule = rule or PressRule()
        self._hist: deque[tuple[float, np.ndarray, float]] = deque()
        self._pressing = False
        self._taken = False
        self._since: float | None = None

    def _steady(self) -> bool:
        r, h = self.rule, self._hist
        n = len(h)
        t0, p0, _ = h[0]
        t1, p1, _ = h[-1]
        span = t1 - t0
        if n < 4 or span < r.steady_s - 1e-9 or float(np.linalg.norm(p1 - p0)) > r.max_speed_m_s * span:
            return False
        k = n // 2
        first, second = list(h)[:k], list(h)[k:]
        dt = sum(x[0] for x in second) / (n - k) - sum(x[0] for x in first) / k
        df = sum(x[2] for x in second) / (n - k) - sum(x[2] for x in first) / k
        return abs(df) <= r.max_force_rate_n_s * dt

    def observe(self, s: HapticState) -> Contact | None:
        """The contact to take at this tick, or ``None``."""
        r = self.rule
        t, f = s.time_s, s.normal_force_n
        h = self._hist
        h.append((t, s.tool_pose.position, f))
        while len(h) > 2 and h[1][0] <= t - r.steady_s + 1e-9:
            h.popleft()
        if self._pressing and (f < r.release_n or s.contact is None):
            self._pressing, self._taken, self._since = False, False, None
        if not self._pressing:
            if s.contact is None or f < r.min_force_n:
                return None
            self._pressing = True
        if self._taken:
            return None
        if not self._steady():
            self._since = None
            return None
        if self._since is None:
            self._since = t
        if t - self._since >= r.settle_s - 1e-9:
            self._taken = True
            return s.contact
        return None


@dataclass
class ReplayOutcome:
    """What a replay produced: the result (written), the taken contacts, the ticks, and —
    with ``keep_ticks`` — the haptic state of every tick (tests, ``bench replay``)."""

    result: RunResult
    ticks: int
    sim_time_s: float
    wall_time_s: float
    read_s: float
    setup: Any = None  # the sensor specs, pad and gravity replayed with (reader.ReplaySetup)
    states: list[HapticState] = field(default_factory=list)


def replay_log(path: str | Path, *, sensor: str | Path | None = None, topics: str | Path | TopicMap | None = None,
               out_dir: str | Path = "results", record: bool = True, rrd: Path | None = None,
               rule: PressRule | None = None, keep_ticks: bool = False,
               on_tick: Callable[[HapticState], None] | None = None) -> ReplayOutcome:
    """Replay the log at ``path`` (module docstring); returns what was written.

    ``sensor``: a sensor file (shipped name or path) whose sections replace the log's specs;
    ``topics``: a topic-map file (or a loaded :class:`TopicMap`); ``record``: also write
    ``OUT/replay.rrd`` (or ``rrd``)."""
    wall0 = time.perf_counter()
    tm = topics if isinstance(topics, TopicMap) else load_topic_map(topics)
    sensor_file = None
    if sensor is not None:
        sensor_file = load_sensor_file(sensor)
    raw = read_log(path, tm)
    setup = replay_setup(raw, sensor_file)
    out = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="explore-replay-") as tmp:
        robot = ReplayRobot(raw, setup, urdf_dir=Path(tmp))  # checks every frame against the sensor
        read_s = time.perf_counter() - wall0
        out.mkdir(parents=True, exist_ok=True)
        rrd_path = (rrd or out / REPLAY_RRD) if record else None
        recorder = Recorder(rrd_path) if rrd_path is not None else None
        try:
            outcome = _replay(robot, raw, setup, recorder, rule or PressRule(), keep_ticks, on_tick)
        except BaseException:
            if recorder is not None:
                recorder.abort()
            raise
        if recorder is not None:
            recorder.close()
    est, states, ticks, max_force, max_normal, haptic = outcome
    sim_time = robot.replayed_s if ticks else 0.0
    wall = time.perf_counter() - wall0
    run = raw.run
    result = RunResult.from_run(
        "success", estimate=est, seed=run.get("seed"), plan=run.get("plan"), files=[raw.path] if raw.path.is_file() else [],
        files_relative_to=Path.cwd(), sim_time_s=sim_time, wall_time_s=wall, max_force_n=max_force, reason=None,
        extra={"replay": {"log": str(raw.path),
                          "log_sha256": file_sha256(raw.path) if raw.path.is_file() else None,
                          "ticks": ticks, "first_tick": robot.first_tick, "read_s": read_s,
                          "topics": {k: raw.topic_map.topic(k) for k in raw.streams},
                          "messages": {k: len(s) for k, s in raw.streams.items()},
                          "sensors": setup.source, "tactile": setup.tactile.name, "force_torque": setup.force_torque.name,
                          "press_rule": asdict(rule or PressRule()),
                          "source_run": run or None},
               "max_normal_force_n": max_normal,
               "rrd": str(rrd_path) if recorder is not None else None,
               "sensor_health": haptic.health.summary()})
    write_result_json(out / "result.json", result.to_dict())
    return ReplayOutcome(result, ticks, sim_time, wall, read_s, setup, states)


def _replay(robot: ReplayRobot, raw: RawLog, setup: Any, recorder: Recorder | None, rule: PressRule,
            keep_ticks: bool, on_tick: Callable[[HapticState], None] | None) -> tuple:
    haptic = HapticLayer(robot)
    detector = PressDetector(rule)
    est = ShapeEstimate()
    tracker = AlignmentTracker(setup.pad.size_m, accept_unsafe=False)
    if recorder is not None:
        with warnings.catch_warnings():
            if not robot.has_arm:  # a log without a robot description: no arm to move
                warnings.filterwarnings("ignore", message="recorder: joints")
            recorder.start(robot)
        recorder.log_event(robot.time_s(), f"replay of {raw.path.name}")
    states: list[HapticState] = []
    ticks = 0
    max_force = max_normal = 0.0
    while not robot.done:
        s = haptic.update()
        f = float(s.kinesthetic.force_n)
        if f > max_force:
            max_force = f
        if s.normal_force_n > max_normal:
            max_normal = s.normal_force_n
        c = detector.observe(s)
        if c is not None:
            est.contacts.append(c)
            tracker.add(c)
            est.scores = dict(tracker.scores(c.tool_pose))
        if keep_ticks:
            states.append(s)
        if on_tick is not None:
            on_tick(s)
        if recorder is not None:
            recorder.observe(robot, s, est)
        ticks += 1
        robot.step()
    edge = _edge(est.contacts)
    if edge is not None:
        est.edges.append(edge)
    return est, states, ticks, max_force if math.isfinite(max_force) else 0.0, max_normal, haptic


def _edge(contacts: list[Contact]) -> dict[str, Any] | None:
    """The edge through the contacts that are edge evidence (≥ 2), from the first to the last
    projected onto the weighted line."""
    evidence = [c for c in contacts if edge_evidence(c) == "edge"]
    if len(evidence) < 2:
        return None
    line = weighted_line(evidence)
    if line is None:
        return None
    centre, d = line
    s = [float((c.position_w - centre) @ d) for c in evidence]
    return {"start": (centre + min(s) * d).tolist(), "end": (centre + max(s) * d).tolist(),
            "source": "replay", "evidence": {"contacts": {"edge": len(evidence)},
                                             "face_contacts": len(contacts) - len(evidence)}}
