"""Tactile perception (explore.haptic.tactile): synthetic frames with known answers.

Frames are rendered by ``synth`` through the sensor's characteristic curve and quantised, as
the simulator does, so the features are computed from realistic integer counts. The
boundary-edge internals are tested in ``test_tactile_boundary.py``, the numba kernels in
``test_tactile_kernels.py``.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from explore.errors import SensorError
from explore.haptic.tactile import (
    BORDER_REGIONS,
    CORNER_REGIONS,
    INTERIOR_REGION,
    REGION_NAMES,
    ContactType,
    TactilePerception,
    TactilePerceptionParams,
    calibrate,
    curvature_classes,
    extract_features,
    features_from_pressure,
    is_intentional,
    to_world,
)
from explore.types import Pose, TactileFrame

from . import synth as S
from ._tactile_helpers import A16, FIXTURES, SENSOFLEX, WTS, _angle_diff_mod_pi, _assert_finite_json

# --- calibration -------------------------------------------------------------------------


def test_calibration_inverts_the_curve_and_applies_the_threshold():
    counts = np.zeros((6, 14), dtype=np.int64)
    counts[0, 0] = WTS.threshold_counts - 1  # below threshold → 0 Pa
    counts[0, 1] = WTS.threshold_counts
    counts[0, 2] = 2000
    counts[0, 3] = -5  # below the ADC range → 0 Pa
    counts[0, 4] = WTS.max_counts + 100  # beyond it → saturation
    p = calibrate(TactileFrame(counts, 0.0, WTS))
    assert p.shape == (6, 14)
    assert p[0, 0] == 0.0 and p[0, 3] == 0.0
    assert p[0, 1] == pytest.approx(float(WTS.counts_to_pressure(WTS.threshold_counts)))
    assert p[0, 2] == pytest.approx(float(WTS.counts_to_pressure(2000)))
    assert p[0, 4] == pytest.approx(WTS.saturation_pressure_pa)
    # round trip through the curve
    assert float(WTS.pressure_to_counts(p[0, 2])) == pytest.approx(2000, abs=1e-6)
    # float counts take the same path as integers
    pf = calibrate(TactileFrame(counts.astype(float), 0.0, WTS))
    np.testing.assert_allclose(pf, p)


def test_is_intentional_uses_max_and_sum_thresholds():
    p = np.zeros((6, 14))
    assert not is_intentional(p, WTS, 0.0, 0.0)
    p[2, 3] = 5_000.0
    assert is_intentional(p, WTS, 1_000.0, 1_000.0)
    assert not is_intentional(p, WTS, 6_000.0, 1_000.0)  # max too low
    assert not is_intentional(p, WTS, 1_000.0, 6_000.0)  # sum too low
    p[2, 4] = 5_000.0
    assert is_intentional(p, WTS, 1_000.0, 6_000.0)
    p[0, 0] = np.nan  # ignored, never NaN-poisoned
    assert is_intentional(p, WTS, 1_000.0, 6_000.0)
    with pytest.raises(SensorError):
        is_intentional(np.zeros((5, 14)), WTS, 0.0, 0.0)


def test_unintentional_frames_are_no_contact():
    fr = S.frame(WTS, S.disc((0.0, 0.0), 0.002, pressure_pa=3_000.0))
    tp = TactilePerception(WTS, TactilePerceptionParams(max_threshold_pa=10_000.0))
    f = tp.process(fr)
    assert not f.in_contact and f.contact_type is ContactType.NONE
    assert f.total_force_n > 0.0  # the reading is still reported
    assert extract_features(fr).in_contact  # default thresholds accept it


def test_wrong_shapes_and_types_raise_sensor_error():
    tp = TactilePerception(WTS)
    with pytest.raises(SensorError):
        features_from_pressure(np.zeros((5, 14)), WTS)
    with pytest.raises(SensorError):
        tp.calibrate(np.zeros((14, 6), dtype=int))
    with pytest.raises(SensorError):
        tp.process(TactileFrame(np.zeros((16, 16), dtype=int), 0.0, A16))  # another sensor
    bad = TactileFrame(np.zeros((6, 14), dtype=int), 0.0, WTS)
    object.__setattr__(bad, "counts", np.zeros((6, 13), dtype=int))  # corrupted after checks
    with pytest.raises(SensorError):
        extract_features(bad)
    with pytest.raises(SensorError):
        tp.calibrate(np.full((6, 14), "x", dtype=object))


def test_nan_frame_is_reported_never_propagated():
    frame = TactileFrame(np.full((6, 14), np.nan), 0.0, WTS)
    with pytest.raises(SensorError, match="non-finite"):
        calibrate(frame)
    assert np.all(calibrate(frame, nan_policy="zero") == 0.0)
    f = extract_features(frame)
    assert f.fault is not None and "84 of 84" in f.fault
    assert not f.in_contact and f.contact_type is ContactType.NONE
    _assert_finite_json(f)

    # a few dead taxels in a real contact: features from the rest, fault set, all finite
    counts = S.quantise(WTS, S.render_pressure(WTS, S.line(0.0))).astype(float)
    counts[2, 3] = np.nan
    counts[4, 9] = np.inf
    f = extract_features(TactileFrame(counts, 0.0, WTS))
    assert f.fault is not None and "2 of 84" in f.fault
    assert f.in_contact and f.contact_type is ContactType.EDGE
    assert abs(math.degrees(f.theta_rad)) < 2.0
    _assert_finite_json(f)

    f = features_from_pressure(np.where(np.eye(6, 14) > 0, np.nan, 1e4), WTS)
    assert f.fault is not None
    _assert_finite_json(f)


# --- moments (seed 003, eqs. 1-11) ------------------------------------------------------


def test_moments_match_the_equations_taxel_by_taxel():
    """eqs. 1-9 and 11 written out as the double sums of the paper, against the vectorised code."""
    rng = np.random.default_rng(7)
    xy = WTS.taxel_centres_m()
    for _ in range(5):
        p = rng.uniform(0.0, 50_000.0, size=(6, 14)) * (rng.uniform(size=(6, 14)) > 0.4)
        f = features_from_pressure(p, WTS)
        m = {}
        for pq in ((0, 0), (1, 0), (0, 1)):
            m[pq] = sum(xy[i, j, 0] ** pq[0] * xy[i, j, 1] ** pq[1] * p[i, j]
                        for i in range(6) for j in range(14))  # eq. 1
        xc, yc = m[1, 0] / m[0, 0], m[0, 1] / m[0, 0]  # eqs. 2-3
        mu = {}
        for pq in ((2, 0), (0, 2), (1, 1)):  # eqs. 4-7
            mu[pq] = sum((xy[i, j, 0] - xc) ** pq[0] * (xy[i, j, 1] - yc) ** pq[1] * p[i, j]
                         for i in range(6) for j in range(14))
        ecc = ((mu[2, 0] - mu[0, 2]) ** 2 + 4 * mu[1, 1] ** 2) / (mu[2, 0] + mu[0, 2]) ** 2  # eq. 8
        assert f.cop_m == pytest.approx([xc, yc], abs=1e-12)
        assert f.contact_position_m == pytest.approx([xc, yc], abs=1e-12)
        assert f.total_force_n == pytest.approx(m[0, 0] * WTS.taxel_area_m2)
        assert f.central_moments == pytest.approx(
            (mu[2, 0] / m[0, 0], mu[1, 1] / m[0, 0], mu[0, 2] / m[0, 0]), rel=1e-9, abs=1e-15)
        assert f.eccentricity == pytest.approx(ecc, rel=1e-9)
        theta9 = 0.5 * math.atan(2 * mu[1, 1] / (mu[2, 0] - mu[0, 2]))  # eq. 9 as printed
        if mu[2, 0] > mu[0, 2]:
            assert f.theta_rad == pytest.approx(theta9, abs=1e-9)
        else:  # atan2 resolves the quadrant: the same line rotated to the major axis
            assert _angle_diff_mod_pi(f.theta_rad, theta9 + math.pi / 2) < 1e-9
        h = WTS.pad_size_m[1] / 2  # eq. 11 with y_p the pad half-width
        assert f.q2 == pytest.approx(math.sqrt(h * h - yc * yc))
        # CoC: centroid of the binarised image
        mask = p > 0
        assert f.coc_m == pytest.approx(xy[mask].mean(axis=0), abs=1e-12)
        assert f.zmp == pytest.approx(f.cop_m - f.coc_m, abs=1e-12)


@pytest.mark.parametrize("deg", [0.0, 10.0, -10.0, 20.0, -20.0, 90.0])
def test_edge_orientation_on_the_6x14_pad(deg):
    f = extract_features(S.frame(WTS, S.line(math.radians(deg))))
    assert f.contact_type is ContactType.EDGE
    assert math.degrees(_angle_diff_mod_pi(f.theta_rad, math.radians(deg))) < 1.0
    assert f.eccentricity > 0.7
    # the edge line: through the CoP along θ
    assert f.edge_direction is not None and f.edge_point_m is not None
    assert np.linalg.norm(f.edge_direction) == pytest.approx(1.0)
    assert f.edge_angle_rad == pytest.approx(math.atan2(f.edge_direction[1], f.edge_direction[0]))
    assert math.degrees(_angle_diff_mod_pi(f.edge_angle_rad, math.radians(deg))) < 1.0
    assert np.linalg.norm(f.edge_point_m) < 0.5e-3
    assert not f.edge_partial


@pytest.mark.parametrize("deg", [30.0, 45.0, 60.0, 75.0, -45.0, -70.0])
def test_edge_orientation_on_a_16x16_pad(deg):
    """Steep angles: on the 6-row WTS the pad clips the imprint into a parallelogram whose
    principal axis is biased by up to ~1.7° (eq. 9 is exact for the image, not for the line),
    so angles above 20° are checked on a square pad."""
    f = extract_features(S.frame(A16, S.line(math.radians(deg), (0.001, -0.0005))))
    assert f.contact_type is ContactType.EDGE
    assert math.degrees(_angle_diff_mod_pi(f.theta_rad, math.radians(deg))) < 1.0


def test_round_blob_and_line_eccentricity():
    blob = extract_features(S.frame(WTS, S.disc((0.002, 0.001), 0.004)))
    assert blob.eccentricity < 0.2
    assert blob.contact_type is ContactType.POINT
    assert blob.cop_m == pytest.approx([0.002, 0.001], abs=0.7e-3)
    assert blob.edge_direction is None and blob.edge_point_m is None
    line = extract_features(S.frame(WTS, S.line(0.0, (0.0, 0.0015))))
    assert line.eccentricity > 0.8
    assert line.contact_type is ContactType.EDGE
    assert line.cop_m[1] == pytest.approx(0.0015, abs=0.3e-3)
    # PCA of the region: an edge has a far smaller eigenvalue ratio than a point (seed 001)
    assert line.eigenvalues[1] / line.eigenvalues[0] < 0.1 < blob.eigenvalues[1] / blob.eigenvalues[0]
    assert blob.eigenvalues[0] >= blob.eigenvalues[1] >= 0.0


def test_q2_centring_quality():
    h = WTS.pad_size_m[1] / 2
    centred = extract_features(S.frame(WTS, S.line(0.0)))
    off = extract_features(S.frame(WTS, S.line(0.0, (0.0, 0.005))))
    assert centred.q2 == pytest.approx(h, rel=1e-3) and centred.q2_norm == pytest.approx(1.0, abs=1e-3)
    assert off.q2 == pytest.approx(math.sqrt(h * h - off.cop_m[1] ** 2))
    assert 0.0 < off.q2 < centred.q2


# --- regions, corners, contact types -------------------------------------------------------


def test_nine_regions_of_a_centred_line():
    f = extract_features(S.frame(WTS, S.line(0.0)))
    on = {REGION_NAMES[k] for k in range(9) if f.regions[k]}
    assert on == {"border_-x", "interior", "border_+x"}
    assert f.regions.dtype == bool and f.regions.shape == (9,)
    assert REGION_NAMES[INTERIOR_REGION] == "interior"
    assert len(CORNER_REGIONS) == len(BORDER_REGIONS) == 4


@pytest.mark.parametrize("spec", [WTS, A16], ids=["6x14", "16x16"])
def test_corner_contact(spec):
    """An object corner under the pad: the surface x > x0, y > y0 with its vertex on the pad."""
    vertex = (0.004, -0.002) if spec is WTS else (0.002, -0.001)
    f = extract_features(S.frame(spec, S.quadrant(vertex, 0.0, math.pi / 2)))
    assert f.contact_type is ContactType.CORNER
    assert f.regions[REGION_NAMES.index("corner_+x+y")]
    assert not f.regions[REGION_NAMES.index("corner_-x-y")]
    assert not f.regions[REGION_NAMES.index("corner_-x+y")]
    assert f.corner_m is not None
    assert np.linalg.norm(f.corner_m - vertex) < 1.0 * spec.pitch_m
    assert f.edge_direction is not None  # the longer of the two edges
    assert min(_angle_diff_mod_pi(f.edge_angle_rad, 0.0), _angle_diff_mod_pi(f.edge_angle_rad, math.pi / 2)) < 0.05


def test_rotated_corner():
    vertex = (0.002, 0.0)
    f = extract_features(S.frame(WTS, S.quadrant(vertex, math.radians(20), math.radians(110))))
    assert f.contact_type is ContactType.CORNER
    assert np.linalg.norm(f.corner_m - vertex) < 1.0 * WTS.pitch_m


def test_surface_with_one_edge():
    """Seed 000's edge feature: the pad flush on a face, overhanging its edge (x = 5 mm)."""
    f = extract_features(S.frame(WTS, S.half_plane(0.0, (0.005, 0.0))))  # surface at x ≥ 5 mm
    assert f.contact_type is ContactType.EDGE
    assert _angle_diff_mod_pi(f.edge_angle_rad, math.pi / 2) < math.radians(1.0)
    assert f.edge_point_m[0] == pytest.approx(0.005, abs=0.5 * WTS.pitch_m)
    (edge,) = [e for e in f.boundary_edges if e.straight]
    assert edge.surface_normal == pytest.approx([1.0, 0.0], abs=1e-9)  # the surface lies at +x
    assert f.edge_surface_normal == pytest.approx([1.0, 0.0], abs=1e-9)
    assert edge.surface_side == "right"  # direction (0, 1) has +x on its right
    # an oblique one
    f = extract_features(S.frame(A16, S.half_plane(math.radians(120), (0.001, 0.0))))
    assert f.contact_type is ContactType.EDGE
    assert math.degrees(_angle_diff_mod_pi(f.edge_angle_rad, math.radians(30))) < 2.0


