"""Reading a raw log (MCAP file or rosbag2 bag) into arrays, and the robot that plays it back.

:func:`read_log` reads every stream of a :class:`~explore.app.rawlog.topics.TopicMap` from

- an ``.mcap`` file: with the ``mcap`` reader (which also gives the ``explore.*`` metadata
  records, the URDF attachment and each message record's ``sequence``), the messages decoded
  by ``rosbags``' CDR deserializer with the types of the file's own schemas;
- anything else ``rosbags.highlevel.AnyReader`` opens (a rosbag2 folder with sqlite3 or mcap
  storage): no metadata records there, so the sensor specs come from
  ``--sensor`` and the tactile frame sequence is the frame's index on its topic.

Every problem with the input is one :class:`~explore.errors.ConfigError` line naming the
file and what is wrong — a file that is not a complete log (truncated), a stream's topic
missing or carrying another message type, a tactile frame whose size does not match the
sensor, an image encoding that is not counts — raised before anything is written.

:class:`ReplayRobot` implements the sensing side of the :class:`~explore.robot.Robot`
protocol from the arrays: one control tick per joint-state message (its log time); the raw
wrench, tactile frame, tool pose and F/T pose of a tick are the latest messages logged at or
before it (by log time, i.e. when they arrived; their header stamps are when they were
measured). ``step`` moves to the next tick; every command method raises a
:class:`ReplayCommandError` (replay is open loop).
"""
from __future__ import annotations

import gc
import json
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, overload

import numpy as np
from numpy.typing import NDArray

from explore.app.rawlog.topics import MESSAGE_TYPES, TopicMap
from explore.app.rawlog.writer import (
    CLOCK_METADATA,
    END_METADATA,
    LOG_FORMAT,
    RUN_METADATA,
    SENSOR_METADATA,
    URDF_ATTACHMENT,
)
from explore.errors import ConfigError
from explore.robot import JointLimits
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

__all__ = ["RawLog", "Stream", "read_log", "ReplaySetup", "replay_setup", "ReplayRobot", "ReplayCommandError",
           "REQUIRED_KEYS"]

#: the streams replay needs (the pad pose may come from ``tool_pose`` or from tf world→tool)
REQUIRED_KEYS: tuple[str, ...] = ("joint_state", "wrench", "tactile")
_STANDARD_GRAVITY = (0.0, 0.0, -9.81)
#: the robot description of a log without one: a base link, no joints (the recorder draws no arm)
_NO_ARM_URDF = '<?xml version="1.0"?>\n<robot name="replayed_robot"><link name="base"/></robot>\n'



class ReplayCommandError(ConfigError):
    """A command sent to a :class:`ReplayRobot`: a log cannot be steered."""


@dataclass
class Stream:
    """One stream's messages in log order: log times (ns), header stamps (ns), values."""

    log_ns: NDArray[np.int64]
    stamp_ns: NDArray[np.int64]
    values: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.log_ns.size)


@dataclass
class RawLog:
    """What :func:`read_log` read: streams by key, the ``explore.*`` metadata records (values
    parsed from JSON), attachments by name, the topics found (``{topic: msgtype}``)."""

    path: Path
    streams: dict[str, Stream]
    metadata: dict[str, dict[str, Any]]
    attachments: dict[str, bytes]
    topics_found: dict[str, str]
    topic_map: TopicMap
    counts_by_topic: dict[str, int]

    @property
    def run(self) -> dict[str, Any]:
        return self.metadata.get(RUN_METADATA, {})

    @property
    def sensors(self) -> dict[str, Any]:
        return self.metadata.get(SENSOR_METADATA, {})

    @property
    def physics_dt_s(self) -> float | None:
        dt = self.metadata.get(CLOCK_METADATA, {}).get("physics_dt_s")
        return float(dt) if dt else None

    @property
    def end(self) -> dict[str, Any]:
        return self.metadata.get(END_METADATA, {})

    def seconds(self, ns: int) -> float:
        """A time stamp in seconds: with the simulator's clock record, the exact float the
        simulator had (``steps · physics_dt_s``); else ``ns / 1e9``."""
        dt = self.physics_dt_s
        if dt is not None:
            return round(ns * 1e-9 / dt) * dt
        return ns / 1e9


