"""Putting the pad over the edge found: ``place_across_edge`` (across the edge the scan found,
publishing ``edge_prior``) and ``turn_over_edge`` (turn the pad about an edge its last imprint
showed, away from the face)."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.haptic.tactile import TactileFeatures
from explore.types import Pose
from skills.base import SkillContext
from skills.edge_search.imprint import imprint_edge_w
from skills.edge_search.region import _SCAN, _object_box
from skills.expr import SkillRuntimeError
from skills.geometry import tilt_about_y, unit
from skills.primitives import PrimitiveStatus, SkillRun, _MoveTo, _pose_with, param, primitive
from skills.transit import LINK_RADIUS_M, followable, lifted_way, pose_path_gap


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
        """Choose the edge (the scan's imprint, else across the bracket), then the first way of
        lying across it the arm reaches and follows (see the comments), and move there.

        Long because the choice is one ordered search (the asked way, flatter and steeper
        ones, either way round, clear of the object's box, followed from the configuration)
        on the same edge, poses and scan state, read top to bottom."""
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
        assert pose is not None  # seen needs the pose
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
