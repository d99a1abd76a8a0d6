"""Control primitives: they close a loop on the sensors or set them up.

press_to_force, hold, zero_force_align, rotate_about_contact and set_sensors, with the
force-loop helpers the continuous engine shares (:func:`force_limit_n`, :func:`force_rate`).
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from explore.config import StrictModel
from explore.types import Pose
from skills.base import SkillContext
from skills.geometry import unit
from skills.primitives.registry import (
    Direction,
    Primitive,
    PrimitiveStatus,
    SkillRun,
    _MoveTo,
    _normal_force_n,
    param,
    primitive,
)


class PressParams(StrictModel):
    model_config = {"title": "press_to_force"}
    force_n: float = param(8.0, "N", "normal force to build up", gt=0.0, le=100.0)
    tolerance_n: float = param(0.4, "N", "done within this of the force", gt=0.0)
    settle_s: float = param(0.05, "s", "for this long", ge=0.0)
    gain_m_s_per_n: float = param(0.004, "m/(s N)", "admittance gain along the pad normal", gt=0.0)
    max_speed_m_s: float = param(0.01, "m/s", "speed limit along the normal", gt=0.0, le=0.1)
    max_retreat_speed_m_s: float = param(0.05, "m/s", "speed limit backing off (force above the set force)",
                                         gt=0.0, le=0.2)
    max_travel_m: float = param(0.02, "m", "give up (no contact) after this travel", gt=0.0)
    max_penetration_m: float = param(
        0.0018, "m", "stop pressing after this travel into the contact once the force is at least half "
        "the set force (F/T-only border contacts: 20 N over the pad's stiffest contact, its 12 kN/m foam, "
        "is 1.7 mm)", gt=0.0)
    timeout_s: float = param(3.0, "s", "fail after this long", gt=0.0)
    measure: Literal["magnitude", "normal"] = param(
        "magnitude", description="regulate the F/T force magnitude (safe for oblique contacts) or its normal part")
    max_tangential_ratio: float = param(
        0.75, description="stop ('oblique') when the force along the pad exceeds this share of the force", gt=0.0)


#: Above this share of the force limit a force loop backs off at its full retreat speed.
CEILING_FRACTION = 0.8


def force_limit_n(ctx: SkillContext, run: SkillRun | None) -> float:
    """The force limit in force: the lower of the skill's ``force_limit_n`` and the context's."""
    lim = float(ctx.force_limit_n)
    if run is not None and "force_limit_n" in run.params:
        lim = min(lim, float(run.params["force_limit_n"]))
    return lim


def force_rate(f_err: float, gain: float, vmax: float, retreat_max: float | None = None,
               force_n: float | None = None, limit_n: float | None = None,
               setpoint_n: float | None = None) -> float:
    """Admittance rate along the pad normal, ``clip(gain · f_err, −retreat_max, vmax)``.

    The loop saturates at ``vmax`` towards the object and at ``retreat_max`` (default
    ``vmax``) away from it: backing off is always safe, so a force overshoot (a contact
    that flips from the pad's border onto its face loads the pad in a few milliseconds) is
    taken out faster than the force is built up. At ``CEILING_FRACTION`` of ``limit_n`` the
    loop backs off at ``retreat_max`` (for a set point below that ceiling; a set point at or
    above it is the caller's error and is left to the skill engine's force-limit guard).
    ``force_n`` is the force the ceiling watches (the F/T magnitude); a loop that regulates
    another measure (the normal part) passes its ``setpoint_n``, else the set point is taken
    as ``f_err + force_n`` — with a large tangential force that would read a set point above
    the ceiling and switch the ceiling off just when it is needed.
    """
    back = vmax if retreat_max is None else max(retreat_max, vmax)
    if force_n is not None and limit_n is not None:
        ceiling = CEILING_FRACTION * limit_n
        sp = f_err + force_n if setpoint_n is None else setpoint_n
        if force_n >= ceiling and sp < ceiling:
            return -back
    return float(np.clip(gain * f_err, -back, vmax))


@primitive("press_to_force", PressParams, kind="control", events=("no_contact", "oblique", "penetration_limit"))
class PressToForce(Primitive):
    """Build up a force along the pad normal with an admittance loop on the F/T sensor.

    ``v_z = clip(gain · (F_set − F), ±v_max)`` in tool axes. When the object pushes the pad
    mostly sideways (its side or corner against an object's corner: the pressing direction
    is blocked) the press stops and raises ``oblique``. The loop backs off faster than it
    presses (``max_retreat_speed_m_s``; at 0.8 × the force limit at once), and it stops
    pressing ``max_penetration_m`` into a border contact in F/T-only mode (``sensors: fts``;
    the tactile sensor sees nothing) once half the set force is reached (``penetration_limit``):
    every contact there is the pad's border pressed on the object, and pressing it deeper
    only rocks the pad further on its foam.
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        self._t0 = ctx.time_s()
        self._ok_since: float | None = None
        self._oblique_since: float | None = None
        self.p0 = ctx.robot.tool_pose().position.copy()
        self.z = ctx.robot.tool_pose().R[:, 2]

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        t = ctx.time_s()
        fv = ctx.haptic.state.kinesthetic.contact_wrench.force
        fmag = float(np.linalg.norm(fv))
        tangential = float(np.hypot(fv[0], fv[1]))
        f = fmag if p.measure == "magnitude" else _normal_force_n(ctx)
        err = p.force_n - f
        v = force_rate(err, p.gain_m_s_per_n, p.max_speed_m_s, p.max_retreat_speed_m_s, fmag,
                       force_limit_n(ctx, run), p.force_n)
        travel = float((ctx.robot.tool_pose().position - self.p0) @ self.z)
        # the cap guards the border contacts of F/T-only tracking (every contact there is the
        # pad's border pressed on the object, again and again); an imprint inside the pad is
        # already on its face
        border = ctx.haptic.sensors == "fts" and not ctx.haptic.state.tactile.in_contact
        capped = border and travel >= p.max_penetration_m and f >= 0.5 * p.force_n and v > 0.0
        # 'oblique' is about pressing into a blocked direction: not checked once the press
        # holds at its penetration cap (a border contact is pushed partly sideways)
        if not capped and fmag > 1.0 and tangential > max(2.0, p.max_tangential_ratio * fmag):
            self._oblique_since = t if self._oblique_since is None else self._oblique_since
            if t - self._oblique_since >= 0.01:
                ctx.controller.hold()
                run.raise_event("oblique")
                return PrimitiveStatus.DONE
        else:
            self._oblique_since = None
        if capped:
            v = 0.0  # deep enough: hold here rather than press on
        ctx.controller.set_twist([0.0, 0.0, v], frame="tool")
        if capped or abs(err) <= p.tolerance_n:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= p.settle_s:
                ctx.controller.hold()
                if capped:
                    run.raise_event("penetration_limit")
                return PrimitiveStatus.DONE
        else:
            self._ok_since = None
        if travel > p.max_travel_m and f < 0.5 * p.force_n:
            ctx.controller.hold()
            run.last_found = False
            run.raise_event("no_contact")
            return PrimitiveStatus.DONE
        if t - self._t0 > p.timeout_s:
            ctx.controller.hold()
            return self.fail(f"force {f:.1f} N after {p.timeout_s:.1f} s, wanted {p.force_n:.1f} N")
        return PrimitiveStatus.RUNNING


class HoldParams(StrictModel):
    model_config = {"title": "hold"}
    duration_s: float = param(0.1, "s", "hold the pose this long", ge=0.0, le=600.0)


@primitive("hold", HoldParams, kind="control")
class Hold(Primitive):
    """Hold the current pose for a while."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        ctx.controller.hold()
        self._t0 = ctx.time_s()

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        return PrimitiveStatus.DONE if ctx.time_s() - self._t0 >= self.p.duration_s else PrimitiveStatus.RUNNING


class ZeroForceAlignParams(StrictModel):
    model_config = {"title": "zero_force_align"}
    force_n: float = param(6.0, "N", "normal force held while aligning", gt=0.0, le=100.0)
    max_time_s: float = param(5.0, "s", "stop trying after this long", gt=0.0)
    torque_tol_nm: float = param(0.01, "N m", "aligned when |m_x|, |m_y| about the pad centre are below", gt=0.0)
    settle_s: float = param(0.1, "s", "aligned for this long", ge=0.0)
    gain_rad_s_per_m: float = param(8.0, "rad/(s m)", "rotation rate per metre of centre-of-pressure offset", gt=0.0)
    max_rate_deg_s: float = param(15.0, "deg/s", "rotation speed limit", gt=0.0)
    axes: list[Literal["x", "y"]] = param(["x", "y"], description="pad axes to rotate about")
    force_gain_m_s_per_n: float = param(0.004, "m/(s N)", "admittance gain along the normal", gt=0.0)
    max_speed_m_s: float = param(0.01, "m/s", "speed limit along the normal", gt=0.0)


#: zero_force_align stops where its force loop has lost the arm: the force above
#: ALIGN_BLOCKED_FORCE times the set force while the arm does not follow its command (the
#: IK's residual above ALIGN_FOLLOW_M (m) or ALIGN_FOLLOW_RAD, or the Jacobian's smallest
#: singular value below the controller's threshold: a joint at its limit or a singularity on
#: the way to level). Pressing on through such an arm drove the pad, held at 3 N, into the
#: face at 18 N within 0.12 s (the safety monitor's trip); a lag alone is no reason (an iiwa
#: passing its wrist singularity while levelling lagged 1.6 mm at 4.7 N and went on to a good
#: edge). It holds (braking), not re-synchronising the command with the arm: that is a step
#: of the position servo's command, a joint-torque step (the Panda's joint 5 at its 12 N·m)
ALIGN_FOLLOW_M, ALIGN_FOLLOW_RAD = 5e-4, math.radians(0.5)
ALIGN_BLOCKED_FORCE = 2.0


@primitive("zero_force_align", ZeroForceAlignParams, kind="control",
           events=("aligned", "not_aligned", "align_blocked"))
class ZeroForceAlign(Primitive):
    """Rotate the pad, pressing at a force, until the F/T torques about its centre vanish.

    Zero-force (zero-torque) control: the centre of pressure (x, y) measured by the F/T sensor
    drives the rotation ``ω_y = k·x``, ``ω_x = −k·y`` that lifts the pressed side, so the pad
    settles flush on a surface (or level along an edge with ``axes: [y]``). Where the force
    loop has lost the arm (:data:`ALIGN_BLOCKED_FORCE`: the force twice the set force while
    the arm does not follow its command) it holds and raises ``not_aligned`` and
    ``align_blocked`` (``values.align_blocked``: when, the force, the residual, σ, the turn
    it was making, where).
    """

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        self._t0 = ctx.time_s()
        self._ok_since: float | None = None

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        p = self.p
        t = ctx.time_s()
        s = ctx.haptic.state
        f = s.normal_force_n
        c = ctx.controller
        res_m, res_rad = c.ik_residual()
        if c.mode == "position" and f > ALIGN_BLOCKED_FORCE * p.force_n:
            lost = res_m > ALIGN_FOLLOW_M or res_rad > ALIGN_FOLLOW_RAD or \
                c.singular_value < c.singular_value_threshold
        else:
            lost = False
        if lost:
            turning = c.commanded_twist[3:]  # read before hold() brakes it
            c.hold()
            run.values["align_blocked"] = {
                "t_s": round(t, 3), "force_n": round(float(f), 2), "ik_residual_mm": round(res_m * 1e3, 2),
                "ik_residual_deg": round(math.degrees(res_rad), 2), "singular_value": round(float(c.singular_value), 4),
                "turning": [round(float(v), 4) for v in turning],
                "position": [round(float(v), 4) for v in ctx.robot.tool_pose().position]}
            run.raise_event("not_aligned")
            run.raise_event("align_blocked")
            return PrimitiveStatus.DONE
        v = force_rate(p.force_n - f, p.force_gain_m_s_per_n, p.max_speed_m_s, 5.0 * p.max_speed_m_s,
                       s.kinesthetic.force_n, force_limit_n(ctx, run), p.force_n)
        w = np.zeros(3)
        m = s.kinesthetic.contact_wrench.torque
        cop = s.kinesthetic.cop_m
        if s.kinesthetic.in_contact and cop is not None and f > 0.3 * p.force_n:
            lim = math.radians(p.max_rate_deg_s)
            if "y" in p.axes:
                w[1] = float(np.clip(p.gain_rad_s_per_m * cop[0], -lim, lim))
            if "x" in p.axes:
                w[0] = float(np.clip(-p.gain_rad_s_per_m * cop[1], -lim, lim))
        ctx.controller.set_twist([0.0, 0.0, v], w, frame="tool")
        ok = abs(p.force_n - f) < 0.25 * p.force_n and all(
            abs(float(m[i])) < p.torque_tol_nm for i, a in ((0, "x"), (1, "y")) if a in p.axes)
        if ok:
            self._ok_since = t if self._ok_since is None else self._ok_since
            if t - self._ok_since >= p.settle_s:
                ctx.controller.hold()
                run.raise_event("aligned")
                return PrimitiveStatus.DONE
        else:
            self._ok_since = None
        if t - self._t0 >= p.max_time_s:
            ctx.controller.hold()
            run.raise_event("not_aligned")
            return PrimitiveStatus.DONE
        return PrimitiveStatus.RUNNING


class RotateAboutContactParams(StrictModel):
    model_config = {"title": "rotate_about_contact"}
    angle_deg: float = param(..., "deg", "rotation angle", ge=-180, le=180)
    axis_tool: Direction = param((0.0, 1.0, 0.0), description="rotation axis in tool axes")
    axis_world: Direction | None = param(None, description="rotation axis in world axes (overrides axis_tool)")
    about: Literal["contact", "corner", "tool"] = param(
        "contact", description="axis through the last contact, the last corner found, or the pad centre")
    angular_speed_deg_s: float = param(20.0, "deg/s", "angular speed limit", gt=0.0, le=180.0)


@primitive("rotate_about_contact", RotateAboutContactParams, kind="control")
class RotateAboutContact(_MoveTo):
    """Rotate the pad about an axis through the last contact point, the last corner found
    (turning round an object's corner) or the pad centre."""

    def start(self, ctx: SkillContext, run: SkillRun) -> None:
        p = self.p
        now = ctx.controller.commanded_pose
        axis_w = unit(p.axis_world, "axis_world") if p.axis_world is not None else now.R @ unit(p.axis_tool, "axis_tool")
        if p.about == "corner" and run.outputs.corners:
            c = np.asarray(run.outputs.corners[-1], dtype=float)
        elif p.about == "contact" and run.contact is not None:
            c = run.contact.position_w
        elif p.about == "contact" and run.edge_contacts:
            c = run.edge_contacts[-1].position_w
        else:
            c = now.position
        dR = Rotation.from_rotvec(axis_w * math.radians(p.angle_deg))
        pos = c + dR.apply(now.position - c)
        target = Pose(pos, (dR * now.rotation).as_quat())
        self.begin(ctx, target, 0.05, p.angular_speed_deg_s)


class SetSensorsParams(StrictModel):
    model_config = {"title": "set_sensors"}
    mode: Literal["combined", "ts", "fts"] = param("combined", description="haptic mode for the rest of the skill")


@primitive("set_sensors", SetSensorsParams, kind="control")
class SetSensors(Primitive):
    """Choose which sensors make contacts (seed 003, 4.2.2): both, tactile only, F/T only;
    the skill restores the mode it found when it ends."""

    def tick(self, ctx: SkillContext, run: SkillRun) -> PrimitiveStatus:
        ctx.haptic.sensors = self.p.mode
        ctx.haptic.update()
        return PrimitiveStatus.DONE
