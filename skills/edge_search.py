"""Finding an edge from a coarse prior: the domain primitives of the ``find_edge`` skill.

A user knows roughly where an object is (a box in the world, the region) and maybe which way
its edge runs; never the exact edge pose. ``find_edge`` (``skills/library/find_edge.yaml``)
turns that prior into a pad lying across a real edge, ready for the edge skills:

1. ``enter_region``: put the pad before the region, its normal along the approach direction,
   and set the guarded travel that crosses the whole region;
2. touch the object, press, level the pad on the face (zero-force alignment), record;
   ``scan_update`` checks the imprint: a flush face (TS ``surface``) starts the scan, an
   imprint that already shows an edge ends it;
3. ``scan_step``: palpate across the face, in its plane, towards the robot (or across
   ``edge_hint``), until the imprint shows the face's boundary inside the pad (the tactile
   *edge* feature of seed 000: a pressed surface bounded by a straight edge), or the pad
   finds nothing (it is past the border: the step is halved between the last face touch and
   the miss); it fails when the scan leaves the region with the face still under the pad;
4. ``place_across_edge``: turn the pad's long side along the edge and its normal
   ``across_deg`` over it (between the two faces, so only the edge line touches), pitched by
   ``tilt_deg`` for the tracking skill that follows, ``clearance_m`` off the edge.

The edge found (point, direction, the face's normal and the outward direction) is kept in
the skill's outputs as ``edge_prior``; it is a starting point, not an estimate: the edge
skills that follow measure the edge and check their own evidence.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.haptic.fusion import ContactKind
from explore.haptic.tactile import ContactType, TactileFeatures
from explore.types import Pose
from skills.base import SkillContext
from skills.expr import SkillRuntimeError
from skills.geometry import tilt_about_y, unit
from skills.transit import LINK_RADIUS_M, followable, followable_length, lifted_way, plan_transit, pose_path_gap
from skills.primitives import Primitive, PrimitiveStatus, SkillRun, Vec3, _MoveTo, _pose_with, param, primitive

__all__ = ["EnterRegion", "Reconfigure", "RoomAlongEdge", "ScanUpdate", "ScanStep", "PlaceAcrossEdge", "TurnOverEdge", "imprint_edge_w"]

_SCAN = "edge_scan"   # run.scratch key of the scan's state


def _region(run: SkillRun, ctx: SkillContext) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half size) of the region prior; an empty centre is below the pad now."""
    c = run.params.get("region_center") or []
    size = np.abs(np.asarray(run.params.get("region_size") or [0.5, 0.5, 0.5], dtype=float))
    if len(c) == 0:
        pad = ctx.controller.commanded_pose
        approach = unit(run.params.get("approach", (0.0, 0.0, -1.0)), "approach")
        centre = pad.position + approach * (0.5 * float(np.abs(size) @ np.abs(approach)))
    else:
        centre = np.asarray(c, dtype=float).reshape(3)
    return centre, 0.5 * size


