"""Tactile perception (explore.haptic.tactile): synthetic frames with known answers.

Frames are rendered by ``synth`` through the sensor's characteristic curve and quantised, as
the simulator does, so the features are computed from realistic integer counts.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from pydantic import ValidationError

from explore.errors import SensorError
from explore.haptic.tactile import (
    BORDER_REGIONS,
    CORNER_REGIONS,
    INTERIOR_REGION,
    REGION_NAMES,
    ContactType,
    TactileFeatures,
    TactilePerception,
    TactilePerceptionParams,
    calibrate,
    curvature_classes,
    extract_features,
    features_from_pressure,
    is_intentional,
    to_world,
)
from explore.specs import TactileSensorSpec
from explore.types import Pose, TactileFrame

from . import synth as S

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


# --- boundary-edge internals (look-up tables, split search, circle test) ---------------------


def _reference_boundary_groups(mask: np.ndarray, gap_rad: float):
    """The documented boundary-edge model written out taxel by taxel (no tables): boundary
    taxels are contact taxels with a free 4-neighbour inside the image; the outward normal is
    the Sobel-weighted sum of the free 8-neighbour offsets (beyond the image: the taxel
    itself, never free); sorted by normal angle (then flat index), a gap above ``gap_rad``
    starts a new group, the sequence starting after the largest gap. (groups of flat taxel
    indices, summed normals per group, closed)."""
    R, C = mask.shape
    offsets = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))  # (dj, di)
    taxels = []
    for i in range(R):
        for j in range(C):
            if not mask[i, j]:
                continue
            free = [not mask[min(max(i + di, 0), R - 1), min(max(j + dj, 0), C - 1)] for dj, di in offsets]
            if not any(free[:4]):
                continue
            nu = sum((2.0 if k < 4 else 1.0) * dj for k, ((dj, di), f) in enumerate(zip(offsets, free, strict=False)) if f)
            nv = sum((2.0 if k < 4 else 1.0) * di for k, ((dj, di), f) in enumerate(zip(offsets, free, strict=False)) if f)
            if abs(nu) + abs(nv) > 0.5:
                taxels.append([0.0, i * C + j, nu, nv])
    if not taxels:
        return [], [], False
    # numpy's arctan2, as the code: math.atan2 differs in the last bit for some normals, which
    # would reorder equal angles and move ties for the largest gap
    for t, a in zip(taxels, np.arctan2([t[3] for t in taxels], [t[2] for t in taxels]).tolist(), strict=False):
        t[0] = a
    taxels.sort(key=lambda t: (t[0], t[1]))
    k = len(taxels)
    gaps = [taxels[t + 1][0] - taxels[t][0] for t in range(k - 1)] + [taxels[0][0] + 2 * math.pi - taxels[-1][0]]
    big = gaps.index(max(gaps))
    closed = gaps[big] <= gap_rad
    start = (big + 1) % k
    taxels, gaps = taxels[start:] + taxels[:start], gaps[start:] + gaps[:start]
    groups, normals = [[taxels[0][1]]], [[taxels[0][2], taxels[0][3]]]
    for t in range(1, k):
        if gaps[t - 1] > gap_rad:
            groups.append([])
            normals.append([0.0, 0.0])
        groups[-1].append(taxels[t][1])
        normals[-1][0] += taxels[t][2]
        normals[-1][1] += taxels[t][3]
    return groups, normals, closed


@pytest.mark.parametrize("spec", [WTS, A16], ids=["6x14", "16x16"])
def test_boundary_taxels_normals_and_groups_match_the_model_taxel_by_taxel(spec):
    """The per-neighbourhood tables reproduce the boundary model exactly: same taxels in the
    same order per edge, same side of the surface, lines through the taxels (PCA); with an
    infinite straightness tolerance no edge is split, so the groups are the model's."""
    tp = TactilePerception(spec, TactilePerceptionParams(straight_tol_taxels=1e9))
    rng = np.random.default_rng(11)
    shapes = [S.half_plane(rng.uniform(-math.pi, math.pi), (rng.uniform(-3e-3, 3e-3), 0.0)) for _ in range(8)]
    shapes += [S.quadrant((rng.uniform(-3e-3, 3e-3), 0.0), a, a + math.pi / 2) for a in rng.uniform(-3, 3, 8)]
    shapes += [S.disc((rng.uniform(-5e-3, 5e-3), rng.uniform(-3e-3, 3e-3)), rng.uniform(2e-3, 9e-3)) for _ in range(8)]
    masks = [S.render_pressure(spec, f) > 1_000.0 for f in shapes]
    masks += [rng.uniform(size=(spec.rows, spec.cols)) < q for q in (0.3, 0.6, 0.9) for _ in range(4)]
    checked = 0
    for mask in masks:
        groups, normals, closed = _reference_boundary_groups(mask, tp.edges.normal_gap_rad)
        edges = tp.boundary_edges(mask)
        kept = [(gr, nr) for gr, nr in zip(groups, normals, strict=False) if len(gr) >= tp.params.min_edge_taxels]
        if len(groups) == 0 or sum(len(gr) for gr in groups) < tp.params.min_edge_taxels:
            assert edges == []
            continue
        assert len(edges) == len(kept)
        for e, (gr, (nu, nv)) in zip(edges, kept, strict=False):
            assert [r * spec.cols + c for r, c in e.taxels.tolist()] == gr
            assert e.closed == closed and e.n_taxels == len(gr)
            # the surface lies opposite the taxels' summed outward normal
            assert e.surface_normal @ np.array([nu, nv]) < 0.0 or nu * e.direction[1] - nv * e.direction[0] == 0.0
            xy = spec.taxel_centres_m().reshape(-1, 2)[gr]
            if len(gr) >= 2 and np.ptp(xy, axis=0).max() > 0:
                d = xy - xy.mean(axis=0)
                major = np.linalg.eigh(d.T @ d)[1][:, 1]
                assert abs(float(major @ e.direction)) == pytest.approx(1.0, abs=1e-9)
            checked += 1
    assert checked > 30


