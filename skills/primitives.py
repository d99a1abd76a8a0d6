"""Primitives: the registered, typed, non-blocking building blocks of skills.

A primitive is a class registered by name with a typed parameter model::

    @primitive("guarded_move", GuardedMoveParams, kind="movement", events=("contact", "no_contact"))
    class GuardedMove(Primitive):
        def start(self, ctx, run): ...
        def tick(self, ctx, run) -> PrimitiveStatus: ...

A skill file calls it by name with arguments (``{guarded_move: {max_travel_m: 0.05}}``);
the arguments are validated against the model when the file is loaded (unknown or
misspelt keys are errors with "did you mean") and again, once ``$`` expressions are
evaluated, when the call starts. One instance serves one call: ``start`` once, then ``tick``
every control tick until it returns ``DONE`` or ``FAILED``; it may raise events
(``run.raise_event``) that the skill's transitions read. A primitive commands
``ctx.controller`` and never steps the robot. :func:`primitive_schema` exports the registry
(names, parameters with types, defaults and units) for ``explore skills show``.

Kinds: **movement** primitives move in the tool or world frame (move_relative, move_to,
move_above, save_pose, guarded_move, depart); **control** primitives close a loop on the
sensors or set them up (press_to_force, hold, zero_force_align, rotate_about_contact,
set_sensors); **domain** primitives build the skill's estimates (record_contact,
detect_corner, mark_corner, align_to_edge_estimate, step_along_edge, reverse_direction,
fit_edge, classify_region).

Units: metres, seconds of sim time, newtons; angles in parameters are degrees (``_deg``).
Motion primitives lower or raise the controller's speed limits for their own motion and
restore them in :meth:`Primitive.end`.
"""
from __future__ import annotations

import enum
import logging
import math
import types
import typing
from dataclasses import dataclass, field
from typing import Annotated, Any, Callable, ClassVar, Literal, Sequence

import numpy as np
from numpy.typing import NDArray
from pydantic import AfterValidator, Field
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import ConfigError, Location, UnreachablePoseError, did_you_mean
from explore.haptic.fusion import AlignmentTracker, Contact, ContactKind, as_border_bound
from explore.haptic.tactile import ContactType, TactileFeatures, truncated_side
from explore.types import Pose
from skills.base import SkillContext, SkillOutputs
from skills.expr import SkillRuntimeError
from skills.transit import followable, lifted_way
from skills.geometry import (aligned_rotation, fit_line, imprint_end, pad_pose_touching, segment_on_line,
                             tilt_about_y, unit)

__all__ = [
    "PrimitiveStatus",
    "Primitive",
    "PrimitiveInfo",
    "SkillRun",
    "PRIMITIVES",
    "primitive",
    "get_primitive",
    "primitive_schema",
    "contact_view",
    "param",
]

log = logging.getLogger(__name__)

Vec3 = tuple[float, float, float]


def _nonzero(v: Vec3) -> Vec3:
    if not math.fsum(x * x for x in v) > 1e-18:
        raise ValueError(f"a direction must not be the zero vector, got {list(v)}")
    return v


#: A direction or an axis: three numbers, not all zero (the primitive normalises it).
Direction = Annotated[Vec3, AfterValidator(_nonzero)]


class PrimitiveStatus(str, enum.Enum):
    RUNNING = "RUNNING"
    DONE = "DONE"
    FAILED = "FAILED"


def param(default: Any = ..., unit: str | None = None, description: str = "", **kw: Any) -> Any:
    """A parameter field with a unit (exported by :func:`primitive_schema`)."""
    extra = {"unit": unit} if unit else None
    return Field(default, description=description, json_schema_extra=extra, **kw)


# ------------------------------------------------------------------------- the run state
def weighted_line(contacts: Sequence[Contact]) -> tuple[np.ndarray, np.ndarray] | None:
    """The line through the contacts' positions weighted by 1/σ² (σ 3 mm where unknown);
    ``None`` when they lie on one point."""
    s = np.array([c.sigma_m for c in contacts], dtype=float)
    s = np.where(np.isfinite(s) & (s > 0), s, 0.003)
    return fit_line([c.position_w for c in contacts], 1.0 / s ** 2)


@dataclass
class SkillRun:
    """The scratch state of one skill execution, shared by its primitives and its engine.

    - ``params`` (bound), ``vars`` (the skill's variables), ``outputs`` (what it produced);
    - ``events``: events raised in the current state or phase (cleared on entry);
      ``contact``: the last contact seen in it (guarded stop or record);
    - ``edge_contacts``: contacts recorded for the edge estimate (``record_contact``),
      ``tracker``: the alignment scores over them, ``direction``: travel sign (+1/−1) along
      the edge estimate, ``approach_w``: the pad normal (world) the edge is approached along;
    - ``poses``: named poses (``save_pose``), ``last_travel_m`` / ``last_found``: outcome of
      the last guarded move, ``last_tactile`` / ``last_tool_pose``: the tactile features and
      pad pose when the last contact was recorded.
    """

    name: str
    params: dict[str, Any]
    outputs: SkillOutputs
    tracker: AlignmentTracker
    pad_size_m: tuple[float, float]
    start_time_s: float
    vars: dict[str, Any] = field(default_factory=dict)
    events: list[str] = field(default_factory=list)
    contact: Contact | None = None
    edge_contacts: list[Contact] = field(default_factory=list)
    direction: int = 1
    approach_w: np.ndarray | None = None
    edge_axis_w: np.ndarray | None = None   # the sign convention of the edge direction
    poses: dict[str, Pose] = field(default_factory=dict)
    last_travel_m: float = 0.0
    last_found: bool = False
    last_tactile: TactileFeatures | None = None
    last_tool_pose: Pose | None = None
    corner_found: bool = False
    state_name: str = ""
    ctx: SkillContext | None = None
    scratch: dict[str, Any] = field(default_factory=dict)  # primitives' private memory

    def raise_event(self, name: str) -> None:
        self.events.append(name)

    @property
    def values(self) -> dict[str, Any]:
        return self.outputs.values

    def add_contact(self, ctx: SkillContext, c: Contact, for_edge: bool = True) -> None:
        self.outputs.contacts.append(c)
        ctx.estimate.contacts.append(c)
        self.contact = c
        if for_edge:
            self.edge_contacts.append(c)
            self.tracker.add(c)
            scores = self.tracker.scores(c.tool_pose)
            ctx.estimate.scores = dict(scores)
            self.values.setdefault("scores", []).append({"kind": c.kind.value, **scores})

    def add_corner(self, ctx: SkillContext, point: np.ndarray, source: str) -> None:
        pt = [float(v) for v in point]
        self.outputs.corners.append(pt)
        ctx.estimate.corners.append(pt)
        self.values.setdefault("corner_sources", []).append(source)

    def edge_line(self, window: int | None = None, kind: str = "local") -> tuple[np.ndarray, np.ndarray] | None:
        """The edge estimate ``(point, unit direction)`` from the recorded contacts, with
        the direction's sign fixed once (along the pad x when the first estimate is made).

        Local: the weighted (1/σ²) line through the contacts. Bounds (TS-contacts cut off by
        the taxel array, ``features.border_bound``) only stand in for positions: once two
        located contacts exist the line goes through those alone; with one, through it along
        its tactile imprint when that shows an edge (else all contacts, weighted)."""
        cs = self.edge_contacts
        if len(cs) < 2:
            return None
        if kind == "2point":
            p1, p2 = cs[-2].position_w, cs[-1].position_w
            if float(np.linalg.norm(p2 - p1)) < 1e-3:
                return None
            line = (p2.copy(), (p2 - p1) / float(np.linalg.norm(p2 - p1)))
        else:
            use = cs if window is None or window <= 0 else cs[-window:]
            located = [c for c in use if not c.features.get("border_bound")]
            line = None
            if len(located) < len(use):
                if len(located) >= 2:
                    use = located
                elif len(located) == 1:
                    line = _imprint_line(located[0])
            if line is None:
                line = weighted_line(use)
            if line is None:
                return None
        c, d = line
        if self.edge_axis_w is None:
            ref = self.last_tool_pose.R[:, 0] if self.last_tool_pose is not None else d
            self.edge_axis_w = d if float(d @ ref) >= 0 else -d
        if float(d @ self.edge_axis_w) < 0:
            d = -d
        return c, d


def _imprint_line(c: Contact) -> tuple[np.ndarray, np.ndarray] | None:
    """The world line through a TS-contact along its tactile edge imprint, or ``None``."""
    t = c.features.get("tactile") or {}
    e = t.get("edge_direction")
    if c.kind is not ContactKind.TS or t.get("contact_type") not in ("edge", "corner") or not e:
        return None
    d = c.tool_pose.R @ np.array([float(e[0]), float(e[1]), 0.0])
    n = float(np.linalg.norm(d))
    return (c.position_w.copy(), d / n) if n > 1e-9 else None


def contact_view(c: Contact | None) -> Any:
    """What expressions see as ``contact``: kind, side, safe, force_n, x, y, position, type."""
    if c is None:
        return None
    side = c.features.get("side") if c.kind is ContactKind.FTS else "inside"
    tac = c.features.get("tactile") or {}
    return types.SimpleNamespace(
        kind=c.kind.value, side=side, safe=c.safe, force_n=c.force_n,
        x=float(c.position_pad_m[0]), y=float(c.position_pad_m[1]),
        position=[float(v) for v in c.position_w], normal=[float(v) for v in c.normal_w],
        type=tac.get("contact_type", "none") if c.kind is ContactKind.TS else "border",
        time_s=c.time_s,
    )


# ------------------------------------------------------------------------- the registry
class Primitive:
    """Base of every primitive: holds the validated parameters; non-blocking.

    Subclasses implement :meth:`start` and :meth:`tick`; :meth:`stop` holds the arm (the
    engine calls it on pre-emption, timeouts and the force limit); :meth:`end` runs after the
    primitive finished or was stopped and restores what it changed (speed limits).
    """

    name: ClassVar[str] = ""
    Params: ClassVar[type[StrictModel]]

    def __init__(self, params: StrictModel) -> None:
        self.p: Any = params
        self.failure: str | None = None
        self._speeds: tuple[float, float] | None = None

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        pass

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        return PrimitiveStatus.DONE

    def stop(self, ctx: SkillContext, run: SkillRun) -> None:
        ctx.controller.hold()

    def end(self, ctx: SkillContext, run: SkillRun) -> None:
        if self._speeds is not None:
            ctx.controller.max_linear_speed_m_s, ctx.controller.max_angular_speed_rad_s = self._speeds
            self._speeds = None

    def fail(self, reason: str) -> PrimitiveStatus:
        self.failure = f"{self.name}: {reason}"
        return PrimitiveStatus.FAILED

    def set_speeds(self, ctx: SkillContext, linear_m_s: float | None, angular_rad_s: float | None = None) -> None:
        """Temporarily lower or raise the controller's speed limits (restored by :meth:`end`)."""
        c = ctx.controller
        if self._speeds is None:
            self._speeds = (c.max_linear_speed_m_s, c.max_angular_speed_rad_s)
        if linear_m_s is not None:
            c.max_linear_speed_m_s = float(linear_m_s)
        if angular_rad_s is not None:
            c.max_angular_speed_rad_s = float(angular_rad_s)


