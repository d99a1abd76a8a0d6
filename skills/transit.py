"""Free-space transits in joint space: which IK solution to go to, and whether the way there
keeps the arm off the object.

A pad pose far from where the arm is (behind the robot, beside it, turned round) is a bad
target for a straight line of the tool: that line may pass the base column, a singularity
or a joint limit, and the last joint may have to turn by a whole turn on the way. A transit
goes instead along the straight line in *joint* space
(:meth:`explore.haptic.motion.CartesianController.set_joint_target`) to one IK solution of
the target, chosen here:

- :func:`ik_choices` collects solutions from several seeds (the joints now, joint 0 turned
  towards the target, the model's default restarts) and :func:`choose_solution` takes the
  one nearest the joints now, keeping away from the joint limits (the last Cartesian moves
  near the object must not start at a limit);
- :func:`path_clear` checks the joint line against a box the object is believed to be in
  (points along the links, each with a radius): a transit that would sweep a link through
  it goes through a via pose backed off along the approach instead (:func:`plan_transit`).

Pure kinematics on the skill's :class:`~explore.haptic.motion.ArmModel`: no simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from explore.errors import UnreachablePoseError
from explore.haptic.motion import ArmModel
from explore.types import Pose

__all__ = ["Transit", "choose_solution", "followable", "followable_length", "ik_choices", "lifted_way", "link_points",
           "path_clear", "plan_transit", "pose_path_gap"]

#: radius kept around the arm's links (m): the iiwa's and the Panda's are 6-7 cm thick
LINK_RADIUS_M = 0.07
#: joints nearer than this to a limit (rad) make a solution worse (see choose_solution)
LIMIT_COMFORT_RAD = math.radians(15.0)
#: the steps of the tool's path at which followable() checks it, and the largest joint
#: change between two of them that counts as following (a bigger one is a switch of branch)
FOLLOW_STEP_M = 0.005
FOLLOW_STEP_RAD = math.radians(5.0)
FOLLOW_MAX_JOINT_STEP_RAD = 0.25
#: how far lifted_way lifts the pad off the surface for a joint-space transit (m): the
#: first the arm reaches and follows (0: the joint move from where the pad is)
LIFTS_M = (0.04, 0.02, 0.0)
#: how far above the surface's plane lifted_way keeps the pad's corners on a joint move (m)
SURFACE_MARGIN_M = 0.003


def ik_choices(model: ArmModel, target: Pose, q_now: NDArray, restarts: int = 4,
               extra_seeds: int = 0) -> list[NDArray]:
    """Distinct IK solutions of ``target`` from a few seeds (may be empty): the joints now,
    joint 0 turned towards the target, mid-range, and ``extra_seeds`` drawn uniformly inside
    the limits from a fixed-seed generator (other branches and elbow positions of a
    redundant arm; the answer depends on the inputs only)."""
    seeds = [np.asarray(q_now, dtype=float)]
    az = math.atan2(float(target.position[1]), float(target.position[0]))
    turned = seeds[0].copy()
    turned[0] = float(np.clip(az, model.ik_lower[0], model.ik_upper[0]))
    seeds.append(turned)
    seeds.append(model.mid_range)
    if extra_seeds:
        rng = np.random.default_rng(0)
        seeds.extend(rng.uniform(model.ik_lower, model.ik_upper) for _ in range(extra_seeds))
    out: list[NDArray] = []
    for k, s in enumerate(seeds):
        try:
            _add_distinct(out, model.ik(target, q0=s, restarts=restarts if k < 3 else 0))
        except UnreachablePoseError:
            continue
    return out


def _add_distinct(solutions: list[NDArray], q: NDArray) -> None:
    """Append ``q`` unless a solution within 1 mrad on every joint is there already."""
    if all(float(np.max(np.abs(q - o))) > 1e-3 for o in solutions):
        solutions.append(q)


def _limit_penalty(model: ArmModel, q: NDArray) -> float:
    """Grows (quadratically, rad) as joints come inside the comfort band of their limits."""
    near = np.minimum(q - model.ik_lower, model.ik_upper - q)
    short = np.clip(LIMIT_COMFORT_RAD - near, 0.0, None)
    return 20.0 * float(np.sum(short ** 2)) / LIMIT_COMFORT_RAD


def _cost(model: ArmModel, q: NDArray, q_now: NDArray) -> float:
    """Joint travel plus the limit penalty."""
    return float(np.sum(np.abs(q - q_now))) + _limit_penalty(model, q)


def choose_solution(model: ArmModel, solutions: list[NDArray], q_now: NDArray) -> NDArray:
    """The solution with the least joint travel from ``q_now``, limits penalised."""
    if not solutions:
        raise ValueError("no IK solution to choose from")
    return min(solutions, key=lambda q: _cost(model, q, q_now))


def link_points(model: ArmModel, q: NDArray, per_segment: int = 3) -> NDArray:
    """Points along the arm at ``q`` (world, m): the joint origins from the second joint on,
    the tool frame, and ``per_segment`` points between consecutive ones."""
    pin.forwardKinematics(model.model, model.data, np.asarray(q, dtype=float))
    fid = model.tool_frame_id
    tool = pin.updateFramePlacement(model.model, model.data, fid).translation.copy()
    origins = [model.data.oMi[i].translation.copy() for i in range(2, model.model.njoints)] + [tool]
    pts = [origins[0]]
    for a, b in zip(origins[:-1], origins[1:], strict=False):
        for k in range(1, per_segment + 1):
            pts.append(a + (b - a) * (k / per_segment))
    return np.asarray(pts)


def _box_distance(points: NDArray, lo: NDArray, hi: NDArray) -> NDArray:
    d = np.maximum(np.maximum(lo - points, points - hi), 0.0)
    return np.sqrt(np.sum(d * d, axis=1))


def _tool_line(a: Pose, b: Pose, n: int) -> list[Pose]:
    """``n`` poses on the tool's straight line from ``a`` to ``b`` (its end included, its
    start not): positions on the segment, orientations slerped."""
    slerp = Slerp([0.0, 1.0], Rotation.from_quat([a.quat_xyzw, b.quat_xyzw]))
    return [Pose(a.position + s * (b.position - a.position), slerp([s])[0].as_quat())
            for s in np.linspace(0.0, 1.0, n + 1)[1:]]


def pose_path_gap(model: ArmModel, q_now: NDArray, poses: list[Pose], box_lo: NDArray, box_hi: NDArray,
                  face: tuple[NDArray, NDArray] | None = None, skip_near_tool_m: float = 0.2,
                  samples_per_leg: int = 6, radius_m: float = LINK_RADIUS_M) -> tuple[float, float]:
    """How close the links come to the box ``[box_lo, box_hi]`` on the way through ``poses``
    (tool moves from where the arm is, one after the other), as ``(at the start, on the
    way)`` in m: the configurations along each leg (``samples_per_leg`` poses interpolated,
    the IK seeded from the last: the path a differential controller follows), the link
    points (:func:`link_points`) farther than ``skip_near_tool_m`` from the tool — the wrist
    and the sensor are near the object on purpose; what they meet the outside-contact guard
    feels. With ``face`` (a point on a face of the object and its outward normal) a link
    point's gap is its height over that face's plane where it lies within ``radius_m`` of
    the box (a convex object lies behind each of its faces; beside the box a link may pass
    below the face's level), else inf. Raises ``UnreachablePoseError`` where a pose on the
    way is out of reach."""
    def gap(q: NDArray) -> float:
        pts = link_points(model, q)
        pts = pts[np.linalg.norm(pts - pts[-1], axis=1) > skip_near_tool_m]
        if not len(pts):
            return np.inf
        d = _box_distance(pts, box_lo, box_hi)
        if face is None:
            return float(np.min(d))
        h = (pts - np.asarray(face[0], dtype=float)) @ np.asarray(face[1], dtype=float)
        h = np.where(d <= radius_m, h, np.inf)
        return float(np.min(h))

    q = np.asarray(q_now, dtype=float)
    start = gap(q)
    worst = np.inf
    a = model.fk(q)
    for b in poses:
        for pose in _tool_line(a, b, samples_per_leg):
            q = model.ik(pose, q0=q, restarts=0)
            worst = min(worst, gap(q))
        a = b
    return start, worst


def path_clear(model: ArmModel, q_a: NDArray, q_b: NDArray, box_lo: NDArray, box_hi: NDArray,
               radius_m: float = LINK_RADIUS_M, samples: int = 16) -> bool:
    """Whether the joint line ``q_a`` → ``q_b`` keeps every link point ``radius_m`` off the
    axis-aligned box ``[box_lo, box_hi]`` (world), checked at ``samples`` + 1 configurations;
    a point nearer than that at an end already (the pad and the wrist start at the object)
    must not come nearer than it is at its ends. Point by point: the pad inside the box at
    both ends says nothing about the upper arm swinging through it (with one limit for the
    whole arm, a box around the pad let every path pass: bench Panda pose 1, the upper arm
    swept into the object beside the robot's shoulder at 0.5 rad/s, 2600 N)."""
    qa, qb = np.asarray(q_a, dtype=float), np.asarray(q_b, dtype=float)

    def gaps(q: NDArray) -> NDArray:
        return _box_distance(link_points(model, q), box_lo, box_hi)

    limit = np.minimum(radius_m, np.minimum(gaps(qa), gaps(qb)) - 1e-3)
    for s in np.linspace(0.0, 1.0, samples + 1)[1:-1]:
        if np.any(gaps(qa + s * (qb - qa)) < limit):
            return False
    return True


@dataclass(frozen=True)
class Transit:
    """A planned transit: a joint move to ``q_via`` (the pose ``via``), then, when ``via`` is
    not the target, the straight tool line from ``via`` to the target. ``clear`` is false
    when no way was found that keeps off the box (the direct one is given)."""

    q_via: NDArray
    via: Pose
    direct: bool
    clear: bool


def plan_transit(model: ArmModel, q_now: NDArray, target: Pose, approach: NDArray,
                 box_lo: NDArray, box_hi: NDArray, backoffs_m: tuple[float, ...] = (0.15, 0.3),
                 deep: Pose | None = None) -> Transit:
    """A way from ``q_now`` to ``target``: straight in joint space where the links keep off
    the box; else a joint move to the target backed off along ``approach`` by one of
    ``backoffs_m`` (then the tool's straight line along the approach). With ``deep`` (the
    pad further along the approach, where the touch may end), the target's solution is taken
    on the branch of the one that reaches ``deep`` best away from the limits: the straight
    touch from the target then does not fold a joint onto its limit on the way. Raises
    :class:`UnreachablePoseError` when the target has no IK solution."""
    sols = ik_choices(model, target, q_now)
    if not sols:
        model.ik(target, q0=q_now)  # raises with the residual and the target
    ref = None
    if deep is not None:
        deeps = ik_choices(model, deep, q_now)
        if deeps:
            ref = min(deeps, key=lambda q: _cost(model, q, q_now) + 10.0 * _limit_penalty(model, q))
            try:
                _add_distinct(sols, model.ik(target, q0=ref, restarts=0))
            except UnreachablePoseError:
                pass
    if ref is not None:
        q_goal = min(sols, key=lambda q: _cost(model, q, q_now) + float(np.sum(np.abs(q - ref))))
    else:
        q_goal = choose_solution(model, sols, q_now)
    if path_clear(model, q_now, q_goal, box_lo, box_hi):
        return Transit(q_goal, target, True, True)
    # the other solutions, then via poses backed off along the approach
    for q in sorted(sols, key=lambda s: _cost(model, s, q_now)):
        if q is not q_goal and path_clear(model, q_now, q, box_lo, box_hi):
            return Transit(q, target, True, True)
    z = np.asarray(approach, dtype=float)
    for back in backoffs_m:
        via = Pose(target.position - back * z, target.quat_xyzw)
        vs = ik_choices(model, via, q_now)
        for q in sorted(vs, key=lambda s: _cost(model, s, q_now)):
            if path_clear(model, q_now, q, box_lo, box_hi):
                return Transit(q, via, False, True)
    return Transit(q_goal, target, True, False)


def followable(model: ArmModel, q_now: NDArray, start: Pose, poses: list[Pose],
               step_m: float = FOLLOW_STEP_M, step_rad: float = FOLLOW_STEP_RAD,
               max_joint_step_rad: float = FOLLOW_MAX_JOINT_STEP_RAD, min_singular: float = 0.0) -> bool:
    """Whether a differential controller can follow the tool's straight lines from ``start``
    (the arm at ``q_now``) through ``poses``: positions on the line, orientations slerped,
    sampled at most ``step_m`` and ``step_rad`` apart, each solved by the IK from the last
    solution without restarts (the local solution the controller's tick moves to). False
    where a sample does not solve, or a joint changes by more than ``max_joint_step_rad``
    between two samples: the local IK jumped to another branch, which the controller reaches
    only through a joint limit or a singularity (the IK check of the end pose alone passes
    such a way: a turn of the pad by half a turn about its normal, the last joint a few
    tenths of a radian from its limit). With ``min_singular`` (the controller's
    ``singular_value_threshold``) also false where, at a sample on the way, the Jacobian of
    the joints not at a limit has a singular value below it: the controller damps the motion
    there and falls behind (a joint held at its limit takes a rank from the others)."""
    lo, hi = model.ik_lower + 1e-3, model.ik_upper - 1e-3

    q = np.asarray(q_now, dtype=float)
    a = start
    for b in poses:
        d_m, d_rad = a.distance_to(b)
        n = max(1, int(math.ceil(max(d_m / step_m, d_rad / step_rad))))
        for pose in _tool_line(a, b, n):
            try:
                q_next = model.ik(pose, q0=q, restarts=0)
            except UnreachablePoseError:
                return False
            if float(np.max(np.abs(q_next - q))) > max_joint_step_rad:
                return False
            if min_singular > 0.0:
                free = (q_next > lo) & (q_next < hi)
                J = model.jacobian(q_next)[:, free]
                if J.shape[1] < 6 or float(np.linalg.svd(J, compute_uv=False)[-1]) < min_singular:
                    return False
            q = q_next
        a = b
    return True


def followable_length(model: ArmModel, q_now: NDArray, start: Pose, direction: NDArray, max_m: float,
                      step_m: float = FOLLOW_STEP_M, min_singular: float = 0.0) -> float:
    """How far (m, at most ``max_m``) the tool can be moved from ``start`` (the arm at
    ``q_now``) along ``direction`` (world), its orientation kept, by a differential
    controller: up to the last of the samples ``step_m`` apart that :func:`followable` would
    pass (a local IK solution, no branch jump, no singular value of the free joints' Jacobian
    below ``min_singular``)."""
    d = np.asarray(direction, dtype=float)
    d = d / float(np.linalg.norm(d))
    lo, hi = model.ik_lower + 1e-3, model.ik_upper - 1e-3
    q, done = np.asarray(q_now, dtype=float), 0.0
    while done + step_m <= max_m + 1e-9:
        pose = Pose(start.position + (done + step_m) * d, start.quat_xyzw)
        try:
            q_next = model.ik(pose, q0=q, restarts=0)
        except UnreachablePoseError:
            break
        if float(np.max(np.abs(q_next - q))) > FOLLOW_MAX_JOINT_STEP_RAD:
            break
        if min_singular > 0.0:
            free = (q_next > lo) & (q_next < hi)
            J = model.jacobian(q_next)[:, free]
            if J.shape[1] < 6 or float(np.linalg.svd(J, compute_uv=False)[-1]) < min_singular:
                break
        q, done = q_next, done + step_m
    return done


def lifted_way(model: ArmModel, q_now: NDArray, now: Pose, target: Pose,
               surface: tuple[NDArray, NDArray], box_lo: NDArray, box_hi: NDArray,
               pad_half_m: tuple[float, float] = (0.0, 0.0), margin_m: float = SURFACE_MARGIN_M,
               lifts_m: tuple[float, ...] = LIFTS_M, min_singular: float = 0.0,
               accept: Callable[[NDArray, Pose], bool] | None = None,
               extra_seeds: int = 0) -> list[Pose | NDArray] | None:
    """A way from ``now`` (the arm at ``q_now``) to ``target`` near a surface whose straight
    tool line the arm cannot follow (:func:`followable`). ``surface`` is a point on the
    surface and its outward normal: for a convex object, a face's plane, which the object
    lies behind. Lift the pad along the normal by the first of ``lifts_m`` the arm reaches
    and follows (0: no lift), a joint-space move to an IK solution of ``target`` lifted the
    same (one of :func:`ik_choices`, the least joint travel first, whose joint line keeps the
    links off the box ``[box_lo, box_hi]`` (:func:`path_clear`) and the pad's corners
    (``pad_half_m``: half its length and width) ``margin_m`` above the surface's plane, or
    where an end is lower, no lower than the ends less 2 mm: the pad, turned and swung on a
    joint line, does not dip into the surface), then straight in to ``target`` (the lift and
    the way in checked by :func:`followable` with ``min_singular``). With ``accept`` only
    solutions ``q`` of the lifted target (``over``) for which ``accept(q, over)`` holds, from
    :func:`ik_choices` with ``extra_seeds`` (a way to another configuration of the arm with
    the pad where it is: ``target`` = ``now``). As legs:
    poses (tool lines) and joint vectors (joint moves); ``None`` when no lift, solution or
    clear line is found."""
    p0, z = np.asarray(surface[0], dtype=float), np.asarray(surface[1], dtype=float)
    hx, hy = pad_half_m
    corners = np.array([[sx * hx, sy * hy, 0.0] for sx in (-1.0, 1.0) for sy in (-1.0, 1.0)])

    def low(q: NDArray) -> float:
        pose = model.fk(q)
        return float(np.min((corners @ pose.R.T + pose.position - p0) @ z))

    def pad_clear(qa: NDArray, qb: NDArray, samples: int = 16) -> bool:
        floor = min(margin_m, low(qa) - 0.002, low(qb) - 0.002)
        return all(low(qa + s * (qb - qa)) >= floor for s in np.linspace(0.0, 1.0, samples + 1)[1:-1])

    for h in lifts_m:
        up = Pose(now.position + h * z, now.quat_xyzw)
        over = Pose(target.position + h * z, target.quat_xyzw)
        if h > 0.0:
            try:
                q_up = model.ik(up, q0=q_now, restarts=0)
            except UnreachablePoseError:
                continue
            if not followable(model, q_now, now, [up], min_singular=min_singular):
                continue
        else:
            q_up = np.asarray(q_now, dtype=float)
        for q_over in sorted(ik_choices(model, over, q_up, extra_seeds=extra_seeds),
                             key=lambda s: _cost(model, s, q_up)):
            if accept is not None and not accept(q_over, over):
                continue
            if not (path_clear(model, q_up, q_over, box_lo, box_hi) and pad_clear(q_up, q_over)):
                continue
            if h == 0.0:
                return [q_over]
            if followable(model, q_over, over, [target], min_singular=min_singular):
                return [up, q_over, target]
    return None