def test_split_search_scalar_and_vectorised_paths_agree_bit_for_bit():
    """The split search takes Python scalars for a few split points and numpy for more; the
    two are the same operations, so they must give the same split, residuals and cost to the
    bit, and both must match an eigenvalue reference."""
    from explore.haptic.tactile.edges import _best_split, _lmin_1

    tp = TactilePerception(A16)
    g = tp.geometry
    rng = np.random.default_rng(5)
    mn = tp.params.min_edge_taxels
    for _ in range(300):
        sz = int(rng.integers(2 * mn, 40))
        seg = rng.choice(g.n, sz, replace=False)
        Z = tp.edges._split_weights(sz) @ g.poly12[seg]
        nsp = sz - 2 * mn + 1
        j, la, lb, cost = _best_split(Z, nsp)
        rows = Z.tolist()
        l_rows = [_lmin_1(r) for r in rows]
        costs = [rows[i][0] * l_rows[i] + rows[nsp + i][0] * l_rows[nsp + i] for i in range(nsp)]
        assert j == costs.index(min(costs))
        assert (la, lb, cost) == (l_rows[j], l_rows[nsp + j], costs[j])
        # reference: the smaller eigenvalue of the covariance of the first t and the other taxels
        uv = g.uv[seg]
        for part, lam in ((uv[:j + mn], la), (uv[j + mn:], lb)):
            ref = np.linalg.eigvalsh(np.cov(part.T, bias=True))[0]
            assert lam == pytest.approx(max(ref, 0.0), abs=1e-9)


def test_circle_decision_shortcut_always_matches_the_vectorised_sum():
    """Short edges decide "within the circle tolerance" from a Python sum; bounds placed at,
    just below and just above numpy's own sum must get numpy's answer."""
    tp = TactilePerception(A16)
    g = tp.geometry
    rng = np.random.default_rng(8)
    for _ in range(300):
        k = int(rng.integers(3, 30))
        pix = rng.choice(g.n, k, replace=False)
        circle = (float(rng.uniform(0.5, 50.0)), float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)))
        uv = g.uv[pix]
        d = np.hypot.reduce(uv - circle[1:], axis=1) - circle[0]
        sq = float(d @ d)
        for mean_form in (False, True):
            exact = (sq / k) * k if mean_form else sq
            for bound in (exact, np.nextafter(exact, -np.inf), np.nextafter(exact, np.inf), 0.5 * exact, 2 * exact):
                assert tp.edges._circle_sq_le(pix, circle, float(bound), mean_form) == (exact <= bound)