def _object_box(run: SkillRun, ctx: SkillContext) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of the box the object is believed to be in: the region's middle
    third (the prior is the object's size × 3) plus 3 cm."""
    centre, half = _region(run, ctx)
    return centre - (half / 3.0 + 0.03), centre + (half / 3.0 + 0.03)


def _strip(f: TactileFeatures) -> bool:
    """A pressed surface bounded by an edge that does not reach the array's side beyond it
    (towards the surface): a face narrower than the pad (a bar's top), not a face's border."""
    esn = f.edge_surface_normal
    if esn is None:
        return False
    sx, sy = float(esn[0]), float(esn[1])
    side = (3 if sy > 0 else 2) if abs(sy) >= abs(sx) else (1 if sx > 0 else 0)
    return not bool(f.sides[side])


def imprint_edge_w(f: TactileFeatures, pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """World (point, direction, outward) of a face's boundary edge seen by the tactile image,
    or ``None``: the imprint must be a pressed surface bounded by an edge (``edge_surface_normal``
    set); ``outward`` is the in-plane unit vector from the surface over the edge."""
    if not f.in_contact or f.contact_type not in (ContactType.EDGE, ContactType.CORNER):
        return None
    esn = getattr(f, "edge_surface_normal", None)
    if esn is None or f.edge_point_m is None or f.edge_direction is None:
        return None
    pt, dr = f.edge_point_m, f.edge_direction
    # the face's border the scan crosses runs along the pad's long side (the scan leads with
    # the short side): of a corner's two edges, or several, take the straight one most along x
    edges = [e for e in f.boundary_edges if e.straight and not e.closed]
    if len(edges) > 1:
        e = max(edges, key=lambda k: (abs(float(k.direction[0])), k.length_m))
        pt, dr, esn = e.point_m, e.direction, e.surface_normal
    R = pose.R
    point = pose.transform_point(np.array([float(pt[0]), float(pt[1]), 0.0]))
    d = R @ np.array([float(dr[0]), float(dr[1]), 0.0])
    out = -(R @ np.array([float(esn[0]), float(esn[1]), 0.0]))
    return point, d / float(np.linalg.norm(d)), out / float(np.linalg.norm(out))


#: how far reconfigure makes room to tilt the pad (about the turn a blocked alignment was
#: making): the first touch levels the pad on a face tilted up to that much from the approach
#: (the bench's box edges tilt 0-35 deg out of the table plane, their faces more seen from an
#: arbitrary yaw)
ALIGN_ROOM_DEG = 40.0


def _tilt_room(ctx: SkillContext, q: NDArray, pose: Pose, turning: NDArray | None = None) -> bool:
    """Whether the arm at ``q`` (the pad at ``pose``) can tilt the pad by
    :data:`ALIGN_ROOM_DEG` either way about its x and y axes through its centre (with
    ``turning``, a world angular velocity: on about that axis only), each way followed by
    the controller (:func:`skills.transit.followable`: no branch switch, no singular value
    below the controller's threshold)."""
    sing = float(ctx.controller.singular_value_threshold)
    if turning is not None and float(np.linalg.norm(turning)) > 1e-6:
        turns = [np.asarray(turning, dtype=float) / float(np.linalg.norm(turning))]
    else:
        turns = [sign * axis for axis in (pose.R[:, 0], pose.R[:, 1]) for sign in (1.0, -1.0)]
    for axis in turns:
        dR = Rotation.from_rotvec(math.radians(ALIGN_ROOM_DEG) * axis)
        tilted = Pose(pose.position, (dR * pose.rotation).as_quat())
        if not followable(ctx.model, q, pose, [tilted], min_singular=sing):
            return False
    return True


#: other configurations of the arm reconfigure draws IK seeds for (besides ik_choices')
RECONFIGURE_SEEDS = 24
#: how far reconfigure lifts the pad off the face for the joint move (m), the first that works
RECONFIGURE_LIFTS_M = (0.04, 0.02)


class ReconfigureParams(StrictModel):
    model_config = {"title": "reconfigure"}
    speed_m_s: float = param(0.03, "m/s", "linear speed limit of the lift and the way back", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)
    joint_speed_rad_s: float = param(0.5, "rad/s", "speed of the fastest joint in the joint move", gt=0.0, le=2.0)
    joint_accel_rad_s2: float = param(1.0, "rad/s^2", "acceleration of the fastest joint", gt=0.0, le=10.0)
    required: bool = param(True, description="where no configuration has room: fail with the reason (true), or stay and raise no_configuration (false)")


@primitive("reconfigure", ReconfigureParams, kind="movement", events=("reconfigured", "no_configuration"))
class Reconfigure(_MoveTo):
    """Another configuration of the arm with the pad where it is (commanded), one with room
    to level the pad (:func:`_tilt_room`), for a zero-force alignment that met a joint limit
    or a singularity (``align_blocked``): the elbow of a redundant arm (the iiwa's, the
    Panda's) or another branch often leaves a wrist joint room the first did not. The way:
    lift the pad off the face (:data:`RECONFIGURE_LIFTS_M`, along the pad's normal: the face
    it pressed lies behind the pad's plane but for the tilt the alignment had left), a joint
    move to a solution among :func:`skills.transit.ik_choices` and :data:`RECONFIGURE_SEEDS`
    seeded ones, the least joint travel first, whose joint line keeps the links off the
    object's likely box and the pad's corners above that plane
    (:func:`skills.transit.lifted_way`), and straight back. Fails with its reason when there
    is none (with ``required: false``: nothing moves, ``no_configuration`` is raised and
    ``values.no_configuration`` holds the reason)."""

    _none = False

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self._none:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        q_now = ctx.robot.joint_state().q
        at = run.contact.position_w if run.contact is not None else now.position + 0.01 * now.R[:, 2]
        surface = (np.asarray(at, dtype=float), -now.R[:, 2])
        lo, hi = _object_box(run, ctx)
        sing = float(ctx.controller.singular_value_threshold)
        half = (0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1])
        blocked = run.values.get("align_blocked") or {}
        turning = np.asarray(blocked["turning"], dtype=float) if "turning" in blocked else None
        way = lifted_way(ctx.model, q_now, now, now, surface, lo, hi, pad_half_m=half,
                         lifts_m=RECONFIGURE_LIFTS_M, min_singular=sing,
                         accept=lambda q, pose: _tilt_room(ctx, q, pose, turning), extra_seeds=RECONFIGURE_SEEDS)
        self._none = way is None
        if way is None:
            reason = ("reconfigure: no other configuration of the arm with the pad here leaves room to level it "
                      f"by {ALIGN_ROOM_DEG:.0f} deg (a joint limit or a singularity at "
                      f"{[round(float(v), 3) for v in now.position]})")
            if p.required:
                raise UnreachablePoseError(reason)
            self.target = now
            run.values["no_configuration"] = reason
            run.raise_event("no_configuration")
            return
        run.values["reconfigured"] = int(run.values.get("reconfigured", 0)) + 1
        self.joint_speed_rad_s, self.joint_accel_rad_s2 = p.joint_speed_rad_s, p.joint_accel_rad_s2
        self._leg_speeds = (p.speed_m_s, p.angular_speed_deg_s)
        self.waypoints = tuple(way[1:])
        self._start_leg(ctx, way[0])
        run.raise_event("reconfigured")


class RoomAlongEdgeParams(StrictModel):
    model_config = {"title": "room_along_edge"}
    along_m: float = param(0.3, "m", "how far along the pad's long side (the edge it lies across), each way, the arm should follow from where it is: an edge of up to this length, the pad anywhere on it", gt=0.0, le=1.0)
    min_gain_m: float = param(0.03, "m", "change configuration only for one that follows this much farther (both ways summed)", gt=0.0, le=1.0)
    speed_m_s: float = param(0.03, "m/s", "linear speed limit of the lift and the way back", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)
    joint_speed_rad_s: float = param(0.5, "rad/s", "speed of the fastest joint in the joint move", gt=0.0, le=2.0)
    joint_accel_rad_s2: float = param(1.0, "rad/s^2", "acceleration of the fastest joint", gt=0.0, le=10.0)


#: the object is taken to lie within this far beyond the pad and across it (m) while
#: room_along_edge moves the arm: its links are kept off that box
ROOM_DEPTH_M = 0.15


@primitive("room_along_edge", RoomAlongEdgeParams, kind="movement", events=("reconfigured",))
class RoomAlongEdge(_MoveTo):
    """Before following an edge the pad lies across (off it, not in contact): put the arm in
    a configuration from which it can follow the edge both ways. A redundant arm reaches the
    pad's pose in many configurations, and a continuous follow stays in the one it starts
    in: where a joint meets its limit on the way, the follow ends there (bench: 10 of 80
    continuous runs, the edge 0.1-0.4 m long, every point of it reachable in *some*
    configuration). The followable line (:func:`skills.transit.followable_length`) along the
    pad's long side, ``along_m`` each way, from the joints now; where it falls short, the
    configuration (:func:`skills.transit.lifted_way`: lift off along the pad's normal, a
    joint move, back) that follows it the whole way, with the pad as it is or turned half
    round its normal (the same line, the wrist's last joint elsewhere; the least joint
    travel first), else the one that follows farthest if that is ``min_gain_m`` farther.
    Nothing moves where the arm already follows the whole way or no configuration does
    better. ``values.room_along_edge``: the reach each way before and after, whether it
    moved and whether the pad was turned."""

    _skip = False

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        model = ctx.model
        now = ctx.controller.commanded_pose
        q_now = ctx.robot.joint_state().q
        sing = float(ctx.controller.singular_value_threshold)
        x, z = now.R[:, 0], now.R[:, 2]

        def reach(q: np.ndarray, pose: Pose) -> tuple[float, float]:
            return (followable_length(model, q, pose, x, p.along_m, min_singular=sing),
                    followable_length(model, q, pose, -x, p.along_m, min_singular=sing))

        have = reach(q_now, now)
        info: dict[str, Any] = {"reach_m": [round(v, 3) for v in have], "moved": False}
        run.values["room_along_edge"] = info
        self.target = now
        self._skip = True
        full = 2.0 * p.along_m - 1e-6
        if sum(have) >= full:
            return
        # the object: behind the pad's plane, along the edge as far as the follow goes and
        # across it (the faces beside the edge run across the pad) as deep as ROOM_DEPTH_M
        y = now.R[:, 1]
        ends = [now.position + s_ * p.along_m * x + t * ROOM_DEPTH_M * y + d * z
                for s_ in (-1.0, 1.0) for t in (-1.0, 1.0) for d in (0.0, ROOM_DEPTH_M)]
        lo, hi = np.min(ends, axis=0) - 0.03, np.max(ends, axis=0) + 0.03
        # or, where a skill before this one had a prior of the object (find_edge's region:
        # values.object_box_w), its box: an object beside the arm's shoulder reaches farther
        # than ROOM_DEPTH_M from the edge (bench Panda pose 1: the upper arm swept into it),
        # and a box round the pad as wide as that would hold the shoulder itself (a point
        # inside at both ends is checked against nothing: path_clear)
        known = (getattr(ctx, "estimate", None) and ctx.estimate.values.get("object_box_w")) or None
        if isinstance(known, dict) and "lo" in known and "hi" in known:
            lo, hi = np.asarray(known["lo"], dtype=float), np.asarray(known["hi"], dtype=float)
        half = (0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1])
        seen: list[tuple[float, np.ndarray, tuple[float, float], Pose]] = []

        def accept_full(q: np.ndarray, pose: Pose, target: Pose) -> bool:
            r = reach(q, pose)
            seen.append((sum(r), q, r, target))
            return sum(r) >= full

        surface = (now.position, -z)
        # the pad as it is and turned half round its normal (the same line along the edge,
        # followed the other way round: the wrist's last joint far from where it is now)
        turned = Pose(now.position, Rotation.from_matrix(now.R @ np.diag([-1.0, -1.0, 1.0])).as_quat())
        way, got, chosen = None, None, now
        for target in (now, turned):
            way = lifted_way(model, q_now, now, target, surface, lo, hi, pad_half_m=half,
                             lifts_m=RECONFIGURE_LIFTS_M, min_singular=sing,
                             accept=lambda q, pose, t=target: accept_full(q, pose, t), extra_seeds=RECONFIGURE_SEEDS)
            if way is not None:
                got, chosen = seen[-1][2], target
                break
        if way is None and seen:
            best = max(seen, key=lambda c: c[0])
            if best[0] >= sum(have) + p.min_gain_m:
                way = lifted_way(model, q_now, now, best[3], surface, lo, hi, pad_half_m=half,
                                 lifts_m=RECONFIGURE_LIFTS_M, min_singular=sing,
                                 accept=lambda q, pose: bool(np.allclose(q, best[1], atol=1e-6)),
                                 extra_seeds=RECONFIGURE_SEEDS)
                got, chosen = best[2], best[3]
        if way is None or got is None:
            return
        info.update({"moved": True, "reach_after_m": [round(v, 3) for v in got], "turned": chosen is turned})
        self._skip = False
        self.joint_speed_rad_s, self.joint_accel_rad_s2 = p.joint_speed_rad_s, p.joint_accel_rad_s2
        self._leg_speeds = (p.speed_m_s, p.angular_speed_deg_s)
        self.waypoints = tuple(way[1:])
        self._start_leg(ctx, way[0])
        run.raise_event("reconfigured")

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self._skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)