# --------------------------------------------------------------------------- reading
def _problem(path: Path, what: str) -> ConfigError:
    return ConfigError(f"{path}: {what}")


def _iter_mcap(path: Path, wanted: set[str], out_meta: dict, out_att: dict,
               topics_found: dict[str, str], counts: dict[str, int]) -> Iterator[tuple[str, int, int, bytes, Any]]:
    """``(topic, log_ns, sequence, raw bytes, schema)`` of the wanted topics of an MCAP file, in
    file order; the file's metadata records, attachments, topics and message counts go into
    the dicts given."""
    # deferred: mcap adds to explore --help (the CLI imports this module), loaded only to read a log
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            raise _problem(path, "not a complete MCAP file (no summary section: truncated, or still being written)")
        for ch in summary.channels.values():
            schema = summary.schemas.get(ch.schema_id)
            topics_found[ch.topic] = schema.name if schema is not None else "?"
        if summary.statistics is not None:
            for cid, n in summary.statistics.channel_message_counts.items():
                counted = summary.channels.get(cid)
                if counted is not None:
                    counts[counted.topic] = counts.get(counted.topic, 0) + int(n)
        for m in reader.iter_metadata():
            out_meta[m.name] = dict(m.metadata)
        for a in reader.iter_attachments():
            out_att[a.name] = bytes(a.data)
        for schema, channel, message in reader.iter_messages(topics=sorted(wanted), log_time_order=False):
            yield channel.topic, int(message.log_time), int(message.sequence), message.data, schema


def _typestore_for(schemas: dict[str, str]) -> Any:
    # deferred: rosbags adds to explore --help (the CLI imports this module), loaded only to read a log
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    types: dict[str, Any] = {}
    for name, text in schemas.items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def read_log(path: str | Path, topic_map: TopicMap | None = None) -> RawLog:
    """Read the log at ``path`` (see the module docstring); a bad one is a :class:`ConfigError`."""
    path = Path(path)
    tm = topic_map or TopicMap()
    if not path.exists():
        raise _problem(path, "no such file or folder (expected an MCAP file or a rosbag2 bag)")
    wanted = {tm.topic(k): k for k in ("joint_state", "wrench", "tactile", "tool_pose", "tf")}
    raw_meta: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    found: dict[str, str] = {}
    counts: dict[str, int] = {}
    collected: dict[str, list[tuple]] = {k: [] for k in wanted.values()}  # raw, decoded by _decode
    messages: dict[str, list[tuple[int, int, Any]]] = {}
    try:
        if path.is_file() and path.suffix == ".mcap":
            stores: dict[int, Any] = {}  # schema id → a type store with that schema's types
            for topic, log_ns, seq, data, schema in _iter_mcap(path, set(wanted), raw_meta, attachments,
                                                               found, counts):
                key = wanted[topic]
                store = stores.get(schema.id)
                if store is None:
                    _check_type(path, tm, key, schema.name)
                    if schema.encoding != "ros2msg":
                        raise _problem(path, f"topic '{topic}': schema encoding '{schema.encoding}', "
                                             "expected ros2msg (ROS 2 messages)")
                    store = stores[schema.id] = _typestore_for({schema.name: schema.data.decode()})
                collected[key].append((log_ns, seq, data, store.deserialize_cdr, schema.name))
        else:
            # deferred: rosbags adds to explore --help (the CLI imports this module), loaded only to read a bag
            from rosbags.highlevel import AnyReader

            with AnyReader([path]) as reader:
                for c in reader.connections:
                    found[c.topic] = c.msgtype
                    counts[c.topic] = counts.get(c.topic, 0) + int(c.msgcount)
                for topic, key in wanted.items():
                    if topic in found:
                        _check_type(path, tm, key, found[topic])
                cons = [c for c in reader.connections if c.topic in wanted]
                index: dict[str, int] = {}
                for con, log_ns, data in reader.messages(connections=cons):
                    key = wanted[con.topic]
                    i = index.get(key, 0)
                    index[key] = i + 1
                    collected[key].append((int(log_ns), i, data, reader.deserialize, con.msgtype))
                messages = _decode(collected, tm)  # while the reader is open
        if path.is_file() and path.suffix == ".mcap":
            messages = _decode(collected, tm)
    except ConfigError:
        raise
    except Exception as exc:  # the readers' own errors: a truncated or foreign file
        what = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise _problem(path, f"not a complete MCAP file or rosbag2 bag ({type(exc).__name__}: {what})") from None
    del collected
    for key in REQUIRED_KEYS:
        if not messages[key]:
            raise _missing(path, tm, key, found)
    if not messages["tool_pose"] and not messages["tf"]:
        raise _missing(path, tm, "tool_pose", found, also_tf=True)
    metadata = {name: _parse_record(path, name, rec) for name, rec in raw_meta.items() if name.startswith("explore.")}
    fmt = metadata.get(RUN_METADATA, {}).get("format")
    if fmt is not None and fmt != LOG_FORMAT:
        raise _problem(path, f"raw log format {fmt!r}, this version reads {LOG_FORMAT!r}")
    was = gc.isenabled()
    gc.disable()  # as in _decode: the message objects are dropped once their arrays are made
    try:
        streams = {key: _stream(path, key, items, tm) for key, items in messages.items() if items}
    finally:
        if was:
            gc.enable()
    return RawLog(path, streams, metadata, attachments, found, tm, counts)


