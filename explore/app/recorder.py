"""The run recorder: observes a run and writes it to Rerun (a ``.rrd`` file and/or a viewer).

Skills never call Rerun. The control loop calls :meth:`Recorder.observe` once per control
tick; the recorder samples the robot, the haptic state and the shape estimate at
``rate_hz`` of **simulation** time (default 30 Hz) and does nothing else on the other ticks
(one float comparison; the tick's time and estimate are kept for :meth:`close`). Samples are
buffered and sent in column batches
(``send_columns``, every ``batch_frames`` samples, and on :meth:`flush`/:meth:`close`), which
costs ~10 x less than one ``log`` call per stream per sample.

Timeline: ``sim_time`` (a duration, seconds of simulation time). The wall-clock
``log_time``/``log_tick`` timelines are switched off (runs are deterministic).

Entity paths
------------
==============================================  ===================================================
``/world``                                      ``ViewCoordinates`` right-handed, z up (static)
``/world/robot/<robot>/...``                    the arm, from its URDF (``log_file_from_path``,
                                                static): ``visual_geometries/<link>/visual_0``,
                                                ``collision_geometries/...``; static joint
                                                frames in ``/tf_static`` (Rerun's URDF loader)
``/world/robot/base``                           static frame relation ``tf#/world/robot`` →
                                                URDF root link (the arm's base pose in the world)
``/world/robot/joint_transforms``               ``Transform3D`` per movable joint and sample
                                                (``parent_frame``/``child_frame`` = the joint's
                                                links): this is what moves the arm
``/world/pad``                                  ``Transform3D``: pad surface pose in the world
``/world/pad/outline``                          pad rectangle (``Boxes3D`` wireframe, static)
``/world/pad/active_area``                      the tactile matrix's active area (static)
``/world/pad/force``                            ``Arrows3D``: contact force on the pad (tool axes,
                                                1 cm per N)
``/world/pad/tactile``                          ``DepthImage``: raw tactile counts, row i along
                                                pad y, column j along pad x (colormap, static
                                                ``depth_range`` 0..max_counts)
``/world/contacts/ts``, ``/world/contacts/fts`` ``Points3D``, one row per contact at its
                                                ``time_s``; colour per kind (TS green, FTS orange;
                                                darker when unsafe)
``/world/contacts/unsafe``                      ``LineStrips3D``: a red ring around each unsafe
                                                contact, in the plane normal to the contact normal
``/world/estimate/edges``                       ``LineStrips3D``: the estimate's edges, one strip
                                                each (``start``-``end``, or a curve's ``points``),
                                                labelled with the skill that found it
``/world/estimate/corners``                     ``Points3D``: corners
``/world/estimate/regions``                     ``Points3D``: classified regions
                                                (``estimate.values["regions"]`` with a ``point``),
                                                labelled and coloured by class
``/world/estimate/hypotheses``                  ``LineStrips3D``: recognition hypotheses as ghost
                                                outlines (``estimate.values["hypotheses"]``, best
                                                first), labelled with the object (and its
                                                ``probability`` when the hypothesis has one)
``/plots/estimate/radius_m``                    ``Scalars``: ``estimate.values["radius_m"]`` (a
                                                bar's or surface's radius of curvature)
``/world/objects/<name>``                       scene objects (static): ``Transform3D`` + geometry,
                                                ``.../outline`` when outline points are given
``/plots/force/{x,y,z}``, ``/plots/torque/{x,y,z}``
                                                ``Scalars``: contact wrench (gravity-compensated,
                                                tool axes, about the pad surface origin) from
                                                the haptic state; the raw F/T reading (ft axes)
                                                when no haptic state is given
``/plots/normal_force``                         ``Scalars``: pressing force along the pad normal
``/plots/scores/<name>``                        ``Scalars``: the estimate's alignment scores
                                                (NaN = no score)
``/estimate/values``                            ``TextDocument``: the estimate's named values
                                                (hypotheses without their outlines), as JSON
``/log``                                        ``TextLog``: :meth:`Recorder.log_event`
``/tree/status``                                ``TextDocument`` (markdown): the behaviour tree
                                                as an indented list, each node with its status,
                                                at every tick where a status or a running
                                                skill's state changed
``/tree/graph``                                 ``GraphNodes`` (labels with the status, coloured
                                                by it) + ``GraphEdges`` (static): the same tree
``/tree/transitions``                           ``TextLog``: every skill state transition
                                                (skill, from → to, the reason where it has one)
``/tree/skills``                                ``TextLog``: how each skill execution ended,
                                                with the failure reason (:mod:`explore.app.tree_panel`)
==============================================  ===================================================

The estimate's sets (edges, corners, regions, hypotheses, the radius) are logged in full at
the first sample that sees them changed, and once more at :meth:`close`, at the time of the
last observed tick: a set that changes in a tick that is not sampled (the run's result, made
in the tick where the tree ends) is in the file, and the end of the timeline shows the
final estimate.

Contacts are logged incrementally (only the ones not logged yet; the estimate's contact
list is assumed to grow by appending; a shorter list restarts the count). Each row holds
the new points only, so the blueprint gives the contact entities a visible time range
``(-inf, cursor]``: the viewer shows every contact so far at any time.

Arm motion: the URDF's static joint transforms (``/tf_static``, at q = 0) come from
Rerun's URDF loader. Every sample logs, on ``/world/robot/joint_transforms``, one
``Transform3D(translation, quaternion, parent_frame=<parent link>, child_frame=<child link>)``
per movable joint, computed here (vectorised) as ``origin(xyz, rpy) · motion(axis, q)`` —
the same as ``rerun.urdf.UrdfJoint.compute_transform`` — which overrides the rest pose.

Files: with ``path``, the recording goes to a temporary file next to ``path`` and
:meth:`close` moves it into place atomically (``os.replace``): the target never holds a
partial recording. ``with Recorder(...) as rec:`` closes (and publishes) also when the body
raises, so a failed run keeps its recording; a process that dies before ``close`` leaves
only the temporary ``.<name>.*.partial`` file.

Live viewers (``spawn``, ``connect``, ``serve_web``; :mod:`explore.app.viewers`) are further
sinks of the same stream, with or without the file. :meth:`close` waits at most
:data:`FLUSH_TIMEOUT_S` for them (a viewer that never answered is a warning), finalises the
file sink alone and publishes the file; a recording the web viewer serves stays live.
"""
from __future__ import annotations