@dataclass(frozen=True)
class PrimitiveInfo:
    name: str
    params: type[StrictModel]
    factory: type[Primitive]
    kind: str
    events: tuple[str, ...]
    description: str

    def validate(self, args: dict[str, Any]) -> StrictModel:
        return self.params.model_validate(args)


PRIMITIVES: dict[str, PrimitiveInfo] = {}


def primitive(name: str, params: type[StrictModel], *, kind: str = "domain",
              events: Sequence[str] = ()) -> Callable[[type[Primitive]], type[Primitive]]:
    """Register a :class:`Primitive` subclass under ``name`` with its parameter model."""
    if kind not in ("movement", "control", "domain"):
        raise ValueError(f"primitive kind must be movement, control or domain, got {kind!r}")

    def deco(cls: type[Primitive]) -> type[Primitive]:
        if name in PRIMITIVES and PRIMITIVES[name].factory is not cls:
            raise ValueError(f"primitive '{name}' is already registered by {PRIMITIVES[name].factory.__name__}")
        cls.name = name
        cls.Params = params
        doc = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        PRIMITIVES[name] = PrimitiveInfo(name, params, cls, kind, tuple(events), doc)
        return cls

    return deco


def get_primitive(name: str, location: Location | None = None) -> PrimitiveInfo:
    if name not in PRIMITIVES:
        raise ConfigError(f"unknown primitive '{name}'" + did_you_mean(name, PRIMITIVES), location)
    return PRIMITIVES[name]


def _type_name(annotation: Any) -> str:
    origin = typing.get_origin(annotation)
    if annotation is float:
        return "float"
    if annotation is int:
        return "int"
    if annotation is bool:
        return "bool"
    if annotation is str:
        return "str"
    if origin is Literal:
        return "str(" + "|".join(str(a) for a in typing.get_args(annotation)) + ")"
    if origin is tuple:
        args = typing.get_args(annotation)
        if len(args) == 3 and all(a is float for a in args):
            return "vec3"
        return "list"
    if origin in (list, Sequence):
        return "list"
    if origin in (typing.Union, types.UnionType):
        parts = [_type_name(a) for a in typing.get_args(annotation) if a is not type(None)]
        opt = type(None) in typing.get_args(annotation)
        return " | ".join(parts) + (" | null" if opt else "")
    if isinstance(annotation, type) and issubclass(annotation, StrictModel):
        return "dict"
    return getattr(annotation, "__name__", str(annotation))


def primitive_schema() -> dict[str, Any]:
    """The registry as plain data: per primitive its kind, events, description and
    parameters (type, default, unit, description)."""
    out: dict[str, Any] = {}
    for name in sorted(PRIMITIVES):
        info = PRIMITIVES[name]
        ps: dict[str, Any] = {}
        for fname, f in info.params.model_fields.items():
            extra = f.json_schema_extra if isinstance(f.json_schema_extra, dict) else {}
            ps[fname] = {
                "type": _type_name(f.annotation),
                "default": None if f.is_required() else _plain(f.default),
                "required": f.is_required(),
                "unit": extra.get("unit"),
                "description": f.description or "",
            }
        out[name] = {"kind": info.kind, "events": list(info.events), "description": info.description,
                     "params": ps}
    return out


def _plain(v: Any) -> Any:
    if isinstance(v, tuple):
        return list(v)
    if isinstance(v, StrictModel):
        return v.model_dump()
    return v


# ------------------------------------------------------------------------- helpers
def _pose_with(pose: Pose, position: np.ndarray | None = None, R: np.ndarray | None = None) -> Pose:
    pos = pose.position if position is None else position
    quat = pose.quat_xyzw if R is None else Rotation.from_matrix(R).as_quat()
    return Pose(np.asarray(pos, dtype=float), quat)


def _force_n(ctx: SkillContext) -> float:
    return float(ctx.haptic.state.kinesthetic.force_n)


def _normal_force_n(ctx: SkillContext) -> float:
    return float(ctx.haptic.state.normal_force_n)


def _touching(ctx: SkillContext, force_n: float, tactile: bool = True) -> bool:
    s = ctx.haptic.state
    if s.kinesthetic.force_n >= force_n:
        return True
    return bool(tactile and ctx.haptic.sensors != "fts" and s.tactile.in_contact)


#: a joint-space leg of a move starts once every joint is slower than this (rad/s), or after
#: REST_WAIT_S (s) held at the leg before
REST_JOINT_SPEED_RAD_S = 0.002
REST_WAIT_S = 0.5


def _hold_to_rest(ctx: SkillContext) -> None:
    """Brake the tool and the null-space pull towards the posture (which would keep the
    joints moving under a held pad): the start of every wait for the arm at rest."""
    ctx.controller.hold()
    ctx.controller.brake_posture()


def _joints_still(ctx: SkillContext, speed_rad_s: float = REST_JOINT_SPEED_RAD_S) -> bool:
    """Every joint slower than ``speed_rad_s`` (measured)."""
    return float(np.abs(ctx.robot.joint_state().dq).max()) < speed_rad_s


class _MoveTo(Primitive):
    """Shared logic of the pose moves: go to ``self.target`` at the speed limits, done when
    the measured pose is within tolerance; fails when the arm cannot follow. A move may go
    through legs: further poses (tool lines) and joint vectors (joint-space moves)."""

    target: Pose
    tol_m: float = 5e-4
    tol_deg: float = 0.5
    timeout_s: float = 20.0
    waypoints: tuple[Pose | NDArray, ...] = ()   # legs still to go after ``target`` (go_through)
    joint_speed_rad_s: float = 0.5      # the fastest joint of a joint-space leg
    joint_accel_rad_s2: float = 1.0
    _joint_leg: bool = False
    _rest_since: float | None = None
    _pending_joint: NDArray | None = None   # a joint leg waiting for the arm to come to rest

    def go_through(self, ctx: SkillContext, poses: list[Pose], speed_m_s: float,
                   angular_speed_deg_s: float, surface: tuple[NDArray, NDArray] | None = None,
                   box: tuple[NDArray, NDArray] | None = None, run: SkillRun | None = None,
                   followable_only: bool = False) -> None:
        """Visit ``poses`` in order at the speed limits; done when the last is reached. Every
        pose is checked for reach before the arm moves (an unreachable one fails the skill
        with the IK residual and the target, at once).

        Near a surface (``surface``: a point on it and its outward normal, a face of a convex
        object; ``box``: where the object is believed to be), a way whose tool lines the arm
        cannot follow (:func:`skills.transit.followable`: the local IK jumps to another
        branch on the way, e.g. the last joint reaches its limit while the pad turns) goes
        instead lifted off the surface where the arm can lift there, in joint space to the
        last pose lifted the same, and straight in, the pad's corners kept above the
        surface's plane (:func:`skills.transit.lifted_way`; counted in
        ``run.values['joint_transits']``). Where no such way is found the lines are kept (the
        arm then fails to follow, with the residual) — or, with ``followable_only``, an
        :class:`UnreachablePoseError` is raised before anything moves (the caller has
        another way to try)."""
        q_now = ctx.robot.joint_state().q
        q = q_now
        for pose in poses[1:]:
            q = ctx.model.ik(pose, q0=q)
        legs: list[Pose | NDArray] = list(poses)
        if surface is not None and box is not None:
            now = ctx.controller.commanded_pose
            sing = float(ctx.controller.singular_value_threshold)
            if not followable(ctx.model, q_now, now, poses, min_singular=sing):
                half = (0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1]) if run is not None else (0.0, 0.0)
                way = lifted_way(ctx.model, q_now, now, poses[-1], surface, box[0], box[1], pad_half_m=half,
                                 min_singular=sing)
                if way is not None:
                    legs = way
                    if run is not None:
                        run.values["joint_transits"] = int(run.values.get("joint_transits", 0)) + 1
                elif followable_only:
                    raise UnreachablePoseError(
                        f"the arm cannot follow the way to {np.round(poses[-1].position, 4).tolist()} from "
                        "its configuration, and no lifted way round it was found")
        self.waypoints = tuple(legs[1:])
        self._leg_speeds = (speed_m_s, angular_speed_deg_s)
        self._start_leg(ctx, legs[0])

    def _start_leg(self, ctx: SkillContext, leg: Pose | NDArray) -> None:
        if isinstance(leg, Pose):
            self._joint_leg = False
            self.begin(ctx, leg, *self._leg_speeds)
        else:
            self._joint_leg = True
            self._t0 = ctx.time_s()
            if self._pending_joint is None and not _joints_still(ctx):
                # the primitive before left the arm moving (a pose move arrives within
                # tolerance with the servo still catching up: bench iiwa pose 33, joint 4 at
                # 1.1 rad/s after a depart): a joint move from rest would stop that motion in
                # one tick (both shoulder joints at the iiwa's 300 N m); brake to rest first
                self._pending_joint = np.asarray(leg, dtype=float)
                self._rest_since = None
                self._at_rest(ctx)
                return
            self._pending_joint = None
            ctx.controller.set_joint_target(leg, speed_rad_s=self.joint_speed_rad_s,
                                            accel_rad_s2=self.joint_accel_rad_s2)

    def begin(self, ctx: SkillContext, target: Pose, speed_m_s: float, angular_speed_deg_s: float) -> None:
        # a pose no joint configuration reaches fails the skill with an UnreachablePoseError
        # (the leaf reports it) before the arm stretches towards it
        ctx.model.ik(target, q0=ctx.robot.joint_state().q)
        self.target = target
        self.set_speeds(ctx, speed_m_s, math.radians(angular_speed_deg_s))
        ctx.controller.set_target_pose(target)
        self._t0 = ctx.time_s()
        self._stuck_since: float | None = None

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self._pending_joint is not None:
            if self._at_rest(ctx):
                self._start_leg(ctx, self._pending_joint)
            return PrimitiveStatus.RUNNING
        if self._joint_leg:
            if ctx.controller.joint_move_active:
                if ctx.time_s() - self._t0 > 60.0:
                    ctx.controller.hold()
                    return self.fail("the joint-space transit did not end within 60 s")
                return PrimitiveStatus.RUNNING
            st = PrimitiveStatus.DONE
        else:
            st = self._tick_leg(ctx)
        if st is PrimitiveStatus.DONE and self.waypoints:
            nxt = self.waypoints[0]
            self.waypoints = self.waypoints[1:]
            self._start_leg(ctx, nxt)  # a joint move starts from rest (held there first)
            return PrimitiveStatus.RUNNING
        return st

    def _at_rest(self, ctx: SkillContext) -> bool:
        """Every joint slower than :data:`REST_JOINT_SPEED_RAD_S`, or held for
        :data:`REST_WAIT_S` since the leg arrived. A pose leg arrives when the tool is within
        tolerance of its target, which the position servo's lag passes with the arm still
        moving (11 mm/s on the iiwa's lift before the find_edge entry); a joint move starts
        from the commanded joints at rest, so the servo would stop that motion within one
        tick (a step of 11 % of the iiwa's joint 1 effort)."""
        t = ctx.time_s()
        if self._rest_since is None:
            self._rest_since = t
            _hold_to_rest(ctx)
        if _joints_still(ctx) or t - self._rest_since >= REST_WAIT_S:
            self._rest_since = None
            return True
        return False

    def _tick_leg(self, ctx: SkillContext) -> PrimitiveStatus:
        c = ctx.controller
        if c.at_target(self.tol_m, math.radians(self.tol_deg)):
            return PrimitiveStatus.DONE
        t = ctx.time_s()
        res_m, res_rad = c.ik_residual()
        far = res_m > 5e-3 or res_rad > math.radians(3.0)
        if far or res_m > 1e-3 or res_rad > math.radians(1.0):
            self._stuck_since = t if self._stuck_since is None else self._stuck_since
            if t - self._stuck_since > (0.5 if far else 2.0):
                c.hold()
                return self.fail(f"the arm cannot follow (IK residual {res_m * 1e3:.1f} mm, "
                                 f"{math.degrees(res_rad):.1f} deg): target out of reach?")
        else:
            self._stuck_since = None
        if t - self._t0 > self.timeout_s:
            e_m, e_rad = c.error()
            c.hold()
            if e_m < 4 * self.tol_m and e_rad < math.radians(4 * self.tol_deg):
                return PrimitiveStatus.DONE
            return self.fail(f"target not reached after {self.timeout_s:.0f} s "
                             f"({e_m * 1e3:.1f} mm, {math.degrees(e_rad):.1f} deg away)")
        return PrimitiveStatus.RUNNING