def _decode(collected: dict[str, list[tuple]], tm: TopicMap) -> dict[str, list[tuple[int, int, Any]]]:
    """Messages decoded, ``(log_ns, sequence, message)``. The pad pose is tf's world→tool when
    tf has it: the ``tool_pose`` topic (the same pose) is then not decoded.

    The cyclic garbage collector is off meanwhile: tens of thousands of message objects (none
    in a cycle) would start its passes over the whole process's heap again and again, ~40 % of
    the read (measured on a sim log)."""
    was = gc.isenabled()
    gc.disable()
    try:
        return _decode_all(collected, tm)
    finally:
        if was:
            gc.enable()


def _decode_all(collected: dict[str, list[tuple]], tm: TopicMap) -> dict[str, list[tuple[int, int, Any]]]:
    out: dict[str, list[tuple[int, int, Any]]] = {}
    for key in ("tf", "joint_state", "wrench", "tactile", "tool_pose"):
        items = collected.get(key, [])
        if key == "tool_pose" and items and out.get("tf") and _tf_has_tool(out["tf"], tm):
            out[key] = []
            continue
        out[key] = [(x[0], x[1], x[3](x[2], x[4])) for x in items]
    return out


def _tf_has_tool(items: list[tuple[int, int, Any]], tm: TopicMap) -> bool:
    tool, world = tm.frames.tool, tm.frames.world
    return any(tr.child_frame_id == tool and tr.header.frame_id == world for tr in items[0][2].transforms)


def _check_type(path: Path, tm: TopicMap, key: str, msgtype: str) -> None:
    want = MESSAGE_TYPES[key]
    if _norm_type(msgtype) != want:
        raise _problem(path, f"topic '{tm.topic(key)}' carries {msgtype}, expected {want} (the {key} "
                             "stream); map the robot's topics with --topics MAP.yaml")


def _norm_type(t: str) -> str:
    parts = t.split("/")
    return f"{parts[0]}/msg/{parts[-1]}" if len(parts) == 2 else t


