"""The data model's fast paths give, bit for bit, what the scipy/numpy reference gives.

Same seed → same contact trace depends on it: ``Pose`` computes its rotation matrix and
``transform_point``/``transform_vector`` without going through ``scipy.spatial.transform``
each call, and the result must not move by one ulp.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from explore.types import Pose, Wrench


def _quats(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    # poses as the sim makes them (float32-rounded quaternions) and exact axis rotations
    q[: n // 4] = q[: n // 4].astype(np.float32)
    q[-4:] = [[0, 0, 0, 1], [1, 0, 0, 0], [0, 0.7071067811865476, 0, 0.7071067811865476], [0, 0, -1, 1e-9]]
    return q


def test_rotation_matrix_equals_scipy_bit_for_bit() -> None:
    for q in _quats(2000):
        pose = Pose(np.zeros(3), q)
        ref = Rotation.from_quat(pose.quat_xyzw).as_matrix()
        assert np.array_equal(pose.R, ref), q


def test_transform_point_and_vector_equal_scipy_apply() -> None:
    rng = np.random.default_rng(1)
    for q in _quats(500, seed=2):
        pose = Pose(rng.normal(size=3), q)
        rot = Rotation.from_quat(pose.quat_xyzw)
        for shape in [(3,), (1, 3), (5, 3)]:
            v = rng.normal(size=shape)
            assert np.array_equal(pose.transform_vector(v), rot.apply(v))
            assert np.array_equal(pose.transform_point(v), rot.apply(v) + pose.position)
        lst = [0.01, -0.02, 0.0]  # lists and ints as callers pass them
        assert np.array_equal(pose.transform_point(lst), rot.apply(np.asarray(lst, float)) + pose.position)
        assert np.array_equal(pose.transform_vector([0, 0, 1]), rot.apply([0.0, 0.0, 1.0]))


def test_pose_normalisation_equals_numpy_norm() -> None:
    for q in _quats(500, seed=3):
        assert np.array_equal(Pose(np.zeros(3), q).quat_xyzw, q / float(np.linalg.norm(q)))


def test_matrix_cache_is_not_shared_with_callers() -> None:
    pose = Pose([0.1, 0.2, 0.3], [0.0, 0.0, 0.3826834323650898, 0.9238795325112867])
    R = pose.R
    R[:] = 0.0
    assert np.array_equal(pose.R, Rotation.from_quat(pose.quat_xyzw).as_matrix())
    assert pose == Pose([0.1, 0.2, 0.3], [0.0, 0.0, 0.3826834323650898, 0.9238795325112867])


def test_bad_shapes_still_raise() -> None:
    with pytest.raises(ValueError, match="position must have 3 elements"):
        Pose(np.zeros(4))
    with pytest.raises(ValueError, match="force must have 3 elements"):
        Wrench(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="no direction"):
        Pose(np.zeros(3), np.zeros(4))
    pose = Pose()
    with pytest.raises(ValueError):
        pose.transform_point(np.zeros(4))


def test_wrench_keeps_float_arrays_and_converts_others() -> None:
    f = np.array([1.0, 2.0, 3.0])
    w = Wrench(f, [0, 0, 1])
    assert w.force is f  # as np.asarray(...).reshape(-1) returns it
    assert w.torque.dtype == np.float64 and w.torque.tolist() == [0.0, 0.0, 1.0]
    assert Wrench(np.float32([1, 2, 3]), np.zeros((3, 1))).force.dtype == np.float64