def test_lazy_and_explicit_boundary_edges_agree():
    """Edges computed for the contact type, on first access of the property, and by the
    public method with the frame's plateau pressure are the same."""
    tp = TactilePerception(WTS)
    for fr in (S.frame(WTS, S.line(0.2)), S.frame(WTS, S.half_plane(0.3, (0.002, 0.0))),
               S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))):
        f = tp.process(fr)
        lazy = [e.as_dict() for e in f.boundary_edges]
        explicit = [e.as_dict() for e in tp.boundary_edges(f.pressure_pa > 0.0, f.max_pressure_pa)]
        assert lazy == explicit and lazy


def test_bench_reports_the_worst_realistic_family():
    """``explore bench features`` reports, per sensor, the worst of the frame families with
    the boundary edges computed, and its speed over the sensor's frame rate."""
    from bench.features import FAMILIES, bench_features, blob_frames, corner_frames, half_plane_frames

    out = bench_features(frames=12, repeats=1)
    for tag in ("6x14", "16x16"):
        fam = {f: out[f"us_per_frame_{tag}_full_{f}"] for f in FAMILIES}
        assert out[f"us_per_frame_{tag}_worst"] == max(fam.values())
        assert out[f"worst_family_{tag}"] in FAMILIES
        assert fam[out[f"worst_family_{tag}"]] == out[f"us_per_frame_{tag}_worst"]
        rate = out["sensor_rate_hz"]
        # reported to 0.1 (on a loaded machine the worst case reads ~3, where 1 % is below that)
        assert out[f"speed_over_rate_{tag}_worst"] == pytest.approx(1e6 / out[f"us_per_frame_{tag}_worst"] / rate,
                                                                    rel=0.01, abs=0.051)
        for key in ("us_per_frame_{t}", "us_per_frame_{t}_boundary_frames", "us_per_frame_{t}_with_boundary_edges",
                    "speed_over_rate_{t}", "contact_types_{t}"):
            assert key.format(t=tag) in out  # the earlier keys stay
    # the families are what they say: surfaces with one edge, vertices, round imprints
    tp = TactilePerception(A16)
    kinds = {name: [tp.process(f).contact_type for f in make(A16, 20)]
             for name, make in (("half_plane", half_plane_frames), ("corner", corner_frames), ("blob", blob_frames))}
    assert kinds["half_plane"].count(ContactType.EDGE) >= 14
    assert kinds["corner"].count(ContactType.CORNER) >= 10
    assert kinds["blob"].count(ContactType.POINT) >= 10


# --- numba kernels: the same results as the Python reference, to the bit ---------------------


def _bitwise_diff(a, b, path="f"):
    """Where ``a`` and ``b`` differ (types, array dtypes/shapes/bytes, float bit patterns,
    dataclass fields but the private ones), or ``None``."""
    import dataclasses
    import struct

    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        ok = (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
              and a.shape == b.shape and a.tobytes() == b.tobytes())
        return None if ok else f"{path}: {a!r} != {b!r}"
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, float):
        return None if struct.pack("<d", a) == struct.pack("<d", b) else f"{path}: {a!r} != {b!r}"
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return f"{path}: {len(a)} != {len(b)} items"
        return next((d for i, (x, y) in enumerate(zip(a, b, strict=False)) if (d := _bitwise_diff(x, y, f"{path}[{i}]"))), None)
    if dataclasses.is_dataclass(a):
        for fl in dataclasses.fields(a):
            if not fl.name.startswith("_"):
                d = _bitwise_diff(getattr(a, fl.name), getattr(b, fl.name), f"{path}.{fl.name}")
                if d:
                    return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def _kernels_or_skip():
    """The kernel module in use, or skip (no numba, or EXPLORE_TACTILE_JIT=0)."""
    pytest.importorskip("numba")
    from explore.haptic.tactile import perception as T

    K = T._kernels()
    if K is None:
        pytest.skip("tactile kernels disabled")
    return K