def _missing(path: Path, tm: TopicMap, key: str, found: dict[str, str], also_tf: bool = False) -> ConfigError:
    have = ", ".join(f"{t} ({m})" for t, m in sorted(found.items())) or "none"
    alt = f" and no tf ('{tm.topic('tf')}')" if also_tf else ""
    return _problem(path, f"no messages on topic '{tm.topic(key)}' (the {key} stream, {MESSAGE_TYPES[key]}){alt}; "
                          f"the log has: {have}; map the robot's topics with --topics MAP.yaml")


def _parse_record(path: Path, name: str, rec: dict[str, str]) -> dict[str, Any]:
    out = {}
    for k, v in rec.items():
        try:
            out[k] = json.loads(v)
        except json.JSONDecodeError:
            raise _problem(path, f"metadata record '{name}': '{k}' is not JSON ({v[:40]!r})") from None
    return out


def _ns_of(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _stream(path: Path, key: str, items: list[tuple[int, int, Any]], tm: TopicMap) -> Stream:
    items.sort(key=lambda x: x[0])  # log order (stable: messages of one time stay in file order)
    log_ns = np.fromiter((x[0] for x in items), np.int64, len(items))
    msgs = [x[2] for x in items]
    if key == "tf":
        return _tf_stream(log_ns, msgs, tm)
    stamp = np.fromiter((_ns_of(m.header.stamp) for m in msgs), np.int64, len(msgs))
    s = Stream(log_ns, stamp)
    if key == "joint_state":
        n = len(msgs[0].position)
        s.values["names"] = tuple(msgs[0].name)
        for name in ("position", "velocity", "effort"):
            rows = [np.asarray(getattr(m, name), dtype=np.float64) for m in msgs]
            if any(r.size != n for r in rows):
                rows = [r if r.size == n else np.zeros(n) for r in rows]  # a driver leaving velocity/effort empty
            s.values[name] = np.vstack(rows) if rows else np.zeros((0, n))
        if any(len(m.position) != n for m in msgs):
            bad = next(i for i, m in enumerate(msgs) if len(m.position) != n)
            raise _problem(path, f"joint state {bad} on '{tm.topic(key)}' has {len(msgs[bad].position)} "
                                 f"positions, the first had {n}")
    elif key == "wrench":
        w = np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                       m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z] for m in msgs], dtype=np.float64)
        s.values["wrench"] = w
    elif key == "tactile":
        s.values["images"] = msgs
        s.values["sequence"] = [x[1] for x in items]
    elif key == "tool_pose":
        s.values["position"] = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                                         for m in msgs], dtype=np.float64)
        s.values["quat"] = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                                      m.pose.orientation.w] for m in msgs], dtype=np.float64)
    return s


def _tf_stream(log_ns: NDArray[np.int64], msgs: list[Any], tm: TopicMap) -> Stream:
    """tf by child frame: ``values[child] = (log_ns, position, quat)`` for the ft and tool
    frames given in the world frame."""
    f = tm.frames
    per: dict[str, list[tuple[int, list[float], list[float]]]] = {f.ft: [], f.tool: []}
    for t, m in zip(log_ns.tolist(), msgs, strict=False):
        for tr in m.transforms:
            if tr.child_frame_id in per and tr.header.frame_id == f.world:
                a, r = tr.transform.translation, tr.transform.rotation
                per[tr.child_frame_id].append((t, [a.x, a.y, a.z], [r.x, r.y, r.z, r.w]))
    s = Stream(log_ns, log_ns.copy())
    for child, rows in per.items():
        if rows:
            s.values[child] = (np.array([x[0] for x in rows], dtype=np.int64),
                               np.array([x[1] for x in rows], dtype=np.float64),
                               np.array([x[2] for x in rows], dtype=np.float64))
    return s


# --------------------------------------------------------------------------- the specs
@dataclass
class ReplaySetup:
    """What the haptic layer needs besides the readings: the sensors, the pad, gravity."""

    tactile: TactileSensorSpec
    force_torque: ForceTorqueSensorSpec
    pad: PadGeometry
    gravity: NDArray
    source: str  # "log" or the --sensor file