# ------------------------------------------------------------------------- movement
class PoseArg(StrictModel):
    """A world pose: ``xyz`` (m) and either ``rpy_deg`` (fixed-axis roll, pitch, yaw) or
    ``quat_xyzw``; without an orientation the current one is kept."""

    model_config = {"title": "pose"}
    xyz: Vec3
    rpy_deg: Vec3 | None = None
    quat_xyzw: tuple[float, float, float, float] | None = None

    def to_pose(self, current: Pose) -> Pose:
        if self.quat_xyzw is not None:
            return Pose(np.array(self.xyz), np.array(self.quat_xyzw))
        if self.rpy_deg is not None:
            return Pose.from_xyz_rpy(self.xyz, np.radians(self.rpy_deg))
        return Pose(np.array(self.xyz), current.quat_xyzw)


class MoveRelativeParams(StrictModel):
    model_config = {"title": "move_relative"}
    translation_m: Vec3 = param((0.0, 0.0, 0.0), "m", "translation of the pad")
    rotation_deg: Vec3 = param((0.0, 0.0, 0.0), "deg", "rotation vector of the pad (about its origin)")
    frame: Literal["tool", "world"] = param("tool", description="axes of translation and rotation")
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


@primitive("move_relative", MoveRelativeParams, kind="movement")
class MoveRelative(_MoveTo):
    """Move the pad by a translation and rotation in the tool or world frame."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        dR = Rotation.from_rotvec(np.radians(p.rotation_deg))
        if p.frame == "tool":
            target = now @ Pose(np.array(p.translation_m), dR.as_quat())
        else:
            target = Pose(now.position + np.array(p.translation_m), (dR * now.rotation).as_quat())
        self.begin(ctx, target, p.speed_m_s, p.angular_speed_deg_s)


class MoveToParams(StrictModel):
    model_config = {"title": "move_to"}
    pose: str | PoseArg | None = param(None, description="a pose saved by save_pose, or {xyz, rpy_deg}")
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)
    offset_tool_m: Vec3 = param((0.0, 0.0, 0.0), "m", "offset of the target in its own tool axes")


@primitive("move_to", MoveToParams, kind="movement")
class MoveTo(_MoveTo):
    """Move the pad to a world pose or a pose saved earlier in the run (``null``: stay)."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        if p.pose is None:
            target = now
        elif isinstance(p.pose, str):
            if p.pose not in run.poses:
                raise SkillRuntimeError(f"move_to: no pose named '{p.pose}' was saved"
                                        + did_you_mean(p.pose, run.poses))
            target = run.poses[p.pose]
        else:
            target = p.pose.to_pose(now)
        target = target @ Pose(np.array(p.offset_tool_m))
        self.begin(ctx, target, p.speed_m_s, p.angular_speed_deg_s)


class MoveAboveParams(StrictModel):
    model_config = {"title": "move_above"}
    point: Vec3 | None = param(None, "m", "world point to approach (null: the pad centre now)")
    direction: Direction = param((0.0, 0.0, -1.0), description="approach direction (world): the pad normal")
    offset_m: float = param(0.03, "m", "stand-off before the point along the direction", ge=0.0, le=0.5)
    tilt_deg: float = param(0.0, "deg", "pad tilt about its y axis", ge=-60, le=60)
    lift_m: float = param(0.0, "m", "transit: first back off to this much above the higher of start and "
                                    "target (along the direction), move across, then in (0: straight)", ge=0.0, le=0.5)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


@primitive("move_above", MoveAboveParams, kind="movement")
class MoveAbove(_MoveTo):
    """Put the pad ``offset_m`` before a world point (or where it is), its normal along
    ``direction``; the pad's x axis stays as close as possible to the current one. With
    ``lift_m`` the move goes up, across and down instead of straight (over obstacles)."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        z = unit(p.direction, "direction")
        x = now.R[:, 0] - float(now.R[:, 0] @ z) * z
        if float(np.linalg.norm(x)) < 1e-6:
            x = now.R[:, 1] - float(now.R[:, 1] @ z) * z
        x = x / float(np.linalg.norm(x))
        R = tilt_about_y(np.column_stack([x, np.cross(z, x), z]), math.radians(p.tilt_deg))
        point = now.position if p.point is None else np.asarray(p.point, dtype=float)
        target = _pose_with(now, point - p.offset_m * z, R)
        poses: list[Pose] = []
        if p.lift_m > 0:
            level = min(float(now.position @ z), float(target.position @ z)) - p.lift_m
            up = now.position + (level - float(now.position @ z)) * z
            over = target.position + (level - float(target.position @ z)) * z
            poses = [_pose_with(now, up, None), _pose_with(now, over, R)]
        poses.append(target)
        self.go_through(ctx, poses, p.speed_m_s, p.angular_speed_deg_s)


class SavePoseParams(StrictModel):
    model_config = {"title": "save_pose"}
    name: str = param(..., description="name to save the current (commanded) pad pose under")


@primitive("save_pose", SavePoseParams, kind="movement")
class SavePose(Primitive):
    """Remember the current commanded pad pose under a name (for ``move_to``)."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        run.poses[self.p.name] = ctx.controller.commanded_pose
        return PrimitiveStatus.DONE


class GuardedMoveParams(StrictModel):
    model_config = {"title": "guarded_move"}
    direction_tool: Direction | None = param((0.0, 0.0, 1.0), description="direction in tool axes (default: the pad normal)")
    direction_world: Direction | None = param(None, description="direction in world axes (overrides direction_tool)")
    max_travel_m: float = param(0.05, "m", "give up after this travel", gt=0.0, le=1.0)
    speed_m_s: float = param(0.02, "m/s", "approach speed", gt=0.0, le=0.1)
    stop_force_n: float = param(1.0, "N", "stop when the F/T force reaches this", gt=0.0, le=50.0)
    stop_on_tactile: bool = param(True, description="also stop on any tactile contact")
    compliant: bool = param(False, description="move under impedance control: something met outside the pad (the sensor housing, a link) is pressed by the controller's spring, not by the position servo's effort; the move stops blocked when the arm lags its command by block_m")
    block_m: float = param(0.003, "m", "compliant: the lag behind the commanded motion that stops the move as blocked", gt=0.0, le=0.05)


#: where a compliant guarded move is blocked, the side of the obstacle: the estimated push's
#: line of action passes this far from the pad centre across the move (the housing's rim or
#: a link beside the pad), else the push has this fraction of its size across the move
BLOCKED_SIDE_OFFSET_M = 0.005
BLOCKED_SIDE_FRACTION = 0.25
#: a compliant guarded move's hand-over to the position servo: once every joint is slower
#: than this (rad/s), at least SETTLE_MIN_S and at most SETTLE_MAX_S after the stop
SETTLE_JOINT_SPEED_RAD_S = 0.002
SETTLE_MIN_S = 0.01
SETTLE_MAX_S = 0.5
#: a compliant guarded move switches to impedance at rest: held under the servo at most
#: this long (s) for every joint to be slower than REST_JOINT_SPEED_RAD_S
COMPLIANT_REST_MAX_S = 2.0


