"""Writing a raw log: every control tick's readings as ROS 2 messages in an MCAP file.

:class:`RawLogWriter` writes the streams of :mod:`explore.app.rawlog.topics` with the ``mcap``
and ``mcap-ros2-support`` libraries (schema encoding ``ros2msg``, message encoding ``cdr``;
the message definitions are the standard ROS 2 Humble ones from ``rosbags``' type store), so
Foxglove, ``ros2 bag`` and ``rosbags`` read the file. The file is written under a temporary
name next to the target (``.NAME.<pid>.<hex>.partial``) and renamed over it by :meth:`close`
(after an fsync): a reader sees a complete log or none. :meth:`abort` removes it.

:class:`LoggingRobot` wraps a robot (like :class:`sim.faults.FaultyRobot`) and records what
passes through it: the state at wrapping time and after every ``step`` (one tick's joint
state, tool pose and tf; the raw wrench when a new sample arrived; the tactile frame when a
new frame arrived) and every joint command. It only reads what the robot holds already
(cached readings), so logging does not change the run: no extra sensor sample, no draw from
any random generator.

The layout (topics, fields, time stamps, metadata records, attachments) is in
``docs/real_data.md``.
"""
from __future__ import annotations

import json
import logging
import os
import uuid
from pathlib import Path
from typing import Any, Mapping

import numpy as np
from numpy.typing import NDArray

from explore.app.rawlog.topics import MESSAGE_TYPES, TOPIC_KEYS, TopicMap
from explore.io import fsync_dir, to_jsonable
from explore.types import JointState, Pose, TactileFrame, Wrench

__all__ = ["RawLogWriter", "LoggingRobot", "start_run_log", "finish_run_log", "sensor_record",
           "message_definition", "tactile_image", "LOG_FORMAT", "RUN_METADATA",
           "SENSOR_METADATA", "CLOCK_METADATA", "END_METADATA", "URDF_ATTACHMENT"]

log = logging.getLogger(__name__)

#: the ``explore.run`` metadata record's ``format`` value (raise it when the layout changes)
LOG_FORMAT = "explore-rawlog-1"
#: metadata record names (each value of a record is a string: JSON for structured values)
RUN_METADATA = "explore.run"        # format, plan, seed, robot, scene, sensor refs, files {path: sha256}
SENSOR_METADATA = "explore.sensors"  # tactile, force_torque (specs), pad, gravity, joint names, frames
CLOCK_METADATA = "explore.clock"     # physics_dt_s: every time stamp is a whole number of physics steps
END_METADATA = "explore.end"         # status, sim_time_s, ticks, messages per stream
#: the attachment holding the arm-with-pad URDF (the recorder draws the arm from it)
URDF_ATTACHMENT = "robot.urdf"

_TYPESTORE: Any = None


def _typestore() -> Any:
    global _TYPESTORE
    if _TYPESTORE is None:
        # deferred: rosbags adds to explore --help (the CLI imports this module), loaded only to write a log
        from rosbags.typesys import Stores, get_typestore

        _TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
    return _TYPESTORE


def message_definition(msgtype: str) -> str:
    """The ROS 2 ``.msg`` text of ``msgtype`` with its dependencies (``MSG:`` sections), as
    ``ros2 bag`` stores it in an MCAP schema."""
    return str(_typestore().generate_msgdef(msgtype, ros_version=2)[0])


def _ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _stamp(t: float) -> dict[str, int]:
    ns = _ns(t)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _vec3(v: NDArray) -> dict[str, float]:
    x, y, z = (float(a) for a in v)
    return {"x": x, "y": y, "z": z}


def _quat(q: NDArray) -> dict[str, float]:
    x, y, z, w = (float(a) for a in q)
    return {"x": x, "y": y, "z": z, "w": w}


