"""The ``recognize`` and ``next_touch`` behaviours without PyBullet: contacts made from the
geometric touch model of the true object stand in for the palpate skill."""
from __future__ import annotations

import math

import numpy as np
from py_trees.common import Status
from scipy.spatial.transform import Rotation

from explore.haptic.fusion import Contact, ContactKind
from explore.recognize.features import FeatureKind
from explore.recognize.models import load_models
from explore.recognize.touch import Touch, touch_result
from explore.types import Pose
from planner import read_blackboard
from planner.recognition import NextTouch, NextTouchParams, Recognize, RecognizeParams
from planner.registry import BehaviourContext, behaviour_types
from planner.testing import FakeClock, make_context
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

PLANE = Pose.from_xyz_rpy([0.0, 0.0, 0.0], [-math.pi / 2, 0.0, 0.0])
TRUE_POSE = (0.0, 0.55, -0.205)  # rec_lying: the notch block in its plane


def _contact(f, plane: Pose) -> Contact:
    """A TS contact the haptic layer would report for a geometric feature (pad pressed
    with its normal along the feature's inward normal, long axis along φ_p)."""
    u = np.array([math.cos(f.phi_p), math.sin(f.phi_p), 0.0])
    d = np.array([-u[1], u[0], 0.0])  # into the object: left of the pad heading
    z = plane.transform_vector(d)
    x = plane.transform_vector(u)
    R = np.column_stack([x, np.cross(z, x), z])
    if f.kind is FeatureKind.SURFACE:
        p = plane.transform_point([f.x_p, f.y_p, 0.0])
        tac = {"contact_type": "surface"}
    else:  # an edge or corner: the edge line crosses the pad x axis at the feature point
        p = plane.transform_point([f.x_p, f.y_p, 0.0])
        tac = {"contact_type": "edge" if f.kind is FeatureKind.EDGE else "corner",
               "edge_point_m": [0.0, 0.0], "edge_direction": [0.0, 1.0],
               "edge_surface_normal": ([1.0, 0.0] if f.side == "right" else [-1.0, 0.0])
               if f.kind is FeatureKind.EDGE else None}
    pose = Pose(p, Rotation.from_matrix(R).as_quat())
    return Contact(time_s=0.0, kind=ContactKind.TS, position_w=p, normal_w=-z, force_n=4.0,
                   position_pad_m=[0.0, 0.0], sigma_m=3e-4, safe=True, features={"tactile": tac}, tool_pose=pose)


def test_behaviours_are_registered():
    types = behaviour_types()
    assert {"recognize", "next_touch"} <= set(types)
    assert "recognized" in types["recognize"].writes and "touch" in types["next_touch"].writes


def test_touch_loop_recognises_the_object():
    models = load_models()
    oi = [m.name for m in models].index("rec_notch")
    prof = models[oi].placed(*TRUE_POSE)
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    bctx = BehaviourContext(lambda: ctx, clock, "/explore")
    nt = NextTouch("next", NextTouchParams(first_point=(0.555, 0.0, 0.25), plane_rpy_deg=(-90, 0, 0), budget=6, max_tilt_deg=0.0), bctx)
    rec = Recognize("rec", RecognizeParams(plane_rpy_deg=(-90, 0, 0)), bctx)
    for b in (nt, rec):
        b.setup()
    statuses = []
    for _ in range(6):
        nt.tick_once()
        statuses.append(nt.status)
        if nt.status != Status.SUCCESS:
            break
        bb = read_blackboard()
        touch, plan = bb["touch"], bb["touch_plan"]
        # the palpate skill, played by the touch model on the true object in its plane
        start = PLANE.inverse().transform_point(np.asarray(touch["points"][0]) - touch["offset_m"] * np.asarray(touch["direction"]))
        assert np.allclose(start[:2], plan["origin"], atol=1e-9)
        f, D = touch_result(prof, Touch(np.asarray(plan["origin"]), np.asarray(plan["direction"])))
        if f is not None and D <= plan["travel_m"]:
            ctx.estimate.contacts.append(_contact(f, PLANE))
        rec.tick_once()
        if read_blackboard()["recognized"] is not None:
            break
    bb = read_blackboard()
    got = bb["recognized"]
    assert got is not None, bctx.report["recognition"]
    assert got["object"] == "rec_notch"
    assert abs(math.remainder(got["theta"] - TRUE_POSE[0], 2 * math.pi)) < math.radians(2)
    assert math.hypot(got["x"] - TRUE_POSE[1], got["y"] - TRUE_POSE[2]) < 3e-3
    rep = bctx.report["recognition"]
    assert rep["recognized"]["object"] == "rec_notch" and rep["touches"] == len(statuses)
    # the hypotheses carry world outlines for the recorder
    hyp = ctx.estimate.values["hypotheses"]
    assert hyp and len(hyp[0]["outline_w"]) >= 6 and all(len(p) == 3 for p in hyp[0]["outline_w"])