@primitive("guarded_move", GuardedMoveParams, kind="movement", events=("contact", "no_contact", "blocked"))
class GuardedMove(Primitive):
    """Move along a direction until contact (F/T force or tactile) or a maximum travel.

    Sets ``travel_m`` and ``found``; raises ``contact`` (and ``contact`` holds the fused
    contact at the stop, if the sensors localise one) or ``no_contact``.

    ``compliant``: the move runs in the controller's impedance mode (switched to at its start,
    with the arm at rest: :meth:`_switch_at_rest`; after the stop the arm brakes under impedance and is handed back to the position servo at
    rest, :meth:`_settled`). A position servo driven into a rigid contact that the F/T sensor does
    not feel — the sensor housing, wider than the pad, on a ridge beside it — meets it with
    the arm's momentum and then the servo's effort (470 N in the first tick at 25 mm/s on
    the iiwa, then the joint at its effort limit: a safety trip); under impedance the arm
    meets it with the spring's ``K · lag`` (a few N). When the pad lags the commanded motion
    by ``block_m`` with neither sensor touching, the move stops and raises ``blocked``;
    ``values.blocked`` holds the time, the lag, the position, where the move started
    (``from``) and its ``direction`` and, from the joint torques the
    arm's dynamics do not explain (``skills.guards.OutsideContactGuard``), the estimated push,
    the point of its line of action nearest the pad centre (``at_m``, relative to it) and
    ``toward`` — the unit direction across the move in which the obstacle lies: towards that
    point where it lies beside the pad's axis, else against the push's part across the move
    (``None`` when neither tells a side).
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        pose = ctx.robot.tool_pose()
        if p.direction_world is not None:
            self.dir_w = unit(p.direction_world, "direction_world")
        else:
            self.dir_w = pose.R @ unit(p.direction_tool, "direction_tool")
        self.p0 = pose.position.copy()
        self._lag0: float | None = None
        self._settle_t0: float | None = None
        self._outcome: str | None = None
        self._t0 = ctx.time_s()
        self._rest_t0: float | None = None
        if p.compliant and not self._switch_at_rest(ctx):
            return  # held until the arm is at rest (tick)
        ctx.controller.set_twist(self.dir_w * p.speed_m_s, frame="world")

    def _switch_at_rest(self, ctx: SkillContext) -> bool:
        """Into impedance mode once every joint is slower than
        :data:`REST_JOINT_SPEED_RAD_S` (held under the servo until then, at most
        :data:`COMPLIANT_REST_MAX_S`). The switch offsets the spring by the load the joint
        torques hold beyond gravity, a static load; on an arm still moving those torques
        carry its acceleration too, which the spring would then drive: the Panda, handed
        over at 0.6 rad/s after a sidestep, reached its joint velocity limit in 60 ms."""
        t = ctx.time_s()
        if self._rest_t0 is None:
            self._rest_t0 = t
            _hold_to_rest(ctx)
        if not _joints_still(ctx) and t - self._rest_t0 < COMPLIANT_REST_MAX_S:
            return False
        ctx.controller.set_mode("impedance")
        self._rest_t0 = None
        self._t0 = t
        return True

    def _stop(self, ctx: SkillContext) -> PrimitiveStatus:
        ctx.controller.hold()
        if self.p.compliant:
            self._settle_t0 = ctx.time_s()  # back to the position servo once at rest
            return PrimitiveStatus.RUNNING
        return PrimitiveStatus.DONE

    def _settled(self, ctx: SkillContext) -> PrimitiveStatus:
        """Braked under impedance: hand over to the position servo once the joints are at
        rest (a servo switched on while the arm still moves steps its torque: 55 N m on the
        Panda's joint 1 from a touch at 20 mm/s), at most SETTLE_MAX_S after the stop."""
        dt = ctx.time_s() - self._settle_t0
        if (_joints_still(ctx, SETTLE_JOINT_SPEED_RAD_S) and dt >= SETTLE_MIN_S) or dt >= SETTLE_MAX_S:
            ctx.controller.set_mode("position")  # holds the measured pose, with its load
            ctx.controller.hold()
            self._settle_t0 = None
            return PrimitiveStatus.DONE
        return PrimitiveStatus.RUNNING

    def _lag_m(self, ctx: SkillContext) -> float:
        """How far the pad is behind the commanded motion, and has fallen behind since the
        start (the smaller: the spring starts offset by the load it took over at the switch,
        and the arm may settle towards it, which is no block)."""
        lag = float((ctx.controller.commanded_pose.position - ctx.robot.tool_pose().position) @ self.dir_w)
        if self._lag0 is None:
            self._lag0 = lag
        return min(lag, lag - self._lag0)

    def _blocked(self, ctx: SkillContext, run: SkillRun, lag: float) -> None:
        q = ctx.robot.joint_state().q
        guard = run.scratch.get("outside_guard")
        wrench = guard.outside_wrench_w(q) if guard is not None else None
        toward, point = None, None
        if wrench is not None:
            f, m = wrench
            f2 = float(f @ f)
            d = self.dir_w
            if f2 > 0.0:
                # the push's line of action: its point nearest the pad centre (f × m / |f|²),
                # across the move — where the obstacle touches the arm beside the pad
                point = np.cross(f, m) / f2
                across = point - float(point @ d) * d
                n = float(np.linalg.norm(across))
                if n > BLOCKED_SIDE_OFFSET_M:
                    toward = (across / n).tolist()
                else:  # on the pad's axis: the side the push comes from, if it has one
                    across = f - float(f @ d) * d
                    n = float(np.linalg.norm(across))
                    if n > BLOCKED_SIDE_FRACTION * math.sqrt(f2):
                        toward = (-across / n).tolist()  # the obstacle pushes away from itself
        run.values["blocked"] = {
            "time_s": round(ctx.time_s(), 4), "lag_m": round(lag, 5),
            "position": [round(float(v), 5) for v in ctx.robot.tool_pose().position],
            "from": [float(v) for v in self.p0], "direction": [float(v) for v in self.dir_w],
            "push_n": None if wrench is None else [round(float(v), 3) for v in wrench[0]],
            "at_m": None if point is None else [round(float(v), 4) for v in point],
            "toward": toward}
        run.raise_event("blocked")

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        if self._settle_t0 is not None:
            return self._settled(ctx)
        if self._rest_t0 is not None:
            if self._switch_at_rest(ctx):
                ctx.controller.set_twist(self.dir_w * p.speed_m_s, frame="world")
            return PrimitiveStatus.RUNNING
        travel = float((ctx.robot.tool_pose().position - self.p0) @ self.dir_w)
        run.last_travel_m = travel
        if _touching(ctx, p.stop_force_n, p.stop_on_tactile):
            run.last_found = True
            run.contact = ctx.haptic.state.contact
            run.raise_event("contact")
            return self._stop(ctx)
        if p.compliant:
            lag = self._lag_m(ctx)
            if lag > p.block_m:
                self._blocked(ctx, run, lag)
                run.last_found = False
                return self._stop(ctx)
        if travel >= p.max_travel_m:
            run.last_found = False
            run.raise_event("no_contact")
            return self._stop(ctx)
        if ctx.time_s() - self._t0 > 3.0 * p.max_travel_m / p.speed_m_s + 2.0:
            self._stop(ctx)
            if p.compliant:
                ctx.controller.set_mode("position")
            return self.fail(f"moved only {travel * 1e3:.1f} mm of {p.max_travel_m * 1e3:.0f} mm: blocked?")
        return PrimitiveStatus.RUNNING

    def end(self, ctx: SkillContext, run: SkillRun) -> None:
        if self.p.compliant and ctx.controller.mode != "position":
            ctx.controller.set_mode("position")  # halted or stopped by a guard mid-move
        super().end(ctx, run)


class DepartParams(StrictModel):
    model_config = {"title": "depart"}
    distance_m: float = param(0.01, "m", "how far to back off along the pad normal", ge=0.0, le=0.5)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)


#: where the arm does not reach straight back: the departure tilted this far from the pad
#: normal (it still leaves the surface at once: its part along the normal is cos of it)
DEPART_TILTS_DEG = (30.0, 60.0)
#: then straight back with the pad turned this far about its normal (parallel to the face,
#: its corners no nearer it): a pad levelled on a face the arm only just reaches flush may
#: have the wrist's last joint at its limit (bench Panda pose 3: joint 7 at its limit, no
#: departure with the pad as it is followable)
DEPART_TURNS_DEG = (10.0, -10.0, 25.0, -25.0, 45.0, -45.0)
#: then with the pad rocked this far about its long and its short side, backed off so far
#: farther that its corners are no nearer the face than ``distance_m`` (a wrist joint at its
#: limit after levelling: bench iiwa pose 17, joint 5 at its limit, no turn about the normal
#: followable)
DEPART_ROCKS_DEG = (8.0, -8.0, 15.0, -15.0)


def departure(ctx: SkillContext, now: Pose, q: NDArray, distance_m: float,
              followed: bool = True, pad_half_m: tuple[float, float] = (0.03, 0.015)) -> tuple[Pose, float] | None:
    """Where :class:`Depart` backs off to from the pad at ``now`` (the arm at ``q``): the
    pose ``distance_m`` back along the pad's normal, else tilted from the normal by
    :data:`DEPART_TILTS_DEG` (first towards the world origin, where the shipped arms stand,
    then the other ways round), with the tilt (deg), else straight back with the pad turned
    about its normal by :data:`DEPART_TURNS_DEG`, else rocked about its long or short side by
    :data:`DEPART_ROCKS_DEG` and backed off the more (``pad_half_m``: half its length and
    width; tilt 0); the first the arm reaches and, with
    ``followed``, also follows there (:func:`skills.transit.followable`, clear of the
    controller's singular-value threshold on the way); ``None`` when none."""
    sing = float(ctx.controller.singular_value_threshold)
    z = now.R[:, 2]
    u = -now.position - float(-now.position @ z) * z
    u = u / float(np.linalg.norm(u)) if float(np.linalg.norm(u)) > 1e-6 else now.R[:, 0]
    cands = [(0.0, Pose(now.position - distance_m * z, now.quat_xyzw))]
    for tilt in DEPART_TILTS_DEG:
        a = math.radians(tilt)
        for turn in (0.0, 90.0, -90.0, 180.0):
            ut = Rotation.from_rotvec(math.radians(turn) * z).apply(u)
            w = -math.cos(a) * z + math.sin(a) * ut
            cands.append((tilt, Pose(now.position + distance_m * w, now.quat_xyzw)))
    for turn in DEPART_TURNS_DEG:
        R = now.R @ Rotation.from_euler("z", turn, degrees=True).as_matrix()
        cands.append((0.0, Pose(now.position - distance_m * z, Rotation.from_matrix(R).as_quat())))
    for rock in DEPART_ROCKS_DEG:
        for axis, half in (("x", pad_half_m[1]), ("y", pad_half_m[0])):
            R = now.R @ Rotation.from_euler(axis, rock, degrees=True).as_matrix()
            back = distance_m + half * math.sin(math.radians(abs(rock)))
            cands.append((0.0, Pose(now.position - back * z, Rotation.from_matrix(R).as_quat())))
    for tilt, cand in cands:
        try:
            ctx.model.ik(cand, q0=q, restarts=0 if followed else 20)
        except UnreachablePoseError:
            continue
        if not followed or followable(ctx.model, q, now, [cand], min_singular=sing):
            return cand, tilt
    return None


@primitive("depart", DepartParams, kind="movement")
class Depart(_MoveTo):
    """Back off from the object along −z of the pad (its normal) by a distance, from where
    the pad is commanded; where the arm could not follow that command (a joint at its limit
    while pressing: the IK residual above 2 mm), from where the pad is. Where the arm does not
    follow straight back (stretched at the edge of its workspace, pressing outwards; a wrist
    joint at its limit), the departure is tilted from the normal (:func:`departure`), the
    first the arm follows; else the first it reaches at all; else the skill fails with the
    straight target's IK error."""

    tol_m = 1e-3

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        if ctx.controller.ik_residual()[0] > 2e-3:
            ctx.controller.reset()
        now = ctx.controller.commanded_pose
        q = ctx.robot.joint_state().q
        half = (0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1])
        found = (departure(ctx, now, q, self.p.distance_m, pad_half_m=half)
                 or departure(ctx, now, q, self.p.distance_m, followed=False, pad_half_m=half))
        if found is None:
            target = now @ Pose(np.array([0.0, 0.0, -self.p.distance_m]))
            ctx.model.ik(target, q0=q)  # raises the straight target's error
            found = (target, 0.0)
        if found[1] > 0.0:
            run.values["depart_tilted_deg"] = found[1]
        self.begin(ctx, found[0], self.p.speed_m_s, 30.0)


# ------------------------------------------------------------------------- control
class PressParams(StrictModel):
    model_config = {"title": "press_to_force"}
    force_n: float = param(8.0, "N", "normal force to build up", gt=0.0, le=100.0)
    tolerance_n: float = param(0.4, "N", "done within this of the force", gt=0.0)
    settle_s: float = param(0.05, "s", "for this long", ge=0.0)
    gain_m_s_per_n: float = param(0.004, "m/(s N)", "admittance gain along the pad normal", gt=0.0)
    max_speed_m_s: float = param(0.01, "m/s", "speed limit along the normal", gt=0.0, le=0.1)
    max_retreat_speed_m_s: float = param(0.05, "m/s", "speed limit backing off (force above the set force)",
                                         gt=0.0, le=0.2)
    max_travel_m: float = param(0.02, "m", "give up (no contact) after this travel", gt=0.0)
    max_penetration_m: float = param(
        0.0018, "m", "stop pressing after this travel into the contact once the force is at least half "
        "the set force (F/T-only border contacts: 20 N over the pad's stiffest contact, its 12 kN/m foam, "
        "is 1.7 mm)", gt=0.0)
    timeout_s: float = param(3.0, "s", "fail after this long", gt=0.0)
    measure: Literal["magnitude", "normal"] = param(
        "magnitude", description="regulate the F/T force magnitude (safe for oblique contacts) or its normal part")
    max_tangential_ratio: float = param(
        0.75, description="stop ('oblique') when the force along the pad exceeds this share of the force", gt=0.0)


