"""Planner behaviours of model-based tactile recognition (seed 000): ``recognize`` feeds
the run's contacts to an :class:`~explore.recognize.interpret.Interpreter` and publishes the
hypotheses; ``next_touch`` chooses where to touch next (active selection) and writes the
parameters of a ``palpate`` leaf (``params_from: touch``).

Recognition works in a *plane*: the x-y plane of the frame ``plane`` (pose in the world)
holds the objects' profiles, the pad's normal must lie in it. For upright prisms on the
table it is the world (``plane_rpy_deg: [0, 0, 0]``); the example plan ``identify_object``
uses an object held on its side, so downward touches are side touches of its profile.

Blackboard keys (plan variables): ``recognizer`` (the session object), ``hypotheses``
(ranked interpretations, JSON-safe), ``n_interpretations``, ``recognized`` (the one
determined interpretation, or ``None``), ``touch`` (palpate parameters), ``touch_plan``
(the chosen approach in plane coordinates, for free space) and ``touches_left``; ``recognize``
reads ``last_skill``: a touch the safety monitor stopped (its failure ``safety monitor: ...``)
gives neither features nor free space. The run
report's ``recognition`` entry (``result.json``) holds the final answer. The recorder draws
the hypotheses (``estimate.values["hypotheses"]``) as ghost outlines.
"""
from __future__ import annotations

import logging
import math
from dataclasses import replace
from typing import Any

import numpy as np
import py_trees
from py_trees.common import Access, Status

from explore.config import StrictModel
from explore.recognize.active import ActiveConfig, choose_touch
from explore.recognize.features import FeatureError, feature_from_contact
from explore.recognize.interpret import InterpretConfig, Interpreter, Sweep
from explore.recognize.models import RecognitionModel, load_models
from explore.recognize.touch import Touch
from explore.types import Pose
from planner.registry import BehaviourContext, register_behaviour

__all__ = ["RecognizeParams", "NextTouchParams", "RecognitionSession", "Recognize", "NextTouch",
           "aborted_by_safety"]

log = logging.getLogger(__name__)

#: hypotheses drawn and published (best first)
MAX_PUBLISHED = 6


class PlaneParams(StrictModel):
    plane_xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    plane_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def plane(self) -> Pose:
        return Pose.from_xyz_rpy(self.plane_xyz, [math.radians(a) for a in self.plane_rpy_deg])


class RecognizeParams(PlaneParams):
    """``models``: object files (shipped names or paths; default the ``rec_*`` set);
    ``sigma_angle_deg``: 1-σ of the pad heading read from a contact; ``pose_tol_mm`` /
    ``pose_tol_deg``: how closely the one remaining interpretation must be determined."""

    models: list[str] | None = None
    sigma_angle_deg: float = 2.0
    pose_tol_mm: float = 5.0
    pose_tol_deg: float = 5.0


class NextTouchParams(PlaneParams):
    """``budget``: touches before giving up; ``first_point``: where the first touch aims
    (world); ``max_tilt_deg``: the approach may lean at most this far from straight down
    (world −z); ``reach_m``: [r_min, r_max] of the pad from the arm base (world xy);
    ``force_n``: press force of the palpation."""

    budget: int = 8
    first_point: tuple[float, float, float]
    max_tilt_deg: float = 35.0
    reach_m: tuple[float, float] = (0.35, 0.8)
    standoff_m: float = 0.02
    force_n: float = 4.0
    #: candidate approach directions (before the tilt filter) and lateral offsets
    n_directions: int = 24
    n_offsets: int = 15