#: sidestep's lower levels: this far back from where the touch was blocked (m), where the
#: arm does not reach across at the touch's start
SIDESTEP_BACK_M = (0.08, 0.04)


class SidestepParams(StrictModel):
    model_config = {"title": "sidestep"}
    distance_m: float = param(0.035, "m", "how far across the approach the pad moves towards what blocked it: the sensor housing reaches its radius beside the pad axis, and the pad should land a half-width inside the face (shipped arms: 25 mm + 10 mm)", gt=0.0, le=0.1)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)


@primitive("sidestep", SidestepParams, kind="movement", events=("sidestepped",))
class Sidestep(_MoveTo):
    """After a compliant touch was blocked outside the pad (``guarded_move`` with
    ``compliant``: ``values.blocked``), touch again ``distance_m`` across the approach
    towards the side the obstacle lies (``toward``): the sensor housing, wider than the pad,
    met the object beside the pad, so its face lies that way, under the housing's overhang.
    The way: back along the touch's own line to where it started (the way it came is free;
    below, the pad may hang beside the face it missed), then across at that level; where the
    arm does not reach across there (a touch entered high above the object, at the edge of
    the arm's reach: 1.03 m up on the Panda), back :data:`SIDESTEP_BACK_M` from where the
    touch was blocked, the first it reaches (the sensor housing, which met the object, is
    12 mm behind the pad: 4 cm back, the pad clears what it met). Fails with its reason when
    the push gave no side or no way is in reach."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        blocked = run.values.get("blocked") or {}
        toward = blocked.get("toward")
        if toward is None or "from" not in blocked:
            raise SkillRuntimeError(
                "sidestep: the push that blocked the touch tells no side to step to (values.blocked: "
                f"{blocked or 'none'})")
        now = ctx.controller.commanded_pose
        start = np.asarray(blocked["from"], dtype=float)
        levels = [start]
        at = np.asarray(blocked.get("position", now.position), dtype=float)
        way_back = float(np.linalg.norm(start - at))
        if way_back > 1e-6:
            up = (start - at) / way_back
            levels += [at + d * up for d in SIDESTEP_BACK_M if d < way_back]
        error: UnreachablePoseError | None = None
        for level in levels:
            back = Pose(level, now.quat_xyzw)
            aside = Pose(level + p.distance_m * np.asarray(toward, dtype=float), now.quat_xyzw)
            try:
                self.go_through(ctx, [back, aside], p.speed_m_s, 30.0, run=run)
            except UnreachablePoseError as exc:
                error = error or exc
                continue
            break
        else:
            assert error is not None
            raise error
        run.values["sidesteps"] = int(run.values.get("sidesteps", 0)) + 1
        run.raise_event("sidestepped")


class TurnPadParams(StrictModel):
    model_config = {"title": "turn_pad"}
    min_slope_deg: float = param(30.0, "deg", "turn when the contact force leans this far from the pad normal (the face at least about as steep across the pad; the housing meets a face 39 deg across the shipped pads), mostly across the pad", gt=0.0, lt=90.0)
    distance_m: float = param(0.025, "m", "back off along the pad normal before turning: the pad's corners sweep the circle the sensor housing spans (the shipped pads: 26 mm), which on a pad tilted 50 deg to the face dips 12 mm below the contact", gt=0.0, le=0.1)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(30.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


@primitive("turn_pad", TurnPadParams, kind="movement", events=("turned",))
class TurnPad(_MoveTo):
    """Before the pad is levelled on a face that slopes steeply across it, back off and turn
    the pad a quarter round its normal, so that it touches again with a short end and levels
    about its short axis. The sensor housing, a disc wider than the pad's width but hardly
    longer than its length, reaches beyond a long side by (housing radius − half-width) at
    the pad's thickness behind its surface (shipped arms: 15 mm at 12 mm): a face sloping
    more than atan(12/15) = 39 deg across the pad meets the housing when the pad levels onto
    it, under the position servo (246-316 N in one tick on the Panda); along the pad only
    beyond 80 deg. The slope is read from the pressed contact's force (F/T, pad axes): it
    leans from the pad normal towards the face's normal (by the face's tilt, less what
    friction holds: 43 and 54 deg on faces 40 and 50 deg across the pad, 24 deg on one 28 deg
    off), across the pad where its part along the pad's width is the larger. The quarter
    turn either way round, the one the arm follows with the smaller joint motion; where the
    slope is flatter or along the pad, or neither turn is followable, nothing moves and no
    event is raised. Raises ``turned`` (``values.turned``: the lean, its direction on the
    pad, the turn)."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        self.target = ctx.controller.commanded_pose
        self.skip = True
        k = ctx.haptic.state.kinesthetic
        if not k.in_contact:
            return
        f = np.asarray(k.contact_wrench.force, dtype=float)
        fn = float(np.linalg.norm(f))
        if fn <= 0.0:
            return
        lean = math.degrees(math.acos(min(1.0, abs(float(f[2])) / fn)))
        if lean < p.min_slope_deg or abs(float(f[1])) <= abs(float(f[0])):
            return
        now = ctx.controller.commanded_pose
        back = Pose(now.position - p.distance_m * now.R[:, 2], now.quat_xyzw)
        q0 = ctx.robot.joint_state().q
        sing = float(ctx.controller.singular_value_threshold)
        best: tuple[float, Pose, float] | None = None
        for sign in (1.0, -1.0):
            R = now.R @ Rotation.from_euler("z", sign * 90.0, degrees=True).as_matrix()
            turned = Pose(back.position, Rotation.from_matrix(R).as_quat())
            # the way the controller goes (the local IK along the tool's lines), not only its end
            if not followable(ctx.model, q0, now, [back, turned], min_singular=sing):
                continue
            try:
                q = ctx.model.ik(turned, q0=ctx.model.ik(back, q0=q0, restarts=0), restarts=0)
            except UnreachablePoseError:
                continue
            cost = float(np.abs(q - q0).max())
            if best is None or cost < best[0]:
                best = (cost, turned, sign * 90.0)
        if best is None:
            return
        self.skip = False
        self.go_through(ctx, [back, best[1]], p.speed_m_s, p.angular_speed_deg_s, run=run)
        run.values["turned"] = {"lean_deg": round(lean, 1), "across": [round(float(v) / fn, 3) for v in f[:2]],
                                "turn_deg": best[2]}
        run.raise_event("turned")

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self.skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)


class EnterRegionParams(StrictModel):
    model_config = {"title": "enter_region"}
    clearance_m: float = param(0.02, "m", "stand-off before the region's near side along the approach", ge=0.0, le=0.3)
    speed_m_s: float = param(0.08, "m/s", "linear speed limit", gt=0.0, le=0.5)
    angular_speed_deg_s: float = param(40.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)
    joint_speed_rad_s: float = param(0.5, "rad/s", "speed of the fastest joint in the transit", gt=0.0, le=2.0)
    joint_accel_rad_s2: float = param(1.0, "rad/s^2", "acceleration of the fastest joint in the transit", gt=0.0, le=10.0)
    skip_approaches: int = param(0, description="enter along the approaches after this many (the skill's approach first, then approach_auto's): a re-entry after the first face touched along them was one the arm cannot level on", ge=0, le=10)


