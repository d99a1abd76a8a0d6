"""The :class:`Recorder`: one run's recording — its stream and sinks, the static scene at
:meth:`Recorder.start`, the samples taken at ``rate_hz`` of simulation time and sent in column
batches, the estimate logged when it changes, and the file published atomically at
:meth:`Recorder.close` (what goes where: :mod:`explore.app.recorder`)."""
from __future__ import annotations

import math
import os
import uuid
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from explore.app.recorder.estimate import _values_text, estimate_sets, log_contacts
from explore.app.recorder.joints import _JointModel
from explore.app.recorder.layout import default_blueprint
from explore.app.recorder.scene import ACTIVE_COLOR, PAD_COLOR, _rect, base_pose, log_object
from explore.app.recorder.streams import _STREAM_POOL, _acquire_stream, _finalize_file, _send_blueprint
from explore.app.recorder.timeline import TIMELINE, _durations
from explore.app.trace import append_scores
from explore.app.viewers import live_sinks, web_viewer
from explore.io import fsync_dir

if TYPE_CHECKING:  # pragma: no cover
    from explore.haptic.perception import HapticState
    from explore.robot import Robot
    from skills.base import ShapeEstimate

#: the force arrow's length per newton of contact force, m
FORCE_ARROW_M_PER_N = 0.01
#: how long :meth:`Recorder.close` waits for the live viewers to take what was logged, s
FLUSH_TIMEOUT_S = 30.0

_LEVELS = {
    "TRACE": "TRACE", "DEBUG": "DEBUG", "INFO": "INFO", "WARN": "WARN", "WARNING": "WARN",
    "ERROR": "ERROR", "CRITICAL": "CRITICAL", "FATAL": "CRITICAL",
}


def _norm_level(level: str) -> str:
    return _LEVELS.get(str(level).upper(), str(level).upper())


class Recorder:
    """Observes a run and records it to Rerun (see :mod:`explore.app.recorder` for what and where).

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
            base = base_pose(robot)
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
                log_object(rec, obj)
            except Exception as exc:
                warnings.warn(f"recorder: cannot draw scene object {obj.get('name')!r}: {exc}",
                              stacklevel=2)

        # rerun binds its module function get_application_id(recording) as this method: the
        # stream is the argument, which its annotations do not show
        app_id = self._app_id if self._owns_stream else str(rec.get_application_id())  # type: ignore[misc]
        _send_blueprint(rec, app_id, self.blueprint())
        self._alloc(robot)

    def blueprint(self) -> rrb.Blueprint:
        """Default layout: 3-D scene over the tree panel (the tree's status, its graph, the
        skills' state transitions) | tactile image, wrench plots, text log
        (:func:`explore.app.recorder.layout.default_blueprint`)."""
        return default_blueprint(getattr(self, "_robot_name", "robot"))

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
            log_contacts(rec, new)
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
        probabilities (:func:`explore.app.recorder.estimate.estimate_sets`): each (small) set
        logged in full at ``t_now`` when it changed since its last log (with ``again``: also
        when it did not)."""
        rec = self.rec
        assert rec is not None
        for entity, key, archetype in estimate_sets(est):
            if self._due(entity, key, t_now, again):
                rec.set_time(TIMELINE, duration=t_now)
                rec.log(entity, archetype())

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