def _kernel_frames(spec, n, seed):
    from bench.features import FAMILIES

    rng = np.random.default_rng(seed)
    frames = [f for make in FAMILIES.values() for f in make(spec, n)]
    lx, ly = spec.active_size_m
    for k in range(n):
        pt = (rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 3, ly / 3))
        a = rng.uniform(-math.pi, math.pi)
        shape = (S.line(a, pt, width_m=rng.uniform(5e-4, 4e-3)), S.half_plane(a, pt),
                 S.quadrant(pt, a, a + rng.uniform(0.6, 2.6)), S.disc(pt, rng.uniform(5e-4, 1.2e-2)))[k % 4]
        frames.append(S.frame(spec, shape, rng=rng, noise_counts=2.0))
        c = rng.integers(-10, spec.max_counts + 50, size=(spec.rows, spec.cols))
        c[rng.uniform(size=c.shape) < rng.uniform(0.0, 0.9)] = 0
        frames.append(TactileFrame(c.astype((np.int64, np.int32, np.uint16)[k % 3]), 0.5, spec, sequence=k))
    return frames


def _assert_same_results(fa, fb, tag):
    d = _bitwise_diff(fa, fb, tag) or _bitwise_diff(fa.boundary_edges, fb.boundary_edges, tag + ".edges")
    assert d is None, d
    ja = json.dumps(fa.as_dict(include_edges=True, include_image=True))
    assert ja == json.dumps(fb.as_dict(include_edges=True, include_image=True)), tag


@pytest.mark.parametrize("spec,kw", [(WTS, {}), (A16, {}), (SENSOFLEX, {}), (WTS, {"straight_tol_taxels": 1e9}),
                                     (A16, {"min_edge_taxels": 2, "normal_gap_deg": 20.0, "border_taxels": 1}),
                                     (A16, {"max_threshold_pa": 15_000.0, "sum_threshold_pa": 4e4,
                                            "straight_tol_taxels": 0.3, "corner_min_angle_deg": 35.0})],
                         ids=["6x14", "16x16", "sensoflex", "6x14-no-split", "16x16-tight", "16x16-thresholds"])
def test_kernels_match_the_python_reference_bit_for_bit(spec, kw, monkeypatch):
    """Every field of every result (floats by bit pattern, arrays by dtype, shape and bytes),
    the boundary edges and the JSON dict: the numba kernels (integer frames calibrated in the
    kernel, and through numpy's product) against the Python reference, on the bench's frame
    families, synthetic shapes, random raw frames of several dtypes, float frames, pressure
    images and bare masks."""
    from explore.haptic.tactile import perception as T

    K = _kernels_or_skip()
    tp = TactilePerception(spec, TactilePerceptionParams(**kw))
    frames = _kernel_frames(spec, 12, 17)

    def run(mode):
        monkeypatch.setattr(T, "_KERNELS", K if mode else False)
        tp.process(frames[0])  # parameters and tables built
        monkeypatch.setattr(tp.geometry, "_k_counts_ok", mode == "counts")
        out = [tp.process(f) for f in frames]
        out += [tp.process(TactileFrame(f.counts.astype(float) + 0.25, 0.0, spec)) for f in frames[::5]]
        out += [tp.features(tp.calibrate(f) * 1.01) for f in frames[::5]]
        edges = [tp.boundary_edges(f.counts > 100, 30_000.0) for f in frames[::3]]
        return out, edges

    ref, ref_edges = run(None)
    for mode in ("counts", "numpy-product"):
        got, got_edges = run(mode)
        for i, (a, b) in enumerate(zip(ref, got, strict=False)):
            _assert_same_results(a, b, f"{mode}/{i}")
        assert _bitwise_diff(ref_edges, got_edges, mode + ".masks") is None
    types = {f.contact_type for f in ref}
    assert len(types) >= 3 and ContactType.EDGE in types  # the set exercises the classifier


def test_counts_kernel_statistics_equal_numpy_product_here():
    """The counts kernel's statistics are numpy's ``V.T @ B`` to the bit on this machine's BLAS
    (else integer frames fall back to numpy's product, still bit-identical: see above)."""
    K = _kernels_or_skip()
    for spec in (WTS, A16):
        tp = TactilePerception(spec)
        prm = tp._kernel_params()
        g = tp.geometry
        assert g._k_counts_ok
        used = tuple(np.array(K.SA_USED).T)
        for f in _kernel_frames(spec, 4, 3):
            c = np.asarray(f.counts, dtype=np.int64).reshape(-1)
            V, Sa = K.counts_stats(c, g.kernel_tables(), prm)
            Vn = g.lut.take(c, axis=0, mode="clip")
            assert V.tobytes() == Vn.tobytes()
            assert (Vn.T @ g.B)[used].tobytes() == Sa[used].tobytes()


