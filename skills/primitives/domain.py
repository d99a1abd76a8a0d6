"""Domain primitives: they build the skill's estimates (contacts, corners, edges, regions).

record_contact, detect_corner, edge_under_pad, mark_corner, align_to_edge_estimate,
step_along_edge, reverse_direction, fit_edge and classify_region, with what the continuous engine and the
raw-log replay share (:func:`edge_evidence`, :func:`tactile_corner`). The find_edge skill's
primitives are in :mod:`skills.edge_search`.
"""
from __future__ import annotations

import math
from typing import Any, Literal

import numpy as np
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.haptic.fusion import Contact, ContactKind, as_border_bound
from explore.haptic.tactile import ContactType, TactileFeatures, truncated_side
from explore.types import Pose
from skills.base import SkillContext
from skills.expr import SkillRuntimeError
from skills.geometry import aligned_rotation, imprint_end, pad_pose_touching, segment_on_line, tilt_about_y
from skills.primitives.registry import (
    Primitive,
    PrimitiveStatus,
    SkillRun,
    Vec3,
    _MoveTo,
    _pose_with,
    param,
    primitive,
    weighted_line,
)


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


def _leading_side(run: SkillRun, pose: Pose) -> float:
    """+1 when the pad's +x side leads in the travel direction (``run.direction`` along the
    edge estimate, else along the pad's x axis), else −1."""
    line = run.edge_line()
    travel = run.direction * (line[1] if line is not None else pose.R[:, 0])
    return 1.0 if float(travel @ pose.R[:, 0]) >= 0 else -1.0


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
        pt = tactile_corner(f, pose, ctx.robot.tactile_spec, _leading_side(run, pose), self.p.min_columns, self.p.margin_taxels,
                            self.p.zmp_tol_m, math.radians(self.p.max_angle_deg))
        if pt is not None:
            run.corner_found = True
            run.add_corner(ctx, pt, "ts")
            run.raise_event("corner")
        return PrimitiveStatus.DONE


class EdgeUnderPadParams(DetectCornerParams):
    model_config = {"title": "edge_under_pad"}
    min_contacts: int = param(0, description="only once this many edge contacts were recorded", ge=0)


@primitive("edge_under_pad", EdgeUnderPadParams, kind="domain", events=("edge_under_pad",))
class EdgeUnderPad(Primitive):
    """Does the tactile sensor see the edge run on under the pad now (after a press that
    stopped ``oblique``, before the pad departs)?

    A press that the object pushes sideways says only that the pressing direction is
    blocked: at the edge's end the pad's side meets the corner, but a pad rolled close to
    one face meets that face with its side mid-edge too (the Panda on a box edge tilted
    20°, its pad 24° off the side face: 7 N across the pad at 3 N along it, the tactile
    image an edge line along the pad). Raises ``edge_under_pad`` when the current contact
    is a TS-contact that is edge evidence (:func:`edge_evidence`: a line along the pad,
    not a face), not cut off by a long side of the array, and whose imprint does not end
    on the pad (:func:`tactile_corner`, with the travel direction's leading side): then
    the edge has not ended here, and the press's contact may be recorded. Nothing
    otherwise (no imprint, a face, a bound, an end on the pad)."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        s = ctx.haptic.state
        c, f, pose = s.contact, s.tactile, s.tool_pose
        if c is None or c.kind is not ContactKind.TS or not isinstance(f, TactileFeatures) or pose is None:
            return PrimitiveStatus.DONE
        if len(run.edge_contacts) < self.p.min_contacts or f.contact_type is not ContactType.EDGE:
            return PrimitiveStatus.DONE
        spec = ctx.robot.tactile_spec
        if edge_evidence(c) != "edge" or truncated_side(f, spec) is not None:
            return PrimitiveStatus.DONE
        if tactile_corner(f, pose, spec, _leading_side(run, pose), self.p.min_columns, self.p.margin_taxels, self.p.zmp_tol_m,
                          math.radians(self.p.max_angle_deg)) is not None:
            return PrimitiveStatus.DONE
        run.values["oblique_edge_contacts"] = int(run.values.get("oblique_edge_contacts", 0)) + 1
        run.raise_event("edge_under_pad")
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
    ts = [np.asarray(k, float) for k, src in zip(run.outputs.corners, sources, strict=False) if src == "ts"]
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
        located = [k for k, e in zip(cs, ev, strict=False) if e in ("edge", "border")]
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
                    "oblique_contacts": int(run.values.get("oblique_edge_contacts", 0)),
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