def test_flush_surface_and_saturation():
    f = extract_features(S.frame(WTS, S.uniform(30_000.0)))
    assert f.contact_type is ContactType.SURFACE and f.regions.all() and f.active_fraction == 1.0
    sat = extract_features(TactileFrame(np.full((6, 14), WTS.max_counts), 0.0, WTS))
    assert sat.in_contact and sat.contact_type is ContactType.SURFACE
    assert sat.saturated_taxels == 84
    assert sat.total_force_n == pytest.approx(84 * WTS.saturation_pressure_pa * WTS.taxel_area_m2)
    _assert_finite_json(sat)


def test_empty_frame():
    f = extract_features(TactileFrame(np.zeros((6, 14), dtype=np.uint16), 3.5, WTS, sequence=7))
    assert not f.in_contact and f.contact_type is ContactType.NONE
    assert f.total_force_n == 0.0 and not f.regions.any()
    assert f.edge_point_m is None and f.edge_direction is None and f.fault is None
    assert f.boundary_edges == []
    assert f.time_s == 3.5 and f.sequence == 7
    # with no contact the position is unknown over the whole pad
    lx, ly = WTS.pad_size_m
    assert f.position_sigma_m == pytest.approx(math.sqrt((lx * lx + ly * ly) / 12))
    _assert_finite_json(f)


