"""The simulated tactile pad: ray depth vs analytic depth, force balance, determinism, presets."""
from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from scipy.ndimage import gaussian_filter

from sim.sensor_files import load_sensor_file
from sim.tactile_array import psf_matrix, ray_grid
from sim.testing_rig import TestingRig

SPEC = load_sensor_file("wts0614").tactile
DEPTH_TOL_M = 2e-5  # platform notes: ray depth matches analytic depth to ~2e-5 m
# Bullet's ray cast against a sphere reads too deep where the ray meets the surface
# obliquely (measured: err ≈ 0.05 R (1 − cos θ) for R = 2 cm, θ the incidence angle),
# so the sphere is checked at 2e-5 where cos θ > 0.98 and at 2e-4 on the rim.
SPHERE_RIM_TOL_M = 2e-4


def _pad_pose(rig: TestingRig) -> tuple[np.ndarray, np.ndarray]:
    st = p.getLinkState(rig.body, rig.pad_link, computeForwardKinematics=True, physicsClientId=rig.client)
    return np.array(st[4]), np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)


def _taxel_xy() -> np.ndarray:
    return SPEC.taxel_centres_m()  # (rows, cols, 2), pad surface frame = pad frame in x, y


@pytest.mark.parametrize("tilt_deg", [0.0, 10.0])
def test_sphere_depth_matches_analytic(tilt_deg: float) -> None:
    radius = 0.02
    with TestingRig(SPEC) as rig:
        rig.set_tilt(math.radians(tilt_deg))
        sphere = rig.add_sphere(radius, gap_m=0.001)
        rig.press(8.0)
        depth = rig.tactile.depth_map()
        o, R = _pad_pose(rig)
        c = R.T @ (np.array(p.getBasePositionAndOrientation(sphere, physicsClientId=rig.client)[0]) - o)
        xy = _taxel_xy()
        r2 = (xy[..., 0] - c[0]) ** 2 + (xy[..., 1] - c[1]) ** 2
        z_hit = c[2] - np.sqrt(np.maximum(radius ** 2 - r2, 0.0))
        expected = np.clip(rig.pad_thickness_m / 2 - z_hit, 0.0, SPEC.foam_thickness_m)
        expected[r2 >= radius ** 2] = 0.0
    assert depth.shape == (SPEC.rows, SPEC.cols)
    assert expected.max() > 7e-4  # the sphere rests on the rigid backing, ~contact_recess_m deep
    steep = np.sqrt(np.maximum(radius ** 2 - r2, 0.0)) / radius > 0.98
    assert steep.sum() >= 4
    np.testing.assert_allclose(depth[steep], expected[steep], atol=DEPTH_TOL_M)
    np.testing.assert_allclose(depth, expected, atol=SPHERE_RIM_TOL_M)


@pytest.mark.parametrize("tilt_deg", [0.0, 10.0])  # the pad rocks on its foam: level up to ~7 deg
def test_plane_depth_matches_analytic(tilt_deg: float) -> None:
    with TestingRig(SPEC) as rig:
        rig.add_floor()
        rig.press(8.0, math.radians(tilt_deg))
        depth = rig.tactile.depth_map()
        o, R = _pad_pose(rig)
        xy = _taxel_xy().reshape(-1, 2)
        surface = np.column_stack([xy, np.full(len(xy), rig.pad_thickness_m / 2)])
        h = (surface @ R.T + o)[:, 2]  # world height of each taxel's surface point; floor top at 0
        expected = np.clip(h / R[2, 2], 0.0, SPEC.foam_thickness_m).reshape(SPEC.rows, SPEC.cols)
    assert expected.max() > 5e-4
    if tilt_deg > 0:
        assert expected.min() == 0.0  # the far edge has lifted
    np.testing.assert_allclose(depth, expected, atol=DEPTH_TOL_M)


def _frames(seed: int, n: int = 4) -> list[np.ndarray]:
    with TestingRig(SPEC, seed=seed) as rig:
        rig.add_floor()
        rig.press(8.0, math.radians(4.0))
        out = []
        for _ in range(n):
            rig.hold(8.0, 0.004)
            out.append(rig.sample().counts.copy())
        return out


def test_same_seed_gives_identical_frames_and_another_seed_other_noise() -> None:
    a, b, c = _frames(7), _frames(7), _frames(8)
    for fa, fb in zip(a, b, strict=False):
        assert fa.dtype == fb.dtype and np.array_equal(fa, fb)
    assert any(not np.array_equal(fa, fc) for fa, fc in zip(a, c, strict=False))
    assert not np.array_equal(a[0], a[1])  # noise is drawn per frame


def test_frame_shape_dtype_sequence_and_time() -> None:
    with TestingRig(SPEC) as rig:
        f0 = rig.sample()
        rig.step(4)
        f1 = rig.tactile.sample(0.125)
    assert f0.counts.shape == (6, 14) and f0.counts.dtype == np.int32
    assert (f0.sequence, f1.sequence) == (0, 1)
    assert f1.time_s == 0.125 and f1.spec is SPEC


def test_free_space_frame_is_below_threshold_with_noise() -> None:
    with TestingRig(SPEC, seed=1) as rig:
        frames = [rig.sample().counts for _ in range(20)]
        rig.step()
        assert rig.tactile.last_taxel_force_n.sum() == 0.0
    stack = np.stack(frames)
    assert stack.max() < SPEC.threshold_counts
    assert stack.max() > 0  # the noise is there (clipped at 0 from below)