#: Above this share of the force limit a force loop backs off at its full retreat speed.
CEILING_FRACTION = 0.8


def force_limit_n(ctx: SkillContext, run: SkillRun | None) -> float:
    """The force limit in force: the lower of the skill's ``force_limit_n`` and the context's."""
    lim = float(ctx.force_limit_n)
    if run is not None and "force_limit_n" in run.params:
        lim = min(lim, float(run.params["force_limit_n"]))
    return lim


def force_rate(f_err: float, gain: float, vmax: float, retreat_max: float | None = None,
               force_n: float | None = None, limit_n: float | None = None,
               setpoint_n: float | None = None) -> float:
    """Admittance rate along the pad normal, ``clip(gain · f_err, −retreat_max, vmax)``.

    The loop saturates at ``vmax`` towards the object and at ``retreat_max`` (default
    ``vmax``) away from it: backing off is always safe, so a force overshoot (a contact
    that flips from the pad's border onto its face loads the pad in a few milliseconds) is
    taken out faster than the force is built up. At ``CEILING_FRACTION`` of ``limit_n`` the
    loop backs off at ``retreat_max`` (for a set point below that ceiling; a set point at or
    above it is the caller's error and is left to the skill engine's force-limit guard).
    ``force_n`` is the force the ceiling watches (the F/T magnitude); a loop that regulates
    another measure (the normal part) passes its ``setpoint_n``, else the set point is taken
    as ``f_err + force_n`` — with a large tangential force that would read a set point above
    the ceiling and switch the ceiling off just when it is needed.
    """
    back = vmax if retreat_max is None else max(retreat_max, vmax)
    if force_n is not None and limit_n is not None:
        ceiling = CEILING_FRACTION * limit_n
        sp = f_err + force_n if setpoint_n is None else setpoint_n
        if force_n >= ceiling and sp < ceiling:
            return -back
    return float(np.clip(gain * f_err, -back, vmax))


@primitive("press_to_force", PressParams, kind="control", events=("no_contact", "oblique", "penetration_limit"))
class PressToForce(Primitive):
    """Build up a force along the pad normal with an admittance loop on the F/T sensor.

    ``v_z = clip(gain · (F_set − F), ±v_max)`` in tool axes. When the object pushes the pad
    mostly sideways (its side or corner against an object's corner: the pressing direction
    is blocked) the press stops and raises ``oblique``. The loop backs off faster than it
    presses (``max_retreat_speed_m_s``; at 0.8 × the force limit at once), and it stops
    pressing ``max_penetration_m`` into a border contact in F/T-only mode (``sensors: fts``;
    the tactile sensor sees nothing) once half the set force is reached (``penetration_limit``):
    every contact there is the pad's border pressed on the object, and pressing it deeper
    only rocks the pad further on its foam.
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        self._t0 = ctx.time_s()
        self._ok_since: float | None = None
        self._oblique_since: float | None = None
        self.p0 = ctx.robot.tool_pose().position.copy()
        self.z = ctx.robot.tool_pose().R[:, 2]

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        t = ctx.time_s()
        fv = ctx.haptic.state.kinesthetic.contact_wrench.force
        fmag = float(np.linalg.norm(fv))
        tangential = float(np.hypot(fv[0], fv[1]))
        f = fmag if p.measure == "magnitude" else _normal_force_n(ctx)
        err = p.force_n - f
        v = force_rate(err, p.gain_m_s_per_n, p.max_speed_m_s, p.max_retreat_speed_m_s, fmag,
                       force_limit_n(ctx, run), p.force_n)
        travel = float((ctx.robot.tool_pose().position - self.p0) @ self.z)
        # the cap guards the border contacts of F/T-only tracking (every contact there is the
        # pad's border pressed on the object, again and again); an imprint inside the pad is
        # already on its face
        border = ctx.haptic.sensors == "fts" and not ctx.haptic.state.tactile.in_contact
        capped = border and travel >= p.max_penetration_m and f >= 0.5 * p.force_n and v > 0.0
        # 'oblique' is about pressing into a blocked direction: not checked once the press
        # holds at its penetration cap (a border contact is pushed partly sideways)
        if not capped and fmag > 1.0 and tangential > max(2.0, p.max_tangential_ratio * fmag):
            self._oblique_since = t if self._oblique_since is None else self._oblique_since
            if t - self._oblique_since >= 0.01:
                ctx.controller.hold()
                run.raise_event("oblique")
                return PrimitiveStatus.DONE
        else:
            self._oblique_since = None
        if capped:
            v = 0.0  # deep enough: hold here rather than press on
        ctx.controller.set_twist([0.0, 0.0, v], frame="tool")
        if capped or abs(err) <= p.tolerance_n:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= p.settle_s:
                ctx.controller.hold()
                if capped:
                    run.raise_event("penetration_limit")
                return PrimitiveStatus.DONE
        else:
            self._ok_since = None
        if travel > p.max_travel_m and f < 0.5 * p.force_n:
            ctx.controller.hold()
            run.last_found = False
            run.raise_event("no_contact")
            return PrimitiveStatus.DONE
        if t - self._t0 > p.timeout_s:
            ctx.controller.hold()
            return self.fail(f"force {f:.1f} N after {p.timeout_s:.1f} s, wanted {p.force_n:.1f} N")
        return PrimitiveStatus.RUNNING


class HoldParams(StrictModel):
    model_config = {"title": "hold"}
    duration_s: float = param(0.1, "s", "hold the pose this long", ge=0.0, le=600.0)


@primitive("hold", HoldParams, kind="control")
class Hold(Primitive):
    """Hold the current pose for a while."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        ctx.controller.hold()
        self._t0 = ctx.time_s()

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        return PrimitiveStatus.DONE if ctx.time_s() - self._t0 >= self.p.duration_s else PrimitiveStatus.RUNNING


class ZeroForceAlignParams(StrictModel):
    model_config = {"title": "zero_force_align"}
    force_n: float = param(6.0, "N", "normal force held while aligning", gt=0.0, le=100.0)
    max_time_s: float = param(5.0, "s", "stop trying after this long", gt=0.0)
    torque_tol_nm: float = param(0.01, "N m", "aligned when |m_x|, |m_y| about the pad centre are below", gt=0.0)
    settle_s: float = param(0.1, "s", "aligned for this long", ge=0.0)
    gain_rad_s_per_m: float = param(8.0, "rad/(s m)", "rotation rate per metre of centre-of-pressure offset", gt=0.0)
    max_rate_deg_s: float = param(15.0, "deg/s", "rotation speed limit", gt=0.0)
    axes: list[Literal["x", "y"]] = param(["x", "y"], description="pad axes to rotate about")
    force_gain_m_s_per_n: float = param(0.004, "m/(s N)", "admittance gain along the normal", gt=0.0)
    max_speed_m_s: float = param(0.01, "m/s", "speed limit along the normal", gt=0.0)


#: zero_force_align stops where its force loop has lost the arm: the force above
#: ALIGN_BLOCKED_FORCE times the set force while the arm does not follow its command (the
#: IK's residual above ALIGN_FOLLOW_M (m) or ALIGN_FOLLOW_RAD, or the Jacobian's smallest
#: singular value below the controller's threshold: a joint at its limit or a singularity on
#: the way to level). Pressing on through such an arm drove the pad, held at 3 N, into the
#: face at 18 N within 0.12 s (the safety monitor's trip); a lag alone is no reason (an iiwa
#: passing its wrist singularity while levelling lagged 1.6 mm at 4.7 N and went on to a good
#: edge). It holds (braking), not re-synchronising the command with the arm: that is a step
#: of the position servo's command, a joint-torque step (the Panda's joint 5 at its 12 N·m)
ALIGN_FOLLOW_M, ALIGN_FOLLOW_RAD = 5e-4, math.radians(0.5)
ALIGN_BLOCKED_FORCE = 2.0


@primitive("zero_force_align", ZeroForceAlignParams, kind="control",
           events=("aligned", "not_aligned", "align_blocked"))
