"""Active choice of the next touch: it picks touches that separate the interpretations."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.recognize.active import ActiveConfig, annulus_reach, choose_touch, particles, random_touch
from explore.recognize.features import FeatureKind, TactileFeature
from explore.recognize.interpret import Interpreter
from explore.recognize.models import load_models
from explore.recognize.touch import touch_feature

SIG = dict(sigma_m=3e-4, sigma_angle_rad=math.radians(0.3))


@pytest.fixture(scope="module")
def models():
    return load_models()


def test_chosen_touch_separates_interpretations_better_than_random(models):
    oi = [m.name for m in models].index("rec_quad")
    m = models[oi]
    pose = (0.4, 0.55, 0.0)
    s0 = m.surfaces[0]
    c, s = math.cos(pose[0]), math.sin(pose[0])
    mid = s0.piece.point_at(0.5)
    p = np.array([c * mid[0] - s * mid[1], s * mid[0] + c * mid[1]]) + pose[1:]
    it = Interpreter(models)
    n1 = it.add(TactileFeature(FeatureKind.SURFACE, pose[0] + s0.orientation, *p, m.config.pad_width_m, 0, **SIG))
    its = it.interpretations()
    cfg = ActiveConfig(sigma_m=SIG["sigma_m"], sigma_angle_rad=SIG["sigma_angle_rad"])
    choice = choose_touch(its, models, cfg=cfg)
    assert choice is not None and choice.expected_remaining < 0.5 * n1
    # the expected count is an average over particles of the interpretations alike
    assert 1.0 <= choice.expected_remaining <= choice.n_candidates
    # taking the touch on the true object leaves fewer interpretations than a random one
    prof = m.placed(*pose)
    f = touch_feature(prof, choice.touch)
    rng = np.random.default_rng(0)
    rand = [touch_feature(prof, random_touch(rng, (0.55, 0.0), 0.09)) for _ in range(5)]
    assert f is not None
    from dataclasses import replace

    it_a = Interpreter(models)
    it_a.add(it.nodes[0].feature)
    n_active = it_a.add(replace(f, **SIG))
    n_random = []
    for g in rand:
        it_r = Interpreter(models)
        it_r.add(it.nodes[0].feature)
        n_random.append(it_r.add(replace(g, **SIG)) if g is not None else n1)
    assert n_active <= np.mean(n_random)  # random touches often miss or repeat what is known


def test_particles_weigh_each_interpretation_the_same(models):
    it = Interpreter(models)
    it.add(TactileFeature(FeatureKind.CORNER, 0.3, 0.55, 0.0, **SIG))
    its = it.interpretations()
    parts = particles(its, 32)
    w = {}
    for k, _, _, wt in parts:
        w[k] = w.get(k, 0.0) + wt
    assert sum(w.values()) == pytest.approx(1.0)
    assert max(w.values()) == pytest.approx(min(w.values()))


def test_reach_filter_rejects_every_touch_out_of_reach(models):
    it = Interpreter(models)
    it.add(TactileFeature(FeatureKind.CORNER, 0.3, 0.55, 0.0, **SIG))
    far = annulus_reach((0.0, 0.0), 2.0, 3.0)
    assert choose_touch(it.interpretations(), models, reach=far) is None
    near = annulus_reach((0.0, 0.0), 0.2, 0.9)
    ch = choose_touch(it.interpretations(), models, reach=near)
    assert ch is not None and near(ch.touch)


def test_an_undetermined_interpretation_counts_as_several_hypotheses(models):
    """Touches on one arc leave one interpretation whose rotation about the arc's centre is
    open: active selection must still have something to decide (several hypotheses) and pick
    a touch that narrows the placement, not an arbitrary one."""
    from explore.recognize.active import hypotheses

    oi = [m.name for m in models].index("rec_d")
    m = models[oi]
    pose = (0.3, 0.55, 0.0)
    prof = m.placed(*pose)
    it = Interpreter(models)
    arc = next(s for s in m.surfaces if not s.planar)
    centre = np.array([math.cos(pose[0]) * arc.piece.centre[0] - math.sin(pose[0]) * arc.piece.centre[1],
                       math.sin(pose[0]) * arc.piece.centre[0] + math.cos(pose[0]) * arc.piece.centre[1]]) + pose[1:]
    # two touches aimed at the arc's centre from directions on its side: tangent contacts
    mid = pose[0] + arc.piece.start_angle + 0.5 * arc.piece.sweep
    for da in (-0.25, 0.25):
        a = mid + da
        from explore.recognize.touch import Touch
        f = touch_feature(prof, Touch.towards(centre, a + math.pi, 0.15))
        assert f is not None and f.kind is FeatureKind.SURFACE
        it.add(replace_sigma(f))
    its = [i for i in it.interpretations() if i.obj == oi]
    assert its and max(i.spread[0] for i in its) > math.radians(5)  # the rotation is open
    parts = [p for p in particles(its, 32)]
    hyp = hypotheses(parts)
    assert hyp.max() + 1 > len(its)
    # the same particles with a tolerance wider than their spread make one hypothesis each
    assert hypotheses(parts, 1.0, math.pi).max() + 1 == len({p[0] for p in parts})
    cfg = ActiveConfig(sigma_m=SIG["sigma_m"], sigma_angle_rad=SIG["sigma_angle_rad"])
    choice = choose_touch(its, models, cfg=cfg)
    assert choice is not None and choice.n_candidates == hyp.max() + 1
    assert choice.expected_remaining < 0.5 * choice.n_candidates


def replace_sigma(f):
    from dataclasses import replace

    return replace(f, **SIG)


def test_a_touch_made_before_is_not_chosen_again_when_the_candidates_move(models):
    """The candidates are laid out round the particles' centre, which moves with every
    sub-millimetre change of the estimates: a touch 1 mm beside one made before (same
    direction) is the same touch and is skipped; one from another direction is not."""
    from explore.recognize.active import same_touch
    from explore.recognize.touch import Touch

    it = Interpreter(models)
    it.add(TactileFeature(FeatureKind.CORNER, 0.3, 0.55, 0.0, **SIG))
    its = it.interpretations()
    first = choose_touch(its, models)
    assert first is not None
    t = first.touch
    u = np.array([t.direction[1], -t.direction[0]])
    beside = Touch(t.origin + 1e-3 * u + 0.02 * t.direction, t.direction)
    W = models[0].config.pad_width_m
    assert same_touch(beside, t, W)
    turned = Touch(t.origin, np.array([t.direction[1], -t.direction[0]]))
    assert not same_touch(turned, t, W)
    assert not same_touch(Touch(t.origin + 0.02 * u, t.direction), t, W)
    again = choose_touch(its, models, exclude=[beside])
    assert again is not None and not same_touch(again.touch, t, W)