def test_partial_edge_zmp():
    """Seed 001: an edge covering only part of the pad, loaded unevenly (the pad tilted about
    y), has its CoP away from its CoC; a centred, evenly loaded edge does not."""
    centred = extract_features(S.frame(WTS, S.line(0.0)))
    assert np.abs(centred.zmp).max() < 0.05e-3
    partial = extract_features(S.frame(WTS, S.line(0.0, t_range=(-1.0, 0.008), slope_pa_per_m=-2e6,
                                                    pressure_pa=40_000.0)))
    assert partial.contact_type is ContactType.EDGE and partial.edge_partial
    assert partial.zmp[0] < -0.5e-3  # pressure rises towards -x: CoP beyond the CoC
    assert abs(partial.zmp[1]) < 0.05e-3
    # the moment of the normal load (pushing the pad along -z) about the CoC
    assert partial.zmp_moment_nm[1] == pytest.approx(partial.total_force_n * partial.zmp[0])
    assert partial.zmp_moment_nm[1] < 0.0
    assert np.abs(partial.zmp - centred.zmp).max() > 0.5e-3


def test_position_sigma_model():
    small = extract_features(S.frame(WTS, S.disc((0.0, 0.0), 0.001)))
    big = extract_features(S.frame(WTS, S.disc((0.0, 0.0), 0.005)))
    model = max(WTS.pitch_m / math.sqrt(12) / math.sqrt(small.n_active), WTS.pitch_m / 10)
    assert small.position_sigma_m == pytest.approx(model)
    assert big.n_active > small.n_active
    assert WTS.pitch_m / 10 <= big.position_sigma_m < small.position_sigma_m <= WTS.pitch_m / math.sqrt(12)
    # true position within 3 sigma of the estimate (noise-free disc)
    shifted = extract_features(S.frame(WTS, S.disc((0.0071, -0.0023), 0.003)))
    assert np.linalg.norm(shifted.contact_position_m - (0.0071, -0.0023)) < 3 * shifted.position_sigma_m