def tactile_image(frame: TactileFrame) -> tuple[str, bytes, int]:
    """``(encoding, data, step)`` of a frame: ``mono16`` (little-endian uint16 counts) when
    every count fits, else ``64FC1`` (float64: a frame of NaN a faulty sensor sent)."""
    c = np.asarray(frame.counts)
    cols = int(c.shape[1])
    if c.dtype.kind in "iu" or (np.all(np.isfinite(c)) and np.array_equal(c, np.round(c))):
        if c.size == 0 or (int(c.min()) >= 0 and int(c.max()) <= 0xFFFF):
            return "mono16", np.ascontiguousarray(c, dtype="<u2").tobytes(), 2 * cols
    return "64FC1", np.ascontiguousarray(c, dtype="<f8").tobytes(), 8 * cols


class RawLogWriter:
    """One MCAP raw log, written atomically (see the module docstring).

    ``metadata``: ``{record name: {key: JSON-able value}}`` written at once (values become
    JSON strings); ``attachments``: ``{name: (media type, bytes)}``.
    """

    def __init__(self, path: str | Path, topics: TopicMap | None = None,
                 metadata: Mapping[str, Mapping[str, Any]] | None = None,
                 attachments: Mapping[str, tuple[str, bytes]] | None = None) -> None:
        # deferred: mcap adds to explore --help (the CLI imports this module), loaded only to write a log
        from mcap_ros2.writer import Writer

        self.path = Path(path)
        self.topics = topics or TopicMap()
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._tmp = self.path.parent / f".{self.path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.partial"
        self._file = open(self._tmp, "wb")
        self._writer = Writer(self._file)
        self._schemas: dict[str, Any] = {}
        self.counts: dict[str, int] = {k: 0 for k in TOPIC_KEYS}
        self.first_t: float | None = None
        self.last_t: float | None = None
        self.closed = False
        self.bytes_written = 0
        for name, record in (metadata or {}).items():
            self.add_metadata(name, record)
        for name, (media, data) in (attachments or {}).items():
            self._writer.add_attachment(0, 0, name, media, data)

    def add_metadata(self, name: str, record: Mapping[str, Any]) -> None:
        self._writer.add_metadata(name, {str(k): json.dumps(to_jsonable(v), allow_nan=False)
                                         for k, v in record.items()})

    def _schema(self, key: str) -> Any:
        msgtype = MESSAGE_TYPES[key]
        s = self._schemas.get(msgtype)  # one schema per type (joint states and commands share one)
        if s is None:
            s = self._writer.register_msgdef(msgtype, message_definition(msgtype))
            self._schemas[msgtype] = s
        return s

    def _write(self, key: str, msg: dict[str, Any], t: float, sequence: int = 0) -> None:
        ns = _ns(t)
        self._writer.write_message(self.topics.topic(key), self._schema(key), msg, log_time=ns,
                                   publish_time=ns, sequence=int(sequence) & 0xFFFFFFFF)
        self.counts[key] += 1
        if self.first_t is None:
            self.first_t = t
        self.last_t = t

    # -- the streams -----------------------------------------------------------------------
    def joint_state(self, t: float, names: tuple[str, ...], js: JointState) -> None:
        self._write("joint_state", {
            "header": {"stamp": _stamp(js.time_s), "frame_id": ""}, "name": list(names),
            "position": js.q.tolist(), "velocity": js.dq.tolist(), "effort": js.tau.tolist()}, t)

    def command(self, t: float, names: tuple[str, ...], position: NDArray | None = None,
                velocity: NDArray | None = None, effort: NDArray | None = None) -> None:
        def as_list(a: NDArray | None) -> list[float]:
            return [] if a is None else np.asarray(a, dtype=float).reshape(-1).tolist()

        self._write("command", {"header": {"stamp": _stamp(t), "frame_id": ""}, "name": list(names),
                                "position": as_list(position), "velocity": as_list(velocity),
                                "effort": as_list(effort)}, t)

    def wrench(self, t: float, w: Wrench) -> None:
        self._write("wrench", {"header": {"stamp": _stamp(w.time_s), "frame_id": self.topics.frames.ft},
                               "wrench": {"force": _vec3(w.force), "torque": _vec3(w.torque)}}, t)

    def tactile(self, t: float, frame: TactileFrame) -> None:
        encoding, data, step = tactile_image(frame)
        rows, cols = np.shape(frame.counts)
        self._write("tactile", {"header": {"stamp": _stamp(frame.time_s), "frame_id": self.topics.frames.tool},
                                "height": int(rows), "width": int(cols), "encoding": encoding,
                                "is_bigendian": 0, "step": step, "data": data}, t, frame.sequence)

    def tool_pose(self, t: float, pose: Pose) -> None:
        self._write("tool_pose", {"header": {"stamp": _stamp(t), "frame_id": self.topics.frames.world},
                                  "pose": {"position": _vec3(pose.position),
                                           "orientation": _quat(pose.quat_xyzw)}}, t)

    def tf(self, t: float, ft: Pose, tool: Pose) -> None:
        f = self.topics.frames

        def one(child: str, pose: Pose) -> dict[str, Any]:
            return {"header": {"stamp": _stamp(t), "frame_id": f.world}, "child_frame_id": child,
                    "transform": {"translation": _vec3(pose.position), "rotation": _quat(pose.quat_xyzw)}}

        self._write("tf", {"transforms": [one(f.ft, ft), one(f.tool, tool)]}, t)

    # -- end -------------------------------------------------------------------------------
    def close(self, end: Mapping[str, Any] | None = None) -> Path:
        """Finish the file (``end``: the ``explore.end`` record) and publish it at ``path``."""
        if self.closed:
            return self.path
        try:
            self.add_metadata(END_METADATA, {**(end or {}), "messages": dict(self.counts)})
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            self.bytes_written = self._tmp.stat().st_size
            os.replace(self._tmp, self.path)
            fsync_dir(self.path.parent)
        except BaseException:
            self.abort()
            raise
        self.closed = True
        return self.path

    def abort(self) -> None:
        """Drop the log: nothing is published at ``path``."""
        self.closed = True
        try:
            self._file.close()
        except Exception:  # pragma: no cover - best effort
            pass
        try:
            self._tmp.unlink()
        except FileNotFoundError:
            pass


