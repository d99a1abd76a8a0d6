"""The pad pressed level on a bag-of-words relief (a concave triangle mesh) feels the press,
not one-tick sideways impulses: loaded by file name, the bow_cross mesh gave contacts at the
pad's borders with normals along the relief's top and 100-650 N for a tick (name_by_pressing
seed 0: 33.6 N filtered, the F/T sensor saturated, joint torque at its limit)."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from explore.types import Pose
from sim.objects import read_obj_triangles
from skills.testing import SceneSession

DOWN = Rotation.from_euler("x", math.pi)


def test_obj_triangles_are_welded_and_fanned(tmp_path):
    obj = tmp_path / "quad.obj"
    # a quad as one polygon, and a triangle repeating two of its vertices as new ones
    obj.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 1 0 0\nv 1 1 0\nv 2 0 0\n"
                   "f 1 2 3 4\nf 5/1 7/1 6/1\n")
    V, idx = read_obj_triangles(obj, np.array([0.001, 0.001, 0.001]))
    assert V.shape == (5, 3) and np.allclose(V.max(axis=0), [0.002, 0.001, 0.0])
    tris = [tuple(V[idx[i:i + 3]].round(6).tolist()) for i in range(0, len(idx), 3)]
    assert len(tris) == 3
    # the third triangle shares the quad's edge (1, 0)-(1, 1): the same vertex indices
    assert idx[6] == idx[1] and idx[8] == idx[2]


def test_a_press_on_the_relief_edge_has_no_sideways_impulse():
    point = [0.6035, 0.0061, 0.108]  # name_by_pressing seed 0's second press: the pad across the cross
    with SceneSession("bow_press", 0) as s:
        s.place_pad(Pose(np.array(point) + [0.0, 0.0, 0.02], DOWN.as_quat()))
        peak = [0.0]
        tick = s.runtime.tick

        def traced(on_tick=None):
            tick(on_tick)
            w = s.robot.true_contact_wrench()
            peak[0] = max(peak[0], float(np.hypot(w[0], w[1])))

        s.runtime.tick = traced
        tr = s.run("palpate", {"points": [point], "force_n": 8.0, "offset_m": 0.02, "depart_m": 0.01, "lift_m": 0.0})
        trips = s.runtime.safety.trip_count
    assert trips == 0, tr.failure
    assert peak[0] < 20.0, f"sideways contact force {peak[0]:.0f} N"  # was 628 N
    assert tr.max_force_n < 0.9 * 20.0