def test_taxel_force_sum_equals_ft_normal_force_for_a_sphere_inside() -> None:
    with TestingRig(SPEC) as rig:
        rig.add_sphere(0.02, gap_m=0.001)
        res = rig.press(8.0)
        counts = rig.sample().counts
        ft = rig.normal_force_n()
    assert abs(res.normal_force_n - 8.0) < 0.08 and res.settle_time_s < 1.0
    taxel = (SPEC.counts_to_pressure(counts) * SPEC.taxel_area_m2).sum()
    assert taxel / ft == pytest.approx(1.0, abs=0.03)


def test_tilted_plane_normal_force_matches_ft_and_border_share_is_dropped() -> None:
    with TestingRig(SPEC) as rig:
        rig.add_floor()
        rig.press(8.0, math.radians(8.0))
        rig.sample()
        ft = rig.normal_force_n()
        ta = rig.tactile
        taxel_sum = ta.last_taxel_force_n.sum()
        normal = ta.last_normal_force_n
    # normal + friction projected on the pad normal; the F/T sensor reads along its own normal, which the
    # pad, rocking on its foam, leaves by a few degrees at this tilt
    assert normal == pytest.approx(ft, rel=0.03)
    assert 0.2 * ft < taxel_sum < 0.9 * ft  # the wedge also loads the blind border


def test_contact_on_the_border_only_is_an_fts_contact() -> None:
    border_centre_y = SPEC.active_size_m[1] / 2 + SPEC.border_m[1] / 2
    with TestingRig(SPEC) as rig:
        # r 2 mm: on the backing (1.55 mm behind the surface) its imprint stays on the 3 mm border
        rig.add_sphere(0.002, surface_point_m=(0.0, border_centre_y), gap_m=0.0005)
        rig.press(1.0)
        counts = rig.sample().counts
        ft = rig.normal_force_n()
    assert ft == pytest.approx(1.0, abs=0.02)
    assert counts.max() < SPEC.threshold_counts


def test_tilt_beyond_the_critical_angle_hides_the_contact() -> None:
    seen = {}
    with TestingRig(SPEC) as rig:
        rig.add_floor()
        for tilt in (10.0, 30.0):
            rig.press(8.0, math.radians(tilt))
            seen[tilt] = rig.sample().counts.max() >= SPEC.threshold_counts
            assert rig.normal_force_n() == pytest.approx(8.0, rel=0.01)  # the F/T still sees it
            rig.retract()
    assert seen == {10.0: True, 30.0: False}


def test_psf_preserves_mass_and_matches_gaussian_filter_inside() -> None:
    M = psf_matrix(SPEC)
    np.testing.assert_allclose(M.sum(axis=0), 1.0, atol=1e-12)
    img = np.zeros((SPEC.rows, SPEC.cols))
    img[3, 7] = 1.0
    ref = gaussian_filter(img, SPEC.psf_sigma_m / SPEC.pitch_m, mode="reflect")
    np.testing.assert_allclose((M @ img.ravel()).reshape(img.shape), ref, atol=1e-12)
    img[:] = 0.0
    img[0, 0] = 2.5  # a corner impulse keeps its mass too
    assert (M @ img.ravel()).sum() == pytest.approx(2.5, abs=1e-12)


@pytest.mark.parametrize("subsamples,offset", [(1, (0.0, 0.0)), (2, (0.0, 0.0)), (1, (0.004, -0.001))])
def test_ray_grid_tiles_the_pad(subsamples: int, offset: tuple[float, float]) -> None:
    spec = SPEC.model_copy(update={"active_offset_m": offset})
    xy, area, taxel = ray_grid(spec, subsamples)
    lx, ly = spec.pad_size_m
    assert area.sum() == pytest.approx(lx * ly, rel=1e-12)
    ax, ay = spec.active_size_m
    assert area[taxel >= 0].sum() == pytest.approx(ax * ay, rel=1e-12)
    assert np.bincount(taxel[taxel >= 0]).tolist() == [subsamples ** 2] * (spec.rows * spec.cols)
    assert np.all(np.abs(xy[:, 0]) < lx / 2) and np.all(np.abs(xy[:, 1]) < ly / 2)
    if subsamples == 1:  # one ray on each taxel centre
        active = taxel >= 0
        centres = spec.taxel_centres_m().reshape(-1, 2)
        np.testing.assert_allclose(xy[active], centres[taxel[active]], atol=1e-15)


def test_shipped_presets_load() -> None:
    wts = load_sensor_file("wts0614")
    assert wts.kind == "sensor" and wts.force_torque is None
    assert (wts.tactile.rows, wts.tactile.cols, wts.tactile.pitch_m) == (6, 14, 0.0034)
    a16 = load_sensor_file("array16x16").tactile
    assert (a16.rows, a16.cols) == (16, 16) and a16.pitch_m == pytest.approx(0.0254 / 16)
    ftc = load_sensor_file("ftc50_40")
    assert ftc.tactile is None
    assert ftc.force_torque.force_range_n == (150.0, 150.0, 150.0)
    assert ftc.force_torque.torque_range_nm == (4.0, 4.0, 8.0) and ftc.force_torque.rate_hz == 1000.0


def test_16x16_preset_runs_on_the_rig() -> None:
    spec = load_sensor_file("array16x16").tactile
    with TestingRig(spec) as rig:
        rig.add_sphere(0.02, gap_m=0.001)
        rig.press(8.0)
        frame = rig.sample()
        ft = rig.normal_force_n()
    assert frame.counts.shape == (16, 16)
    taxel = (spec.counts_to_pressure(frame.counts) * spec.taxel_area_m2).sum()
    assert taxel / ft == pytest.approx(1.0, abs=0.1)  # 8-bit quantisation is coarse
