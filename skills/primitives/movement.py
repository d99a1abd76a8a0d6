"""Movement primitives: they move the pad in the tool or world frame.

move_relative, move_to, move_above, save_pose, guarded_move (a move that stops at contact,
blocked sides and all) and depart (back off a surface, tilted or turned where the arm
cannot follow the straight way).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError, did_you_mean
from explore.types import Pose
from skills.base import SkillContext
from skills.expr import SkillRuntimeError
from skills.geometry import tilt_about_y, unit
from skills.primitives.registry import (
    Direction,
    Primitive,
    PrimitiveStatus,
    SkillRun,
    Vec3,
    _hold_to_rest,
    _joints_still,
    _MoveTo,
    _pose_with,
    _touching,
    param,
    primitive,
)
from skills.transit import followable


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
        assert self._settle_t0 is not None  # set by _stop: tick calls this only while settling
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