class RecognitionSession:
    """The interpreter of one run and its bookkeeping (how many contacts were read)."""

    def __init__(self, models: list[RecognitionModel], plane: Pose, params: RecognizeParams) -> None:
        self.models = models
        self.plane = plane
        self.params = params
        cfg = InterpretConfig(pose_tol_m=params.pose_tol_mm * 1e-3, pose_tol_rad=math.radians(params.pose_tol_deg))
        self.interp = Interpreter(models, cfg)
        self.n_read = 0
        self.skipped: list[str] = []
        self.aborted: list[str] = []

    def feed(self, contacts: list[Any], plan: dict | None, aborted: str | None = None) -> int:
        """Read the contacts not seen yet; returns how many became features.

        ``aborted`` is the failure reason of a touch the safety monitor stopped
        (:func:`aborted_by_safety`): its contacts are passed over, and it says nothing
        about free space either (the arm hit something, or the force ran away, before the
        touch was complete), so the interpretations stay as they were.
        """
        n = 0
        new = contacts[self.n_read:]
        self.n_read = len(contacts)
        if aborted is not None:
            msg = f"touch aborted ({aborted}): {len(new)} contact(s) not used, no free space"
            self.aborted.append(msg)
            log.info("recognize: %s", msg)
            return 0
        W = self.models[0].config.pad_width_m
        for c in new:
            try:
                f = feature_from_contact(c, W, math.radians(self.params.sigma_angle_deg), plane=self.plane)
            except FeatureError as exc:
                self.skipped.append(str(exc))
                log.info("contact not used for recognition: %s", exc)
                continue
            if plan is not None:
                o = np.asarray(plan["origin"], float)
                d = np.asarray(plan["direction"], float)
                pad = self.plane.inverse().transform_point(c.tool_pose.position)[:2]

                f = replace(f, approach=(float(o[0]), float(o[1]), math.atan2(d[1], d[0]), float((pad - o) @ d)))
            self.interp.add(f)
            n += 1
        if not new and plan is not None and plan.get("contacts_before") == len(contacts):
            # the touch met nothing: its whole travel is free space
            self.interp.add_free_space(Sweep(tuple(plan["origin"]), tuple(plan["direction"]),
                                             float(plan["travel_m"]), W))
        return n

    def hypotheses(self) -> list[dict[str, Any]]:
        out = []
        its = self.interp.interpretations()
        for it in its[:MAX_PUBLISHED]:
            prof = self.models[it.obj].placed(*it.pose)
            pts = prof.outline(1e-3)
            w = [self.plane.transform_point([p[0], p[1], 0.0]).tolist() for p in pts]
            d = it.to_dict()
            d["outline_w"] = w
            out.append(d)
        return out

    def summary(self) -> dict[str, Any]:
        its = self.interp.interpretations()
        res = self.interp.resolved(its)
        return {
            "method": "model-based interpretation (seed 000)",
            "features": [f.to_dict() for f in self.interp.features],
            "n_interpretations": len(its),
            "interpretations": [i.to_dict() for i in its[:MAX_PUBLISHED]],
            "recognized": res.to_dict() if res is not None else None,
            "plane": self.plane.to_dict(),
            "skipped_contacts": list(self.skipped),
            "aborted_touches": list(self.aborted),
        }


#: how ``skills.runtime.MonitoredRunner`` starts the failure reason of a skill it stopped
SAFETY_PREFIX = "safety monitor:"


def aborted_by_safety(last_skill: Any) -> str | None:
    """The safety monitor's reason if the skill that finished last (``last_skill`` of the
    blackboard) was stopped by it, else ``None``. A skill around which the plan puts
    ``force_success`` still publishes its own FAILURE and reason here."""
    if not isinstance(last_skill, dict):
        return None
    failure = last_skill.get("failure")
    if isinstance(failure, str) and failure.startswith(SAFETY_PREFIX):
        return failure
    return None


class Recognize(py_trees.behaviour.Behaviour):
    """Feed new contacts to the interpreter; publish the hypotheses. Always SUCCESS."""

    def __init__(self, name: str, params: RecognizeParams, ctx: BehaviourContext) -> None:
        super().__init__(name=name)
        self.params, self.ctx = params, ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        for k in ("recognizer", "hypotheses", "n_interpretations", "recognized"):
            self.bb.register_key(key=k, access=Access.WRITE)
        self.bb.register_key(key="touch_plan", access=Access.READ)
        self.bb.register_key(key="last_skill", access=Access.READ)
        self.session: RecognitionSession | None = None

    def update(self) -> Status:
        if self.session is None:
            self.session = RecognitionSession(load_models(self.params.models), self.params.plane(), self.params)
            self.bb.recognizer = self.session
        est = self.ctx.skill_ctx.estimate
        try:
            plan = self.bb.touch_plan
        except KeyError:
            plan = None
        try:
            aborted = aborted_by_safety(self.bb.last_skill)
        except KeyError:
            aborted = None
        self.session.feed(est.contacts, plan, aborted)
        hyps = self.session.hypotheses()
        self.bb.hypotheses = [{k: v for k, v in h.items() if k != "outline_w"} for h in hyps]
        summary = self.session.summary()
        self.bb.n_interpretations = summary["n_interpretations"]
        self.bb.recognized = summary["recognized"]
        est.values["hypotheses"] = hyps
        est.values["n_interpretations"] = summary["n_interpretations"]
        self.ctx.report["recognition"] = {**self.ctx.report.get("recognition", {}), **summary}
        self.feedback_message = f"{summary['n_interpretations']} interpretations"
        return Status.SUCCESS


