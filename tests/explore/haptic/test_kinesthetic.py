"""Kinesthetic perception on synthetic F/T readings (no simulator).

Raw readings follow the module's convention: raw = contact wrench on the pad + weight
(m R_world_ft.T g, its moment c × that) + bias + noise, F/T axes, about the F/T origin.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from explore.errors import ConfigError, SensorError
from explore.haptic.kinesthetic import (
    KinestheticPerception,
    WrenchFilter,
    compensate_gravity,
    ray_to_border,
    weight_wrench_in_ft,
)
from explore.specs import ForceTorqueSensorSpec
from explore.types import PadGeometry, Pose, Wrench

G = np.array([0.0, 0.0, -9.81])
SIZE = (0.0536, 0.0264)  # WTS 0614 pad: 14 x 6 taxels at 3.4 mm + 3 mm border each side
A, B = SIZE[0] / 2, SIZE[1] / 2


def make_pad(com=(0.002, -0.001, 0.004), surface=None, mass=0.3) -> PadGeometry:
    surface = surface if surface is not None else Pose([0.0, 0.0, 0.005])
    return PadGeometry(size_m=SIZE, surface_in_ft=surface, mass_kg=mass, com_in_ft_m=np.array(com))


def synthetic_raw(
    pad: PadGeometry,
    ft_pose: Pose,
    point_tool=(0.0, 0.0, 0.0),
    force_tool=(0.0, 0.0, 0.0),
    rng: np.random.Generator | None = None,
    spec: ForceTorqueSensorSpec | None = None,
    t: float = 0.0,
) -> Wrench:
    """What a real (or the simulated) F/T sensor reads for a point contact on the pad."""
    S = pad.surface_in_ft
    f_ft = S.transform_vector(np.asarray(force_tool, float))
    r_ft = S.transform_point(np.asarray(point_tool, float))
    w = weight_wrench_in_ft(ft_pose.R, pad.mass_kg, pad.com_in_ft_m, G)
    raw = np.concatenate([f_ft, np.cross(r_ft, f_ft)]) + w
    if spec is not None:
        raw = raw + np.asarray(spec.bias)
        if rng is not None:
            sigma = np.array([spec.noise_force_n] * 3 + [spec.noise_torque_nm] * 3)
            raw = raw + rng.normal(0.0, 1.0, 6) * sigma
    return Wrench.from_array(raw, t, "ft")


ORIENTATIONS = [
    (0.0, 0.0, 0.0),
    (math.pi, 0.0, 0.0),  # tool pointing down
    (math.pi / 2, 0.0, 0.0),
    (0.0, math.pi / 2, 0.3),
    (0.4, -0.7, 1.2),
    (2.5, 0.9, -2.0),
]


def run(kp: KinestheticPerception, pad, ft_pose, n, rng, spec, **contact):
    est = None
    for i in range(n):
        est = kp.process(synthetic_raw(pad, ft_pose, rng=rng, spec=spec, t=i * 1e-3, **contact), ft_pose)
    return est


# --------------------------------------------------------------- gravity compensation
@pytest.mark.parametrize("rpy", ORIENTATIONS)
def test_free_space_compensates_to_zero_in_any_orientation(rpy):
    rng = np.random.default_rng(1)
    spec = ForceTorqueSensorSpec(bias=(0.3, -0.2, 0.5, 0.01, -0.02, 0.003))
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    ft_pose = Pose.from_xyz_rpy((0.4, 0.1, 0.6), rpy)
    weight = pad.mass_kg * 9.81
    for i in range(60):
        est = kp.process(synthetic_raw(pad, ft_pose, rng=rng, spec=spec, t=i * 1e-3), ft_pose)
        if i >= 7:
            # raw carries ~2.9 N of weight; compensated is noise only
            assert est.force_n < 0.25 < weight
            assert np.all(np.abs(est.wrench_ft.torque) < 0.01)
            assert not est.in_contact
            assert est.border_point_m is None and est.position_w is None and not est.safe
            assert est.fault is None


def test_free_space_reading_is_the_weight_in_ft_axes():
    # the documented convention: hanging pad reads raw force = m * R_world_ft.T @ g
    pad = make_pad(com=(0, 0, 0))
    ft_pose = Pose.from_xyz_rpy((0, 0, 0), (math.pi, 0, 0))  # tool down
    raw = synthetic_raw(pad, ft_pose)
    np.testing.assert_allclose(raw.force, [0.0, 0.0, pad.mass_kg * 9.81], atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    q=st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1),
    w=st.lists(st.floats(-20, 20), min_size=6, max_size=6),
)
def test_global_chain_equals_local_weight_subtraction(q, w):
    R = Rotation.from_quat(q).as_matrix()
    com = np.array([0.003, -0.002, 0.01])
    raw = Wrench.from_array(np.array(w))
    out = compensate_gravity(raw, R, 0.25, com, G)
    expected = raw.as_array() - weight_wrench_in_ft(R, 0.25, com, G)
    np.testing.assert_allclose(out.as_array(), expected, atol=1e-9)


@pytest.mark.parametrize("rpy", ORIENTATIONS[:4])
def test_known_contact_load_recovered_within_2_percent(rpy):
    rng = np.random.default_rng(7)
    spec = ForceTorqueSensorSpec()
    # a rotated surface frame and an off-centre CoM exercise every transform
    surface = Pose([0.001, -0.002, 0.006], Rotation.from_euler("z", 0.3).as_quat())
    pad = make_pad(surface=surface, mass=0.4)
    kp = KinestheticPerception(pad, spec, G)
    ft_pose = Pose.from_xyz_rpy((0.5, 0.0, 0.3), rpy)
    f_true = np.array([0.8, -0.5, -8.0])  # object pushes on the pad along -z_tool, some friction
    r_true = np.array([0.012, -0.006, 0.0])
    forces, torques = [], []
    for i in range(300):
        est = kp.process(
            synthetic_raw(pad, ft_pose, r_true, f_true, rng, spec, t=i * 1e-3), ft_pose
        )
        assert est.in_contact
        forces.append(est.contact_wrench.force)
        torques.append(est.contact_wrench.torque)
    f_est = np.mean(forces[10:], axis=0)
    m_est = np.mean(torques[10:], axis=0)
    assert np.linalg.norm(f_est - f_true) < 0.02 * np.linalg.norm(f_true)
    m_true = np.cross(r_true, f_true)
    assert np.linalg.norm(m_est - m_true) < 0.02 * np.linalg.norm(m_true)
    # per filtered sample the typical normal-force error is well inside 2 % too
    assert np.median([abs(-f[2] - 8.0) for f in forces[10:]]) < 0.16


def test_tare_removes_an_unknown_offset():
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    poses = [Pose.from_xyz_rpy((0, 0, 0), rpy) for rpy in ORIENTATIONS]
    offset = np.array([0.7, -0.4, 1.1, 0.02, 0.01, -0.03])
    samples = [
        (Wrench.from_array(synthetic_raw(pad, p).as_array() + offset), p) for p in poses
    ]
    kp = KinestheticPerception(pad, spec, G)
    np.testing.assert_allclose(kp.tare(samples), offset, atol=1e-12)
    est = kp.process(samples[2][0], poses[2])
    assert est.force_n < 1e-9
    with pytest.raises(SensorError):
        kp.tare([])


# --------------------------------------------------------------------- median filter
def test_median_filter_removes_a_single_sample_spike():
    f = WrenchFilter(7)
    base = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    outs = []
    for i in range(20):
        w = base.copy()
        if i == 10:
            w = w + np.array([80.0, -80.0, 120.0, 3.0, -3.0, 5.0])
        outs.append(f.push(Wrench.from_array(w, time_s=i * 1e-3)).as_array())
    for o in outs:
        np.testing.assert_allclose(o, base)
    assert len(f) == 7


def test_median_filter_window_and_timestamp():
    f = WrenchFilter(3)
    vals = [0.0, 10.0, 1.0, 2.0, 50.0, 3.0]
    out = [f.push(Wrench.from_array([v, 0, 0, 0, 0, 0], time_s=i)).force[0] for i, v in enumerate(vals)]
    # medians of [0], [0,10], [0,10,1], [10,1,2], [1,2,50], [2,50,3]
    assert out == [0.0, 5.0, 1.0, 2.0, 2.0, 3.0]
    assert f.push(Wrench.from_array(np.zeros(6), time_s=42.0)).time_s == 42.0
    with pytest.raises(SensorError):
        f.push(Wrench.from_array([math.nan, 0, 0, 0, 0, 0]))
    with pytest.raises(ConfigError):
        WrenchFilter(0)


def test_spike_does_not_make_a_contact():
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    pose = Pose.from_xyz_rpy((0, 0, 0), (math.pi, 0, 0))
    for i in range(20):
        raw = synthetic_raw(pad, pose, t=i * 1e-3)
        if i == 12:
            raw = Wrench.from_array(raw.as_array() + np.array([0, 0, -30.0, 0.5, 0.5, 0]), raw.time_s)
        assert not kp.process(raw, pose).in_contact


# ------------------------------------------------------------------ contact detection
def test_contact_threshold_with_hysteresis():
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G, window=1, contact_threshold_n=0.5, release_threshold_n=0.35)
    pose = Pose.identity()
    seq = [0.3, 0.45, 0.55, 0.45, 0.36, 0.3, 0.45, 0.6]
    got = [
        kp.process(synthetic_raw(pad, pose, (0.02, 0, 0), (0, 0, -f)), pose).in_contact for f in seq
    ]
    # off, off, on (>=0.5), on (>=0.35), on, off (<0.35), off (<0.5), on
    assert got == [False, False, True, True, True, False, False, True]
    with pytest.raises(ConfigError):
        KinestheticPerception(pad, spec, G, contact_threshold_n=0.5, release_threshold_n=0.7)


# ------------------------------------------------------------------ FTS localisation
SIDE_POINTS = [
    ((A, 0.0), "+x"),
    ((-A, 0.0), "-x"),
    ((0.0, B), "+y"),
    ((0.0, -B), "-y"),
    ((A, 0.006), "+x"),
    ((-0.015, -B), "-y"),
    ((0.01, B), "+y"),
]


@pytest.mark.parametrize("point,side", SIDE_POINTS)
@pytest.mark.parametrize("rpy", [(math.pi, 0.0, 0.0), (2.5, 0.9, -2.0)])
def test_border_contacts_are_localised_on_their_side(point, side, rpy):
    rng = np.random.default_rng(3)
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    ft_pose = Pose.from_xyz_rpy((0.3, -0.2, 0.5), rpy)
    tool_pose = ft_pose @ pad.surface_in_ft
    f = np.array([0.3, -0.2, -8.0])
    est = run(kp, pad, ft_pose, 30, rng, spec, point_tool=(*point, 0.0), force_tool=f)
    assert est.in_contact and est.side == side
    assert np.linalg.norm(est.border_point_m - np.array(point)) < 0.002
    assert est.safe and not est.near_corner and est.fault is None
    # on the border exactly
    assert math.isclose(abs(est.border_point_m[0]), A) or math.isclose(abs(est.border_point_m[1]), B)
    np.testing.assert_allclose(
        est.position_w, tool_pose.transform_point([*est.border_point_m, 0.0]), atol=1e-12
    )
    # contact normal = direction of the force on the pad, in the world
    np.testing.assert_allclose(est.normal_w, tool_pose.transform_vector(f / np.linalg.norm(f)), atol=0.01)
    assert 0.003 <= est.sigma_m < 0.006


@pytest.mark.parametrize("sx", [1, -1])
@pytest.mark.parametrize("sy", [1, -1])
def test_corner_contacts_are_unsafe(sx, sy):
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    pose = Pose.from_xyz_rpy((0, 0, 0), (math.pi, 0, 0))
    corner = (sx * A, sy * B, 0.0)
    est = run(kp, pad, pose, 10, None, None, point_tool=corner, force_tool=(0, 0, -8.0))
    assert est.in_contact and est.near_corner and not est.safe
    assert np.linalg.norm(est.border_point_m - np.array(corner[:2])) < 1e-9
    # 2 mm from the corner along the long side: still within the corner margin
    kp.reset()
    est = run(kp, pad, pose, 10, None, None, point_tool=(sx * (A - 0.002), sy * B, 0), force_tool=(0, 0, -8.0))
    assert est.near_corner and not est.safe
    # near the diagonal but well inside the pad: the angle criterion flags it
    kp.reset()
    est = run(kp, pad, pose, 10, None, None, point_tool=(sx * A * 0.5, sy * B * 0.47, 0), force_tool=(0, 0, -8.0))
    assert est.near_corner and not est.safe


@pytest.mark.parametrize("inside", [(0.01, 0.004), (-0.005, 0.006), (0.02, -0.002), (-0.003, -0.009)])
def test_inside_points_map_to_the_border_along_the_same_direction(inside):
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    pose = Pose.from_xyz_rpy((0.1, 0.2, 0.3), (0.4, -0.7, 1.2))
    est = run(kp, pad, pose, 10, None, None, point_tool=(*inside, 0.0), force_tool=(0.5, 0.5, -6.0))
    np.testing.assert_allclose(est.cop_m, inside, atol=1e-9)
    b = est.border_point_m
    u = np.array(inside) / np.linalg.norm(inside)
    assert abs(u[0] * b[1] - u[1] * b[0]) < 1e-9 and float(u @ b) > 0  # same ray
    assert np.linalg.norm(b) > np.linalg.norm(inside)
    assert math.isclose(abs(b[0]), A) or math.isclose(abs(b[1]), B)
    assert math.isclose(est.alpha_rad, math.atan2(inside[1], inside[0]), abs_tol=1e-9)


def test_alpha_sign_convention_matches_the_derivation():
    # press at +x of the pad: m_y = -x f_z > 0 and m_x = 0, alpha = atan2(-m_x, m_y) = 0
    pad = make_pad(com=(0, 0, 0))
    kp = KinestheticPerception(pad, ForceTorqueSensorSpec(), G, window=1)
    est = kp.process(synthetic_raw(pad, Pose.identity(), (A, 0, 0), (0, 0, -5.0)), Pose.identity())
    assert est.contact_wrench.torque[1] > 0 and abs(est.contact_wrench.torque[0]) < 1e-12
    assert est.alpha_rad == pytest.approx(0.0) and est.side == "+x"
    est = kp.process(synthetic_raw(pad, Pose.identity(), (0, B, 0), (0, 0, -5.0)), Pose.identity())
    assert est.contact_wrench.torque[0] < 0
    assert est.alpha_rad == pytest.approx(math.pi / 2) and est.side == "+y"


def test_ray_to_border():
    for alpha, expected, side in [
        (0.0, (A, 0.0), "+x"),
        (math.pi, (-A, 0.0), "-x"),
        (math.pi / 2, (0.0, B), "+y"),
        (-math.pi / 2, (0.0, -B), "-y"),
        (math.atan2(B, A), (A, B), "+x"),
    ]:
        p, s = ray_to_border(alpha, SIZE)
        np.testing.assert_allclose(p, expected, atol=1e-12)
        assert s == side


def test_sigma_grows_as_the_force_shrinks():
    rng = np.random.default_rng(0)
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    pose = Pose.identity()
    sig = []
    for f in (20.0, 8.0, 2.0, 0.7):
        kp = KinestheticPerception(pad, spec, G)
        sig.append(run(kp, pad, pose, 10, rng, spec, point_tool=(A, 0, 0), force_tool=(0, 0, -f)).sigma_m)
    assert sig == sorted(sig) and sig[0] >= kp.sigma_floor_m


def test_saturation_makes_the_estimate_unsafe():
    spec = ForceTorqueSensorSpec()
    pad = make_pad()
    kp = KinestheticPerception(pad, spec, G)
    pose = Pose.identity()
    raw = synthetic_raw(pad, pose, (A, 0, 0), (0, 0, -150.0))
    raw = Wrench.from_array(np.clip(raw.as_array(), -spec.range, spec.range))
    est = kp.process(raw, pose)
    assert est.saturated and est.in_contact and not est.safe


def test_lateral_force_is_not_localised():
    pad = make_pad()
    kp = KinestheticPerception(pad, ForceTorqueSensorSpec(), G, window=1)
    pose = Pose.identity()
    est = kp.process(synthetic_raw(pad, pose, (A, 0, 0), (-5.0, 0, 0.1)), pose)
    assert est.in_contact and est.border_point_m is None and not est.safe
    assert "does not press" in est.fault


def test_non_finite_reading_is_a_fault_not_an_exception():
    pad = make_pad()
    kp = KinestheticPerception(pad, ForceTorqueSensorSpec(), G)
    pose = Pose.identity()
    for _ in range(7):
        kp.process(synthetic_raw(pad, pose, (A, 0, 0), (0, 0, -8.0)), pose)
    est = kp.process(Wrench.from_array([math.nan] * 6, 0.5), pose)
    assert est.fault and "non-finite" in est.fault and not est.safe
    assert est.in_contact  # the filter's history still holds the contact
    est = kp.process(synthetic_raw(pad, pose, (A, 0, 0), (0, 0, -8.0)), pose)
    assert est.fault is None and est.safe


def test_as_dict_is_strict_json():
    pad = make_pad()
    kp = KinestheticPerception(pad, ForceTorqueSensorSpec(), G)
    pose = Pose.identity()
    for point in ((0.0, 0.0, 0.0), (A, 0.0, 0.0)):
        d = kp.process(synthetic_raw(pad, pose, point, (0, 0, -8.0)), pose).as_dict()
        json.dumps(d, allow_nan=False)
    assert d["side"] == "+x" and d["in_contact"] is True and len(d["position_w"]) == 3