# --- seed 000, Fig. 3 / Table I ---------------------------------------------------------------


def test_seed000_fig3_two_straight_edges_as_in_table_i():
    """The raw 16x16 image of seed 000's Fig. 3 and the two edges of its Table I.

    Mapping: Table I's (row, column) are 0-based image indices (its endpoints are boundary
    taxels of Fig. 4); in our pad frame row i runs along +y and column j along +x
    (docs/conventions.md), taxel (i, j) at x = (j − 7.5)·pitch, y = (i − 7.5)·pitch. Table I's
    orientation column (180°, 304°) is not consistent with its own endpoints under square
    taxels for any axis convention (the endpoints put the edges 35° apart, the angles 56°
    or 124°), so we check endpoints, straightness, the horizontal edge's orientation (180° ≡
    along the rows, i.e. along x) and the oblique edge's direction from its endpoints.
    """
    counts = np.loadtxt(FIXTURES / "seed000_fig3.txt", dtype=np.int64)
    assert counts.shape == (16, 16)
    f = extract_features(TactileFrame(counts, 0.0, SENSOFLEX))
    P = SENSOFLEX.pitch_m

    def xy(row, col):
        return np.array([(col - 7.5) * P, (row - 7.5) * P])

    def dist_to_line(pt, e):
        d = pt - e.point_m
        return abs(d[0] * e.direction[1] - d[1] * e.direction[0])

    straight = [e for e in f.boundary_edges if e.straight]
    assert len(straight) == 2
    horizontal = min(straight, key=lambda e: _angle_diff_mod_pi(e.angle_rad, 0.0))
    oblique = next(e for e in straight if e is not horizontal)

    # edge 1: row 9, column 1 → row 9, column 14; orientation 180°: along x
    assert math.degrees(_angle_diff_mod_pi(horizontal.angle_rad, 0.0)) < 5.0
    for rc in ((9, 1), (9, 14)):
        assert dist_to_line(xy(*rc), horizontal) < 1.0 * P
    assert horizontal.start_m[0] == pytest.approx(xy(9, 1)[0], abs=1.5 * P)
    assert horizontal.end_m[0] == pytest.approx(xy(9, 14)[0], abs=1.5 * P)
    assert horizontal.length_m > 11 * P  # "across the pad"
    # edge 2: row 8, column 13 → row 1, column 3
    table_dir = xy(1, 3) - xy(8, 13)
    assert math.degrees(_angle_diff_mod_pi(oblique.angle_rad, math.atan2(table_dir[1], table_dir[0]))) < 6.0
    for rc in ((8, 13), (1, 3)):
        assert dist_to_line(xy(*rc), oblique) < 1.0 * P
    ends = sorted([oblique.start_m, oblique.end_m], key=lambda p: p[1])
    assert np.linalg.norm(ends[0] - xy(1, 3)) < 1.5 * P
    assert np.linalg.norm(ends[1] - xy(8, 13)) < 1.5 * P
    # curvature 0.00 in Table I: straight, class 0 of Table III
    for e in straight:
        assert e.curvature_classes == (0,) and e.curvature_per_m == 0.0 and math.isinf(e.radius_m)
    # the pressed surface lies above edge 1 (smaller rows: -y) and left of edge 2 (-x, +y)
    assert horizontal.surface_normal[1] < -0.9
    assert oblique.surface_normal[0] < 0 and oblique.surface_normal[1] > 0
    # Fig. 4's boundary taxels are (nearly all) the taxels of the two edges
    fig4 = {(1, 3), (2, 4), (3, 5), (3, 6), (4, 7), (5, 8), (5, 9), (6, 10), (7, 11), (8, 12), (8, 13),
            (9, 1), *((9, j) for j in range(6, 15)), *((10, j) for j in range(2, 6))}
    found = {tuple(t) for e in straight for t in e.taxels.tolist()}
    assert len(fig4 & found) >= len(fig4) - 2
    # two straight edges meeting on the pad: an object vertex near row 9, column 14.5
    assert f.contact_type is ContactType.CORNER
    assert np.linalg.norm(f.corner_m - xy(9.3, 14.8)) < 1.5 * P