import json
import math
import os
import uuid
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from explore.app.trace import append_scores
from explore.app.viewers import live_sinks, web_viewer
from explore.haptic.motion import ArmModel
from explore.io import fsync_dir, to_jsonable
from explore.types import Pose

if TYPE_CHECKING:  # pragma: no cover
    from explore.haptic.perception import HapticState
    from explore.robot import Robot
    from skills.base import ShapeEstimate

__all__ = [
    "Recorder",
    "CONTACT_COLORS",
    "UNSAFE_RING_COLOR",
    "TIMELINE",
    "joint_transforms",
]

TIMELINE = "sim_time"

#: RGBA per (kind, safe)
CONTACT_COLORS: dict[tuple[str, bool], tuple[int, int, int, int]] = {
    ("TS", True): (40, 200, 40, 255),
    ("TS", False): (20, 100, 20, 255),
    ("FTS", True): (255, 140, 0, 255),
    ("FTS", False): (140, 70, 0, 255),
}
UNSAFE_RING_COLOR = (230, 30, 30, 255)
EDGE_COLOR = (30, 120, 255, 255)
CORNER_COLOR = (255, 0, 255, 255)
#: RGBA per region class (``classify_region``)
REGION_COLORS: dict[str, tuple[int, int, int, int]] = {
    "surface": (60, 160, 255, 255),
    "hole": (20, 20, 20, 255),
    "cavity": (160, 60, 200, 255),
}
PAD_COLOR = (200, 200, 200, 255)
ACTIVE_COLOR = (80, 160, 255, 255)
OBJECT_COLOR = (170, 170, 190, 255)
CONTACT_RADIUS_M = 0.0015
RING_RADIUS_M = 0.004
FORCE_ARROW_M_PER_N = 0.01

_LEVELS = {
    "TRACE": "TRACE", "DEBUG": "DEBUG", "INFO": "INFO", "WARN": "WARN", "WARNING": "WARN",
    "ERROR": "ERROR", "CRITICAL": "CRITICAL", "FATAL": "CRITICAL",
}


# ------------------------------------------------------------------------- stream pool
#: Idle recording streams by application id. rerun-sdk 0.41 keeps the native memory of every
#: RecordingStream it ever made, freed or not (~0.3 MB per stream plus ~1 MB per 1000 logged
#: rows, measured), so a process that records many runs (``explore bench soak``, batch runs)
#: grows without bound; a recorder that owns its stream takes an idle one from here and points
#: it at its own file. Rerun gives every stream of a process the same recording id unless told
#: otherwise, so reuse changes nothing in the files. A recorder with its own ``recording_id``
#: makes a fresh stream.
_STREAM_POOL: dict[str, list[rr.RecordingStream]] = {}


def _acquire_stream(app_id: str) -> rr.RecordingStream:
    idle = _STREAM_POOL.get(app_id)
    return idle.pop() if idle else rr.RecordingStream(app_id)


#: One blueprint stream per application id, for the same reason: ``send_blueprint`` makes a
#: new native blueprint stream on every call (~0.45 MB kept per call, measured).
_BLUEPRINT_STREAMS: dict[str, rr.RecordingStream] = {}


def _send_blueprint(rec: rr.RecordingStream, app_id: str, blueprint: rrb.Blueprint) -> None:
    """``rec.send_blueprint(blueprint, make_active=True, make_default=True)`` through a
    reused blueprint stream (rerun 0.41 internals; the public call when they change)."""
    try:  # private rerun modules: a rerun without them takes the public call below
        import rerun_bindings as bindings
        from rerun.recording_stream import RecordingStream

        stream = _BLUEPRINT_STREAMS.get(app_id)
        if stream is None:
            stream = RecordingStream._from_native(bindings.new_blueprint(
                application_id=app_id, make_default=False, make_thread_default=False,
                default_enabled=True))
            _BLUEPRINT_STREAMS[app_id] = stream
        stream.set_time("blueprint", sequence=0)
        blueprint.to_blueprint()._log_to_stream(stream)
        storage = stream.memory_recording().storage  # takes what was just logged
        bindings.send_blueprint(storage, True, True, recording=rec.to_native())
    except (ImportError, AttributeError, TypeError):  # pragma: no cover - another rerun version
        rec.send_blueprint(blueprint, make_active=True, make_default=True)


#: how long :meth:`Recorder.close` waits for the live viewers to take what was logged, s
FLUSH_TIMEOUT_S = 30.0


def _finalize_file(rec: rr.RecordingStream) -> None:
    """Close the file sink of ``rec`` (its footer written) and leave its streaming sinks on
    (``finalize_deferred_sinks``, rerun's ``RecordingStream.__exit__``; a rerun without it:
    ``disconnect``, which closes them all)."""
    try:
        import rerun_bindings as bindings

        bindings.finalize_deferred_sinks(recording=rec.to_native())
    except (ImportError, AttributeError):  # pragma: no cover - another rerun version
        rec.disconnect()


# ----------------------------------------------------------------------------- kinematics
def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) xyzw quaternions."""
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def _quat_from_rpy(rpy: Sequence[float]) -> np.ndarray:
    """URDF rpy (fixed axes x, then y, then z) as an xyzw quaternion."""
    r, p, y = (0.5 * float(v) for v in rpy)
    qx = np.array([math.sin(r), 0.0, 0.0, math.cos(r)])
    qy = np.array([0.0, math.sin(p), 0.0, math.cos(p)])
    qz = np.array([0.0, 0.0, math.sin(y), math.cos(y)])
    return _quat_mul(qz, _quat_mul(qy, qx))


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vector v (3,) by unit quaternion q (4,)."""
    u, w = q[:3], q[3]
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


