"""Adjusting a touch that met the object badly: ``sidestep`` (the sensor housing met the object
beside the pad: touch again towards it) and ``turn_pad`` (a face sloping steeply across the pad:
turn it a quarter round before levelling it)."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.errors import UnreachablePoseError
from explore.types import Pose
from skills.base import SkillContext
from skills.expr import SkillRuntimeError
from skills.primitives import PrimitiveStatus, SkillRun, _MoveTo, param, primitive
from skills.transit import followable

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