@primitive("enter_region", EnterRegionParams, kind="movement", events=("entered",))
class EnterRegion(_MoveTo):
    """Put the pad ``clearance_m`` before the region (the skill's ``region_center``,
    ``region_size``), its normal along the skill's ``approach``, on the line through the
    region's centre; sets the skill variable ``touch_travel_m`` (the travel that crosses the
    whole region). The pad's long side goes along ``edge_hint`` when one is given.

    The way there: back off along the approach first (when the pad is below the entry's
    level), then a joint-space transit (:mod:`skills.transit`) to the IK solution nearest the
    joints, away from their limits, whose joint line keeps the links off the object's likely
    box (the region's middle third, as the prior's 3x, plus 3 cm); where it would not, to the
    entry backed off along the approach and then straight in."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        centre, half = _region(run, ctx)
        hint = run.params.get("edge_hint") or []
        q0 = ctx.robot.joint_state().q
        asked = unit(run.params.get("approach", (0.0, 0.0, -1.0)), "approach")
        approaches = [asked]
        if run.params.get("approach_auto", True):
            # where the arm reaches no entry along the asked direction: down and away from
            # the robot at 45 deg, then level away from it (the region seen from the base)
            away = centre - np.asarray(run.params.get("toward", (0.0, 0.0, 0.0)), dtype=float)
            away[2] = 0.0
            if float(np.linalg.norm(away)) > 1e-6:
                away /= float(np.linalg.norm(away))
                for a in (unit(away - np.array([0.0, 0.0, 1.0]), "approach"), away):
                    if float(a @ asked) < 0.99:
                        approaches.append(a)
        if p.skip_approaches:
            if p.skip_approaches >= len(approaches):
                raise UnreachablePoseError(
                    f"enter_region: no approach left after {p.skip_approaches} (tried "
                    f"{[[round(float(v), 2) for v in a] for a in approaches]}; approach_auto: "
                    f"{bool(run.params.get('approach_auto', True))})")
            approaches = approaches[p.skip_approaches:]
        # the first approach along which the arm also reaches the region's centre (the touch
        # may go that deep: an arm that reaches only the entry folds onto a joint limit on the
        # way down); else the first entry it reaches at all
        found, reachable, errors = None, [], []
        for z in approaches:
            try:
                found = self._entry(ctx, now, z, centre, half, hint, q0, reachable)
                break
            except UnreachablePoseError as exc:
                errors.append(str(exc))
        if found is None and reachable:
            found = reachable[0]
        if found is None:
            raise UnreachablePoseError("; ".join(errors))
        target, z, entry, reach = found
        run.values["approach"] = [float(v) for v in z]
        run.vars["touch_travel_m"] = float(min(1.0, entry + reach + p.clearance_m))
        run.values["entry_m"] = float(entry)
        run.scratch[_SCAN] = {"centre": centre, "half": half, "entry_R": target.R.copy(), "approach": z.copy()}
        # transit: first back off along the approach to the entry level (the arm may start
        # beside the object and below its top); where the arm cannot back off that far where
        # it is, as far as it can (halfway, a quarter); then in joint space (class doc)
        level = float(target.position @ z)
        legs: list[Pose | np.ndarray] = []
        q_start = q0
        rise = float(now.position @ z) - level
        for frac in (1.0, 0.5, 0.25):
            if rise <= 1e-3:
                break
            up = _pose_with(now, now.position - frac * rise * z, None)
            try:
                q_start = ctx.model.ik(up, q0=q0, restarts=4)
            except UnreachablePoseError:
                continue
            legs.append(up)
            break
        lo, hi = _object_box(run, ctx)
        # the touch may go on to the region's centre: the arm must reach that on the way
        deep = _pose_with(target, centre, None)
        way = plan_transit(ctx.model, q_start, target, z, lo, hi, deep=deep)
        legs.append(way.q_via)
        if not way.direct:
            legs.append(target)
        run.values["transit"] = {"via_backoff": not way.direct, "clear": way.clear}
        self.target = target
        self.joint_speed_rad_s, self.joint_accel_rad_s2 = p.joint_speed_rad_s, p.joint_accel_rad_s2
        self._leg_speeds = (p.speed_m_s, p.angular_speed_deg_s)
        self.waypoints = tuple(legs[1:])
        self._start_leg(ctx, legs[0])
        run.raise_event("entered")

    def _entry(self, ctx: SkillContext, now: Pose, z: np.ndarray, centre: np.ndarray, half: np.ndarray,
               hint: Any, q0: np.ndarray, reachable: list) -> tuple[Pose, np.ndarray, float, float]:
        """(entry pose, approach, its distance before the centre, the region's half extent
        along it) the arm reaches, or :class:`UnreachablePoseError`. The entry lies before the
        region's near side; where the arm cannot reach that far, a nearer one on the same line,
        down to above the object (a third of the region's extent about its centre, the prior's
        3x) plus the prior's offset. The pad's turn about the approach is free (without
        edge_hint): the arm may reach it turned. The arm must reach the pad at the region's
        centre too, turned the same way; the first entry it reaches without that is appended
        to ``reachable`` (the caller's fallback) and the search goes on."""
        p = self.p
        reach = float(np.abs(z) @ half)
        x = np.asarray(hint, dtype=float) if len(hint) == 3 else now.R[:, 0]
        x = x - float(x @ z) * z
        if float(np.linalg.norm(x)) < 1e-6:
            x = now.R[:, 1] - float(now.R[:, 1] @ z) * z
        x = x / float(np.linalg.norm(x))
        if float(x @ now.R[:, 0]) < 0:
            x = -x
        turns = (0.0,) if len(hint) == 3 else (0.0, 90.0, -90.0, 180.0, 45.0, -45.0, 135.0, -135.0)
        entry, tried = reach + p.clearance_m, []
        nearest = reach / 3.0 + 0.03 + p.clearance_m
        while entry >= nearest - 1e-9:
            for turn in turns:
                c, s_ = math.cos(math.radians(turn)), math.sin(math.radians(turn))
                xt = c * x + s_ * np.cross(z, x)
                cand = _pose_with(now, centre - entry * z, np.column_stack([xt, np.cross(z, xt), z]))
                try:
                    q_c = ctx.model.ik(cand, q0=q0, restarts=4)
                except UnreachablePoseError as exc:
                    tried.append(exc)
                    continue
                try:  # the pad turned the same way at the region's centre
                    ctx.model.ik(_pose_with(cand, centre, None), q0=q_c, restarts=2)
                    return cand, z, entry, reach
                except UnreachablePoseError:
                    if not reachable:
                        reachable.append((cand, z, entry, reach))
            entry -= 0.05
        raise UnreachablePoseError(
            f"no entry along {[round(float(v), 2) for v in z]} (the pad {(reach + p.clearance_m):.2f} down to "
            f"{nearest:.2f} m before the region's centre {[round(float(v), 3) for v in centre]}, turned "
            f"{len(turns)} ways; the farthest: {tried[0] if tried else 'none tried'})")


class ScanUpdateParams(StrictModel):
    model_config = {"title": "scan_update"}
    fresh_candidates: bool = param(False, description="count the imprint-edge candidates afresh (after the pad was levelled on the face: the boundaries seen before moved with a pad that was not flush)")


#: first touches that were no face, each followed by a touch beside it (then: not_face)
RETOUCHES = 2


def _retouch(run: SkillRun, scan: dict[str, Any], at: np.ndarray) -> bool:
    """After a first touch that is no face (a line, a point, a border contact: the pad came
    down on an edge or a corner), plan a touch beside it: ``0.6`` pad lengths away from
    the robot across the approach, where one of the faces that meet there lies. False when
    the retouches are used up."""
    if scan.get("retouches", 0) >= RETOUCHES or "approach" not in scan:
        return False
    z = scan["approach"]
    away = at - np.asarray(run.params.get("toward", (0.0, 0.0, 0.0)), dtype=float)
    away = away - float(away @ z) * z
    if float(np.linalg.norm(away)) < 1e-6:
        away = scan["entry_R"][:, 1].copy()
    away /= float(np.linalg.norm(away))
    if scan.get("retouches", 0) == 1:  # the second: the other way round the first
        away = -away
    scan["retouch"] = at + 0.6 * run.pad_size_m[0] * away
    if scan.get("retouches", 0) == 0:  # where the arm does not reach the first, the second
        scan["retouch_other"] = at - 0.6 * run.pad_size_m[0] * away
    scan["retouches"] = scan.get("retouches", 0) + 1
    run.raise_event("retouch")
    return True


#: imprint edges a scan checks by a second touch (each one that does not stay put is dropped)
MAX_CANDIDATES = 3
#: a second look at an imprint edge confirms it within this distance and angle
CONFIRM_M, CONFIRM_DEG = 0.003, 8.0
#: how far the pad moves across an imprint edge for the second look
CONFIRM_SHIFT_M = 0.006


def _same_line(cand: dict[str, Any], point: np.ndarray, d: np.ndarray) -> bool:
    """The boundary seen now lies on the candidate's line: the same edge of the world."""
    e = cand["direction"]
    off = point - cand["point"]
    off = off - float(off @ e) * e
    angle = math.degrees(math.acos(min(1.0, abs(float(e @ d)))))
    return float(np.linalg.norm(off)) < CONFIRM_M and angle < CONFIRM_DEG


def _rejected(run: SkillRun) -> None:
    run.values["scan_rejected_imprints"] = int(run.values.get("scan_rejected_imprints", 0)) + 1


@primitive("scan_update", ScanUpdateParams, kind="domain",
           events=("face", "edge_seen", "miss", "not_face", "bracketed", "recentre", "retouch", "confirm",
                   "unconfirmed"))
class ScanUpdate(Primitive):
    """Read the last touch of the face scan (after ``record_contact``, or a guarded move that
    found nothing) and update the scan's bracket.

    - a flush face (TS ``surface`` imprint, or a bound: the face under the array's outermost
      row) → ``face``: the pad centre is the last known point over the face; the first one
      also fixes the face's plane (the pad's normal, levelled by zero-force alignment);
    - an imprint of a surface bounded by an edge → ``confirm``: a candidate, touched again
      with the pad moved :data:`CONFIRM_SHIFT_M` across it (``scan_step``); the same line of
      the world seen again (within
      :data:`CONFIRM_M`, :data:`CONFIRM_DEG`) → ``edge_seen`` (the edge in the world: point,
      direction, outward) — the scan is done. A pad that is not flush on the face presses a
      band of it bounded by a straight line that moves with the pad: a second look elsewhere,
      a flush face or a miss drops the candidate (counted in ``scan_rejected_imprints``;
      after :data:`MAX_CANDIDATES` the touch counts as the face's, or, with no face touch
      yet, ``unconfirmed``);
    - nothing within the travel → ``miss``: the pad is past the face's border;
    - after a face touch, an FTS-contact on the pad's trailing border (the tactile array
      beyond the face, its blind border on the face's border) → ``edge_seen`` there
      (source ``border``: across the scan direction, at the F/T-localised contact);
    - any other first touch (a line or a point: the pad came down on an edge or a corner, or
      the sensors did not localise it) → ``retouch`` (a touch beside it, up to
      :data:`RETOUCHES` times), then ``not_face``;
    - ``bracketed`` when the last face touch and the nearest miss are closer than a quarter
      of the pad's width: the edge lies between them.
    """

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        scan = run.scratch.setdefault(_SCAN, {})
        if self.p.fresh_candidates:
            scan.pop("candidate", None)
            scan["candidates"] = 0
        pose = ctx.controller.commanded_pose
        if not run.last_found:
            if scan.pop("candidate", None) is not None:
                _rejected(run)
            if "face_point" not in scan:
                run.raise_event("not_face")
                return PrimitiveStatus.DONE
            scan["miss"] = pose.position.copy()
            run.raise_event("miss")
            self._bracket(run, scan)
            return PrimitiveStatus.DONE
        c = run.contact
        f = run.last_tactile
        tool = run.last_tool_pose or ctx.robot.tool_pose()
        if c is None or not isinstance(f, TactileFeatures) or c.kind is not ContactKind.TS:
            run.values.setdefault("scan", []).append({"kind": c.kind.value if c else None, "type": None})
            d = scan.get("direction")
            if c is not None and c.kind is ContactKind.FTS and "face_point" in scan and d is not None \
                    and float((c.position_w - tool.position) @ d) < -0.25 * run.pad_size_m[1]:
                # past a face touch, only the pad's trailing blind border (the side towards
                # the face) met something: the face's border lies under it, where the F/T
                # sensor localised the contact (the pad is over the edge, the array beside it)
                n = scan["normal"]
                point = c.position_w - float((c.position_w - scan["face_contacts"][-1]) @ n) * n
                scan["edge"] = {"point": point, "direction": unit(np.cross(n, d), "edge"), "outward": d.copy(),
                                "source": "border"}
                run.raise_event("edge_seen")
                return PrimitiveStatus.DONE
            at = c.position_w if c is not None else tool.position
            if "face_point" in scan or not _retouch(run, scan, np.asarray(at, dtype=float)):
                run.raise_event("not_face")
            return PrimitiveStatus.DONE
        run.values.setdefault("scan", []).append({"kind": "TS", "type": f.contact_type.value,
                                                  "position": [float(v) for v in c.position_w]})
        line = f.contact_type is ContactType.EDGE and f.edge_direction is not None and (
            (f.edge_surface_normal is None and "face_point" not in scan) or _strip(f))
        if line and not c.features.get("border_bound"):
            # the touch came down on a line or a strip narrower than the pad (a bar's top, a
            # ridge): that is the edge; the pad stays on the approach direction
            d = tool.R @ np.array([float(f.edge_direction[0]), float(f.edge_direction[1]), 0.0])
            scan["normal"] = -tool.R[:, 2].copy()
            scan["edge"] = {"point": c.position_w.copy(), "direction": d / float(np.linalg.norm(d)),
                            "outward": None, "source": "line"}
            run.raise_event("edge_seen")
            return PrimitiveStatus.DONE
        if "face_point" not in scan and not scan.get("recentred") and f.edge_surface_normal is not None \
                and f.contact_type in (ContactType.EDGE, ContactType.CORNER):
            # the first touch shows a boundary off the pad's centre: a face's border, or a
            # face narrower than the pad seen at the pad's end. Touch again with the pad
            # centred on the imprint, where the two look different (a strip stays inside)
            scan["recentre"] = c.position_w.copy()
            scan["recentre_normal"] = -tool.R[:, 2].copy()
            scan["recentred"] = True
            run.raise_event("recentre")
            return PrimitiveStatus.DONE
        if f.contact_type is ContactType.CORNER and f.corner_m is not None and "face_point" in scan \
                and scan.get("corner_shifts", 0) < 3:
            # the face's corner is under the pad: its two short boundary edges are poor
            # estimates of either edge. Move the scan sideways, away from the corner, by half
            # the pad's length, and cross the face's border there
            x = tool.R[:, 0]
            side = -1.0 if float(f.corner_m[0]) > 0 else 1.0
            scan["face_point"] = scan["face_point"] + side * 0.5 * run.pad_size_m[0] * x
            scan.pop("miss", None)
            scan["corner_shifts"] = scan.get("corner_shifts", 0) + 1
            run.raise_event("face")
            return PrimitiveStatus.DONE
        seen = imprint_edge_w(f, tool)
        if seen is not None:
            point, d, out = seen
            cand = scan.pop("candidate", None)
            if cand is not None and _same_line(cand, point, d):
                scan["edge"] = {"point": point, "direction": d, "outward": out, "source": "imprint"}
                if "normal" not in scan:
                    scan["normal"] = -tool.R[:, 2]
                run.raise_event("edge_seen")
                return PrimitiveStatus.DONE
            if cand is not None:
                _rejected(run)
            if scan.get("candidates", 0) < MAX_CANDIDATES:
                # an edge is a place in the world, a pressure boundary of a pad not flush on
                # the face moves with the pad: touch again with the pad's centre line on it
                scan["candidate"] = {"point": point, "direction": d, "outward": out}
                # move the pad CONFIRM_SHIFT_M across the line (towards it, or over it when it
                # lies under the pad's centre): a border stays where it is in the world, so
                # it moves by as much in the pad; a pressure boundary moves with the pad
                o = float((point - tool.position) @ out)
                shift = CONFIRM_SHIFT_M * (1.0 if o >= 0.0 else -1.0) * out
                scan["confirm"] = {"shift": shift, "normal": scan.get("normal", -tool.R[:, 2]), "point": point}
                scan["candidates"] = scan.get("candidates", 0) + 1
                run.raise_event("confirm")
                return PrimitiveStatus.DONE
            if "face_point" not in scan:
                run.raise_event("unconfirmed")
                return PrimitiveStatus.DONE
            # candidates used up: this touch counts as the face's, the scan goes on
            scan["face_point"] = pose.position.copy()
            scan.setdefault("face_contacts", []).append(c.position_w.copy())
            run.raise_event("face")
            self._bracket(run, scan)
            return PrimitiveStatus.DONE
        if "face_point" in scan and f.contact_type in (ContactType.POINT, ContactType.EDGE) \
                and f.edge_surface_normal is None and not c.features.get("border_bound"):
            # a point or a sliver under the pad while scanning: only a corner or a strip of the
            # face reaches under it, the face's border is that close: bracketed like a miss
            scan["miss"] = pose.position.copy()
            run.raise_event("miss")
            self._bracket(run, scan)
            return PrimitiveStatus.DONE
        bound = bool(c.features.get("border_bound"))
        if "candidate" in scan:
            scan.pop("candidate")
            _rejected(run)
        if f.contact_type is ContactType.SURFACE or (bound and "face_point" in scan):
            if "normal" not in scan:
                scan["normal"] = -tool.R[:, 2].copy()
                scan["pad_R"] = tool.R.copy()
                scan["start"] = tool.position.copy()
            scan["face_point"] = pose.position.copy()
            scan.setdefault("face_contacts", []).append(c.position_w.copy())
            run.raise_event("face")
            self._bracket(run, scan)
            return PrimitiveStatus.DONE
        if "face_point" in scan or not _retouch(run, scan, c.position_w):
            run.raise_event("not_face")
        return PrimitiveStatus.DONE

    @staticmethod
    def _bracket(run: SkillRun, scan: dict[str, Any]) -> None:
        if "miss" in scan and "face_point" in scan:
            gap = float(np.linalg.norm(scan["miss"] - scan["face_point"]))
            if gap < 0.25 * run.pad_size_m[1]:
                run.raise_event("bracketed")


class ScanStepParams(StrictModel):
    model_config = {"title": "scan_step"}
    step_m: float = param(0.02, "m", "step across the face between touches", gt=0.0, le=0.2)
    toward: Vec3 = param((0.0, 0.0, 0.0), "m", "without edge_hint, scan towards this world point (the robot base)")
    speed_m_s: float = param(0.06, "m/s", "linear speed limit", gt=0.0, le=0.5)


@primitive("scan_step", ScanStepParams, kind="movement", events=("stepped", "left_region"))
class ScanStep(_MoveTo):
    """Move the pad (still ``clearance`` off the face, its orientation kept) to the next
    point of the face scan (or, to confirm an imprint edge, moved across it as
    :class:`ScanUpdate` asked): ``step_m`` on from the last face touch along the scan direction
    (the face's plane, across ``edge_hint`` or towards ``toward``, the pad's short side
    first), or, once a touch missed the face, halfway between the last face touch and that
    miss. Raises ``left_region`` (and does not move) when the next point would take the pad
    centre out of the region."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        scan = run.scratch.get(_SCAN)
        now = ctx.controller.commanded_pose
        lift = float(run.params.get("clearance_m", 0.01))
        if scan and "retouch" in scan:  # beside a first touch that was no face: as entered
            point, z = scan.pop("retouch"), scan["approach"]
            other = scan.pop("retouch_other", None)
            if scan.get("retouches", 0) >= RETOUCHES:
                other = None
            self.skip = False
            R = scan["entry_R"]
            # backed off 3 clearances along the approach, else 1 (a pad high beside the
            # arm's shoulder reaches no further back); beside the touch this way round it,
            # else the other (then the retouch after this one)
            tries = [(h, at) for h in (3.0 * lift, lift) for at in (point, other) if at is not None]
            for i, (h, at) in enumerate(tries):
                up = now.position - h * z
                above = at - (float((at - up) @ z)) * z   # at the level backed off to
                try:
                    self.go_through(ctx, [_pose_with(now, up, None), _pose_with(now, above, R)], p.speed_m_s, 30.0)
                except UnreachablePoseError:
                    if i == len(tries) - 1:
                        raise
                    continue
                if at is other:
                    scan["retouches"] = scan.get("retouches", 0) + 1
                    run.values["retouch_other_side"] = True
                break
            run.raise_event("stepped")
            return
        if scan and "confirm" in scan:  # the pad moved across an imprint edge, as it is turned
            c = scan.pop("confirm")
            self.skip = False
            n, point = c["normal"], c["point"]
            up = now.position - (float((now.position - point) @ n) - lift) * n
            q = up + c["shift"]
            poses = [_pose_with(now, q, None)]
            if float((up - now.position) @ n) > 1e-3:
                poses.insert(0, _pose_with(now, up, None))
            self.go_through(ctx, poses, p.speed_m_s, 30.0, surface=(point, n), box=_object_box(run, ctx), run=run)
            run.raise_event("stepped")
            return
        if scan and "recentre" in scan:  # the pad centre over the first touch's imprint
            point, n = scan.pop("recentre"), scan["recentre_normal"]
            self.skip = False
            up = now.position - (float((now.position - point) @ n) - lift) * n
            q = point + lift * n
            self.go_through(ctx, [_pose_with(now, up, None), _pose_with(now, q, None)], p.speed_m_s, 30.0,
                            surface=(point, n), box=_object_box(run, ctx), run=run)
            run.raise_event("stepped")
            return
        if not scan or "face_point" not in scan:
            raise SkillRuntimeError("scan_step needs a face touch first (scan_update raised 'face')")
        n = scan["normal"]
        if "direction" not in scan:
            hint = run.params.get("edge_hint") or []
            if len(hint) == 3:
                e = np.asarray(hint, dtype=float)
                d = np.cross(n, e)
                ref = np.asarray(p.toward, dtype=float) - scan["start"]
                if float(d @ ref) < 0:
                    d = -d
            else:
                d = np.asarray(p.toward, dtype=float) - scan["start"]
            d = d - float(d @ n) * n
            if float(np.linalg.norm(d)) < 1e-6:  # the face faces the robot: scan along the pad's y
                d = now.R[:, 1] - float(now.R[:, 1] @ n) * n
            d = d / float(np.linalg.norm(d))
            scan["direction"] = d
            # the pad's short side (y) leads: the face's border shows on the pad soonest
            z = -n
            x = np.cross(d, z)
            scan["pad_R"] = np.column_stack([x, d, z]) if float(x @ now.R[:, 0]) >= 0 \
                else np.column_stack([-x, -d, z])
        d = scan["direction"]
        face = scan["face_point"]
        if "miss" in scan:
            q = 0.5 * (face + scan["miss"])
        else:
            q = face + p.step_m * d
        centre, half = scan["centre"], scan["half"]
        if np.any(np.abs(q - centre) > half + 1e-9):
            self.target = now
            self.skip = True
            run.values["scan_left_region_at"] = [float(v) for v in q]
            run.raise_event("left_region")
            return
        self.skip = False
        # at the stand-off from the face's plane (after a miss the pad is below it, past the
        # border: it rises before it moves across)
        plane = scan["face_contacts"][-1]
        lift = float(run.params.get("clearance_m", 0.01))
        q = q - (float((q - plane) @ n) - lift) * n
        up = now.position - (float((now.position - plane) @ n) - lift) * n
        R = self._reachable_R(ctx, q, scan["pad_R"])
        if R is not None:
            try:
                self._go(ctx, run, now, up, q, R, plane, n,
                         followable_only="miss" not in scan and not scan.get("reversed"))
                return
            except UnreachablePoseError:
                # the target is reached, not the way there (the lift to the stand-off, from
                # the joints now; or a way the arm would not follow from its configuration,
                # nor lifted round it): as if the target were not
                if "miss" in scan or scan.get("reversed"):
                    raise
        if "miss" not in scan and not scan.get("reversed"):
            # the arm does not reach on across the face this way (either way round): scan
            # for the face's opposite border, from the first face touch
            scan["reversed"] = True
            scan["direction"] = d = -d
            scan["face_point"] = scan["start"].copy()
            q = scan["start"] + p.step_m * d
            q = q - (float((q - plane) @ n) - lift) * n
            R = self._reachable_R(ctx, q, scan["pad_R"])
            run.values["scan_reversed"] = True
        if R is None:
            raise UnreachablePoseError(
                f"the arm reaches the face no further at {np.round(q, 4).tolist()} (the pad "
                "either way round, the scan both ways across the face)")
        self._go(ctx, run, now, up, q, R, plane, n)

    def _go(self, ctx: SkillContext, run: SkillRun, now: Pose, up: np.ndarray, q: np.ndarray,
            R: np.ndarray, plane: np.ndarray, n: np.ndarray, followable_only: bool = False) -> None:
        scan = run.scratch[_SCAN]
        poses = [_pose_with(now, q, R)]
        if float((up - now.position) @ n) > 1e-3:
            poses.insert(0, _pose_with(now, up, None))
        self.go_through(ctx, poses, self.p.speed_m_s, 30.0, surface=(plane, n), box=_object_box(run, ctx), run=run,
                        followable_only=followable_only)
        scan["pad_R"] = R
        run.raise_event("stepped")

    @staticmethod
    def _reachable_R(ctx: SkillContext, q: np.ndarray, R: np.ndarray) -> np.ndarray | None:
        """``R`` or ``R`` turned half round the normal (the short side still leads), the
        nearer to the pad's orientation now first; of those, the first the arm reaches at
        ``q`` from its joints now (a local solution: the path the controller follows), else
        the first it reaches at all (IK restarts: another configuration, which the
        controller may reach only by winding a joint onto its limit and the others through
        a singularity); ``None`` if neither."""
        now = ctx.controller.commanded_pose
        cands = sorted((R, R @ np.diag([-1.0, -1.0, 1.0])),
                       key=lambda Rc: -float(np.trace(now.R.T @ Rc)))   # the smaller turn first
        q0 = ctx.robot.joint_state().q
        for restarts in (0, None):
            for Rc in cands:
                try:
                    kw = {} if restarts is None else {"restarts": restarts}
                    ctx.model.ik(Pose(q, _pose_with(now, None, Rc).quat_xyzw), q0=q0, **kw)
                    return Rc
                except UnreachablePoseError:
                    continue
        return None

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self.skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)


def _across_candidates(asked: float) -> list[float]:
    """Angles over the edge to try, the asked one first: flatter ones, then steeper."""
    out = [asked]
    for a in (asked - 10.0, asked + 10.0, asked - 15.0, asked + 20.0, 10.0):
        if 5.0 <= a <= 60.0 and all(abs(a - b) > 1.0 for b in out):
            out.append(a)
    return out


class PlaceParams(StrictModel):
    model_config = {"title": "place_across_edge"}
    tilt_deg: float = param(0.0, "deg", "pitch of the pad about its y axis (the tracking skill's start)", ge=-45, le=45)
    across_deg: float = param(25.0, "deg", "the pad normal turned from the face's normal over the edge", ge=0, le=80)
    clearance_m: float = param(0.012, "m", "stand-off of the pad from the edge along the pad normal (of its nearest point: the pitched end, the turned side)", ge=0.0, le=0.1)
    speed_m_s: float = param(0.05, "m/s", "linear speed limit", gt=0.0, le=0.5)
    lift_m: float = param(0.02, "m", "back off this much from the face first", ge=0.0, le=0.2)


@primitive("place_across_edge", PlaceParams, kind="movement", events=("placed",))
class PlaceAcrossEdge(_MoveTo):
    """Put the pad across the edge the scan found: long side along it, normal ``across_deg``
    over it from the face, pitched by ``tilt_deg``, ``clearance_m`` off it. Without an edge
    imprint (the scan bracketed the border between a face touch and a miss) the edge is taken
    across the scan direction, midway between the face's last known point under the pad and
    the miss. Publishes ``edge_prior`` (point, direction, face normal, outward, source) and,
    with a region prior, ``estimate.values['object_box_w']`` (the box the object is believed
    to be in, for the joint moves of the skills after it)."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        scan = run.scratch.get(_SCAN) or {}
        if "normal" not in scan:
            raise SkillRuntimeError("place_across_edge needs a face scan first")
        n = scan["normal"]
        edge = scan.get("edge")
        if edge is None:
            if "miss" not in scan or "face_point" not in scan:
                raise SkillRuntimeError("place_across_edge: the scan found no edge")
            d = scan["direction"]
            w_face = 0.5 * ctx.robot.tactile_spec.rows * ctx.robot.tactile_spec.pitch_m
            lo = scan["face_point"] + w_face * d      # the face went on at least to here
            hi = scan["miss"] + 0.5 * run.pad_size_m[1] * d   # and ended before here
            point = 0.5 * (lo + hi)
            point = point - float((point - scan["face_contacts"][-1]) @ n) * n
            edge = {"point": point, "direction": np.cross(n, d), "outward": d, "source": "bracket"}
        e = unit(edge["direction"], "edge direction")
        e = e - float(e @ n) * n
        e = e / float(np.linalg.norm(e))
        if edge["outward"] is None:  # a line under the pad: no face beside it to turn away from
            out = np.cross(n, e)
            angles = [0.0]
        else:
            out = edge["outward"] - float(edge["outward"] @ n) * n - float(edge["outward"] @ e) * e
            angles = _across_candidates(p.across_deg)
        out = out / float(np.linalg.norm(out))
        now = ctx.controller.commanded_pose
        q_now = ctx.robot.joint_state().q
        tried: list[float] = []
        half_l, half_w = 0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1]
        lo, hi = _object_box(run, ctx)
        # the arm may not reach every way of lying across the edge: the asked one first, then
        # flatter and steeper ones, each with the pad turned either way round; of those it
        # reaches, the first whose way there keeps the links (all but the wrist and the
        # sensor) LINK_RADIUS_M above the face's plane where they are over the object's likely
        # box (the object lies behind its face), else the one that comes closest to it (a
        # link swept into the object at speed is a one-tick impulse of hundreds of newtons:
        # a safety trip, not a force the guards can stop); and of those, one whose way the
        # arm follows from its configuration (or lifted round it: go_through) before one it
        # would not (bench Panda pose 7: a clear way the arm did not follow, 37 mm off)
        sing = float(ctx.controller.singular_value_threshold)

        def follows(poses: list[Pose]) -> bool:
            if followable(ctx.model, q_now, now, poses, min_singular=sing):
                return True
            return lifted_way(ctx.model, q_now, now, poses[-1], (edge["point"], n), lo, hi,
                              pad_half_m=(half_l, half_w), min_singular=sing) is not None

        best: tuple[tuple[bool, bool, float], list[Pose]] | None = None
        for across in angles:
            b = math.radians(across)
            z = -(math.cos(b) * n + math.sin(b) * out)
            for sign in (1.0, -1.0):
                x = sign * (e if float(e @ now.R[:, 0]) >= 0 else -e)
                Rc = tilt_about_y(np.column_stack([x, np.cross(z, x), z]), math.radians(p.tilt_deg))
                # the stand-off is the pad's nearest point's: its pitched end and its turned
                # side come closer to the edge than its centre
                off = p.clearance_m + half_l * math.sin(math.radians(abs(p.tilt_deg))) + half_w * math.sin(b)
                cand = Pose(edge["point"] - off * Rc[:, 2], _pose_with(now, None, Rc).quat_xyzw)
                try:
                    ctx.model.ik(cand, q0=q_now)
                except UnreachablePoseError:
                    tried.append(across)
                    continue
                poses = self._way(ctx, now, n, cand, Rc, q_now)
                try:
                    g0, g = pose_path_gap(ctx.model, q_now, poses, lo, hi, face=(edge["point"], n))
                    clear = g >= min(LINK_RADIUS_M, g0 - 1e-3)
                    ok = clear and follows(poses)
                except UnreachablePoseError:
                    # a pose on the way did not solve from the last: the arm does not follow
                    # it from its configuration; a lifted way round (a joint move whose links
                    # keep off the box) is as good as a clear one, else last choice
                    g0, g = np.inf, -np.inf
                    clear = ok = follows(poses)
                    if ok:
                        g = LINK_RADIUS_M
                if best is None or (ok, clear, g) > best[0]:
                    best = ((ok, clear, g), poses)
                    run.values["across_deg"] = across
                if ok:
                    break
            if best is not None and best[0][0]:
                break
        if best is None:
            raise UnreachablePoseError(
                f"place_across_edge: the arm cannot put the pad across the edge found at "
                f"{[round(float(v), 4) for v in edge['point']]} (tried {sorted(set(tried))} deg over it, "
                "either way round)")
        (_, _, gap), poses = best
        run.values["place_link_gap_m"] = round(float(gap), 4) if math.isfinite(gap) else None
        if run.params.get("region_center"):
            # where the object is believed to be, for the skills after this one (their
            # joint moves keep the links off it: room_along_edge)
            ctx.estimate.values["object_box_w"] = {"lo": [float(v) for v in lo], "hi": [float(v) for v in hi]}
        run.values["edge_prior"] = {"point": [float(v) for v in edge["point"]], "direction": [float(v) for v in e],
                                    "face_normal": [float(v) for v in n], "outward": [float(v) for v in out] if edge["outward"] is not None else None,
                                    "source": edge["source"]}
        self.go_through(ctx, poses, p.speed_m_s, 40.0, surface=(edge["point"], n), box=(lo, hi), run=run)
        run.raise_event("placed")

    def _way(self, ctx: SkillContext, now: Pose, n: np.ndarray, target: Pose, R: np.ndarray,
             q_now: np.ndarray) -> list[Pose]:
        """The lifted way to ``target`` (off the face along ``n``, then in over the edge) as
        far as the arm reaches it: the full lift, half of it, none."""
        p = self.p
        for lift in (p.lift_m, 0.5 * p.lift_m):
            if lift <= 0.0:
                break
            try:
                q_up = ctx.model.ik(_pose_with(now, now.position + lift * n, None), q0=q_now)
                ctx.model.ik(_pose_with(now, target.position - lift * R[:, 2], R), q0=q_up)
            except UnreachablePoseError:
                continue
            return [_pose_with(now, now.position + lift * n, None),
                    _pose_with(now, target.position - lift * R[:, 2], R), target]
        return [target]