def test_split_axis_order_emulates_numpy_eigh_bit_for_bit():
    """The second split attempt orders a bent edge's taxels along its principal axis; the
    kernel reproduces ``np.linalg.eigh(d.T @ d)`` (syrk, LAPACK dsteqr/dlaev2) and ``d @ v``
    (gemv) to the bit, so ties between taxels break as in numpy."""
    pytest.importorskip("numba")
    from explore.haptic import _tactile_kernels as K

    rng = np.random.default_rng(23)
    for trial in range(3000):
        k = int(rng.integers(6, 50))
        if trial % 3 == 0:  # anywhere on a 16 x 16 grid
            uv = rng.integers(-8, 8, size=(k, 2)) + 0.5
        elif trial % 3 == 1:  # L shapes: exact ties along the axes
            t, s = rng.integers(0, 8, size=k), rng.integers(0, 2, size=k)
            uv = np.stack([np.where(s, t, 0), np.where(s, 0, t)], 1) + rng.integers(-3, 3, size=2) + 0.5
        else:  # digitised lines
            a, t = rng.uniform(0, np.pi), rng.uniform(-7, 7, size=k)
            uv = np.round(np.stack([t * np.cos(a), t * np.sin(a)], 1)) + 0.5
        mu, mv = uv[:, 0].sum() / k, uv[:, 1].sum() / k
        d = uv - (mu, mv)
        M = d.T @ d
        V = np.linalg.eigh(M)[1]
        key = d @ V[:, 1]
        perm, abc, kkey = K.split_axis_order(np.ascontiguousarray(uv), mu, mv)
        assert abc[:3].tobytes() == np.array([M[0, 0], M[0, 1], M[1, 1]]).tobytes()
        assert abc[3:].tobytes() == V[:, 1].tobytes()
        assert kkey.tobytes() == key.tobytes()
        assert perm.tolist() == np.argsort(key, kind="stable").tolist()


def test_kernel_leaves_close_decisions_to_the_reference(monkeypatch):
    """A circle-residual sum within 1e-12 of its bound is not decided in the kernel (numpy's
    summation order decides in the reference); a frame the kernel flags so is computed by the
    Python reference, with the same result."""
    pytest.importorskip("numba")
    from explore.haptic import _tactile_kernels as K
    from explore.haptic.tactile import perception as T

    rows = np.zeros((7, 12))
    rows[:, 1] = np.arange(7) - 3.0
    rows[:, 2] = 0.5 * (np.arange(7) % 3)
    r, uc, vc = 4.0, 0.3, -3.1
    d = np.hypot(rows[:, 1] - uc, rows[:, 2] - vc) - r
    sq = float(d @ d)
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq) == -1
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq * (1 + 1e-9)) == 1
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq * (1 - 1e-9)) == 0

    tp = TactilePerception(WTS)
    fr = S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))
    monkeypatch.setattr(T, "_KERNELS", False)
    ref = tp.process(fr)
    monkeypatch.setattr(T, "_KERNELS", K)
    calls = []
    real = K.frame_features_counts

    def flagged(*args):
        out, rc = real(*args)
        out[K.F_STATUS] = K.FALLBACK
        return out, rc

    monkeypatch.setattr(K, "frame_features_counts", flagged)
    real_py = TactilePerception._features_py
    monkeypatch.setattr(TactilePerception, "_features_py", lambda self, *a: calls.append(1) or real_py(self, *a))
    got = tp.process(fr)
    assert calls and got.contact_type is ContactType.CORNER
    _assert_same_results(ref, got, "fallback")