# --- curvature (seed 000, Table III) -------------------------------------------------------------


def test_curvature_classes_table_iii():
    inch = 0.0254
    assert curvature_classes(math.inf) == (0,)
    assert curvature_classes(3.0 * inch) == (0,)
    assert curvature_classes(2.1 * inch) == (0, 1)
    assert curvature_classes(1.0 * inch) == (1,)
    assert curvature_classes(0.8 * inch) == (1, 2)
    assert curvature_classes(0.55 * inch) == (2, 3)
    assert curvature_classes(0.32 * inch) == (3, 4)
    assert curvature_classes(0.1 * inch) == (4,)
    assert curvature_classes(float("nan")) == (0,)


def test_curved_edge_radius_and_class():
    """A disc of radius 15 mm whose rim crosses a 16x16 pad: a curved, convex edge."""
    R = 0.015
    f = extract_features(S.frame(A16, S.disc((-R + 0.004, 0.0), R)))
    assert f.contact_type is ContactType.EDGE
    (edge,) = f.boundary_edges
    assert not edge.straight
    assert edge.radius_m == pytest.approx(R, rel=0.25)
    assert edge.curvature_per_m > 0.0  # convex: the circle's centre on the surface side
    assert set(edge.curvature_classes) & set(curvature_classes(R))
    assert edge.surface_normal[0] < -0.9  # the surface lies towards -x