class LoggingRobot:
    """A robot whose readings and commands go to a :class:`RawLogWriter` as they pass.

    Everything else is the wrapped robot's (``__getattr__``). The state before the first tick
    is logged when wrapping; then, after each control step, the tick's joint state (its time
    stamp is the tick's), tool pose and tf (world→ft, world→tool), a wrench when the robot
    holds a new sample (another object than the last one logged), a tactile frame when a new
    one arrived (its ``(time_s, sequence)`` changed; the MCAP message's sequence is the
    frame's). Every message's log time is the tick's time; its header stamp the reading's own
    (a sample-and-hold frame keeps the time it was taken).
    """

    def __init__(self, robot: Any, writer: RawLogWriter) -> None:
        self._robot = robot
        self.log = writer
        self.ticks = 0
        self._last_wrench: Wrench | None = None
        self._last_frame: tuple[float, int] | None = None
        self._names = tuple(robot.joint_names)
        self._record()

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)

    def _record(self) -> None:
        r, w = self._robot, self.log
        t = r.time_s()
        w.joint_state(t, self._names, r.joint_state())
        raw = r.raw_wrench()
        if raw is not self._last_wrench:
            self._last_wrench = raw
            w.wrench(t, raw)
        frame = r.raw_tactile()
        key = (frame.time_s, frame.sequence)
        if key != self._last_frame:
            self._last_frame = key
            w.tactile(t, frame)
        tool = r.tool_pose()
        w.tool_pose(t, tool)
        w.tf(t, r.ft_pose(), tool)

    def command_joint_positions(self, q: NDArray, dq: NDArray | None = None) -> None:
        self._robot.command_joint_positions(q, dq)
        self.log.command(self._robot.time_s(), self._names, position=q, velocity=dq)

    def command_joint_torques(self, tau: NDArray) -> None:
        self._robot.command_joint_torques(tau)
        self.log.command(self._robot.time_s(), self._names, effort=tau)

    def step(self, n: int = 1) -> None:
        for _ in range(int(n)):
            self._robot.step(1)
            self.ticks += 1
            self._record()


