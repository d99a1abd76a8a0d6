"""The joint least-squares fit of an interpretation (features and free space together),
the ranking by its χ², and curvature classes that allow for the radius noise."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.recognize.interpret import InterpretConfig, Interpreter, Sweep
from explore.recognize.models import ModelConfig, RecognitionModel, curvature_classes, load_models, readable_classes
from explore.recognize.touch import Touch, touch_feature


@pytest.fixture(scope="module")
def models() -> list[RecognitionModel]:
    return load_models()


def _depth(models, it, sweeps) -> float:
    """Deepest outline point of the interpretation's object, at its pose, inside a sweep."""
    P = models[it.obj].profile.point_at(np.arange(0.0, models[it.obj].profile.perimeter, 5e-4))
    c, s = math.cos(it.theta), math.sin(it.theta)
    W = P @ np.array([[c, -s], [s, c]]).T + (it.x, it.y)
    worst = 0.0
    for sw in sweeps:
        d = np.asarray(sw.direction)
        u = np.array([d[1], -d[0]])
        rel = W - sw.origin
        along, lat = rel @ d, np.abs(rel @ u)
        worst = max(worst, float(np.minimum(np.minimum(along, sw.length_m - along), 0.5 * sw.width_m - lat).max()))
    return worst


def _wedge_on_one_side(models, config=None):
    """Two flush touches on the wedge's long side (placement free to slide along it) and a
    miss just past the side's end: the object cannot have slid into the missed strip."""
    obj = [m.name for m in models].index("rec_wedge")
    pose = (0.0, 0.55, 0.0)
    prof = models[obj].placed(*pose)
    it = Interpreter(models, config)
    for x in (0.53, 0.57):  # model x −0.02 and +0.02 on side 0 (y = −0.04)
        f = touch_feature(prof, Touch(np.array([x, -0.15]), np.array([0.0, 1.0])))
        assert f is not None and f.key == "surface"
        it.add(f)
    miss = Touch(np.array([0.55 + 0.07 + 0.026, -0.15]), np.array([0.0, 1.0]))
    assert touch_feature(prof, miss) is None  # the strip [0.622, 0.670] passes the corner at 0.62
    sw = Sweep(tuple(miss.origin), tuple(miss.direction), 0.4, models[obj].config.pad_width_m, 1e-3)
    it.add_free_space(sw)
    its = [i for i in it.interpretations() if i.obj == obj and i.elements == ("s0", "s0")]
    return it, its, sw, pose


def _at(it, v):
    return type("P", (), {"obj": it.obj, "theta": v[0], "x": v[1], "y": v[2]})()


def test_fitted_pose_keeps_the_object_out_of_free_space(models):
    it, its, sw, pose = _wedge_on_one_side(models)
    assert len(its) == 1
    # the network's tolerances still let values slide into the missed strip ...
    vals = its[0].values
    start = vals[int(np.argmax(vals[:, 1]))]
    assert _depth(models, _at(its[0], start), it.sweeps) > 5e-3
    # ... the joint fit started there does not stay: at most about the travel's and the
    # contact's σ (√2 mm) inside it
    v, chi2, dof = it._refine(its[0].obj, its[0].elements, start, vals)
    assert _depth(models, _at(its[0], v), it.sweeps) <= 2.5e-3
    assert chi2 < it._chi2_limit(dof)
    # without free space in the fit, nothing moves the placement along the side
    off, _, _ = _wedge_on_one_side(models, InterpretConfig(fit_free_space=False))[0:3]
    v2, _, _ = off._refine(its[0].obj, its[0].elements, start, vals)
    assert _depth(models, _at(its[0], v2), it.sweeps) > 5e-3
    # and every reported placement is clear of it
    assert all(_depth(models, i, it.sweeps) <= 2.5e-3 for i in it.interpretations())


def test_ranking_is_the_joint_chi2(models):
    it, its, sw, pose = _wedge_on_one_side(models)
    ranked = it.interpretations()
    assert [i.residual for i in ranked] == sorted(i.residual for i in ranked)
    # the residual reported is the χ² of the fit at the reported placement
    th, xy = its[0].theta, (its[0].x, its[0].y)
    start = np.array([th, *xy])
    v, chi2, dof = it._refine(its[0].obj, its[0].elements, start, its[0].values)
    assert chi2 == pytest.approx(its[0].residual, rel=1e-3, abs=1e-6)


def test_readable_classes_allow_for_the_radius_noise():
    assert readable_classes(math.inf, 0.15) == {0}  # a planar side reads as flat
    assert readable_classes(0.025, 0.0) == curvature_classes(0.025) == {1}
    # 25 mm × e^(−3·0.15) = 16 mm lies in class 2 only
    assert readable_classes(0.025, 0.15) == {1, 2}
    assert readable_classes(0.040, 0.15) == {0, 1}


def test_models_use_readable_classes(models):
    d = next(m for m in models if m.name == "rec_d")
    curved = [s for s in d.samples if s.template == "curved"]
    assert curved and all(s.classes == {0, 1} for s in curved)
    tight = RecognitionModel.from_profile(d.profile, "d", ModelConfig(radius_log_sigma=0.0))
    tight_curved = [s for s in tight.samples if s.template == "curved"]
    assert len(tight_curved) == len(curved) and all(s.classes == {1} for s in tight_curved)