def test_changed_parameters_reach_the_kernels():
    """A new parameter object handed to a perception takes effect (the kernels' packed
    parameters are rebuilt), as on a perception constructed with it; the old habit of setting
    an attribute is an error, not a silent no-op."""
    fr = S.frame(WTS, S.half_plane(0.3, (0.002, 0.0)))
    tp = TactilePerception(WTS)
    assert tp.params == WTS.perception
    assert tp.process(fr).contact_type is ContactType.EDGE
    tp.params = tp.params.replace(surface_fraction=0.3, min_edge_taxels=4)
    fresh = TactilePerception(WTS, TactilePerceptionParams(surface_fraction=0.3, min_edge_taxels=4))
    _assert_same_results(fresh.process(fr), tp.process(fr), "changed")
    assert tp.process(fr).contact_type is ContactType.SURFACE
    with pytest.raises(AttributeError):
        tp.surface_fraction = 0.5
    with pytest.raises(ValidationError):
        tp.params.surface_fraction = 0.5  # frozen
    with pytest.raises(ValidationError):
        tp.params.replace(min_edge_taxels=1)  # validated like a file
    with pytest.raises(SensorError):
        tp.params = {"surface_fraction": 0.3}


def test_perception_parameters_come_from_the_sensor_file(tmp_path):
    """A sensor file's ``tactile.perception`` section is the default perception's parameters;
    unknown keys are errors naming the key."""
    from explore.errors import ConfigError
    from sim.sensor_files import load_sensor_file

    f = tmp_path / "s.yaml"
    f.write_text("kind: sensor\ntactile:\n  name: t\n  perception:\n    surface_fraction: 0.3\n"
                 "    border_taxels: 1\n")
    spec = load_sensor_file(f).tactile
    tp = TactilePerception(spec)
    assert tp.params.surface_fraction == 0.3 and tp.geometry.border_taxels == 1
    fr = S.frame(spec, S.half_plane(0.3, (0.002, 0.0)))
    assert tp.process(fr).contact_type is ContactType.SURFACE
    f.write_text("kind: sensor\ntactile:\n  perception:\n    surface_fractoin: 0.3\n")
    with pytest.raises(ConfigError, match="surface_fractoin"):
        load_sensor_file(f)


def test_result_arrays_are_independent():
    """Array fields built from one kernel buffer are separate slices: writing into one leaves
    the others (and the edges) unchanged."""
    f = extract_features(S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2)))
    assert f.contact_type is ContactType.CORNER
    e0 = f.boundary_edges[0]
    before = {k: np.array(getattr(f, k)) for k in ("contact_position_m", "coc_m", "zmp", "eigenvalues",
                                                   "edge_point_m", "edge_direction", "corner_m")}
    pt, sn = e0.point_m.copy(), e0.surface_normal.copy()
    f.cop_m[:] = 99.0
    f.edge_surface_normal[:] = 99.0
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(f, k), v)
    np.testing.assert_array_equal(e0.point_m, pt)
    np.testing.assert_array_equal(e0.surface_normal, sn)
    assert f.boundary_edges is f.boundary_edges  # built once


def test_overshoot_table_matches_the_formula():
    """An integer frame's edge overshoot is looked up per table pressure: the same value as
    :meth:`TactilePerception.edge_overshoot_m`."""
    K = _kernels_or_skip()
    for spec in (WTS, SENSOFLEX):
        tp = TactilePerception(spec)
        prm = tp._kernel_params()
        tabs = tp.geometry.kernel_tables()
        for p in np.unique(tp.geometry.lut[:, 0]).tolist()[::37]:
            assert K._overshoot_of(p, tabs, prm) == tp.edge_overshoot_m(p)
        assert math.isnan(K._overshoot_of(12_345.678, tabs, prm))  # not a table pressure


def test_read_only_and_strided_inputs_take_the_same_kernel():
    """Read-only or non-contiguous counts and masks give the same results (and are copied, so
    the kernels keep one compiled specialisation)."""
    tp = TactilePerception(WTS)
    fr = S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))
    ro = fr.counts.copy()
    ro.flags.writeable = False
    strided = np.zeros((6, 28), dtype=np.int64)
    strided[:, ::2] = fr.counts
    ref = tp.process(fr)
    for c in (ro, strided[:, ::2]):
        _assert_same_results(ref, tp.process(TactileFrame(c, 0.0, WTS)), "input")
    mask = fr.counts > 100
    mask.flags.writeable = False
    assert _bitwise_diff(tp.boundary_edges(fr.counts > 100), tp.boundary_edges(mask)) is None
    K = pytest.importorskip("explore.haptic._tactile_kernels")
    for kernel in (K.frame_features_counts, K.frame_features, K.mask_edges):
        assert len(kernel.signatures) <= 1  # at most one specialisation each (none if unused)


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