# --- world frame ------------------------------------------------------------------------------


def test_to_world_position_and_normal():
    f = extract_features(S.frame(WTS, S.line(0.0, (0.0, 0.002))))
    wc = to_world(f, Pose.identity())
    assert wc.position == pytest.approx([f.cop_m[0], f.cop_m[1], 0.0])
    assert wc.normal == pytest.approx([0.0, 0.0, -1.0])  # object normal: towards the pad, -z_tool
    assert wc.edge_direction == pytest.approx([1.0, 0.0, 0.0], abs=1e-6)
    # pad facing down (tool z = -world z) at (0.5, 0.1, 0.3), rotated 90° about z as well
    pose = Pose.from_xyz_rpy((0.5, 0.1, 0.3), (math.pi, 0.0, math.pi / 2))
    wc = to_world(f, pose, depth_m=0.001)
    assert wc.normal == pytest.approx([0.0, 0.0, 1.0], abs=1e-12)  # a table top's normal: up
    expected = pose.transform_point(np.array([f.cop_m[0], f.cop_m[1], -0.001]))
    assert wc.position == pytest.approx(expected)
    assert abs(float(wc.edge_direction @ pose.R[:, 0])) == pytest.approx(1.0, abs=1e-6)
    assert wc.sigma_m == f.position_sigma_m
    json.dumps(wc.as_dict(), allow_nan=False)