# --------------------------------------------------------------------------- a run's log
def sensor_record(robot: Any, topics: TopicMap) -> dict[str, Any]:
    """The ``explore.sensors`` record of ``robot``: the sensor specs, the pad, gravity, joint
    names, the control period, the tool frame and the base pose (replay's Robot side)."""
    pad = robot.pad
    base = getattr(robot, "base_pose", None)
    return {
        "tactile": robot.tactile_spec.model_dump(mode="json"),
        "force_torque": robot.ft_spec.model_dump(mode="json"),
        "pad": {"size_m": list(pad.size_m), "surface_in_ft": pad.surface_in_ft.to_dict(),
                "mass_kg": float(pad.mass_kg), "com_in_ft_m": pad.com_in_ft_m.tolist()},
        "gravity": np.asarray(robot.gravity, dtype=float).tolist(),
        "joint_names": list(robot.joint_names),
        "dt_s": float(robot.dt_s),
        "tool_frame": str(getattr(robot, "tool_frame", "tool")),
        "base_pose": base.to_dict() if isinstance(base, Pose) else None,
        "frames": topics.frames.model_dump(),
    }


def start_run_log(path: str | Path, robot: Any, run: Mapping[str, Any],
                  topics: TopicMap | None = None) -> LoggingRobot:
    """Open the raw log of a run at ``path`` and wrap ``robot`` in a :class:`LoggingRobot`.

    ``run``: the ``explore.run`` record (plan, seed, robot, scene, sensors, files with their
    SHA-256); the format is added. The simulator's physics step (``robot.world.dt_s``) goes
    into ``explore.clock`` when the robot has a world, the URDF into the ``robot.urdf``
    attachment when it exists."""
    topics = topics or TopicMap()
    metadata: dict[str, dict[str, Any]] = {RUN_METADATA: {"format": LOG_FORMAT, **run},
                                           SENSOR_METADATA: sensor_record(robot, topics)}
    world = getattr(robot, "world", None)
    if world is not None and getattr(world, "dt_s", None):
        metadata[CLOCK_METADATA] = {"physics_dt_s": float(world.dt_s),
                                    "rule": "every time stamp is a whole number of physics steps"}
    attachments: dict[str, tuple[str, bytes]] = {}
    urdf = getattr(robot, "urdf_path", None)
    if urdf is not None and Path(urdf).is_file():
        attachments[URDF_ATTACHMENT] = ("application/xml", Path(urdf).read_bytes())
    writer = RawLogWriter(path, topics, metadata, attachments)
    try:
        return LoggingRobot(robot, writer)
    except BaseException:
        writer.abort()
        raise


def finish_run_log(robot: LoggingRobot, status: str, sim_time_s: float) -> dict[str, Any]:
    """Publish the log (``explore.end``: status, sim time, ticks) and say what it holds:
    ``{path, bytes, mb_per_sim_minute, messages, sim_time_s}`` (``result.json`` ``extra.log``)."""
    w = robot.log
    span = (w.last_t - w.first_t) if w.first_t is not None and w.last_t is not None else 0.0
    w.close({"status": status, "sim_time_s": float(sim_time_s), "ticks": robot.ticks})
    mb = w.bytes_written / 1e6
    return {"path": str(w.path), "bytes": w.bytes_written, "sim_time_s": span,
            "mb_per_sim_minute": (mb / (span / 60.0)) if span > 0 else None,
            "messages": dict(w.counts)}