def test_next_touch_fails_when_the_budget_is_spent():
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    bctx = BehaviourContext(lambda: ctx, clock, "/explore")
    nt = NextTouch("next", NextTouchParams(first_point=(0.555, 0.0, 0.25), plane_rpy_deg=(-90, 0, 0), budget=2), bctx)
    nt.setup()
    seq = []
    for _ in range(3):
        nt.tick_once()
        seq.append(nt.status)
    # SUCCESS, SUCCESS, then FAILURE (budget of 2)
    assert seq == [Status.SUCCESS, Status.SUCCESS, Status.FAILURE]
    assert bctx.report["recognition"]["touch_budget_spent"] is True


def _touch_session():
    """A ``next_touch`` + ``recognize`` pair on a fake clock, and the true placed profile."""
    models = load_models()
    prof = models[[m.name for m in models].index("rec_notch")].placed(*TRUE_POSE)
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    bctx = BehaviourContext(lambda: ctx, clock, "/explore")
    nt = NextTouch("next", NextTouchParams(first_point=(0.555, 0.0, 0.25), plane_rpy_deg=(-90, 0, 0), budget=6,
                                           max_tilt_deg=0.0), bctx)
    rec = Recognize("rec", RecognizeParams(plane_rpy_deg=(-90, 0, 0)), bctx)
    for b in (nt, rec):
        b.setup()
    return ctx, bctx, nt, rec, prof


def _last_skill(failure):
    import py_trees

    py_trees.blackboard.Blackboard.set("/explore/last_skill", {
        "name": "palpate", "label": "touch", "status": "FAILURE" if failure else "SUCCESS",
        "failure": failure, "n_contacts": 0})


def _true_touch(ctx, prof):
    """Play the palpate skill on the true object for the touch next_touch wrote."""
    plan = read_blackboard()["touch_plan"]
    f, D = touch_result(prof, Touch(np.asarray(plan["origin"]), np.asarray(plan["direction"])))
    if f is not None and D <= plan["travel_m"]:
        ctx.estimate.contacts.append(_contact(f, PLANE))


TRIP = "safety monitor: joint 3 torque 297.7 N·m at 99% of its limit in touch"


def test_a_touch_the_safety_monitor_aborted_is_neither_a_feature_nor_free_space():
    ctx, bctx, nt, rec, prof = _touch_session()
    nt.tick_once()
    _true_touch(ctx, prof)
    _last_skill(None)
    rec.tick_once()
    session = read_blackboard()["recognizer"]
    n_features, n_its = len(session.interp.features), read_blackboard()["n_interpretations"]
    n_sweeps = len(session.interp.sweeps)  # the approach of a touch is free space up to its contact
    assert n_features == 1 and n_its > 1
    # the next touch trips the monitor: the arm hit the object; a contact was recorded on the
    # way (a wrong one: a surface 3 cm off the object) and force_success hides the failure
    nt.tick_once()
    from dataclasses import replace

    f0 = session.interp.features[0]
    ctx.estimate.contacts.append(_contact(replace(f0, x_p=f0.x_p + 0.03, y_p=f0.y_p + 0.03), PLANE))
    _last_skill(TRIP)
    rec.tick_once()
    assert len(session.interp.features) == n_features and len(session.interp.sweeps) == n_sweeps
    assert read_blackboard()["n_interpretations"] == n_its
    rep = bctx.report["recognition"]
    assert len(rep["aborted_touches"]) == 1 and TRIP in rep["aborted_touches"][0]
    # a tripped touch with no contact is not free space either
    nt.tick_once()
    _last_skill(TRIP)
    rec.tick_once()
    assert len(session.interp.sweeps) == n_sweeps and read_blackboard()["n_interpretations"] == n_its
    # while a completed touch that met nothing is
    nt.tick_once()
    _last_skill(None)
    rec.tick_once()
    assert len(session.interp.sweeps) == n_sweeps + 1


def test_aborted_by_safety_reads_the_monitor_prefix():
    from planner.recognition import aborted_by_safety

    assert aborted_by_safety({"status": "FAILURE", "failure": TRIP}) == TRIP
    assert aborted_by_safety({"status": "FAILURE", "failure": "no contact within 0.15 m"}) is None
    assert aborted_by_safety({"status": "SUCCESS", "failure": None}) is None
    assert aborted_by_safety(None) is None