def replay_setup(log: RawLog, sensor: Any = None) -> ReplaySetup:
    """The specs: ``sensor`` (a :class:`explore.specs.SensorFile`; its sections replace the
    log's), else the log's ``explore.sensors`` record. Without both: a :class:`ConfigError`.
    The pad: the log's; for a bag from elsewhere the tactile spec's pad size, the pad surface
    in the F/T frame from the first tf pair (world→ft, world→tool), no pad mass (zero the F/T
    sensor with the pad mounted)."""
    rec = log.sensors
    tac = getattr(sensor, "tactile", None)
    ft = getattr(sensor, "force_torque", None)
    try:
        if tac is None and rec.get("tactile") is not None:
            tac = TactileSensorSpec.model_validate(rec["tactile"])
        if ft is None and rec.get("force_torque") is not None:
            ft = ForceTorqueSensorSpec.model_validate(rec["force_torque"])
    except Exception as exc:
        raise _problem(log.path, f"metadata record '{SENSOR_METADATA}' holds no valid sensor spec ({exc})") from None
    if tac is None:
        raise _problem(log.path, "the log names no tactile sensor (no 'explore.sensors' metadata): "
                                 "give the sensor file with --sensor SENSOR")
    if ft is None:
        ft = ForceTorqueSensorSpec()
    pad_rec = rec.get("pad")
    if pad_rec is not None:
        pad = PadGeometry(tuple(pad_rec["size_m"]), Pose.from_dict(pad_rec["surface_in_ft"]),
                          float(pad_rec["mass_kg"]), pad_rec["com_in_ft_m"])
    else:
        pad = PadGeometry(tac.pad_size_m, _surface_in_ft(log), 0.0)
    gravity = np.asarray(rec.get("gravity", _STANDARD_GRAVITY), dtype=float)
    return ReplaySetup(tac, ft, pad, gravity, "log" if sensor is None else "--sensor")


def _surface_in_ft(log: RawLog) -> Pose:
    f = log.topic_map.frames
    tf = log.streams.get("tf")
    if tf is None or f.ft not in tf.values or f.tool not in tf.values:
        return Pose.identity()
    _, p_ft, q_ft = tf.values[f.ft]
    _, p_tool, q_tool = tf.values[f.tool]
    return Pose(p_ft[0], q_ft[0]).inverse() @ Pose(p_tool[0], q_tool[0])


