"""The sensor file's per-taxel fields in the haptic layer, and the calibration fitter on
synthetic recordings made with numpy from the model it fits (no simulator: the simulated
recordings are tests/explore/test_calibrate.py's)."""
from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.ndimage import gaussian_filter

from explore.haptic.calibration import (
    CalibrationError,
    calibrated_spec,
    fit_calibration,
    force_at_frames,
    zeroed_normal_force,
)
from explore.haptic.health import SensorHealth
from explore.haptic.tactile import TactilePerception
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import TactileFrame

TRUTH_DEAD = ((1, 3), (4, 10), (2, 12))


def _truth(**kw: object) -> TactileSensorSpec:
    g = np.ones((6, 14))
    g[3:5, 5:9] = 1.1
    return TactileSensorSpec(curve_pressure_pa=80_000.0, psf_sigma_m=0.002, noise_counts=3.0,
                             taxel_gain=g.tolist(), dead_taxels=TRUTH_DEAD, **kw)


def _read(spec: TactileSensorSpec, pressure: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Counts of a pressure image the way sim/tactile_array.py reads them."""
    c = spec.pressure_to_counts(spec.gain_matrix() * pressure) + spec.noise_counts * rng.standard_normal(pressure.shape)
    c = np.clip(np.rint(c), 0, spec.max_counts).astype(np.int64)
    c[spec.dead_mask()] = 0
    return c


def _recording(spec: TactileSensorSpec, *, flat=(4.0, 8.0, 15.0, 25.0, 40.0), points=True, seed: int = 0,
               free: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """frames, normal force: free space, flat presses (uniform over the pad face), impulse
    point contacts spread by the PSF (one taxel's share: a sphere between rays)."""
    rng = np.random.default_rng(seed)
    frames, force = [], []
    zero = np.zeros((spec.rows, spec.cols))

    def add(p: np.ndarray, f: float, n: int) -> None:
        for _ in range(n):
            frames.append(_read(spec, p, rng))
            force.append(f + 0.02 * rng.standard_normal())

    add(zero, 0.0, free)
    pad_area = float(np.prod(spec.pad_size_m))
    for f in flat:
        add(np.full((spec.rows, spec.cols), f / pad_area), f, 15)
        add(zero, 0.0, 5)
    if points:
        for (i, j) in ((2, 3), (3, 6), (2, 9), (1, 5), (4, 8), (3, 11)):
            for f in (0.5, 1.0):
                pre = np.zeros((spec.rows, spec.cols))
                pre[i, j] = f / spec.taxel_area_m2
                add(gaussian_filter(pre, spec.psf_sigma_m / spec.pitch_m, mode="reflect"), f, 6)
            add(zero, 0.0, 5)
    return np.array(frames), np.array(force)


# --------------------------------------------------------------------------- the spec fields
def test_taxel_gain_and_dead_taxels_are_validated_with_clear_errors() -> None:
    with pytest.raises(ValidationError, match=r"taxel_gain must be 2 rows of 3 values \(rows x cols\), got 1 rows"):
        TactileSensorSpec(rows=2, cols=3, taxel_gain=[[1, 1, 1]])
    with pytest.raises(ValidationError, match=r"taxel_gain must be 2 rows of 3 values .*got 2 rows of 2/3"):
        TactileSensorSpec(rows=2, cols=3, taxel_gain=[[1, 1, 1], [1, 1]])
    with pytest.raises(ValidationError, match=r"taxel_gain must be > 0 on every taxel, got -1.0 at \[1, 2\]"):
        TactileSensorSpec(rows=2, cols=3, taxel_gain=[[1, 1, 1], [1, 1, -1]])
    with pytest.raises(ValidationError, match=r"dead_taxels: \[2, 0\] is outside the 2 x 3 array"):
        TactileSensorSpec(rows=2, cols=3, dead_taxels=[[2, 0]])
    with pytest.raises(ValidationError, match=r"dead_taxels: \[1, 1\] is listed twice"):
        TactileSensorSpec(rows=2, cols=3, dead_taxels=[[1, 1], [1, 1]])
    spec = TactileSensorSpec()
    assert spec.taxel_gain is None and spec.dead_taxels == () and not spec.calibrated_per_taxel
    assert np.array_equal(spec.gain_matrix(), np.ones((6, 14))) and not spec.dead_mask().any()


def test_the_inverse_curve_divides_by_the_taxel_gain() -> None:
    g = np.ones((6, 14))
    g[2, 5] = 1.25
    spec = TactileSensorSpec(taxel_gain=g.tolist())
    counts = np.full((6, 14), 800, dtype=np.int32)
    base = TactilePerception(TactileSensorSpec()).calibrate(counts)
    p = TactilePerception(spec).calibrate(counts)
    assert p[2, 5] == pytest.approx(base[2, 5] / 1.25, rel=1e-12)
    mask = np.ones((6, 14), dtype=bool)
    mask[2, 5] = False
    assert np.array_equal(p[mask], base[mask])
    # the features read the divided pressure too (the counts kernel is bypassed)
    f = TactilePerception(spec).process(TactileFrame(counts, 0.0, spec))
    assert f.total_force_n == pytest.approx(float(p.sum()) * spec.taxel_area_m2, rel=1e-9)


def test_dead_taxels_of_the_file_are_known_bad_from_the_first_frame_and_repaired() -> None:
    spec = TactileSensorSpec(dead_taxels=[[2, 5]])
    health = SensorHealth(spec, ForceTorqueSensorSpec(), TactilePerception(spec))
    assert health.bad_taxels.tolist() == [2 * 14 + 5]
    counts = np.full((6, 14), 500, dtype=np.int32)
    counts[2, 5] = 0
    frame = TactileFrame(counts, 0.0, spec)
    assert health.repair(frame).counts[2, 5] == 500
    tp = TactilePerception(spec)
    health.tactile(frame, tp.process(frame), 0.0)
    assert health.summary()["detected"] == {"known_dead_taxels": 1}
    # a sensor file without dead taxels repairs nothing before evidence
    plain = SensorHealth(TactileSensorSpec(), ForceTorqueSensorSpec(), TactilePerception(TactileSensorSpec()))
    assert plain.bad_taxels.size == 0 and plain.repair(frame) is frame


# --------------------------------------------------------------------------- the fitter
def test_the_fit_recovers_the_parameters_of_a_synthetic_recording() -> None:
    truth = _truth()
    frames, force = _recording(truth)
    fit = fit_calibration(frames, force, truth.model_copy(update={"curve_pressure_pa": 60_000.0}))
    assert fit.curve_pressure_pa == pytest.approx(80_000.0, rel=0.005)
    assert fit.noise_counts == pytest.approx(3.0, rel=0.05)
    assert fit.psf_sigma_m == pytest.approx(0.002, rel=0.03)
    assert sorted(fit.dead_taxels) == sorted(TRUTH_DEAD) and fit.stuck_taxels == ()
    live = ~truth.dead_mask()
    assert np.max(np.abs(fit.taxel_gain - truth.gain_matrix())[live]) < 0.01
    assert fit.residuals["flat_rms_counts"] < 5.0 and fit.residuals["flat_force_balance_rel_rms"] < 0.01
    assert fit.presses == {"flat": 5, "point": 12}  # 6 places x 2 forces


def test_a_stuck_taxel_and_a_noisy_dead_one_are_found_and_written_as_dead() -> None:
    truth = _truth()
    frames, force = _recording(truth)
    frames[:, 0, 7] = 1234
    # dead but reading noise: below the threshold in the flat presses while the others read
    frames[:, 5, 0] = np.random.default_rng(1).integers(0, 6, len(frames))
    fit = fit_calibration(frames, force, truth)
    assert fit.stuck_taxels == ((0, 7),)
    assert sorted(fit.dead_taxels) == sorted(TRUTH_DEAD + ((5, 0),))
    out = calibrated_spec(TactileSensorSpec(), fit)
    assert set(out.dead_taxels) == set(TRUTH_DEAD) | {(0, 7), (5, 0)}
    assert out.taxel_gain is not None and out.curve_pressure_pa == pytest.approx(80_000.0, rel=0.005)


def test_c_max_is_fitted_only_when_asked_and_then_with_its_standard_error() -> None:
    truth = _truth(adc_bits=12)
    frames, force = _recording(truth, flat=(8.0, 25.0, 50.0, 80.0, 110.0))
    fixed = fit_calibration(frames, force, truth)
    assert fixed.c_max == 4095.0 and not fixed.c_max_fitted
    free = fit_calibration(frames, force, truth, fit_c_max=True)
    assert free.c_max_fitted and abs(free.c_max - 4095.0) < 4 * free.c_max_std + 5.0
    assert free.c_max_std < 50.0


@pytest.mark.parametrize("what, kwargs, message", [
    ("no point contacts", {"points": False}, r"0 point-contact frames: the PSF needs at least 4"),
    ("one flat press", {"flat": (10.0,)},
     r"1 flat presses \(\d+ frames\) at 1 force levels: the curve and the gains need at least 2"),
    ("no free space", {"free": 0}, r"unloaded frames: the noise needs at least 10"),
])
def test_too_few_presses_of_a_kind_is_a_clear_error(what: str, kwargs: dict, message: str) -> None:
    truth = _truth()
    frames, force = _recording(truth, **kwargs)
    if what == "no free space":  # the presses' pauses are free space too: drop them
        keep = (frames >= truth.threshold_counts).reshape(len(frames), -1).any(axis=1)
        frames, force = frames[keep], force[keep]
    with pytest.raises(CalibrationError, match=message):
        fit_calibration(frames, force, truth)


def test_a_frame_size_other_than_the_sensors_is_an_error() -> None:
    with pytest.raises(CalibrationError, match=r"frames of shape \(16, 16\) do not match sensor 'tactile' \(6, 14\)"):
        fit_calibration(np.zeros((20, 16, 16)), np.zeros(20), TactileSensorSpec())


def test_the_ft_zero_and_sign_come_from_the_unloaded_frames() -> None:
    truth = _truth()
    frames, force = _recording(truth)
    weight = 0.49
    fz = weight - force  # the sim's convention: a press reads -F_z, the pad's weight on top
    got, zero, sign, unloaded = zeroed_normal_force(fz, frames, truth.threshold_counts)
    assert sign == -1.0 and zero == pytest.approx(weight, abs=0.01)
    assert np.allclose(got, force - (zero - weight) * -1.0)
    _, _, sign_up, _ = zeroed_normal_force(force + 3.0, frames, truth.threshold_counts)
    assert sign_up == 1.0
    assert unloaded.sum() >= 40


def test_force_at_frames_averages_the_samples_of_each_frame_period() -> None:
    tw = np.arange(0.001, 0.0205, 0.001)
    v = np.arange(tw.size, dtype=float)
    got = force_at_frames([0.004, 0.008, 0.0305], tw, v, 0.004)
    assert got.tolist() == pytest.approx([np.mean(v[0:4]), np.mean(v[4:8]), v[-1]])
