"""The arm's configuration under a pad that stays where it is: ``reconfigure`` (another
configuration with room to level the pad, after a zero-force alignment was blocked) and
``room_along_edge`` (one from which the arm follows the edge the pad lies across both ways)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.types import Pose
from skills.base import SkillContext
from skills.edge_search.region import _object_box
from skills.primitives import PrimitiveStatus, SkillRun, _MoveTo, param, primitive
from skills.transit import followable, followable_length, lifted_way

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
                             # (the default binds this iteration's target; mypy cannot infer such a lambda)
                             accept=lambda q, pose, t=target: accept_full(q, pose, t),  # type: ignore[misc]
                             extra_seeds=RECONFIGURE_SEEDS)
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
