"""The face scan: ``scan_update`` reads each touch (a face, an imprint edge to confirm, a miss, a
first touch that was no face) and updates the scan's bracket; ``scan_step`` moves the pad to
the next touch across the face, towards its boundary."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.haptic.fusion import ContactKind
from explore.haptic.tactile import ContactType, TactileFeatures
from explore.types import Pose
from skills.base import SkillContext
from skills.edge_search.imprint import _strip, imprint_edge_w
from skills.edge_search.region import _SCAN, _object_box
from skills.expr import SkillRuntimeError
from skills.geometry import unit
from skills.primitives import Primitive, PrimitiveStatus, SkillRun, Vec3, _MoveTo, _pose_with, param, primitive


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
        """Classify the last touch and update the scan (the class docstring's rules, in order).

        Long because it is the class docstring's rules in their order, read top to bottom:
        one touch is classified once, each rule reading and updating the same scan state
        (``run.scratch[_SCAN]``)."""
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
            assert f.edge_direction is not None  # line says so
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
        """Choose the next point of the scan (beside a first touch, across an imprint, over its
        centre, ``step_m`` on or halfway to the miss) and the way there the arm reaches, and
        move.

        Long because the cases (retouch, confirm, recentre, the next scan point, the scan's
        opposite border) are one decision on the same scan state, read top to bottom as the
        class docstring states them."""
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
                    kw: dict[str, Any] = {} if restarts is None else {"restarts": restarts}
                    ctx.model.ik(Pose(q, _pose_with(now, None, Rc).quat_xyzw), q0=q0, **kw)
                    return Rc
                except UnreachablePoseError:
                    continue
        return None

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        if self.skip:
            return PrimitiveStatus.DONE
        return super().tick(ctx, run)