class NextTouch(py_trees.behaviour.Behaviour):
    """Choose the next touch (active selection over the current interpretations); write
    the palpate parameters to ``touch``. FAILURE once the budget is spent."""

    def __init__(self, name: str, params: NextTouchParams, ctx: BehaviourContext) -> None:
        super().__init__(name=name)
        self.params, self.ctx = params, ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        for k in ("touch", "touch_plan", "touches_left"):
            self.bb.register_key(key=k, access=Access.WRITE)
        self.bb.register_key(key="recognizer", access=Access.READ)
        self.issued = 0
        self.made: list[Touch] = []

    def _reach(self, plane: Pose) -> Any:
        p = self.params
        cos_tilt = math.cos(math.radians(p.max_tilt_deg))

        def ok(t: Touch) -> bool:
            d = plane.transform_vector([t.direction[0], t.direction[1], 0.0])
            if -d[2] < cos_tilt - 1e-9:
                return False
            o = plane.transform_point([t.origin[0], t.origin[1], 0.0])
            r = math.hypot(o[0], o[1])
            return p.reach_m[0] <= r <= p.reach_m[1]

        return ok

    def update(self) -> Status:
        p = self.params
        if self.issued >= p.budget:
            self.feedback_message = f"touch budget of {p.budget} spent"
            rep = self.ctx.report.setdefault("recognition", {})
            rep["touch_budget_spent"] = True
            return Status.FAILURE
        plane = p.plane()
        try:
            session = self.bb.recognizer
        except KeyError:
            session = None
        contacts_before = len(self.ctx.skill_ctx.estimate.contacts)
        inv = plane.inverse()
        choice = None
        if session is not None and session.interp.nodes:
            its = session.interp.interpretations()
            if not its:
                self.feedback_message = "the contacts fit no object model"
                self.ctx.report.setdefault("recognition", {})["failure"] = self.feedback_message
                return Status.FAILURE
            acfg = ActiveConfig(n_directions=p.n_directions, n_offsets=p.n_offsets, standoff_m=p.standoff_m,
                                sigma_angle_rad=math.radians(session.params.sigma_angle_deg))
            choice = choose_touch(its, session.models, self._reach(plane), acfg, exclude=self.made)
        if choice is None or not math.isfinite(choice.travel_min_m):
            # first touch (or no reachable touch meets anything): straight down at first_point
            target = inv.transform_point(p.first_point)[:2]
            d = inv.transform_vector([0.0, 0.0, -1.0])[:2]
            d = d / np.linalg.norm(d)
            origin = target - 0.05 * d
            travel = 0.15
        else:
            self.made.append(choice.touch)
            origin, d = np.asarray(choice.touch.origin), np.asarray(choice.touch.direction)
            # start standoff_m before the earliest predicted contact; travel past the latest
            lead = max(0.0, choice.travel_min_m - p.standoff_m)
            origin = origin + lead * d
            travel = choice.travel_max_m - lead + 0.03
        start_w = plane.transform_point([origin[0], origin[1], 0.0])
        d_w = plane.transform_vector([d[0], d[1], 0.0])
        self.bb.touch = {"points": [(start_w + p.standoff_m * d_w).tolist()], "direction": d_w.tolist(),
                         "offset_m": p.standoff_m, "max_travel_m": max(0.01, travel - p.standoff_m),
                         "force_n": p.force_n}
        self.bb.touch_plan = {"origin": origin.tolist(), "direction": d.tolist(), "travel_m": float(travel),
                              "contacts_before": contacts_before}
        self.issued += 1
        self.bb.touches_left = p.budget - self.issued
        self.ctx.report.setdefault("recognition", {})["touches"] = self.issued
        self.feedback_message = f"touch {self.issued}/{p.budget}"
        return Status.SUCCESS


@register_behaviour("recognize", params=RecognizeParams,
                    writes=("recognizer", "hypotheses", "n_interpretations", "recognized"))
def make_recognize(name: str, params: RecognizeParams, ctx: BehaviourContext) -> py_trees.behaviour.Behaviour:
    """feed new contacts to the model-based recognizer (seed 000) and publish its hypotheses"""
    return Recognize(name, params, ctx)


@register_behaviour("next_touch", params=NextTouchParams, writes=("touch", "touch_plan", "touches_left"))
def make_next_touch(name: str, params: NextTouchParams, ctx: BehaviourContext) -> py_trees.behaviour.Behaviour:
    """choose the next touch that is expected to eliminate the most interpretations"""
    return NextTouch(name, params, ctx)
