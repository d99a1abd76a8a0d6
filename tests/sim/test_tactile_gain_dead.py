"""The simulator honours a sensor file's per-taxel gain and dead taxels (sim/tactile_array.py)."""
from __future__ import annotations

import numpy as np

from explore.specs import TactileSensorSpec
from sim.testing_rig import TestingRig


def test_a_taxel_gain_scales_the_pressure_before_the_curve_and_dead_taxels_read_zero() -> None:
    g = np.ones((6, 14))
    g[2, 5], g[4, 11] = 1.1, 0.8
    spec = TactileSensorSpec(noise_counts=0.0, taxel_gain=g.tolist(), dead_taxels=[[0, 0], [3, 7]])
    with TestingRig(spec) as rig:
        rig.add_floor()
        rig.press(10.0)
        frame = rig.sample()
        p = rig.tactile.last_taxel_force_n / spec.taxel_area_m2
    counts = np.asarray(frame.counts)
    expected = np.rint(spec.pressure_to_counts(g * p))
    expected[0, 0] = expected[3, 7] = 0
    assert np.array_equal(counts, expected)
    # the gain matters: without it the two taxels read what their neighbours read
    plain = np.rint(spec.pressure_to_counts(p))
    assert counts[2, 5] > plain[2, 5] + 10 and counts[4, 11] < plain[4, 11] - 10
    assert counts[1, 1] == plain[1, 1] > 100
