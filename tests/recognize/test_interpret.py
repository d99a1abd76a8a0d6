"""Model-based interpretation (seed 000) on exact, noise-free features where the answer is
known: object models, templates, candidate lists, network consistency, free space."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.profile import wrap_angle
from explore.recognize.features import FeatureError, FeatureKind, TactileFeature
from explore.recognize.interpret import Interpreter, Sweep
from explore.recognize.models import (
    CURVATURE_CLASSES_M,
    ModelConfig,
    RecognitionModel,
    classify_radius,
    curvature_classes,
    library_names,
    load_models,
)
from explore.recognize.touch import Touch, touch_feature

SIG = dict(sigma_m=2e-4, sigma_angle_rad=math.radians(0.2))


@pytest.fixture(scope="module")
def models() -> list[RecognitionModel]:
    return load_models()


def _model(models: list[RecognitionModel], name: str) -> tuple[int, RecognitionModel]:
    i = [m.name for m in models].index(name)
    return i, models[i]


def _to_table(pose: tuple[float, float, float], p: np.ndarray) -> np.ndarray:
    th, x, y = pose
    c, s = math.cos(th), math.sin(th)
    return np.array([c * p[0] - s * p[1] + x, s * p[0] + c * p[1] + y])


def _correct(it, obj: int, pose: tuple[float, float, float], tol_m: float = 1e-3, tol_deg: float = 0.5) -> bool:
    return (it.obj == obj and abs(float(wrap_angle(it.theta - pose[0]))) <= math.radians(tol_deg)
            and math.hypot(it.x - pose[1], it.y - pose[2]) <= tol_m)


def test_library_has_nine_objects_with_planar_and_curved_sides(models):
    assert len(library_names()) == 9 and len(models) == 9
    kinds = {s.kind for m in models for s in m.surfaces}
    assert kinds == {"planar", "curved"}
    # every object can give each basic feature type
    for m in models:
        keys = {s.key for s in m.samples}
        assert {"surface", "corner"} <= keys, m.name
        assert keys & {"edge_left", "edge_right"}, m.name


def test_table_iv_of_the_wedge(models):
    _, m = _model(models, "rec_wedge")
    s0 = m.table_iv()[0]
    # side 0 runs from (-0.06, -0.04) to (0.07, -0.04)
    assert s0["rho1"] == pytest.approx(math.hypot(0.06, 0.04))
    assert s0["theta1"] == pytest.approx(math.atan2(-0.04, -0.06))
    assert s0["rho2"] == pytest.approx(math.hypot(0.07, 0.04))
    assert s0["length"] == pytest.approx(0.13)
    assert s0["orientation"] == pytest.approx(0.0) and s0["curvature"] == 0.0
    assert len(m.corners) == 3


def test_curvature_classes_follow_table_iii():
    assert curvature_classes(math.inf) == {0}
    assert curvature_classes(0.040) == {1}  # 1.57 in
    assert curvature_classes(0.015) == {2, 3}  # 0.59 in: two overlapping bands
    assert curvature_classes(0.005) == {4}
    assert classify_radius(0.015) in {2, 3}
    lo, hi = CURVATURE_CLASSES_M[1]
    assert lo == pytest.approx(0.75 * 0.0254) and hi == pytest.approx(2.2 * 0.0254)


def test_templates_put_the_contact_on_the_element(models):
    _, m = _model(models, "rec_d")
    for s in m.samples:
        if s.template == "planar" and s.key == "surface":
            side = m.surfaces[s.element]
            d = (s.point - side.start) @ np.array([math.sin(side.orientation), -math.cos(side.orientation)])
            assert np.allclose(d, 0.0, atol=1e-12)
            lam = (s.point - side.start) @ np.array([math.cos(side.orientation), math.sin(side.orientation)])
            W = m.config.pad_width_m
            assert lam.min() >= W / 2 - 1e-9 and lam.max() <= side.length - W / 2 + 1e-9
        if s.template == "curved":
            arc = m.surfaces[s.element].piece
            assert np.allclose(np.linalg.norm(s.point - arc.centre, axis=1), arc.radius)
        if s.key == "corner":
            c = next(c for c in m.corners if c.index == s.element)
            off = np.asarray(wrap_angle(s.heading - c.heading_in))
            assert off.min() >= m.config.corner_min_angle_rad - 1e-9
            assert off.max() <= c.turn - m.config.corner_min_angle_rad + 1e-9


def _features(models, name, pose):
    """Three exact features of a placed model: flush on side 0, a left edge at the end of
    side 1, a corner at the vertex where side 3 starts (pad 45° from its sides)."""
    oi, m = _model(models, name)
    s0, s1 = m.surfaces[0], m.surfaces[1]
    mid = s0.piece.point_at(0.5)
    p = _to_table(pose, mid)
    f_flush = TactileFeature(FeatureKind.SURFACE, pose[0] + s0.orientation, *p, m.config.pad_width_m, 0, **SIG)
    e = _to_table(pose, s1.end)
    f_edge = TactileFeature(FeatureKind.EDGE, pose[0] + s1.exit_angle, *e, 0.03, 0, side="left", **SIG)
    c = next(c for c in m.corners if c.index == 3)
    v = _to_table(pose, c.point)
    f_corner = TactileFeature(FeatureKind.CORNER, pose[0] + c.heading_in + c.turn / 2, *v, **SIG)
    return oi, [f_flush, f_edge, f_corner]


def test_one_feature_alone_leaves_many_interpretations(models):
    pose = (0.7, 0.55, 0.01)
    oi, fs = _features(models, "rec_quad", pose)
    for f in fs:
        it = Interpreter(models)
        n = it.add(f)
        assert n >= 15, f.type_label  # seed 000 Table VI: 49 to 61 for each feature alone
        # the true interpretation is among them: some value of the right element is the truth
        truth = [i for i in it.interpretations() if i.obj == oi and any(
            abs(float(wrap_angle(v[0] - pose[0]))) < 1e-3 and math.hypot(v[1] - pose[1], v[2] - pose[2]) < 1e-3
            for v in i.values)]
        assert truth, f.type_label


@pytest.mark.parametrize("name", ["rec_quad", "rec_pentagon", "rec_notch", "rec_bulge"])
def test_the_right_three_features_leave_one_the_true_one(models, name):
    pose = (-2.1, 0.52, -0.015)
    oi, fs = _features(models, name, pose)
    it = Interpreter(models)
    counts = [it.add(f) for f in fs]
    assert counts[0] > counts[-1] == 1, counts
    (only,) = it.interpretations()
    assert _correct(only, oi, pose)
    res = it.resolved()
    assert res is not None and res.elements == only.elements == ("s0", "s1", "c3")


def test_network_consistency_prunes_every_feature(models):
    pose = (0.7, 0.55, 0.01)
    _, fs = _features(models, "rec_quad", pose)
    it = Interpreter(models)
    it.add(fs[0])
    before = it.counts()[0]
    it.add(fs[1])
    # the first feature's candidates were pruned by the second (arc F1 -> F2 revised)
    assert it.counts()[0] < before
    # every surviving candidate of each feature has a compatible value in the other
    for i, k in ((0, 1), (1, 0)):
        for a in it.nodes[i].alive():
            ia = np.nonzero(a.alive)[0]
            ok = any(it._compatible(it.nodes[i].feature, a, ia, it.nodes[k].feature, b,
                                    np.nonzero(b.alive)[0]).any() for b in it.nodes[k].alive() if b.obj == a.obj)
            assert ok


def test_object_consistency_needs_a_candidate_in_every_feature(models):
    # a flush class-1 touch: only objects with a radius 19-56 mm side remain
    oi, m = _model(models, "rec_d")
    arc = m.surfaces[1]
    p = _to_table((0.0, 0.5, 0.0), arc.piece.point_at(0.5))
    it = Interpreter(models)
    it.add(TactileFeature(FeatureKind.SURFACE, arc.orientation, *p, 0.0, 1, **SIG))
    objs = {i.object_name for i in it.interpretations()}
    assert objs == {mm.name for mm in models if any(1 in s.classes for s in mm.samples if s.template == "curved")}
    assert "rec_wedge" not in objs


def test_free_space_removes_placements_that_overlap_a_swept_pad(models):
    pose = (0.7, 0.55, 0.01)
    oi, fs = _features(models, "rec_quad", pose)
    it = Interpreter(models)
    n0 = it.add(fs[0])
    # sweep a pad through the middle of the object: the true placement must go
    it.add_free_space(Sweep((0.45, 0.01), (1.0, 0.0), 0.2, 0.0476, 2e-4))
    assert not any(i.obj == oi and any(math.hypot(v[1] - pose[1], v[2] - pose[2]) < 1e-3 for v in i.values)
                   for i in it.interpretations())
    assert len(it.interpretations()) <= n0


def test_touch_model_features_are_exact(models):
    oi, m = _model(models, "rec_quad")
    pose = (0.3, 0.55, 0.0)
    prof = m.placed(*pose)
    s0 = m.surfaces[0]
    # approach side 0 head-on through its middle: a flush surface with the side's heading
    n_out = s0.orientation + pose[0] - math.pi / 2
    mid = _to_table(pose, s0.piece.point_at(0.5))
    f = touch_feature(prof, Touch.towards(mid, n_out + math.pi, 0.05))
    assert f is not None and f.kind is FeatureKind.SURFACE and f.curvature_class == 0
    assert float(wrap_angle(f.phi_p - (pose[0] + s0.orientation))) == pytest.approx(0.0, abs=1e-9)
    assert np.allclose(f.point, mid, atol=1e-9)
    assert f.approach[3] == pytest.approx(0.05)
    # a touch far off the object misses
    assert touch_feature(prof, Touch.towards(mid + 0.5, 0.0, 0.05)) is None


def test_random_exact_touches_identify_most_placements(models):
    rng = np.random.default_rng(4)
    ok = 0
    trials = 8
    for _ in range(trials):
        oi = int(rng.integers(len(models)))
        pose = (float(rng.uniform(-math.pi, math.pi)), 0.55, 0.0)
        prof = models[oi].placed(*pose)
        it = Interpreter(models)
        for _ in range(40):
            if len(it.nodes) == 4:
                break
            f = touch_feature(prof, Touch.towards(np.array([0.55, 0.0]), float(rng.uniform(-math.pi, math.pi)),
                                                  0.15, float(rng.uniform(-0.06, 0.06))))
            if f is not None:
                from dataclasses import replace

                it.add(replace(f, **SIG))
        its = it.interpretations()
        ok += bool(its) and _correct(its[0], oi, pose, tol_m=2e-3, tol_deg=1.0)
    assert ok >= 6


def test_feature_validation():
    with pytest.raises(FeatureError, match="side"):
        TactileFeature(FeatureKind.EDGE, 0.0, 0.0, 0.0)
    with pytest.raises(FeatureError, match="no side"):
        TactileFeature(FeatureKind.SURFACE, 0.0, 0.0, 0.0, side="left")
    with pytest.raises(FeatureError, match="curvature class"):
        TactileFeature(FeatureKind.SURFACE, 0.0, 0.0, 0.0, curvature_class=7)
    f = TactileFeature(FeatureKind.EDGE, 0.1, 0.2, 0.3, 0.02, 0, side="right", approach=(0.0, 0.0, 1.0, 0.1))
    assert TactileFeature.from_dict(f.to_dict()) == f
    assert f.type_label == "rightedge-0" and f.key == "edge_right"


def test_non_prism_objects_are_refused():
    from explore.profile import ObjectModel

    obj = ObjectModel(name="ball", shape={"type": "sphere", "radius": 0.03})
    with pytest.raises(ValueError, match="uniform cross-section"):
        RecognitionModel.from_object(obj, ModelConfig())
