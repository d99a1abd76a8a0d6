"""The sensors and checks shared by the tactile-perception tests (``test_tactile*.py``)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from explore.haptic.tactile import TactileFeatures
from explore.specs import TactileSensorSpec

FIXTURES = Path(__file__).parent / "fixtures"

WTS = TactileSensorSpec()  # Weiss WTS 0614: 6 x 14 at 3.4 mm
A16 = TactileSensorSpec(name="array16x16", rows=16, cols=16, pitch_m=0.0254 / 16)
# Seed 000's Barry Wright Sensoflex: 16 x 16 over about one square inch; the raw image of
# Fig. 3 holds 8-bit values with exact zeros off contact, so any count > 0 is contact.
SENSOFLEX = TactileSensorSpec(name="sensoflex16", rows=16, cols=16, pitch_m=0.0254 / 16, adc_bits=8,
                              threshold_counts=1, psf_sigma_m=0.0)


def _angle_diff_mod_pi(a: float, b: float) -> float:
    """|a − b| for undirected lines, in radians, in [0, π/2]."""
    d = (a - b) % math.pi
    return min(d, math.pi - d)


def _all_numbers(obj):
    if isinstance(obj, dict):
        for v in obj.values():
            yield from _all_numbers(v)
    elif isinstance(obj, (list, tuple)):
        for v in obj:
            yield from _all_numbers(v)
    elif isinstance(obj, (int, float)) and not isinstance(obj, bool):
        yield obj


def _assert_finite_json(f: TactileFeatures) -> None:
    d = f.as_dict(include_edges=True, include_image=True)
    json.dumps(d, allow_nan=False)  # raises on NaN/inf
    assert all(math.isfinite(x) for x in _all_numbers(d))
    for name in ("contact_position_m", "coc_m", "cop_m", "zmp", "eigenvalues", "zmp_moment_nm"):
        assert np.all(np.isfinite(getattr(f, name))), name
    for v in (f.position_sigma_m, f.total_force_n, f.theta_rad, f.eccentricity, f.q2):
        assert math.isfinite(v)
