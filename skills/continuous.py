"""The continuous engine: the cascaded controller of seed 003, Fig. 2, run through phases.

Every control tick of a servo phase (pad axes, sent as one twist)::

    e_F   = F_set − F_n                                  (F/T normal force)
    v_z   = clip(k_F · e_F, −3 v_F, v_F)                 outer force loop: hold the pressure
                                                         (back off at −3 v_F above 0.8 × limit)
    if |e_F| < tol_F:                                    inner tactile loop, only in the band
        for each term:  twist[axis] += clip(k · (feature − setpoint), ±max)
        if aligned enough (edge angle, offset):  v_x += feed · speed     the feed motion

Terms drive tactile features (CoP/CoC, the ZMP CoP − CoC that levels a pad over an edge
which only partly covers it — seed 001 —, the edge angle θ of eq. 9) or the F/T centre of
pressure (zero-torque alignment while the tactile sensor is blind). A phase ends on its
``until`` conditions — ``aligned`` (every term with a tolerance inside it for
``aligned_for_s``), ``corner`` (the tactile imprint of the edge ends on the pad ahead, for
``corner_frames`` frames), ``contact_lost`` (neither sensor feels anything for
``contact_lost_s``), ``travel`` (path length ≥ ``max_travel_m``), ``timeout`` — and fails the
skill on its ``fail_if`` ones. A phase with ``do`` runs primitive calls instead (return to
a saved pose, depart, fit the edge). Contacts are sampled every ``sample_every_m`` of travel.
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from explore.haptic.fusion import ContactKind
from skills.base import SkillContext, SkillStatus
from skills.engine import CallRunner, RunnerBase
from skills.primitives import force_limit_n, force_rate, tactile_corner
from skills.spec import TWISTS, CompiledSkill, PhaseSpec

__all__ = ["ContinuousRunner", "feature_value"]

log = logging.getLogger(__name__)

#: The force loop backs off up to this many times faster than it presses (see force_rate).
RETREAT_FACTOR = 3.0
#: the arm does not follow the servo when the IK residual stays above these for FOLLOW_STUCK_S
FOLLOW_RESIDUAL_M = 2e-3
FOLLOW_RESIDUAL_RAD = math.radians(2.0)
FOLLOW_STUCK_S = 0.2


def _fold(a: float) -> float:
    """An axis angle folded into (−π/2, π/2]."""
    a = math.fmod(a, math.pi)
    if a > math.pi / 2:
        a -= math.pi
    elif a <= -math.pi / 2:
        a += math.pi
    return a


def feature_value(name: str, state: Any) -> float | None:
    """The value of a controller feature in a :class:`~explore.haptic.perception.HapticState`
    (``None`` when the sensor cannot give it now)."""
    tac = state.tactile
    if name.startswith("ft_"):
        cop = state.kinesthetic.cop_m
        if cop is None or not state.kinesthetic.in_contact:
            return None
        return float(cop[0] if name == "ft_cop_x" else cop[1])
    if not tac.in_contact:
        return None
    if name == "cop_x":
        return float(tac.cop_m[0])
    if name == "cop_y":
        return float(tac.cop_m[1])
    if name == "coc_x":
        return float(tac.coc_m[0])
    if name == "coc_y":
        return float(tac.coc_m[1])
    if name == "zmp_x":
        return float(tac.zmp[0])
    if name == "zmp_y":
        return float(tac.zmp[1])
    if name == "edge_angle":
        a = tac.edge_angle_rad if tac.edge_angle_rad is not None else tac.theta_rad
        return _fold(float(a))
    raise KeyError(name)


@dataclass
class _Term:
    feature: str
    setpoint: float
    gain: float
    axis: int
    limit: float
    tolerance: float | None
    requires: str


@dataclass
class _Cascade:
    f_set: float
    f_tol: float
    f_gain: float
    f_vmax: float
    terms: list[_Term]
    feed_speed: float
    feed_max_angle: float
    feed_max_offset: float
    feed_gate: dict[str, float]
    corner_frames: int
    lost_s: float
    max_travel: float | None
    timeout: float | None
    aligned_for: float
    margin_taxels: float
    zmp_tol: float
    sample_every: float
    max_total: float | None
    max_phases: int


class ContinuousRunner(RunnerBase):
    """One execution of a continuous skill (a :class:`~skills.base.SkillRunner`)."""

    def __init__(self, skill: CompiledSkill, params: dict[str, Any]) -> None:
        super().__init__(skill, params)
        self.phase_index = -1
        self._calls: CallRunner | None = None
        self._servo = False

    # -- set-up ---------------------------------------------------------------------------
    def _num(self, path: tuple[Any, ...], value: Any, ns: dict[str, Any]) -> float:
        e = self.skill.exprs.get(path)
        return float(e.evaluate(ns)) if e is not None else float(value)

    def start(self, ctx: SkillContext) -> None:
        super().start(ctx)
        ctl = self.skill.spec.controller
        assert ctl is not None
        ns = {**self.params, **(self.run.vars if self.run else {})}
        c = ("controller",)
        n = lambda path, v: self._num(c + path, v, ns)  # noqa: E731
        terms = []
        for i, t in enumerate(ctl.tactile):
            p = ("tactile", i)
            req = t.requires or ("contact" if t.feature.startswith("ft_") else "ts")
            terms.append(_Term(t.feature, n(p + ("setpoint",), t.setpoint), n(p + ("gain",), t.gain),
                               TWISTS.index(t.twist), math.inf if t.max is None else n(p + ("max",), t.max),
                               None if t.tolerance is None else n(p + ("tolerance",), t.tolerance), req))
        st, fd = ctl.stop, ctl.feed
        self.cascade = _Cascade(
            f_set=n(("force", "setpoint_n"), ctl.force.setpoint_n),
            f_tol=n(("force", "tolerance_n"), ctl.force.tolerance_n),
            f_gain=n(("force", "gain_m_s_per_n"), ctl.force.gain_m_s_per_n),
            f_vmax=n(("force", "max_speed_m_s"), ctl.force.max_speed_m_s),
            terms=terms,
            feed_speed=0.0 if fd is None else n(("feed", "speed_m_s"), fd.speed_m_s),
            feed_max_angle=math.radians(90.0 if fd is None else n(("feed", "max_edge_angle_deg"), fd.max_edge_angle_deg)),
            feed_max_offset=math.inf if fd is None else n(("feed", "max_offset_m"), fd.max_offset_m),
            feed_gate={} if fd is None else {k: float(v) for k, v in fd.gate.items()},
            corner_frames=int(st.corner_frames),
            lost_s=n(("stop", "contact_lost_s"), st.contact_lost_s),
            max_travel=None if st.max_travel_m is None else n(("stop", "max_travel_m"), st.max_travel_m),
            timeout=None if st.timeout_s is None else n(("stop", "timeout_s"), st.timeout_s),
            aligned_for=n(("stop", "aligned_for_s"), st.aligned_for_s),
            margin_taxels=n(("stop", "margin_taxels"), st.margin_taxels),
            zmp_tol=n(("stop", "zmp_tol_m"), st.zmp_tol_m),
            sample_every=n(("sample_every_m",), ctl.sample_every_m),
            max_total=None if st.max_total_m is None else n(("stop", "max_total_m"), st.max_total_m),
            max_phases=int(st.max_phases),
        )
        self._outputs.values["phases"] = []
        self._total_m = 0.0
        self._entered = 0
        self._goto_phase(ctx, 0)

    # -- phases ---------------------------------------------------------------------------
    @property
    def phases(self) -> list[PhaseSpec]:
        assert self.skill.spec.controller is not None
        return self.skill.spec.controller.phases

    def _goto_phase(self, ctx: SkillContext, index: int, reason: str | None = None) -> None:
        """Enter phase ``index`` (skipping phases whose ``if`` is false); past the last one
        the skill succeeds. ``reason``: how the previous phase ended (the transition's)."""
        run = self.run
        assert run is not None
        self.phase_index = index - 1
        while True:
            self.phase_index += 1
            if self.phase_index >= len(self.phases):
                self._outputs.states.append("success")
                self._finish(ctx, SkillStatus.SUCCESS, reason=reason)
                return
            ph = self.phases[self.phase_index]
            cond = self.skill.exprs.get(("controller", "phases", self.phase_index, "if"))
            if cond is not None and not cond.evaluate({**self.params, **run.vars}):
                continue
            break
        self._entered += 1
        if self._entered > self.cascade.max_phases:
            self._finish(ctx, SkillStatus.FAILURE, f"more than {self.cascade.max_phases} phases (a loop?)")
            return
        self._transition_to(ctx, ph.name, reason)
        run.state_name = ph.name
        run.events = []
        self._outputs.states.append(ph.name)
        self._phase_t0 = ctx.time_s()
        if ph.do is not None:
            self._servo = False
            self._calls = CallRunner(self.skill.calls[("phases", self.phase_index)])
            return
        self._servo = True
        self._calls = None
        t = self.skill.exprs.get(("controller", "phases", self.phase_index, "timeout_s"))
        self._phase_timeout = float(t.evaluate(self.params)) if t is not None else self.cascade.timeout
        p0 = ctx.robot.tool_pose().position.copy()
        self._stuck_since: float | None = None
        self._last_p = p0
        self._path_m = 0.0
        self._since_sample_m = math.inf
        self._lost_since: float | None = None
        self._aligned_since: float | None = None
        self._corner_frames = 0
        self._corner_seq = -1
        self._corner_pt: np.ndarray | None = None
        run.direction = int(ph.feed) if ph.feed else run.direction

    def _end_phase(self, ctx: SkillContext, reason: str) -> None:
        run = self.run
        assert run is not None
        ph = self.phases[self.phase_index]
        ctx.controller.hold()
        if ph.save_pose:
            run.poses[ph.save_pose] = ctx.controller.commanded_pose
        rec: dict[str, Any] = {"name": ph.name, "end": reason, "duration_s": ctx.time_s() - self._phase_t0}
        if self._servo:
            rec["travel_m"] = self._path_m
        self._outputs.values["phases"].append(rec)
        target = ph.next.get(reason)  # type: ignore[call-overload]
        if target is None and reason == "total":
            names = [p.name for p in self.phases]
            target = "finish" if "finish" in names else "success"
        if target == "success":
            self._outputs.states.append("success")
            self._finish(ctx, SkillStatus.SUCCESS, reason=reason)
        elif target == "failure":
            self._finish(ctx, SkillStatus.FAILURE, f"phase '{ph.name}' ended: {reason}")
        elif target is not None:
            self._goto_phase(ctx, [p.name for p in self.phases].index(target), reason)
        else:
            self._goto_phase(ctx, self.phase_index + 1, reason)

    def _stop_motion(self, ctx: SkillContext) -> None:
        if self._calls is not None and self.run is not None:
            self._calls.stop(ctx, self.run)
        ctx.controller.hold()

    # -- the tick -------------------------------------------------------------------------
    def tick(self, ctx: SkillContext) -> SkillStatus:
        if self.status is not SkillStatus.RUNNING or self.run is None:
            return self.status
        st = self._guard(ctx)
        if st is not None:
            return st
        run = self.run
        ph = self.phases[self.phase_index]
        if not self._servo:
            assert self._calls is not None
            self._calls.tick(ctx, run, lambda: self._names(ctx))
            if self._calls.failure is not None:
                self._finish(ctx, SkillStatus.FAILURE, f"phase '{ph.name}': {self._calls.failure}")
                return self.status
            if self._calls.done:
                bad = [e for e in run.events if e in ph.fail_on]
                if bad:
                    self._finish(ctx, SkillStatus.FAILURE, f"phase '{ph.name}': {bad[0].replace('_', ' ')}")
                    return self.status
                self._end_phase(ctx, "done")
            return self.status
        return self._servo_tick(ctx, ph)

    def _servo_tick(self, ctx: SkillContext, ph: PhaseSpec) -> SkillStatus:
        """One control tick of a servo phase: the force loop, the tactile terms and the feed
        into a twist, the check that the arm follows, then the phase's stop conditions.

        Long because it is a per-tick path read top to bottom, each stage using the state
        and twist of the ones before; helpers would add Python calls to every tick."""
        run = self.run
        assert run is not None
        c = self.cascade
        t = ctx.time_s()
        s = ctx.haptic.state
        k = s.kinesthetic
        ts = ctx.haptic.sensors != "fts" and bool(s.tactile.in_contact)
        touching = bool(k.in_contact or ts)
        f = float(s.normal_force_n)
        e_f = c.f_set - f
        in_band = abs(e_f) < c.f_tol
        twist = np.zeros(12)  # tool axes [v; w], then world axes [v; w]
        # outer force loop, saturated: towards the object at f_vmax, away from it faster
        # (RETREAT_FACTOR x), and at CEILING_FRACTION of the force limit straight back
        twist[2] = force_rate(e_f, c.f_gain, c.f_vmax, RETREAT_FACTOR * c.f_vmax, float(k.force_n),
                              force_limit_n(ctx, run), c.f_set)
        aligned = in_band and ts
        for term in c.terms:
            active = in_band and (
                (term.requires == "ts" and ts) or (term.requires == "contact" and touching)
                or (term.requires == "no_ts" and touching and not ts))
            if not active:
                if term.tolerance is not None and term.requires == "ts":
                    aligned = False
                continue
            v = feature_value(term.feature, s)
            if v is None:
                if term.tolerance is not None:
                    aligned = False
                continue
            err = v - term.setpoint
            twist[term.axis] += float(np.clip(term.gain * err, -term.limit, term.limit))
            if term.tolerance is not None and abs(err) > term.tolerance:
                aligned = False
        if ph.feed and in_band and ts:
            ang = feature_value("edge_angle", s) or 0.0
            off = feature_value("cop_y", s) or 0.0
            gated = any(abs(feature_value(f, s) or 0.0) > lim for f, lim in c.feed_gate.items())
            if abs(ang) <= c.feed_max_angle and abs(off) <= c.feed_max_offset and not gated:
                twist[0] += ph.feed * c.feed_speed
        if twist[6:].any():
            Rt = s.tool_pose.R.T
            twist[:3] += Rt @ twist[6:9]
            twist[3:6] += Rt @ twist[9:12]
        ctx.controller.set_twist(twist[:3], twist[3:6], frame="tool")

        p = ctx.robot.tool_pose().position
        step = float(np.linalg.norm(p - self._last_p))
        self._last_p = p.copy()
        self._path_m += step
        self._total_m += step
        self._since_sample_m += step
        if ph.sample and in_band and s.contact is not None and self._since_sample_m >= c.sample_every:
            if s.contact.kind is ContactKind.TS or ctx.haptic.sensors == "fts":
                run.last_tactile, run.last_tool_pose = s.tactile, s.tool_pose
                if run.approach_w is None:
                    run.approach_w = s.tool_pose.R[:, 2].copy()
                run.add_contact(ctx, s.contact, True)
                self._since_sample_m = 0.0

        # the arm must follow the servo's command: where it cannot (a joint at its limit, out of
        # reach), what the sensors see next (a contact lost, an imprint of the pad's end) says
        # nothing about the edge, and an end found there would be a phantom
        res_m, res_rad = ctx.controller.ik_residual()  # (position mode: the IK's own residual)
        if ctx.controller.mode == "position" and (res_m > FOLLOW_RESIDUAL_M or res_rad > FOLLOW_RESIDUAL_RAD):
            self._stuck_since = t if self._stuck_since is None else self._stuck_since
            if t - self._stuck_since >= FOLLOW_STUCK_S:
                self._stop_motion(ctx)
                self._finish(ctx, SkillStatus.FAILURE,
                             f"phase '{ph.name}': the arm cannot follow (IK residual {res_m * 1e3:.1f} mm, "
                             f"{math.degrees(res_rad):.1f} deg at {np.round(p, 3).tolist()}: a joint limit or out "
                             "of reach), the edge beyond is not measured")
                return self.status
        else:
            self._stuck_since = None
        # stop conditions
        hits: set[str] = set()
        if touching:
            self._lost_since = None
        else:
            self._lost_since = t if self._lost_since is None else self._lost_since
            if t - self._lost_since >= c.lost_s:
                hits.add("contact_lost")
        if aligned:
            self._aligned_since = t if self._aligned_since is None else self._aligned_since
            if t - self._aligned_since >= c.aligned_for:
                hits.add("aligned")
        else:
            self._aligned_since = None
        if ph.feed and ts:
            frame_seq = s.tactile.sequence
            if frame_seq != self._corner_seq:
                self._corner_seq = frame_seq
                lead = float(ph.feed)
                pt = tactile_corner(s.tactile, s.tool_pose, ctx.robot.tactile_spec, lead, 3, c.margin_taxels,
                                    c.zmp_tol) if in_band else None
                self._corner_frames = self._corner_frames + 1 if pt is not None else 0
                if pt is not None:
                    self._corner_pt = pt
                if self._corner_frames >= c.corner_frames:
                    hits.add("corner")
        if c.max_travel is not None and self._path_m >= c.max_travel:
            hits.add("travel")
        if self._phase_timeout is not None and t - self._phase_t0 >= self._phase_timeout:
            hits.add("timeout")
        if c.max_total is not None and self._total_m >= c.max_total:
            self._end_phase(ctx, "total")
            return self.status
        for cond in ph.fail_if:
            if cond in hits:
                self._stop_motion(ctx)
                self._finish(ctx, SkillStatus.FAILURE, f"phase '{ph.name}': {cond.replace('_', ' ')}")
                return self.status
        for cond in ph.until:
            if cond in hits:
                if cond == "corner" and self._corner_pt is not None:
                    run.add_corner(ctx, self._corner_pt, "ts")
                elif cond == "contact_lost" and ph.feed and run.edge_contacts:
                    travel = ph.feed * ctx.robot.tool_pose().R[:, 0]
                    front = max(run.edge_contacts, key=lambda q: float(q.position_w @ travel))
                    run.add_corner(ctx, front.position_w, "contact_lost")
                self._end_phase(ctx, cond)
                return self.status
        if hits & {"timeout"} and not (set(ph.until) | set(ph.fail_if)) & {"timeout"}:
            self._end_phase(ctx, "timeout")
        return self.status