class _JointModel:
    """The movable joints of a URDF in ``Robot.joint_names`` order, for vectorised transforms."""

    def __init__(self, tree: Any, joint_names: Sequence[str]) -> None:
        self.parent: list[str] = []
        self.child: list[str] = []
        self.index: list[int] = []  # column in q
        origin_t: list[np.ndarray] = []
        origin_q: list[np.ndarray] = []
        axes: list[np.ndarray] = []
        prismatic: list[bool] = []
        missing: list[str] = []
        for k, name in enumerate(joint_names):
            j = tree.get_joint_by_name(name)
            if j is None:
                missing.append(name)
                continue
            if j.joint_type not in ("revolute", "continuous", "prismatic"):
                continue
            self.parent.append(j.parent_link)
            self.child.append(j.child_link)
            self.index.append(k)
            origin_t.append(np.asarray(j.origin_xyz, dtype=float))
            origin_q.append(_quat_from_rpy(j.origin_rpy))
            a = np.asarray(j.axis, dtype=float)
            n = float(np.linalg.norm(a))
            axes.append(a / n if n > 0 else np.array([0.0, 0.0, 1.0]))
            prismatic.append(j.joint_type == "prismatic")
        if missing:
            warnings.warn(f"recorder: joints {missing} not found in the URDF; they will not move",
                          stacklevel=3)
        self.n = len(self.index)
        self.origin_t = np.array(origin_t).reshape(self.n, 3)
        self.origin_q = np.array(origin_q).reshape(self.n, 4)
        self.axis = np.array(axes).reshape(self.n, 3)
        self.prismatic = np.array(prismatic, dtype=bool)
        # translation offset direction of prismatic joints, in the parent frame
        self.slide = np.array([_rotate(q, a) for q, a in zip(self.origin_q, self.axis)]).reshape(
            self.n, 3)

    def transforms(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K, n_joints) positions → translations (K·m, 3), quaternions (K·m, 4), row-major."""
        v = np.asarray(q, dtype=float)[:, self.index]  # (K, m)
        angle = np.where(self.prismatic, 0.0, v)
        half = 0.5 * angle
        s, c = np.sin(half), np.cos(half)
        q_axis = np.concatenate([self.axis[None] * s[..., None], c[..., None]], axis=-1)
        quat = _quat_mul(np.broadcast_to(self.origin_q, q_axis.shape), q_axis)
        trans = self.origin_t[None] + np.where(self.prismatic, v, 0.0)[..., None] * self.slide[None]
        return trans.reshape(-1, 3), quat.reshape(-1, 4)


def joint_transforms(urdf_path: str | Path, joint_names: Sequence[str],
                     q: Sequence[float]) -> list[rr.Transform3D]:
    """The ``Transform3D`` the recorder logs for joint positions ``q`` (for tests and tools)."""
    jm = _JointModel(rr.urdf.UrdfTree.from_file_path(str(urdf_path)), joint_names)
    t, quat = jm.transforms(np.asarray(q, dtype=float).reshape(1, -1))
    return [
        rr.Transform3D(translation=t[i], quaternion=rr.Quaternion(xyzw=quat[i]),
                       parent_frame=jm.parent[i], child_frame=jm.child[i])
        for i in range(jm.n)
    ]


# ------------------------------------------------------------------------------- helpers
def _pose(p: Any) -> Pose:
    if p is None:
        return Pose.identity()
    if isinstance(p, Pose):
        return p
    if isinstance(p, Mapping):
        return Pose(p.get("position", (0.0, 0.0, 0.0)), p.get("quat_xyzw", (0.0, 0.0, 0.0, 1.0)))
    a = np.asarray(p, dtype=float)
    if a.shape == (4, 4):
        return Pose.from_matrix(a)
    if a.shape == (7,):
        return Pose(a[:3], a[3:])
    if a.shape == (3,):
        return Pose(a)
    raise ValueError(f"cannot read a pose from {p!r}")


def _rect(half_x: float, half_y: float, cx: float = 0.0, cy: float = 0.0, z: float = 0.0) -> np.ndarray:
    return np.array([
        [cx - half_x, cy - half_y, z], [cx + half_x, cy - half_y, z],
        [cx + half_x, cy + half_y, z], [cx - half_x, cy + half_y, z],
        [cx - half_x, cy - half_y, z],
    ])


def _rings(centres: np.ndarray, normals: np.ndarray, radius: float, n: int = 16) -> np.ndarray:
    """(N, n+1, 3) closed circles around ``centres`` in the planes normal to ``normals``."""
    nrm = normals / np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    ref = np.where(np.abs(nrm[:, [0]]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    u = np.cross(nrm, ref)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(nrm, u)
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return (centres[:, None, :] + radius * (np.cos(a)[None, :, None] * u[:, None, :]
                                            + np.sin(a)[None, :, None] * v[:, None, :]))


def _durations(t: Sequence[float] | np.ndarray) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))


def _values_text(values: Mapping[str, Any]) -> str:
    return "```json\n" + json.dumps(to_jsonable(values), indent=2, sort_keys=True) + "\n```\n"


def _hypotheses_key(hyps: Any) -> Any:
    if not hyps:
        return ()
    return tuple((h.get("object"), round(float(h.get("theta", 0.0)), 4), round(float(h.get("x", 0.0)), 5),
                  round(float(h.get("y", 0.0)), 5), h.get("probability")) for h in hyps)


def _hypothesis_label(h: Mapping[str, Any]) -> str:
    p = h.get("probability")
    return f"{h.get('object')}" + (f" p={float(p):.2f}" if p is not None else "")


def _hypotheses_strips(hyps: Sequence[Mapping[str, Any]]) -> rr.LineStrips3D:
    """Recognition hypotheses (``estimate.values["hypotheses"]``, best first) as ghost
    outlines: closed world polylines, the best one brighter."""
    strips, colors, labels = [], [], []
    for k, h in enumerate(hyps):
        pts = np.asarray(h.get("outline_w") or [], dtype=float).reshape(-1, 3)
        if len(pts) < 2:
            continue
        strips.append(np.vstack([pts, pts[:1]]))
        colors.append((80, 220, 120, 230) if k == 0 else (200, 200, 200, 110))
        labels.append(_hypothesis_label(h))
    return rr.LineStrips3D(strips, colors=colors, radii=0.0008 if strips else None,
                           labels=labels or None, show_labels=False)


def _edges_strips(edges: Sequence[Mapping[str, Any]]) -> rr.LineStrips3D:
    """The estimate's edges: a curve (``model: curve``) through its ``points``, a line from
    ``start`` to ``end``."""
    strips = []
    for e in edges:
        pts = e.get("points")
        if pts is not None and len(pts) >= 2:
            strips.append(np.asarray(pts, dtype=float).reshape(-1, 3))
        else:
            strips.append(np.array([e["start"], e["end"]], dtype=float))
    return rr.LineStrips3D(strips, colors=[EDGE_COLOR] * len(strips), radii=0.001,
                           labels=[str(e.get("source", "")) for e in edges], show_labels=False)


def _regions_points(regions: Sequence[Mapping[str, Any]]) -> rr.Points3D:
    """Classified regions with a probed point, coloured by class (see :data:`REGION_COLORS`)."""
    placed = [r for r in regions if r.get("point") is not None]
    pts = np.array([r["point"] for r in placed], dtype=float).reshape(-1, 3)
    return rr.Points3D(pts, colors=[REGION_COLORS.get(str(r.get("class")), (128, 128, 128, 255))
                                    for r in placed],
                       radii=0.003, labels=[str(r.get("class")) for r in placed])


def _set_key(items: Sequence[Any]) -> Any:
    """What tells a grown or changed set apart: its length and its last item (sets grow by
    appending)."""
    return (len(items), repr(items[-1])) if items else ()


def _norm_level(level: str) -> str:
    return _LEVELS.get(str(level).upper(), str(level).upper())


# ------------------------------------------------------------------------------ recorder
class Recorder:
    """Observes a run and records it to Rerun (see the module docstring for what and where).

    - ``path``: write a ``.rrd`` there (atomically, on :meth:`close`);
    - ``spawn``: also stream to a newly spawned viewer; ``connect``: to a viewer running at
      this gRPC address; ``serve_web``: to Rerun's web viewer served from this process
      (:mod:`explore.app.viewers`; any of these with or without ``path``);
    - ``recording``: log to this stream instead of making one (tests: a stream with
      ``memory_recording()``); the caller owns its sinks (not combinable with the above);
    - none of these: a disabled recorder (every call returns at once).
    - ``rate_hz``: samples per second of simulation time; ``batch_frames``: samples per
      ``send_columns`` batch (1 = send every sample at once; the viewer lags by at most
      ``batch_frames / rate_hz`` of simulation time).
    """

    def __init__(
        self,
        path: Path | str | None = None,
        *,
        spawn: bool = False,
        connect: str | None = None,
        serve_web: bool = False,
        rate_hz: float = 30.0,
        app_id: str = "explore",
        recording: rr.RecordingStream | None = None,
        batch_frames: int = 15,
        recording_id: str | None = None,
    ) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        if int(batch_frames) < 1:
            raise ValueError(f"batch_frames must be ≥ 1, got {batch_frames}")
        live = bool(spawn or connect is not None or serve_web)
        if recording is not None and (path is not None or live):
            raise ValueError("pass either recording= (its sinks are the caller's) or "
                             "path=/spawn=/connect=/serve_web=")
        self.rate_hz = float(rate_hz)
        self.period_s = 1.0 / self.rate_hz
        self.batch_frames = int(batch_frames)
        self.path = Path(path) if path is not None else None
        self._tmp_path: Path | None = None
        self._owns_stream = recording is None
        self.enabled = bool(path is not None or live or recording is not None)
        self._closed = False
        self._started = False
        self._next_t = -math.inf  # observe() is due when t >= _next_t
        self._last_t = -math.inf  # the last sample's time
        self._tick_t = -math.inf  # the last observed tick's time
        self._estimate: Any = None  # the last observed tick's estimate
        self.frames_logged = 0

        if not self.enabled:
            self.rec: rr.RecordingStream | None = None
            return
        if recording is not None:
            rec = recording
        elif recording_id is None:
            rec = _acquire_stream(app_id)
        else:
            rec = rr.RecordingStream(app_id, recording_id=recording_id)
        self._pooled = recording is None and recording_id is None
        self._app_id = app_id
        self.rec = rec
        sinks: list[Any] = []  # the file (via a temporary name) and/or live viewers
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._tmp_path = self.path.parent / (
                f".{self.path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.partial")
            sinks.append(rr.FileSink(str(self._tmp_path)))
        if live:
            sinks += live_sinks(rec, spawn=spawn, connect=connect, serve_web_viewer=serve_web)
        if sinks:
            rec.set_sinks(*sinks)
        if self._owns_stream:
            rec.set_log_time_enabled(False)
            rec.set_log_tick_enabled(False)

    # -- context manager -------------------------------------------------------------------
    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- static scene ----------------------------------------------------------------------
    def start(self, robot: "Robot", scene_objects: list[dict] | None = None) -> None:
        """Log what does not change: the arm (URDF), pad outline, scene objects, blueprint."""
        if not self.enabled or self._started:
            return
        rec = self.rec
        assert rec is not None
        self._started = True
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)

        # the arm
        urdf = Path(robot.urdf_path)
        self._robot_name = "robot"
        self._joints: _JointModel | None = None
        try:
            tree = rr.urdf.UrdfTree.from_file_path(str(urdf))
            self._robot_name = tree.name
            root = tree.root_link().name
            self._joints = _JointModel(tree, tuple(robot.joint_names))
        except Exception as exc:  # a URDF Rerun cannot parse: record everything else
            warnings.warn(f"recorder: cannot parse the URDF {urdf} ({exc}); the arm will not move",
                          stacklevel=2)
            root = None
        rec.log_file_from_path(urdf, entity_path_prefix="world/robot", static=True)
        if root is not None:
            base = self._base_pose(robot)
            rec.log("world/robot/base", rr.Transform3D(
                translation=base.position, quaternion=rr.Quaternion(xyzw=base.quat_xyzw),
                parent_frame="tf#/world/robot", child_frame=root), static=True)

        # the pad
        pad = robot.pad
        lx, ly = pad.size_m
        rec.log("world/pad/outline", rr.Boxes3D(
            half_sizes=[[0.5 * lx, 0.5 * ly, 0.0]], colors=[PAD_COLOR], fill_mode="majorwireframe",
            radii=0.0004), static=True)
        spec = robot.tactile_spec
        try:
            c = spec.taxel_centres_m()
            lo = c.reshape(-1, 2).min(axis=0) - 0.5 * spec.pitch_m
            hi = c.reshape(-1, 2).max(axis=0) + 0.5 * spec.pitch_m
            ctr, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
            rec.log("world/pad/active_area", rr.LineStrips3D(
                [_rect(half[0], half[1], ctr[0], ctr[1], 0.0002)], colors=[ACTIVE_COLOR],
                radii=0.0002), static=True)
        except Exception:  # pragma: no cover - a spec without taxel geometry
            pass
        self._max_counts = int(getattr(spec, "max_counts", 4095))
        self._img_dtype = np.uint16 if self._max_counts <= np.iinfo(np.uint16).max else np.uint32
        self._img_shape = (int(spec.rows), int(spec.cols))
        self._img_format = rr.components.ImageFormat(
            width=self._img_shape[1], height=self._img_shape[0],
            channel_datatype="U16" if self._img_dtype == np.uint16 else "U32", color_model="L")
        rec.log("world/pad/tactile", rr.DepthImage.from_fields(
            colormap="viridis", depth_range=(0.0, float(self._max_counts))), static=True)
        rec.log("world/pad/force", rr.Arrows3D.from_fields(colors=[(255, 60, 60, 255)], radii=0.0008),
                static=True)

        # plot styles
        for name, col in (("x", (230, 60, 60)), ("y", (60, 180, 60)), ("z", (60, 100, 230))):
            rec.log(f"plots/force/{name}", rr.SeriesLines(colors=[col], names=[f"f{name}"]), static=True)
            rec.log(f"plots/torque/{name}", rr.SeriesLines(colors=[col], names=[f"t{name}"]), static=True)
        rec.log("plots/normal_force", rr.SeriesLines(colors=[(0, 0, 0)], names=["normal force"]),
                static=True)

        for obj in scene_objects or []:
            try:
                self._log_object(obj)
            except Exception as exc:
                warnings.warn(f"recorder: cannot draw scene object {obj.get('name')!r}: {exc}",
                              stacklevel=2)

        _send_blueprint(rec, self._app_id if self._owns_stream else str(rec.get_application_id()),
                        self.blueprint())
        self._alloc(robot)

    def _base_pose(self, robot: "Robot") -> Pose:
        """The URDF root's pose in the world: ``tool_pose · fk_tool(q)⁻¹`` (identity on failure)."""
        bp = getattr(robot, "base_pose", None)
        if isinstance(bp, Pose):
            return bp
        try:
            arm = ArmModel(robot.urdf_path, robot.tool_frame, tuple(robot.joint_names))
            q = robot.joint_state().q
            return robot.tool_pose() @ arm.fk(q).inverse()
        except Exception as exc:  # pragma: no cover - kinematics unavailable
            warnings.warn(f"recorder: cannot compute the arm's base pose ({exc}); using identity",
                          stacklevel=3)
            return Pose.identity()

    def blueprint(self) -> rrb.Blueprint:
        """Default layout: 3-D scene over the tree panel (the tree's status, its graph, the
        skills' state transitions) | tactile image, wrench plots, text log."""
        always = rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
            end=rrb.TimeRangeBoundary.cursor_relative())])
        name = getattr(self, "_robot_name", "robot")
        scene = rrb.Spatial3DView(
            name="scene",
            origin="/",
            contents=[
                "+ /world/**",
                "+ /tf_static",
                "- /world/pad/tactile",
                f"- /world/robot/{name}/collision_geometries/**",
            ],
            overrides={
                "/world/contacts": always,
                "/world/contacts/ts": always,
                "/world/contacts/fts": always,
                "/world/contacts/unsafe": always,
            },
        )
        side = rrb.Vertical(
            rrb.Spatial2DView(name="tactile (raw counts)", origin="/world/pad/tactile"),
            rrb.TimeSeriesView(name="force [N]", origin="/plots/force"),
            rrb.TimeSeriesView(name="torque [N·m]", origin="/plots/torque"),
            rrb.TimeSeriesView(name="normal force [N], scores",
                               contents=["/plots/normal_force", "/plots/scores/**"]),
            rrb.Tabs(
                rrb.TextLogView(name="log", origin="/log"),
                rrb.TextDocumentView(name="estimate", origin="/estimate"),
                rrb.TimeSeriesView(name="radius [m]", origin="/plots/estimate"),
            ),
            row_shares=[2, 2, 2, 2, 2],
        )
        tree = rrb.Tabs(
            rrb.TextDocumentView(name="tree", origin="/tree/status"),
            rrb.GraphView(name="tree graph", origin="/tree/graph"),
            rrb.TextLogView(name="skill transitions", origin="/tree"),
        )
        return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(scene, tree, row_shares=[3, 2]), side,
                                            column_shares=[3, 2]),
                             collapse_panels=False)

    def _log_object(self, obj: Mapping[str, Any]) -> None:
        rec = self.rec
        assert rec is not None
        name = str(obj.get("name", "object")).replace("/", "_") or "object"
        kind = str(obj.get("kind", "")).lower()
        ent = f"world/objects/{name}"
        pose = _pose(obj.get("pose"))
        color = tuple(obj.get("color", OBJECT_COLOR))
        rec.log(ent, rr.Transform3D(translation=pose.position,
                                    quaternion=rr.Quaternion(xyzw=pose.quat_xyzw)), static=True)
        params = dict(obj.get("params") or {})
        params.update({k: v for k, v in obj.items() if k not in ("params",)})
        if kind == "box":
            size = params.get("size")
            half = (np.asarray(size, dtype=float) / 2 if size is not None
                    else np.asarray(params["half_sizes"], dtype=float))
            rec.log(f"{ent}/geometry", rr.Boxes3D(half_sizes=[half], colors=[color],
                                                  fill_mode="solid"), static=True)
        elif kind == "cylinder":
            r = float(params["radius"])
            h = float(params.get("height", params.get("length", 0.0)))
            rec.log(f"{ent}/geometry", rr.Cylinders3D(lengths=[h], radii=[r], colors=[color],
                                                      fill_mode="solid"), static=True)
        elif kind == "sphere":
            r = float(params["radius"])
            rec.log(f"{ent}/geometry", rr.Ellipsoids3D(half_sizes=[[r, r, r]], colors=[color],
                                                       fill_mode="solid"), static=True)
        elif kind == "mesh":
            mesh = params.get("path") or params.get("file")
            if mesh is not None:
                rec.log(f"{ent}/geometry", rr.Asset3D(path=str(mesh), albedo_factor=color),
                        static=True)
            elif "vertices" in params:
                rec.log(f"{ent}/geometry", rr.Mesh3D(
                    vertex_positions=np.asarray(params["vertices"], dtype=float),
                    triangle_indices=np.asarray(params.get("triangles", params.get("faces")),
                                                dtype=np.uint32),
                    albedo_factor=color), static=True)
        elif kind == "profile":
            pass  # drawn from its outline below (top and bottom loops + vertical edges)
        elif kind:
            warnings.warn(f"recorder: unknown scene object kind {kind!r}; drawing its outline only",
                          stacklevel=3)
        outline = obj.get("outline")
        if outline is not None:
            pts = np.asarray(outline, dtype=float)
            if pts.ndim == 2 and pts.shape[1] == 2:
                h = float(params.get("height", 0.0))
                loop = np.vstack([pts, pts[:1]])
                if h > 0:
                    top = np.column_stack([loop, np.full(len(loop), 0.5 * h)])
                    bot = np.column_stack([loop, np.full(len(loop), -0.5 * h)])
                    strips = [top, bot] + [np.array([bot[i], top[i]]) for i in range(len(pts))]
                else:
                    strips = [np.column_stack([loop, np.zeros(len(loop))])]
            else:
                strips = [pts.reshape(-1, 3)]
            rec.log(f"{ent}/outline", rr.LineStrips3D(strips, colors=[(40, 40, 40, 255)],
                                                      radii=0.0005), static=True)

    # -- buffers ---------------------------------------------------------------------------
    def _alloc(self, robot: "Robot") -> None:
        K = self.batch_frames
        n = int(robot.n_joints) if hasattr(robot, "n_joints") else len(robot.joint_names)
        self._n = 0
        self._t = np.zeros(K)
        self._q = np.zeros((K, n))
        self._pos = np.zeros((K, 3))
        self._quat = np.zeros((K, 4))
        self._wrench = np.zeros((K, 6))
        self._normal = np.full(K, np.nan)
        self._img_t: list[float] = []
        self._img: list[bytes] = []
        self._last_frame_key: tuple[float, int] | None = None
        self._score_t: list[float] = []
        self._scores: dict[str, list[float]] = {}
        self._estimate = None
        self._n_contacts = 0
        #: entity → (key, sim time) of its last log, for the estimate's sets and values
        self._logged: dict[str, tuple[Any, float]] = {}

    # -- per tick --------------------------------------------------------------------------
    def observe(self, robot: "Robot", haptic_state: "HapticState | None",
                estimate: "ShapeEstimate | None") -> None:
        """Called every control tick; samples only every ``1 / rate_hz`` of simulation time."""
        t = haptic_state.time_s if haptic_state is not None else robot.time_s()
        if t < self._next_t:
            if t >= self._last_t:
                self._tick_t = t
                if estimate is not None:
                    self._estimate = estimate
                return
            self._rewind(t)  # the clock went backwards: a new run on the same recorder
        self._sample(robot, haptic_state, estimate, t)
        self._tick_t = t

    def _rewind(self, t: float) -> None:
        self.flush()
        self._log_final()  # the previous run's estimate as it ended
        self._logged = {}
        self._next_t = -math.inf
        self._last_t = t
        self._last_frame_key = None

    def _sample(self, robot: "Robot", haptic_state: "HapticState | None",
                estimate: "ShapeEstimate | None", t: float) -> None:
        if not self.enabled or self._closed:
            self._next_t = math.inf
            return
        if not self._started:
            self.start(robot)
        # next due time: the next multiple of the period (no drift, ≈ rate_hz samples/s)
        k = math.floor(t * self.rate_hz + 1e-9) + 1
        self._next_t = k * self.period_s - 1e-9
        self._last_t = t
        i = self._n
        self._t[i] = t
        self._q[i] = robot.joint_state().q
        if haptic_state is not None:
            tool = haptic_state.tool_pose
            w = haptic_state.kinesthetic.contact_wrench
            self._wrench[i, :3] = w.force
            self._wrench[i, 3:] = w.torque
            self._normal[i] = haptic_state.normal_force_n
        else:
            tool = robot.tool_pose()
            w = robot.raw_wrench()
            self._wrench[i, :3] = w.force
            self._wrench[i, 3:] = w.torque
            self._normal[i] = math.nan
        self._pos[i] = tool.position
        self._quat[i] = tool.quat_xyzw
        frame = robot.raw_tactile()
        key = (frame.time_s, frame.sequence)
        if key != self._last_frame_key:
            self._last_frame_key = key
            self._img_t.append(float(frame.time_s))
            self._img.append(np.ascontiguousarray(frame.counts, dtype=self._img_dtype).tobytes())
        if estimate is not None:
            self._estimate = estimate
            self._log_sets(estimate, t)
            if estimate.scores:
                append_scores(self._scores, estimate.scores, len(self._score_t))
                self._score_t.append(t)
        self._n = i + 1
        self.frames_logged += 1
        if self._n >= self.batch_frames:
            self.flush()

    # -- sending ---------------------------------------------------------------------------
    def flush(self) -> None:
        """Send the buffered samples and any estimate changes now."""
        if not self.enabled or not self._started or self._closed:
            return
        rec = self.rec
        assert rec is not None
        n = self._n
        if n:
            t = self._t[:n]
            idx = [_durations(t)]
            jm = self._joints
            if jm is not None and jm.n:
                trans, quat = jm.transforms(self._q[:n])
                rec.send_columns(
                    "world/robot/joint_transforms",
                    indexes=[_durations(np.repeat(t, jm.n))],
                    columns=rr.Transform3D.columns(
                        translation=trans, quaternion=quat,
                        parent_frame=jm.parent * n, child_frame=jm.child * n),
                )
            rec.send_columns("world/pad", indexes=idx, columns=rr.Transform3D.columns(
                translation=self._pos[:n], quaternion=self._quat[:n]))
            rec.send_columns("world/pad/force", indexes=idx, columns=rr.Arrows3D.columns(
                vectors=self._wrench[:n, :3] * FORCE_ARROW_M_PER_N))
            for a, name in enumerate("xyz"):
                rec.send_columns(f"plots/force/{name}", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=self._wrench[:n, a]))
                rec.send_columns(f"plots/torque/{name}", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=self._wrench[:n, 3 + a]))
            rec.send_columns("plots/normal_force", indexes=idx,
                             columns=rr.Scalars.columns(scalars=self._normal[:n]))
            self._n = 0
        if self._img:
            rec.send_columns("world/pad/tactile", indexes=[_durations(self._img_t)],
                             columns=rr.DepthImage.columns(
                                 buffer=self._img, format=[self._img_format] * len(self._img)))
            self._img_t, self._img = [], []
        if self._score_t:
            idx = [_durations(self._score_t)]
            for name, col in self._scores.items():
                rec.send_columns(f"plots/scores/{name}", indexes=idx,
                                 columns=rr.Scalars.columns(scalars=np.asarray(col, dtype=float)))
            self._score_t, self._scores = [], {}
        if self._estimate is not None:
            self._flush_estimate(self._estimate, float(self._last_t))

    def _log_final(self) -> None:
        """The estimate as the run ends, at the last observed tick: its contacts not logged
        yet, and every set and the values once more (also those that did not change)."""
        est = self._estimate
        if not self.enabled or not self._started or self._closed or est is None:
            return
        t = max(self._tick_t, self._last_t)
        self._log_sets(est, t, again=True)
        self._flush_estimate(est, t, again=True)

    def _due(self, entity: str, key: Any, t: float, again: bool) -> bool:
        """Whether ``entity`` is to be logged at ``t``: its key changed since its last log,
        or ``again`` and it was not logged at ``t`` already; never for a set (key ``()``)
        that has held nothing yet. Records the log when it is due."""
        prev = self._logged.get(entity)
        if prev is None:
            due = key != ()
        elif prev[0] != key:
            due = True
        else:
            due = again and prev[1] != t
        if due:
            self._logged[entity] = (key, t)
        return due

    def _flush_estimate(self, est: "ShapeEstimate", t_now: float, again: bool = False) -> None:
        """Contacts not logged yet; the named values when they changed (with ``again``: also
        when they did not)."""
        rec = self.rec
        assert rec is not None
        contacts = est.contacts
        if len(contacts) < self._n_contacts:
            self._n_contacts = 0  # the list was replaced by a shorter one: log it from the start
        new = contacts[self._n_contacts:]
        if new:
            self._log_contacts(new)
            self._n_contacts = len(contacts)

        if est.values:
            values = {k: v for k, v in est.values.items() if k != "hypotheses"}
            hyps = est.values.get("hypotheses")
            if hyps:
                values["hypotheses"] = [{k: v for k, v in h.items() if k != "outline_w"}
                                        for h in hyps]
            text = _values_text(values)
            if self._due("estimate/values", text, t_now, again):
                rec.set_time(TIMELINE, duration=t_now)
                rec.log("estimate/values", rr.TextDocument(text, media_type="text/markdown"))

    def _log_sets(self, est: "ShapeEstimate", t_now: float, again: bool = False) -> None:
        """Edges, corners, regions, hypotheses, the radius and a recognizer's class
        probabilities: each (small) set logged in full at ``t_now`` when it changed since its
        last log (with ``again``: also when it did not)."""
        rec = self.rec
        assert rec is not None
        values = est.values or {}
        regions = values.get("regions") or []
        hyps = values.get("hypotheses") or []
        radius = values.get("radius_m")
        if not isinstance(radius, (int, float)) or isinstance(radius, bool):
            radius = None
        sets: tuple[tuple[str, Any, Any], ...] = (
            ("world/estimate/edges", _set_key(est.edges), lambda: _edges_strips(est.edges)),
            ("world/estimate/corners", _set_key(est.corners), lambda: rr.Points3D(
                np.asarray(est.corners, dtype=float).reshape(-1, 3),
                colors=[CORNER_COLOR] * len(est.corners), radii=0.003)),
            ("world/estimate/regions", _set_key(regions), lambda: _regions_points(regions)),
            ("world/estimate/hypotheses", _hypotheses_key(hyps), lambda: _hypotheses_strips(hyps)),
            ("plots/estimate/radius_m", () if radius is None else float(radius),
             lambda: rr.Scalars(math.nan if radius is None else float(radius))),
        )
        # a recognizer's class probabilities (bag of words: values.recognition), one plot each
        recognition = values.get("recognition")
        probs = recognition.get("probabilities") if isinstance(recognition, Mapping) else None
        if isinstance(probs, Mapping):
            sets += tuple((f"plots/recognition/{name}", float(p), lambda p=float(p): rr.Scalars(p))
                          for name, p in probs.items() if isinstance(p, (int, float)) and not isinstance(p, bool))
        for entity, key, archetype in sets:
            if self._due(entity, key, t_now, again):
                rec.set_time(TIMELINE, duration=t_now)
                rec.log(entity, archetype())

    def _log_contacts(self, contacts: Sequence[Any]) -> None:
        rec = self.rec
        assert rec is not None
        groups: dict[str, list[Any]] = {"TS": [], "FTS": []}
        unsafe: list[Any] = []
        for c in contacts:
            p = c.position_w
            if not np.all(np.isfinite(p)):
                continue
            kind = getattr(c.kind, "value", str(c.kind))
            groups.setdefault(kind, []).append(c)
            if not c.safe:
                unsafe.append(c)
        for kind, cs in groups.items():
            if not cs:
                continue
            pos = np.array([c.position_w for c in cs], dtype=float)
            col = np.array([CONTACT_COLORS.get((kind, bool(c.safe)), (128, 128, 128, 255))
                            for c in cs], dtype=np.uint8)
            rec.send_columns(
                f"world/contacts/{kind.lower()}",
                indexes=[_durations([c.time_s for c in cs])],
                columns=rr.Points3D.columns(
                    positions=pos, colors=col,
                    radii=np.full(len(cs), CONTACT_RADIUS_M, dtype=np.float32)).partition(
                    np.ones(len(cs), dtype=np.int32)),
            )
        if unsafe:
            centres = np.array([c.position_w for c in unsafe], dtype=float)
            normals = np.array([c.normal_w for c in unsafe], dtype=float)
            rings = _rings(centres, normals, RING_RADIUS_M)
            rec.send_columns(
                "world/contacts/unsafe",
                indexes=[_durations([c.time_s for c in unsafe])],
                columns=rr.LineStrips3D.columns(
                    strips=list(rings), colors=np.tile(np.array(UNSAFE_RING_COLOR, np.uint8),
                                                       (len(unsafe), 1)),
                    radii=np.full(len(unsafe), 0.0005, dtype=np.float32)).partition(
                    np.ones(len(unsafe), dtype=np.int32)),
            )

    # -- events ----------------------------------------------------------------------------
    def log_event(self, time_s: float, text: str, level: str = "INFO") -> None:
        """A behaviour-tree status change (or any run event) as a ``TextLog`` line at ``/log``."""
        if not self.enabled or self._closed:
            return
        rec = self.rec
        assert rec is not None
        rec.set_time(TIMELINE, duration=float(time_s))
        rec.log("log", rr.TextLog(str(text), level=_norm_level(level)))

    def log_at(self, time_s: float, entity: str, *archetypes: Any, static: bool = False) -> None:
        """Log ``archetypes`` at ``entity``, at ``time_s`` of simulation time (``static``: for
        every time), e.g. the tree panel's views (:mod:`explore.app.tree_panel`)."""
        if not self.enabled or self._closed:
            return
        rec = self.rec
        assert rec is not None
        if not static:
            rec.set_time(TIMELINE, duration=float(time_s))
        rec.log(entity, *archetypes, static=static)

    # -- end -------------------------------------------------------------------------------
    def close(self) -> None:
        """Send what is buffered, flush the sinks; with ``path``, publish the ``.rrd`` atomically."""
        if self._closed:
            return
        if not self.enabled:
            self._closed = True
            return
        self.flush()
        self._log_final()
        self._closed = True
        rec = self.rec
        assert rec is not None
        try:
            rec.flush(timeout_sec=FLUSH_TIMEOUT_S)
        except RuntimeError as exc:  # a viewer that never answered: the file has it all
            warnings.warn(f"recorder: a live viewer did not get the whole recording ({exc})",
                          stacklevel=2)
        web = web_viewer()
        served = self._owns_stream and web is not None and web.serves(rec)
        if self._tmp_path is None:
            if not served:
                self._release()
            return
        _finalize_file(rec)  # the file sink alone: its footer; the viewers' sinks stay
        if served:
            self._pooled = False  # the web viewer's relay serves it on (viewers.stop_serving)
        else:
            rec.disconnect()
            self._release()
        tmp, dst = self._tmp_path, self.path
        assert dst is not None
        try:
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            os.replace(tmp, dst)
            fsync_dir(dst.parent)
        except FileNotFoundError:
            # nothing was written (a disabled sink?): leave no file behind
            warnings.warn(f"recorder: the recording {tmp} was not written", stacklevel=2)

    def abort(self) -> None:
        """Stop recording and delete the temporary file: nothing is published at ``path``."""
        if self._closed:
            return
        self._closed = True
        if self.rec is not None and self._tmp_path is not None:
            self.rec.disconnect()
            try:
                self._tmp_path.unlink()
            except FileNotFoundError:
                pass
        self._release()

    def _release(self) -> None:
        """Hand a pooled stream back for the next recorder of this process."""
        if getattr(self, "_pooled", False) and self.rec is not None:
            _STREAM_POOL.setdefault(self._app_id, []).append(self.rec)
            self._pooled = False

