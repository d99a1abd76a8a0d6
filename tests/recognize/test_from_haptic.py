"""A contact from the real haptic layer (PyBullet scene, palpate skill) reads as the right
recognition feature, and the interpreter keeps the true placement."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.profile import wrap_angle
from explore.recognize.features import FeatureKind, feature_from_contact
from explore.recognize.interpret import Interpreter
from explore.recognize.models import load_models
from explore.types import Pose


def test_palpated_side_is_a_flush_surface_feature(run_skill_on_scene):
    # rec_lying: the notch block on its side, profile plane = world x-z, side 0 facing up
    tr = run_skill_on_scene("palpate", "rec_lying", {"points": [[0.555, 0.0, 0.25]], "offset_m": 0.02,
                                                     "force_n": 4.0})
    assert tr.status.value.lower() == "success" and len(tr.contacts) == 1
    plane = Pose.from_xyz_rpy([0.0, 0.0, 0.0], [-math.pi / 2, 0.0, 0.0])  # the object's axes
    models = load_models()
    f = feature_from_contact(tr.contacts[0], models[0].config.pad_width_m, plane=plane)
    assert f.kind is FeatureKind.SURFACE and f.curvature_class == 0
    # side 0 of the notch block heads along model +x = plane +x; its line is y = -0.205 - 0.045 = -0.25
    assert abs(float(wrap_angle(f.phi_p))) < math.radians(2.0)
    assert f.y_p == pytest.approx(-0.25, abs=2e-3)
    assert 0.49 + 0.024 <= f.x_p <= 0.61 - 0.024
    # the true placement (θ 0, x 0.55, y -0.205 in the plane frame) survives among the values
    it = Interpreter(models)
    it.add(f)
    oi = [m.name for m in models].index("rec_notch")
    assert any(i.obj == oi and i.elements == ("s0",) and np.any(
        (np.abs(np.asarray(wrap_angle(i.values[:, 0]))) < math.radians(3))
        & (np.hypot(i.values[:, 1] - 0.55, i.values[:, 2] + 0.205) < 3e-3)) for i in it.interpretations())
