"""Entering the region prior: ``enter_region`` puts the pad before the region, its normal along
the approach, and sets the guarded travel that crosses the whole region."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.types import Pose
from skills.base import SkillContext
from skills.edge_search.region import _SCAN, _object_box, _region
from skills.geometry import unit
from skills.primitives import SkillRun, _MoveTo, _pose_with, param, primitive
from skills.transit import plan_transit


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
        found: tuple[Pose, np.ndarray, float, float] | None = None
        reachable: list[tuple[Pose, np.ndarray, float, float]] = []
        errors: list[str] = []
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