# --------------------------------------------------------------------------- the robot
def _latest(log_ns: NDArray[np.int64], ticks_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """For each tick, the index of the last message logged at or before it (−1: none yet)."""
    return np.searchsorted(log_ns, ticks_ns, side="right").astype(np.int64) - 1


class ReplayRobot:
    """The sensing side of the Robot protocol, played from a :class:`RawLog` (module doc).

    Ticks before every needed stream has its first message are skipped (``first_tick``).
    ``done`` is true once ``step`` went past the last tick.
    """

    tool_frame = "tool"

    def __init__(self, log: RawLog, setup: ReplaySetup, urdf_dir: Path | None = None) -> None:
        self.log = log
        self.tactile_spec = setup.tactile
        self.ft_spec = setup.force_torque
        self.pad = setup.pad
        self._gravity = setup.gravity
        js = log.streams["joint_state"]
        self.joint_names: tuple[str, ...] = tuple(log.sensors.get("joint_names") or js.values["names"])
        self.dt_s = float(log.sensors.get("dt_s") or _median_dt(js.log_ns))
        self.base_pose = Pose.from_dict(log.sensors["base_pose"]) if log.sensors.get("base_pose") else Pose.identity()
        self.urdf_path = self._urdf(urdf_dir)
        self._ticks_ns = js.log_ns
        sec = log.seconds
        self._t = [sec(int(n)) for n in js.log_ns.tolist()]
        self._js_t = [sec(int(n)) for n in js.stamp_ns.tolist()]
        self._q, self._dq, self._tau = js.values["position"], js.values["velocity"], js.values["effort"]
        w = log.streams["wrench"]
        self._w_idx = _latest(w.log_ns, self._ticks_ns)
        self._w_t = [sec(int(n)) for n in w.stamp_ns.tolist()]
        self._w = w.values["wrench"]
        self._wrenches: dict[int, Wrench] = {}
        tac = log.streams["tactile"]
        self._f_idx = _latest(tac.log_ns, self._ticks_ns)
        self._frames = self._decode_frames(tac, sec)
        self._tool_idx, self._tool_p, self._tool_q = self._poses("tool_pose", log.topic_map.frames.tool)
        self._ft_idx, self._ft_p, self._ft_q = self._poses(None, log.topic_map.frames.ft)
        need = [self._w_idx, self._f_idx, self._tool_idx] + ([self._ft_idx] if self._ft_idx is not None else [])
        first = 0
        for idx in need:
            ok = np.nonzero(idx >= 0)[0]
            if ok.size == 0:
                raise _problem(log.path, "no tick with a wrench, a tactile frame and a pad pose all received")
            first = max(first, int(ok[0]))
        self.first_tick = first
        self._i = first
        self.n_ticks = len(self._t) - first
        self._pose_cache: dict[tuple[int, int], Pose] = {}

    # -- set-up --------------------------------------------------------------------------
    def _urdf(self, folder: Path | None) -> Path:
        data = self.log.attachments.get(URDF_ATTACHMENT)
        self.has_arm = data is not None
        if data is None:  # a bag from elsewhere: no arm to draw, the pad and its readings are
            data = _NO_ARM_URDF.encode()
        folder = Path(folder) if folder is not None else Path(tempfile.mkdtemp(prefix="explore-replay-"))
        path = folder / URDF_ATTACHMENT
        path.write_bytes(data)
        return path

    def _decode_frames(self, tac: Stream, sec: Any) -> list[TactileFrame]:
        spec = self.tactile_spec
        frames = []
        for i, (img, seq) in enumerate(zip(tac.values["images"], tac.values["sequence"], strict=False)):
            t = sec(int(tac.stamp_ns[i]))
            if (int(img.height), int(img.width)) != (spec.rows, spec.cols):
                raise _problem(self.log.path, (
                    f"tactile frame {i} at {t:.3f} s on '{self.log.topic_map.topic('tactile')}' is "
                    f"{img.height} x {img.width} taxels; sensor '{spec.name}' has {spec.rows} x {spec.cols} "
                    "(rows x cols): give the matching sensor file with --sensor"))
            enc = str(img.encoding).lower()
            data = np.asarray(img.data, dtype=np.uint8).tobytes()
            if enc in ("mono16", "16uc1"):
                dt = ">u2" if img.is_bigendian else "<u2"
                width_bytes = 2
            elif enc in ("mono8", "8uc1"):
                dt, width_bytes = "u1", 1
            elif enc == "64fc1":
                dt, width_bytes = (">f8" if img.is_bigendian else "<f8"), 8
            else:
                raise _problem(self.log.path, f"tactile frame {i}: image encoding '{img.encoding}', expected "
                                              "mono16 (raw counts), mono8 or 64FC1")
            step = int(img.step) or width_bytes * spec.cols
            if step < width_bytes * spec.cols or len(data) < step * spec.rows:
                raise _problem(self.log.path, f"tactile frame {i}: {len(data)} bytes of data for "
                                              f"{spec.rows} x {spec.cols} {enc} taxels (step {step})")
            a = np.frombuffer(data, dtype=np.uint8)[: step * spec.rows].reshape(spec.rows, step)
            a = a[:, : width_bytes * spec.cols].copy().view(dt).reshape(spec.rows, spec.cols)
            counts = a.astype(np.float64) if enc == "64fc1" else a.astype(np.int32)
            frames.append(TactileFrame._trusted(counts, t, spec, int(seq)))
        return frames

    @overload
    def _poses(self, key: str, child: str) -> tuple[NDArray, NDArray, NDArray]: ...
    @overload
    def _poses(self, key: None, child: str) -> tuple[NDArray | None, NDArray, NDArray]: ...
    def _poses(self, key: str | None, child: str) -> tuple[NDArray | None, NDArray, NDArray]:
        """A frame's pose per tick: tf world→child, else the ``key`` topic (PoseStamped)."""
        tf = self.log.streams.get("tf")
        if tf is not None and child in tf.values:
            t, p, q = tf.values[child]
            return _latest(t, self._ticks_ns), p, q
        s = self.log.streams.get(key) if key is not None else None
        if s is not None:
            return _latest(s.log_ns, self._ticks_ns), s.values["position"], s.values["quat"]
        if key is None:
            return None, np.zeros((0, 3)), np.zeros((0, 4))  # ft pose from the tool pose and the pad
        raise _problem(self.log.path, f"no pad pose: no '{self.log.topic_map.topic('tool_pose')}' and no tf "
                                      f"{self.log.topic_map.frames.world}→{child}")

    # -- the protocol ---------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @property
    def gravity(self) -> NDArray:
        return self._gravity

    @property
    def joint_limits(self) -> JointLimits:
        n = self.n_joints
        return JointLimits(np.full(n, -np.inf), np.full(n, np.inf), np.full(n, np.inf), np.zeros(n))

    @property
    def done(self) -> bool:
        return self._i >= len(self._t)

    @property
    def tick(self) -> int:
        """Ticks replayed so far."""
        return self._i - self.first_tick

    @property
    def replayed_s(self) -> float:
        """Time from the first replayed tick to the current (the last, once done)."""
        return self.time_s() - self._t[self.first_tick]

    def time_s(self) -> float:
        return self._t[min(self._i, len(self._t) - 1)]

    def _at(self) -> int:
        if self._i >= len(self._t):
            raise IndexError("the replay has ended")
        return self._i

    def joint_state(self) -> JointState:
        i = self._at()
        return JointState(self._q[i], self._dq[i], self._tau[i], self._js_t[i])

    def raw_wrench(self) -> Wrench:
        k = int(self._w_idx[self._at()])
        w = self._wrenches.get(k)
        if w is None:
            a = self._w[k]
            w = Wrench._trusted(a[:3].copy(), a[3:].copy(), self._w_t[k], "ft")
            self._wrenches = {k: w}
        return w

    def raw_tactile(self) -> TactileFrame:
        return self._frames[int(self._f_idx[self._at()])]

    def _pose(self, which: int, idx: NDArray, p: NDArray, q: NDArray) -> Pose:
        k = int(idx[self._at()])
        pose = self._pose_cache.get((which, k))
        if pose is None:
            pose = Pose._trusted(p[k].copy(), q[k].copy())
            self._pose_cache[(which, k)] = pose
            if len(self._pose_cache) > 8:
                self._pose_cache = {(which, k): pose}
        return pose

    def tool_pose(self) -> Pose:
        return self._pose(0, self._tool_idx, self._tool_p, self._tool_q)

    def ft_pose(self) -> Pose:
        if self._ft_idx is None:
            return self.tool_pose() @ self.pad.surface_in_ft.inverse()
        return self._pose(1, self._ft_idx, self._ft_p, self._ft_q)

    def step(self, n: int = 1) -> None:
        """The next tick (the log's next joint-state message)."""
        self._i += int(n)

    def command_joint_positions(self, q: NDArray, dq: NDArray | None = None) -> None:
        raise ReplayCommandError("replay is open loop: a logged robot cannot be commanded "
                                 "(command_joint_positions)")

    def command_joint_torques(self, tau: NDArray) -> None:
        raise ReplayCommandError("replay is open loop: a logged robot cannot be commanded "
                                 "(command_joint_torques)")


def _median_dt(log_ns: NDArray[np.int64]) -> float:
    if log_ns.size < 2:
        return 0.001
    d = np.diff(log_ns)
    d = d[d > 0]
    return float(np.median(d)) * 1e-9 if d.size else 0.001