# --- robustness and API ------------------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, (6, 14), elements=st.one_of(
    st.floats(0.0, 5e5), st.just(0.0), st.just(np.nan), st.just(np.inf), st.floats(-1e3, 0.0))))
def test_any_pressure_image_gives_finite_json_features(p):
    f = features_from_pressure(p, WTS)
    _assert_finite_json(f)
    assert 0.0 <= f.eccentricity <= 1.0
    assert -math.pi / 2 < f.theta_rad <= math.pi / 2
    assert f.regions.shape == (9,) and f.regions.dtype == bool
    assert f.in_contact == (f.contact_type is not ContactType.NONE)
    if f.edge_direction is not None:
        assert np.linalg.norm(f.edge_direction) == pytest.approx(1.0)


@settings(max_examples=30, deadline=None)
@given(arrays(np.int64, (16, 16), elements=st.integers(-10, 5000)))
def test_any_raw_frame_gives_finite_json_features(c):
    f = extract_features(TactileFrame(c, 0.0, A16))
    _assert_finite_json(f)


def test_perception_object_matches_module_functions_and_is_deterministic():
    rng = np.random.default_rng(3)
    fr = S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2), rng=rng, noise_counts=2.0)
    tp = TactilePerception(WTS)
    a, b = tp.process(fr).as_dict(), extract_features(fr).as_dict()
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    p = calibrate(fr)
    c = features_from_pressure(p, WTS).as_dict()
    for k in ("contact_type", "contact_position_m", "theta_rad", "eccentricity", "regions", "corner_m"):
        assert c[k] == a[k]


def test_as_dict_keys_other_modules_use():
    f = extract_features(S.frame(WTS, S.line(0.3)))
    d = f.as_dict()
    for k in ("in_contact", "contact_type", "contact_position_m", "position_sigma_m", "total_force_n",
              "theta_rad", "eccentricity", "q2", "regions", "coc_m", "cop_m", "zmp", "eigenvalues",
              "edge_point_m", "edge_direction", "fault"):
        assert k in d
    assert d["contact_type"] == "edge" and len(d["regions"]) == 9
    assert f.q1 == f.theta_rad


# ------------------------------------------------------------- imprint cut off by a side
@pytest.mark.parametrize("y_line", [0.0085, 0.0095, 0.0105])
def test_an_edge_on_or_beyond_the_outer_row_is_cut_off_by_that_side(y_line):
    from explore.haptic.tactile import truncated_side

    for sign, side in ((1.0, "+y"), (-1.0, "-y")):
        f = extract_features(S.frame(WTS, S.line(0.0, point=(0.0, sign * y_line))))
        assert f.in_contact
        # the CoP is clamped onto the outermost row (8.5 mm) whatever lies beyond it
        assert abs(f.contact_position_m[1]) <= 0.0086
        assert truncated_side(f, WTS) == side


@pytest.mark.parametrize("y_line, angle_deg", [(0.0, 0.0), (0.005, 0.0), (0.0, 30.0), (0.003, 60.0)])
def test_an_edge_inside_the_array_or_across_it_is_not_cut_off(y_line, angle_deg):
    from explore.haptic.tactile import truncated_side

    f = extract_features(S.frame(WTS, S.line(math.radians(angle_deg), point=(0.0, y_line))))
    assert f.in_contact
    assert truncated_side(f, WTS) is None
    assert truncated_side(extract_features(S.frame(WTS, S.uniform(0.0))), WTS) is None
