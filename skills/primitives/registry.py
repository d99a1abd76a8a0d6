"""The primitive registry and what every primitive builds on.

The :func:`primitive` decorator and its lookup (:func:`get_primitive`, :data:`PRIMITIVES`,
:func:`primitive_schema` for ``explore skills show``), the base :class:`Primitive` and the
pose moves' shared :class:`_MoveTo`, the run state :class:`SkillRun` with
:func:`contact_view`, and the helpers the primitives of every kind share (parameter fields
with units, force and contact readings, waiting for the arm at rest). The primitives
themselves are in :mod:`skills.primitives.movement`, :mod:`~skills.primitives.control` and
:mod:`~skills.primitives.domain`; importing :mod:`skills.primitives` registers them all.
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
from explore.haptic.fusion import AlignmentTracker, Contact, ContactKind
from explore.haptic.tactile import TactileFeatures
from explore.types import Pose
from skills.base import SkillContext, SkillOutputs
from skills.geometry import fit_line
from skills.transit import followable, lifted_way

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
    extra: dict[str, Any] | None = {"unit": unit} if unit else None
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
        c.features["skill"] = self.name  # which skill took it (result.json, benches, touch_skill)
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
        line: tuple[np.ndarray, np.ndarray] | None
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