class ZeroForceAlign(Primitive):
    """Rotate the pad, pressing at a force, until the F/T torques about its centre vanish.

    Zero-force (zero-torque) control: the centre of pressure (x, y) measured by the F/T sensor
    drives the rotation ``ω_y = k·x``, ``ω_x = −k·y`` that lifts the pressed side, so the pad
    settles flush on a surface (or level along an edge with ``axes: [y]``). Where the force
    loop has lost the arm (:data:`ALIGN_BLOCKED_FORCE`: the force twice the set force while
    the arm does not follow its command) it holds and raises ``not_aligned`` and
    ``align_blocked`` (``values.align_blocked``: when, the force, the residual, σ, the turn
    it was making, where).
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        self._t0 = ctx.time_s()
        self._ok_since: float | None = None

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        t = ctx.time_s()
        s = ctx.haptic.state
        f = s.normal_force_n
        c = ctx.controller
        res_m, res_rad = c.ik_residual()
        if c.mode == "position" and f > ALIGN_BLOCKED_FORCE * p.force_n:
            lost = res_m > ALIGN_FOLLOW_M or res_rad > ALIGN_FOLLOW_RAD or \
                c.singular_value < c.singular_value_threshold
        else:
            lost = False
        if lost:
            turning = c.commanded_twist[3:]  # read before hold() brakes it
            c.hold()
            run.values["align_blocked"] = {
                "t_s": round(t, 3), "force_n": round(float(f), 2), "ik_residual_mm": round(res_m * 1e3, 2),
                "ik_residual_deg": round(math.degrees(res_rad), 2), "singular_value": round(float(c.singular_value), 4),
                "turning": [round(float(v), 4) for v in turning],
                "position": [round(float(v), 4) for v in ctx.robot.tool_pose().position]}
            run.raise_event("not_aligned")
            run.raise_event("align_blocked")
            return PrimitiveStatus.DONE
        v = force_rate(p.force_n - f, p.force_gain_m_s_per_n, p.max_speed_m_s, 5.0 * p.max_speed_m_s,
                       s.kinesthetic.force_n, force_limit_n(ctx, run), p.force_n)
        w = np.zeros(3)
        m = s.kinesthetic.contact_wrench.torque
        cop = s.kinesthetic.cop_m
        if s.kinesthetic.in_contact and cop is not None and f > 0.3 * p.force_n:
            lim = math.radians(p.max_rate_deg_s)
            if "y" in p.axes:
                w[1] = float(np.clip(p.gain_rad_s_per_m * cop[0], -lim, lim))
            if "x" in p.axes:
                w[0] = float(np.clip(-p.gain_rad_s_per_m * cop[1], -lim, lim))
        ctx.controller.set_twist([0.0, 0.0, v], w, frame="tool")
        ok = abs(p.force_n - f) < 0.25 * p.force_n and all(
            abs(float(m[i])) < p.torque_tol_nm for i, a in ((0, "x"), (1, "y")) if a in p.axes)
        if ok:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= p.settle_s:
                ctx.controller.hold()
                run.raise_event("aligned")
                return PrimitiveStatus.DONE
        else:
            self._ok_since = None
        if t - self._t0 >= p.max_time_s:
            ctx.controller.hold()
            run.raise_event("not_aligned")
            return PrimitiveStatus.DONE
        return PrimitiveStatus.RUNNING


class RotateAboutContactParams(StrictModel):
    model_config = {"title": "rotate_about_contact"}
    angle_deg: float = param(..., "deg", "rotation angle", ge=-180, le=180)
    axis_tool: Direction = param((0.0, 1.0, 0.0), description="rotation axis in tool axes")
    axis_world: Direction | None = param(None, description="rotation axis in world axes (overrides axis_tool)")
    about: Literal["contact", "corner", "tool"] = param(
        "contact", description="axis through the last contact, the last corner found, or the pad centre")
    angular_speed_deg_s: float = param(20.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


@primitive("rotate_about_contact", RotateAboutContactParams, kind="control")
class RotateAboutContact(_MoveTo):
    """Rotate the pad about an axis through the last contact point, the last corner found
    (turning round an object's corner) or the pad centre."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        axis_w = unit(p.axis_world, "axis_world") if p.axis_world is not None else now.R @ unit(p.axis_tool, "axis_tool")
        if p.about == "corner" and run.outputs.corners:
            c = np.asarray(run.outputs.corners[-1], dtype=float)
        elif p.about == "contact" and run.contact is not None:
            c = run.contact.position_w
        elif p.about == "contact" and run.edge_contacts:
            c = run.edge_contacts[-1].position_w
        else:
            c = now.position
        dR = Rotation.from_rotvec(axis_w * math.radians(p.angle_deg))
        pos = c + dR.apply(now.position - c)
        target = Pose(pos, (dR * now.rotation).as_quat())
        self.begin(ctx, target, 0.05, p.angular_speed_deg_s)


class SetSensorsParams(StrictModel):
    model_config = {"title": "set_sensors"}
    mode: Literal["combined", "ts", "fts"] = param("combined", description="haptic mode for the rest of the skill")


@primitive("set_sensors", SetSensorsParams, kind="control")
class SetSensors(Primitive):
    """Choose which sensors make contacts (seed 003, 4.2.2): both, tactile only, F/T only;
    the skill restores the mode it found when it ends."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        ctx.haptic.sensors = self.p.mode
        ctx.haptic.update()
        return PrimitiveStatus.DONE


# ------------------------------------------------------------------------- domain
class RecordContactParams(StrictModel):
    model_config = {"title": "record_contact"}
    settle_frames: int = param(2, description="fresh tactile frames to wait for before reading", ge=0, le=100)
    edge: bool = param(True, description="use the contact for the edge estimate and alignment scores")
    require: Literal["any", "ts", "fts"] = param("any", description="only this kind counts as a contact")
    border_bound: bool = param(True, description="a TS imprint cut off by a long side of the taxel array is kept as a bound (wider sigma, features.border_bound)")
    evidence: bool = param(False, description="only edge evidence counts for the edge (edge_evidence): a face contact is kept as a contact but raises 'face_contact' instead of joining the edge estimate")


#: the edge_evidence of a contact that is no edge point
FACE = "face"
#: a tactile line imprint this far from the pad's long axis runs across the pad: a pitched pad's end on a face
_ACROSS_RAD = math.radians(45.0)


def edge_evidence(c: Contact) -> str:
    """What a contact says about an edge under the pad, from its own sensor data only.

    - ``"bound"``: a TS imprint cut off by the taxel array's long side (``border_bound``):
      the edge lies at or beyond the outermost row;
    - ``"border"``: an FTS-contact (the tactile sensor blind: the object touches the pad's
      border, as a pad pitched across an edge does);
    - ``"face"``: a flush face (TS ``surface``), a pressed surface bounded by an edge (the
      pad lies on a face beside the edge: its centre of pressure is on the face, not on the
      edge), or a line running across the pad (more than 45° off its long axis: the end of
      a pad pitched on a face);
    - ``"edge"``: a line imprint along the pad, a point (a pitched pad's end on the edge) or
      a corner of lines: edge evidence.
    """
    if c.features.get("border_bound"):
        return "bound"
    if c.kind is ContactKind.FTS:
        return "border"
    t = c.features.get("tactile") or {}
    typ = t.get("contact_type")
    if typ == "surface":
        return FACE
    if typ in ("edge", "corner") and t.get("edge_surface_normal"):
        return FACE
    e = t.get("edge_direction")
    if typ == "edge" and e and abs(float(e[0])) < math.cos(_ACROSS_RAD):
        return FACE
    return "edge"


@primitive("record_contact", RecordContactParams, kind="domain",
           events=("recorded", "not_localised", "border_bound", "face_contact"))
class RecordContact(Primitive):
    """Take the fused contact now (TS, else FTS) and keep it: outputs, estimate, scores.

    Raises ``recorded``, or ``not_localised`` when the sensors give no contact (of the
    required kind) to record. A TS-contact whose imprint is cut off by a long side of the
    taxel array (:func:`~explore.haptic.tactile.truncated_side`: its centre of pressure is
    clamped onto the outermost row, the object touches there or beyond) is kept as a bound
    (:func:`~explore.haptic.fusion.as_border_bound`) and also raises ``border_bound``.
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        self._seq0 = ctx.robot.raw_tactile().sequence
        self._t0 = ctx.time_s()

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        frames = ctx.robot.raw_tactile().sequence - self._seq0
        if frames < self.p.settle_frames and ctx.time_s() - self._t0 < 0.2:
            return PrimitiveStatus.RUNNING
        s = ctx.haptic.state
        c = s.contact
        if c is not None and self.p.require != "any" and c.kind.value.lower() != self.p.require:
            c = None
        if c is None:
            run.raise_event("not_localised")
            return PrimitiveStatus.DONE
        c.features["skill"] = run.name   # which skill took it (result.json, benches)
        run.last_tactile = s.tactile
        run.last_tool_pose = s.tool_pose
        if run.approach_w is None:
            run.approach_w = s.tool_pose.R[:, 2].copy()
        bound = None
        if self.p.border_bound and c.kind is ContactKind.TS and isinstance(s.tactile, TactileFeatures):
            spec = ctx.robot.tactile_spec
            bound = truncated_side(s.tactile, spec)
            if bound is not None:
                c = as_border_bound(c, bound, 0.5 * spec.pad_size_m[1], spec.pitch_m)
        if self.p.edge and self.p.evidence and edge_evidence(c) == FACE:
            c.features["evidence"] = FACE
            run.add_contact(ctx, c, False)
            run.values["face_contacts"] = int(run.values.get("face_contacts", 0)) + 1
            run.raise_event("recorded")
            run.raise_event("face_contact")
            return PrimitiveStatus.DONE
        run.add_contact(ctx, c, self.p.edge)
        run.raise_event("recorded")
        if bound is not None:
            run.raise_event("border_bound")
        return PrimitiveStatus.DONE


class DetectCornerParams(StrictModel):
    model_config = {"title": "detect_corner"}
    min_columns: int = param(3, description="the imprint must cover at least this many taxel columns", ge=1)
    margin_taxels: float = param(1.0, description="its end must lie this far inside the leading side", ge=0.0)
    zmp_tol_m: float = param(0.0025, "m", "|CoP − CoC| along x below this (pressure even along the imprint)", ge=0.0)
    min_contacts: int = param(2, description="only once this many edge contacts were recorded", ge=0)
    max_angle_deg: float = param(10.0, "deg", "the imprint must run within this of the pad's long axis", gt=0.0,
                                 le=90.0)


#: the largest load, over a covered column's, that the leading column may carry where the
#: imprint ends on the pad (tactile_corner)
LEADING_RESIDUAL = 0.25


def tactile_corner(features: TactileFeatures, pose: Pose, spec: Any, lead_sign: float,
                   min_columns: int, margin_taxels: float, zmp_tol_m: float,
                   max_angle_rad: float = math.radians(10.0)) -> np.ndarray | None:
    """World point where a line imprint along the pad's x axis ends on the pad (the edge's
    end, a corner of the object), or ``None``: the imprint must run within ``max_angle_rad``
    of the x axis (a line crossing the pad obliquely leaves it through a long side, which is
    not an end), start at the trailing side, stop ``margin_taxels`` before the leading side
    with the leading column unloaded (at most ``LEADING_RESIDUAL`` of a covered column's
    load), span ``min_columns`` and press evenly (``|ZMP_x| ≤ zmp_tol_m``: a pad pitched
    against the edge presses unevenly)."""
    if not features.in_contact or features.pressure_pa is None:
        return None
    # a point imprint is no end: a pad still pitched against the edge touches it only at its
    # low end (a short, round imprint), however far the edge runs on
    if features.contact_type not in (ContactType.EDGE, ContactType.CORNER):
        return None
    theta = math.remainder(float(features.theta_rad), math.pi)  # a line's direction, mod 180 deg
    if features.contact_type is ContactType.EDGE and abs(theta) > max_angle_rad:
        return None
    end = imprint_end(features.pressure_pa, spec, lead_sign, float(features.cop_m[1]))
    if end is None or not end.reaches_trailing or end.reaches_leading or end.columns < min_columns:
        return None
    # an end is a drop to the foam's spread: a column past it carries at most Φ(-½ pitch / σ)
    # of a covered column's load (13 % at the WTS's 3.4 mm pitch, σ 1.5 mm). A line whose load
    # only tapers towards the leading side (the pad pressing its trailing half harder) still
    # presses the leading column: it runs on beyond the pad
    if end.leading_frac > LEADING_RESIDUAL:
        return None
    active_len = spec.cols * spec.pitch_m
    if end.length_m > active_len - margin_taxels * spec.pitch_m:
        return None
    if abs(float(features.zmp[0])) > zmp_tol_m:
        return None
    # where the imprint's line is at its end: within a pitch of a long side of the array, the
    # line leaves the array there (the pad is not yet aligned), which ends the imprint too
    cop_x, cop_y = float(features.cop_m[0]), float(features.cop_m[1])
    y_end = cop_y + math.tan(theta) * (end.end_x_m - cop_x)
    if abs(y_end - spec.active_offset_m[1]) > spec.rows * spec.pitch_m / 2.0 - spec.pitch_m:
        return None
    return pose.transform_point(np.array([end.end_x_m, end.y_m, 0.0]))


@primitive("detect_corner", DetectCornerParams, kind="domain", events=("corner",))
class DetectCorner(Primitive):
    """Did the tactile image of the last recorded contact show the edge ending on the pad?

    The travel direction (``run.direction`` along the edge estimate, else +x) says which
    side of the pad leads; a corner adds its point to the outputs and raises ``corner``.
    """

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        run.corner_found = False
        f, pose = run.last_tactile, run.last_tool_pose
        if f is None or pose is None or len(run.edge_contacts) < self.p.min_contacts:
            return PrimitiveStatus.DONE
        if run.contact is None or run.contact.kind is not ContactKind.TS:
            return PrimitiveStatus.DONE
        line = run.edge_line()
        travel = run.direction * (line[1] if line is not None else pose.R[:, 0])
        lead = 1.0 if float(travel @ pose.R[:, 0]) >= 0 else -1.0
        pt = tactile_corner(f, pose, ctx.robot.tactile_spec, lead, self.p.min_columns, self.p.margin_taxels,
                            self.p.zmp_tol_m, math.radians(self.p.max_angle_deg))
        if pt is not None:
            run.corner_found = True
            run.add_corner(ctx, pt, "ts")
            run.raise_event("corner")
        return PrimitiveStatus.DONE


class MarkCornerParams(StrictModel):
    model_config = {"title": "mark_corner"}
    source: str = param("fts", description="what found it (kept with the corner)")
    extend_m: float = param(0.0, "m", "put the end this far beyond the front-most contact", ge=0.0, le=0.1)


@primitive("mark_corner", MarkCornerParams, kind="domain", events=("corner",))
class MarkCorner(Primitive):
    """Take the front-most edge contact (moved ``extend_m`` on along the edge) as the end of
    the edge: an FTS "corner", the next step found nothing within its travel, so the end
    lies between the last contact and one step beyond (``extend_m`` = half a step is the
    unbiased guess)."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if not run.edge_contacts:
            return PrimitiveStatus.DONE
        line = run.edge_line()
        if line is None:
            pt = run.edge_contacts[-1].position_w
        else:
            c, d = line
            travel = run.direction * d
            front = max(run.edge_contacts, key=lambda k: float(k.position_w @ travel))
            pt = c + (float((front.position_w - c) @ d) + run.direction * self.p.extend_m) * d
        run.add_corner(ctx, pt, self.p.source)
        run.raise_event("corner")
        return PrimitiveStatus.DONE


class AlignParams(StrictModel):
    model_config = {"title": "align_to_edge_estimate"}
    estimate: Literal["local", "2point"] = param("local", description="edge estimate to align with")
    window: int = param(0, description="local estimate over the last n contacts (0: all)", ge=0)
    tilt_deg: float = param(0.0, "deg", "pitch the pad so its trailing end touches first (FTS tracking)", ge=0, le=45)
    use_tactile: bool = param(True, description="with one contact, turn in-plane by a tactile edge imprint")
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


def _edge_frame(ctx: SkillContext, run: SkillRun, d: np.ndarray, tilt_deg: float, now: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(rotation, pad point that touches first) for a pad along ``d``, optionally pitched."""
    approach = run.approach_w if run.approach_w is not None else now.R[:, 2]
    R = aligned_rotation(d, approach, now.R[:, 0])
    lead = 1.0 if float((run.direction * d) @ R[:, 0]) >= 0 else -1.0
    point = np.zeros(2)
    if tilt_deg > 0:
        R = tilt_about_y(R, lead * math.radians(tilt_deg))
        point[0] = -lead * (0.5 * run.pad_size_m[0] - 0.002)
    return R, point


@primitive("align_to_edge_estimate", AlignParams, kind="domain", events=("aligned", "no_estimate"))
class AlignToEdgeEstimate(_MoveTo):
    """Turn the pad (about its centre) so its long side lies along the edge estimate.

    With two or more contacts the estimate is the line through them (3-D: it also levels
    the pad along the edge); with one TS contact whose imprint is an edge, the imprint's
    angle turns the pad in its plane; else nothing is done (``no_estimate``).
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        line = run.edge_line(p.window or None, p.estimate)
        d = None
        if line is not None:
            d = line[1]
        elif p.use_tactile and run.last_tactile is not None and run.last_tactile.in_contact \
                and run.last_tactile.contact_type is ContactType.EDGE and run.last_tactile.edge_direction is not None \
                and run.last_tool_pose is not None:
            e = run.last_tactile.edge_direction
            d = run.last_tool_pose.R @ np.array([e[0], e[1], 0.0])
        if d is None and p.tilt_deg == 0:
            self.target = now
            self.skip = True
            run.raise_event("no_estimate")
            return
        self.skip = False
        if d is None:
            d = now.R[:, 0]
        R, _ = _edge_frame(ctx, run, d, p.tilt_deg, now)
        self.begin(ctx, _pose_with(now, None, R), 0.05, p.angular_speed_deg_s)
        run.raise_event("aligned")

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self.skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)


class StepParams(StrictModel):
    model_config = {"title": "step_along_edge"}
    step_m: float = param(0.01, "m", "step along the edge estimate", gt=0.0, le=0.2)
    clearance_m: float = param(0.01, "m", "stand-off from the edge before the next approach", ge=0.0, le=0.1)
    estimate: Literal["local", "2point"] = param("local", description="edge estimate to follow")
    window: int = param(0, description="local estimate over the last n contacts (0: all)", ge=0)
    tilt_deg: float = param(0.0, "deg", "pitch so the trailing end touches first (FTS tracking)", ge=0, le=45)
    lift_m: float = param(0.02, "m", "for moves that turn the pad (> 5 deg), go up this much more first", ge=0.0, le=0.2)
    stall_steps: int = param(3, description="raise 'stalled' when the front has not advanced for this many steps", ge=1)
    bound_margin_m: float = param(0.0, "m", "after a contact cut off by the taxel array's side (a bound), move the pad centre this far beyond that side's old border line", ge=0.0, le=0.05)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


#: rolls (deg) about the edge tried for a step the arm cannot reach as it is (StepAlongEdge)
STEP_ROLLS_DEG = (0.0, 10.0, -10.0, 20.0, -20.0, 30.0, -30.0)


@primitive("step_along_edge", StepParams, kind="domain", events=("stepped", "stalled"))
class StepAlongEdge(_MoveTo):
    """Move the pad, aligned with the edge estimate (the correction), one step beyond the
    front-most contact in the travel direction and ``clearance_m`` off the edge.

    The step is measured from where the pad's first-touching point (its centre; the
    trailing end when pitched by ``tilt_deg``) was at the front-most contact, projected on
    the estimate, so an imprint off the pad's centre does not hold the pad back. Without an
    estimate yet (one contact) the pad just moves ``step_m`` along its own x axis. After
    ``reverse_direction`` the front-most contact is the one at the other end, so the same
    call jumps back there; moves that turn the pad by more than 5° go up by ``lift_m``
    first (the pad's ends swing when its pitch flips). Raises ``stalled`` when the front has not advanced by a
    quarter step for ``stall_steps`` steps.

    When the last edge contact is a bound (``border_bound``: its imprint was cut off by the
    long side ±y of the taxel array, so the edge lies at or beyond the outermost row), the
    correction moves the pad sideways by at least the full distance to that side: the new
    pad centre lies on (or ``bound_margin_m`` beyond) the line of the old pad's border on
    that side. An edge under the outermost row or the blind border then comes to lie inside
    the array (between the centre and the second row on the other side) and the next
    contact locates it; an edge further out gives another bound and another such move. The
    edge estimate (:meth:`SkillRun.edge_line`) drops bounds once contacts locate the edge.
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        if not run.edge_contacts:
            raise SkillRuntimeError("step_along_edge needs a recorded contact first (record_contact)")
        line = run.edge_line(p.window or None, p.estimate)
        if line is None:
            x = now.R[:, 0]
            if run.edge_axis_w is None:
                run.edge_axis_w = x.copy()
            sign = 1.0 if float(x @ run.edge_axis_w) >= 0 else -1.0
            target = now @ Pose(np.array([run.direction * sign * p.step_m, 0.0, 0.0]))
            shift = self._bound_shift(run, target.R, target.position)
            if shift is not None:
                target = Pose(target.position + shift, target.quat_xyzw)
            self._go(ctx, [target])
            run.raise_event("stepped")
            return
        c, d = line
        travel = run.direction * d
        R, point = _edge_frame(ctx, run, d, p.tilt_deg, now)
        pad_pt = np.array([point[0], point[1], 0.0])

        def ahead(k: Contact) -> float:
            return float(k.tool_pose.transform_point(pad_pt) @ travel) if p.tilt_deg == 0 else float(k.position_w @ travel)

        front = max(run.edge_contacts, key=ahead)
        ref = front.tool_pose.transform_point(pad_pt) if p.tilt_deg == 0 else front.position_w
        anchor = c + float((ref - c) @ d) * d
        q = anchor + p.step_m * travel
        if p.tilt_deg == 0:
            shift = self._bound_shift(run, R, q)
            if shift is not None:
                q = q + shift
        target = self._reachable(ctx, run, R, point, q, d)
        # progress check: the front along the travel direction, per step, in this direction
        hist = run.scratch.setdefault("front_history", [])
        if hist and hist[-1][0] != run.direction:
            hist.clear()
        hist.append((run.direction, ref))
        if len(hist) > p.stall_steps and float((ref - hist[-1 - p.stall_steps][1]) @ travel) < 0.25 * p.step_m:
            run.raise_event("stalled")
        turn = now.distance_to(target)[1] > math.radians(5.0)
        # the plane through the edge facing the pad (its normal across the edge, between the
        # faces' normals) has a convex object behind it: a way the arm cannot follow goes
        # over it in joint space (go_through); the links keep off the contacts' box
        out = -target.R[:, 2] + float(target.R[:, 2] @ d) * d
        pts = np.array([k.position_w for k in run.edge_contacts])
        way = dict(surface=(c, out / float(np.linalg.norm(out))),
                   box=(pts.min(axis=0) - 0.03, pts.max(axis=0) + 0.03), run=run)
        if turn and p.lift_m > 0:
            up = now @ Pose(np.array([0.0, 0.0, -p.lift_m]))
            over = target @ Pose(np.array([0.0, 0.0, -p.lift_m]))
            self._go(ctx, [up, over, target], **way)
        else:
            self._go(ctx, [target], **way)
        run.raise_event("stepped")

    def _reachable(self, ctx: SkillContext, run: SkillRun, R: np.ndarray, point: np.ndarray,
                   q: np.ndarray, d: np.ndarray) -> Pose:
        """The step's pad pose, or where the arm cannot reach it (an edge running out of the
        arm's reach), the same pose rolled about the edge by ``STEP_ROLLS_DEG``: the pad
        still lies along the edge and only the edge line touches it (a box edge's faces are
        90° apart, the pad lies ``across_deg`` over it), approached from a little to one
        side. A roll that reaches is kept for the next steps (the approach turns with it);
        none: the arm's reach ends the edge here (``UnreachablePoseError``, as before)."""
        from scipy.spatial.transform import Rotation

        q_now = ctx.robot.joint_state().q
        first: UnreachablePoseError | None = None
        for roll in STEP_ROLLS_DEG:
            Rr = Rotation.from_rotvec(math.radians(roll) * d).as_matrix() @ R if roll else R
            cand = pad_pose_touching(Rr, point, q, self.p.clearance_m)
            try:
                ctx.model.ik(cand, q0=q_now)
            except UnreachablePoseError as exc:
                first = first or exc
                continue
            if roll:
                run.approach_w = Rr[:, 2].copy()
                run.values.setdefault("step_rolls_deg", []).append(roll)
            return cand
        assert first is not None
        raise UnreachablePoseError(f"{first} (also rolled {list(STEP_ROLLS_DEG[1:])} deg about the edge)")

    def _bound_shift(self, run: SkillRun, R: np.ndarray, centre: np.ndarray) -> np.ndarray | None:
        """World shift, along the new pad's y axis ``R[:, 1]``, that puts the pad centre
        ``centre`` on (or ``bound_margin_m`` beyond) the old pad's border line on the side a
        bound contact was cut off at; ``None`` when the last edge contact is no bound or the
        centre is there already."""
        last = run.edge_contacts[-1]
        side = last.features.get("border_bound")
        if side not in ("+y", "-y"):
            return None
        s = 1.0 if side == "+y" else -1.0
        old = last.tool_pose
        border = old.transform_point(np.array([float(last.position_pad_m[0]),
                                               s * (0.5 * run.pad_size_m[1] + self.p.bound_margin_m), 0.0]))
        u = np.asarray(R, dtype=float)[:, 1]
        if float(u @ (s * old.R[:, 1])) < 0:
            u = -u
        short = float((border - np.asarray(centre, dtype=float)) @ u)
        if short <= 0:
            return None
        run.values["bound_shifts"] = int(run.values.get("bound_shifts", 0)) + 1
        return short * u

    def _go(self, ctx: SkillContext, poses: list[Pose], **near: Any) -> None:
        self.go_through(ctx, poses, self.p.speed_m_s, self.p.angular_speed_deg_s, **near)


class ReverseParams(StrictModel):
    model_config = {"title": "reverse_direction"}


@primitive("reverse_direction", ReverseParams, kind="domain", events=("reversed",))
class ReverseDirection(Primitive):
    """Turn the travel direction along the edge round (after the first corner)."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        run.direction = -run.direction
        run.raise_event("reversed")
        return PrimitiveStatus.DONE


class FitEdgeParams(StrictModel):
    model_config = {"title": "fit_edge"}
    min_contacts: int = param(2, description="fewer located edge contacts (edge_evidence edge or border): no edge", ge=2)
    use_corners: bool = param(True, description="extend the segment to the corners found")
    max_rms_m: float = param(0.005, "m", "the located edge contacts must lie on one line within this (rms; a curve: each within this of the chord of its neighbours): else the skill fails", gt=0.0, le=0.1)
    model: Literal["line", "curve"] = param("line", description="a straight edge, or a curved one (a bent bar): then the contacts in travel order are published as its points")


def _chord_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Distance of ``p`` from the segment ``a``-``b``'s line (``|p - a|`` when they coincide)."""
    u = b - a
    n = float(np.linalg.norm(u))
    if n < 1e-9:
        return float(np.linalg.norm(p - a))
    u = u / n
    w = p - a
    return float(np.linalg.norm(w - float(w @ u) * u))


def _travel_order(P: np.ndarray) -> np.ndarray:
    """Indices of points along a curve: from one end (the point farthest from the centroid),
    each next the nearest not yet taken."""
    left = list(range(len(P)))
    cur = int(np.argmax(np.linalg.norm(P - P.mean(axis=0), axis=1)))
    order = [cur]
    left.remove(cur)
    while left:
        cur = min(left, key=lambda j: float(np.linalg.norm(P[j] - P[order[-1]])))
        order.append(cur)
        left.remove(cur)
    return np.array(order, dtype=int)


#: a contact this far (m) past a corner the tactile image saw lies beyond the edge's end
BEYOND_CORNER_M = 0.003


def _fit_contacts(run: SkillRun, located: list[Contact]) -> tuple[np.ndarray, np.ndarray] | None:
    """:func:`weighted_line` through ``located``, its direction along the run's edge axis."""
    line = weighted_line(located)
    if line is None:
        return None
    c, d = line
    if run.edge_axis_w is not None and float(d @ run.edge_axis_w) < 0:
        d = -d
    return c, d


def _beyond_tactile_corners(run: SkillRun, c: np.ndarray, d: np.ndarray, located: list[Contact]) -> list[int]:
    """Indices of ``located`` that project more than ``BEYOND_CORNER_M`` past a corner the
    tactile sensor saw (``corner_sources`` ``ts``) on the line ``c + t d``, on that corner's
    side of the contacts' median."""
    sources = list(run.values.get("corner_sources", []))
    ts = [np.asarray(k, float) for k, src in zip(run.outputs.corners, sources) if src == "ts"]
    if not ts or not located:
        return []
    t = np.array([float((np.asarray(k.position_w) - c) @ d) for k in located])
    mid = float(np.median(t))
    lo, hi = -np.inf, np.inf
    for k in ts:
        tc = float((k - c) @ d)
        if tc >= mid:
            hi = min(hi, tc)
        else:
            lo = max(lo, tc)
    return [i for i, ti in enumerate(t) if ti > hi + BEYOND_CORNER_M or ti < lo - BEYOND_CORNER_M]


@primitive("fit_edge", FitEdgeParams, kind="domain", events=("edge", "no_edge"))
class FitEdge(Primitive):
    """Fit the line through the edge contacts (weighted by 1/σ²) and publish the segment
    between the extreme contacts (or the corners) projected onto it."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        cs = run.edge_contacts
        ev = [edge_evidence(k) for k in cs]
        faces = sum(1 for k in run.outputs.contacts if k.features.get("evidence") == FACE) \
            + sum(1 for e in ev if e == FACE)
        located = [k for k, e in zip(cs, ev) if e in ("edge", "border")]
        n_beyond = 0
        while True:
            # the second pass: without the contacts past a corner the tactile image saw (the
            # edge ends there; at a box's corner the pad's border presses the next edge:
            # FTS-contacts in line with this one within millimetres)
            where = f" between the tactile corners ({n_beyond} lay beyond them)" if n_beyond else ""
            if len(located) < p.min_contacts:
                run.raise_event("no_edge")
                return self.fail(f"{len(located)} of {len(run.outputs.contacts)} contacts are edge evidence{where} "
                                 f"({faces} face contacts, {ev.count('bound')} bounds): too few for an edge")
            line = _fit_contacts(run, located)
            if line is None:
                run.raise_event("no_edge")
                return self.fail(f"the edge contacts{where} lie on one point: no direction")
            c, d = line
            beyond = _beyond_tactile_corners(run, c, d, located) if p.use_corners and p.model == "line" \
                and not n_beyond else []
            if not beyond:
                break
            located = [k for i, k in enumerate(located) if i not in beyond]
            n_beyond = len(beyond)
            run.values["beyond_corner_contacts"] = n_beyond
        P = np.array([k.position_w for k in located])
        dev = (P - c) - np.outer((P - c) @ d, d)
        rms = float(np.sqrt(np.mean(np.sum(dev * dev, axis=1))))
        curve_dev = None
        if p.model == "curve":
            order = np.argsort(P @ d) if len(located) < 3 else _travel_order(P)
            Q = P[order]
            devs = [_chord_distance(Q[i], Q[i - 2], Q[i + 2]) for i in range(2, len(Q) - 2)]
            curve_dev = float(np.sqrt(np.mean(np.square(devs)))) if devs else 0.0
            if curve_dev > p.max_rms_m:
                run.raise_event("no_edge")
                return self.fail(f"the {len(located)} edge contacts do not lie on one smooth curve: rms "
                                 f"{curve_dev * 1e3:.1f} mm from their neighbours' chords > {p.max_rms_m * 1e3:.1f} mm")
        elif rms > p.max_rms_m:
            run.raise_event("no_edge")
            return self.fail(f"the {len(located)} edge contacts do not lie on one line: rms {rms * 1e3:.1f} mm "
                             f"> {p.max_rms_m * 1e3:.1f} mm")
        pts = [k.position_w for k in located]
        if p.use_corners and run.outputs.corners:
            pts = pts + [np.asarray(k) for k in run.outputs.corners]
        a, b = segment_on_line(c, d, pts)
        if curve_dev is not None and len(P) >= 3:  # a curve's ends are its end contacts, not a chord's
            Q = P[_travel_order(P)]
            a, b = (Q[0], Q[-1]) if float((Q[-1] - Q[0]) @ d) >= 0 else (Q[-1], Q[0])
        kinds = {"TS": sum(1 for k in located if k.kind is ContactKind.TS),
                 "FTS": sum(1 for k in located if k.kind is ContactKind.FTS)}
        types: dict[str, int] = {}
        for k in located:
            t = (k.features.get("tactile") or {}).get("contact_type", "border") if k.kind is ContactKind.TS else "border"
            types[t] = types.get(t, 0) + 1
        evidence = {"contacts": kinds, "types": types, "bounds": ev.count("bound"), "face_contacts": faces,
                    "beyond_corners": int(run.values.get("beyond_corner_contacts", 0)),
                    "rms_m": rms, "max_rms_m": p.max_rms_m,
                    "corner_sources": list(run.values.get("corner_sources", []))}
        edge = {"start": a.tolist(), "end": b.tolist(), "direction": d.tolist(),
                "length_m": float(np.linalg.norm(b - a)), "n_contacts": len(located),
                "rms_m": rms, "corners": len(run.outputs.corners), "source": run.name, "evidence": evidence}
        if curve_dev is not None:
            evidence["curve_rms_m"] = curve_dev
            edge["model"] = "curve"
            edge["points"] = [k.tolist() for k in P[_travel_order(P)]] if len(P) >= 3 else P.tolist()
            pts_c = np.asarray(edge["points"])
            edge["length_m"] = float(np.sum(np.linalg.norm(np.diff(pts_c, axis=0), axis=1)))  # along the curve
        run.outputs.edges.append(edge)
        ctx.estimate.edges.append(edge)
        run.values["edge_length_m"] = edge["length_m"]
        run.raise_event("edge")
        return PrimitiveStatus.DONE


class ClassifyRegionParams(StrictModel):
    model_config = {"title": "classify_region"}
    plane_offset_m: float = param(0.0, "m", "travel of the last guarded move before it reached the region's plane", ge=0.0)
    cavity_travel_m: float = param(0.02, "m", "contact deeper than this past the plane: a cavity", gt=0.0)
    point: Vec3 | None = param(None, "m", "the probed point (kept with the result)")


@primitive("classify_region", ClassifyRegionParams, kind="domain", events=("surface", "hole", "cavity"))
class ClassifyRegion(Primitive):
    """Seed 002: contact within ``cavity_travel_m`` past the region's plane → surface; deeper
    → cavity; the full travel without contact → hole."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        depth = run.last_travel_m - self.p.plane_offset_m
        if not run.last_found:
            cls = "hole"
        elif depth > self.p.cavity_travel_m:
            cls = "cavity"
        else:
            cls = "surface"
        rec = {"class": cls, "depth_m": float(depth) if run.last_found else None,
               "point": list(self.p.point) if self.p.point is not None else None}
        run.values.setdefault("regions", []).append(rec)
        ctx.estimate.values.setdefault("regions", []).append(dict(rec))
        run.raise_event(cls)
        return PrimitiveStatus.DONE


# the find_edge skill's primitives register themselves on import (they build on the above)
import skills.edge_search  # noqa: E402,F401  (after every name it imports from this module)
