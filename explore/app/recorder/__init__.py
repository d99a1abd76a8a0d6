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

Modules, one concept each (every name is re-exported here, so ``from explore.app.recorder
import X`` works as before): :mod:`~explore.app.recorder.recording` (:class:`Recorder`: the
stream and sinks, sampling, sending, publishing), :mod:`~explore.app.recorder.timeline` (the
``sim_time`` timeline), :mod:`~explore.app.recorder.streams` (the reused recording and
blueprint streams), :mod:`~explore.app.recorder.joints` (the arm's joint transforms from its
URDF), :mod:`~explore.app.recorder.scene` (the static scene: base pose, pad, scene objects),
:mod:`~explore.app.recorder.estimate` (contacts and the estimate's sets and values),
:mod:`~explore.app.recorder.layout` (the default blueprint). A test that replaces a name the
recorder uses (``monkeypatch.setattr``) patches the module that uses it, not this package.
"""
from __future__ import annotations

from explore.app.recorder.estimate import (
    CONTACT_COLORS,
    CONTACT_RADIUS_M,
    CORNER_COLOR,
    EDGE_COLOR,
    REGION_COLORS,
    RING_RADIUS_M,
    UNSAFE_RING_COLOR,
    _edges_strips,
    _hypotheses_key,
    _hypotheses_strips,
    _hypothesis_label,
    _regions_points,
    _rings,
    _set_key,
    _values_text,
    estimate_sets,
    log_contacts,
)
from explore.app.recorder.joints import _JointModel, _quat_from_rpy, _quat_mul, _rotate, joint_transforms
from explore.app.recorder.layout import default_blueprint
from explore.app.recorder.recording import _LEVELS, FLUSH_TIMEOUT_S, FORCE_ARROW_M_PER_N, Recorder, _norm_level
from explore.app.recorder.scene import ACTIVE_COLOR, OBJECT_COLOR, PAD_COLOR, _pose, _rect, base_pose, log_object
from explore.app.recorder.streams import (
    _BLUEPRINT_STREAMS,
    _STREAM_POOL,
    _acquire_stream,
    _finalize_file,
    _send_blueprint,
)
from explore.app.recorder.timeline import TIMELINE, _durations

__all__ = [
    "Recorder",
    "CONTACT_COLORS",
    "UNSAFE_RING_COLOR",
    "TIMELINE",
    "joint_transforms",
    # the rest of the names the package has always offered, re-exported from its modules
    "CONTACT_RADIUS_M",
    "CORNER_COLOR",
    "EDGE_COLOR",
    "REGION_COLORS",
    "RING_RADIUS_M",
    "estimate_sets",
    "log_contacts",
    "default_blueprint",
    "FLUSH_TIMEOUT_S",
    "FORCE_ARROW_M_PER_N",
    "ACTIVE_COLOR",
    "OBJECT_COLOR",
    "PAD_COLOR",
    "base_pose",
    "log_object",
    # private names, re-exported so that the old dotted path keeps working for the code and tests that import them
    "_edges_strips",
    "_hypotheses_key",
    "_hypotheses_strips",
    "_hypothesis_label",
    "_regions_points",
    "_rings",
    "_set_key",
    "_values_text",
    "_JointModel",
    "_quat_from_rpy",
    "_quat_mul",
    "_rotate",
    "_LEVELS",
    "_norm_level",
    "_pose",
    "_rect",
    "_BLUEPRINT_STREAMS",
    "_STREAM_POOL",
    "_acquire_stream",
    "_finalize_file",
    "_send_blueprint",
    "_durations",
]