class TurnOverEdgeParams(StrictModel):
    model_config = {"title": "turn_over_edge"}
    angle_deg: float = param(15.0, "deg", "turn of the pad about the edge, away from the face", gt=0.0, le=60.0)
    clearance_m: float = param(0.01, "m", "stand-off of the pad's nearest point from the edge", ge=0.0, le=0.1)
    speed_m_s: float = param(0.03, "m/s", "linear speed limit", gt=0.0, le=0.5)


@primitive("turn_over_edge", TurnOverEdgeParams, kind="movement", events=("turned", "no_edge_seen", "unreachable"))
class TurnOverEdge(_MoveTo):
    """After a contact that pressed a face beside an edge (the imprint of the last recorded
    contact: a pressed surface bounded by the edge, inside the pad: the pad lies too flat on
    the face), turn the pad ``angle_deg`` about that edge, away from the face (its normal
    towards the outward side), its centre line over the edge and ``clearance_m`` off it: the
    next touch meets the edge line, not the face (where the arm does not reach that, the pad
    turned half round its normal, then two thirds of the turn). The pad's pitch along the
    edge is kept, and
    the turned normal becomes the skill's approach (``SkillRun.approach_w``: the steps along
    the edge keep it). Raises ``turned``; ``no_edge_seen`` (and does not move) when the last
    imprint shows no face boundary (a flush face, a line, no tactile contact): nothing to turn
    over; ``unreachable`` (and does not move) when the arm does not reach the turned pose."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        f, pose = run.last_tactile, run.last_tool_pose
        seen = imprint_edge_w(f, pose) if isinstance(f, TactileFeatures) and pose is not None else None
        if seen is None:
            self.target, self.skip = now, True
            run.raise_event("no_edge_seen")
            return
        self.skip = False
        point, e, out = seen
        z = pose.R[:, 2]
        out = out - float(out @ z) * z - float(out @ e) * e
        out = out / float(np.linalg.norm(out))
        # turn about the edge so that the pad normal (-z) moves towards the outward side
        sign = 1.0 if float(np.cross(e, z) @ -out) > 0 else -1.0
        centre = point + float((now.position - point) @ e) * e   # the pad centre's place on the edge
        half_l, half_w = 0.5 * run.pad_size_m[0], 0.5 * run.pad_size_m[1]
        # the turned pad as it lies, else turned half round its normal (the same pad on the
        # edge; the arm may reach only one), else turned two thirds as far
        q0, error, target = ctx.robot.joint_state().q, None, None
        for angle, flip in ((p.angle_deg, False), (p.angle_deg, True), (2.0 * p.angle_deg / 3.0, False),
                            (2.0 * p.angle_deg / 3.0, True)):
            R = Rotation.from_rotvec(sign * math.radians(angle) * e).as_matrix() @ now.R
            if flip:
                R = R @ np.diag([-1.0, -1.0, 1.0])
            tilt = math.asin(min(1.0, abs(float(R[:, 2] @ e))))   # the pad pitched along the edge
            off = p.clearance_m + half_w * math.sin(math.radians(angle)) + half_l * math.sin(tilt)
            cand = Pose(centre - off * R[:, 2], _pose_with(now, None, R).quat_xyzw)
            try:
                ctx.model.ik(cand, q0=q0)
            except UnreachablePoseError as exc:
                error = error or exc
                continue
            target = cand
            break
        if target is None:
            self.target, self.skip = now, True
            run.values["turn_over_edge_unreachable"] = str(error)[:200]
            run.raise_event("unreachable")
            return
        self.go_through(ctx, [target], p.speed_m_s, 30.0)
        # the steps that follow keep this approach (the first contact fixed the flat one)
        run.approach_w = R[:, 2].copy()
        run.values["turned_over_edge_deg"] = float(run.values.get("turned_over_edge_deg", 0.0)) + angle
        run.raise_event("turned")

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self.skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)
