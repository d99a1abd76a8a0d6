"""``explore bench sensor``: figures of the simulated tactile pad, measured on the test rig.

- ``critical_angle_deg``: the default sensor pressed at 8 N (F/T normal force) against a flat
  box, tilted about the pad's long (x) axis in 0.5° steps, so the long edge goes down and the
  short half-width is the lever; the largest tilt at which a TS-contact is still seen (any
  taxel ≥ ``threshold_counts``, noise on). Paper (seed 003, 4.1): 18° at 8 N.
- ``taxel_force_over_ft_force``: a sphere pressed at 8 N on the pad centre at 0°, 5°, 10° tilt;
  sum of taxel forces from the calibrated counts (``counts_to_pressure × taxel area``) over the
  F/T normal force (gravity-compensated); the value furthest from 1 and all three by tilt.
- ``critical_angle_deg_by_force_n``: the same at 4, 8 and 12 N (None: still seen at 45°).
- ``frame_us``: wall time of one :meth:`TactileArray.sample` (median of repeats), for scale.

Every figure is measured when the function runs.
"""
from __future__ import annotations

import math
import time

import numpy as np

from explore.app.progress import Stages
from explore.specs import TactileSensorSpec
from sim.sensor_files import load_sensor_file
from sim.testing_rig import TestingRig

__all__ = ["bench_sensor", "critical_angle_deg", "force_ratio"]

_PAPER_FORCE_N = 8.0  # seed 003, 4.1: "Applying the maximum force of 8N towards a planar surface"
_PAPER_CRITICAL_DEG = 18.0  # seed 003, 4.1
_SPHERE_RADIUS_M = 0.02


def critical_angle_deg(spec: TactileSensorSpec, *, force_n: float = _PAPER_FORCE_N, step_deg: float = 0.5,
                       max_deg: float = 45.0, seed: int = 0, lateral_friction: float = 0.5,
                       ) -> tuple[float, list[dict]]:
    """Largest tilt (deg) with a TS-contact at ``force_n`` against a flat box, and the sweep.

    The sweep runs from 0° up in ``step_deg`` and stops 3° past the first tilt without a
    TS-contact; NaN if no tilt shows one, ``inf`` if the contact is still seen at ``max_deg``.
    """
    last = math.nan
    rows: list[dict] = []
    with TestingRig(spec, seed=seed, lateral_friction=lateral_friction) as rig:
        rig.add_floor()
        for k in range(int(round(max_deg / step_deg)) + 1):
            tilt = k * step_deg
            r = rig.press(force_n, math.radians(tilt))
            frame = rig.sample()
            peak = int(frame.counts.max())
            seen = peak >= spec.threshold_counts
            settle = None if math.isnan(r.settle_time_s) else round(r.settle_time_s, 3)
            rows.append({"tilt_deg": tilt, "ft_normal_n": round(r.normal_force_n, 4), "max_counts": peak,
                         "ts_contact": seen, "settle_s": settle})
            rig.retract()
            if seen:
                last = tilt
            elif not math.isnan(last) and tilt >= last + 3.0:
                break
    if rows and rows[-1]["ts_contact"]:
        last = math.inf
    return last, rows


def force_ratio(spec: TactileSensorSpec, tilt_deg: float, *, force_n: float = _PAPER_FORCE_N,
                radius_m: float = _SPHERE_RADIUS_M, seed: int = 0) -> dict:
    """Taxel force sum (calibrated counts) over F/T normal force for a sphere on the pad centre."""
    with TestingRig(spec, seed=seed) as rig:
        rig.set_tilt(math.radians(tilt_deg))
        rig.add_sphere(radius_m, gap_m=0.001)
        r = rig.press(force_n)
        frame = rig.sample()
        taxel_n = float((spec.counts_to_pressure(frame.counts) * spec.taxel_area_m2).sum())
        ft_n = rig.normal_force_n()
        return {"ratio": taxel_n / ft_n, "taxel_sum_n": taxel_n, "ft_normal_n": ft_n,
                "max_counts": int(frame.counts.max()), "settle_s": r.settle_time_s}


def _finite(x: float) -> float | None:
    """JSON-safe: None for NaN (never seen) or inf (seen up to the sweep's end)."""
    return x if math.isfinite(x) else None


def _frame_us(spec: TactileSensorSpec, seed: int, n: int = 300, repeats: int = 5) -> dict:
    """Median wall time of one frame with the pad pressed flat on the box and on a sphere."""
    out = {}
    for target in ("flat", "sphere"):
        with TestingRig(spec, seed=seed) as rig:
            if target == "flat":
                rig.add_floor()
            else:
                rig.add_sphere(_SPHERE_RADIUS_M, gap_m=0.001)
            rig.press(_PAPER_FORCE_N, 0.0)
            ta = rig.tactile
            assert ta is not None
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                for _ in range(n):
                    ta.sample(0.0)
                times.append((time.perf_counter() - t0) / n * 1e6)
            out[target] = round(float(np.median(times)), 1)
            out["rays"] = ta.n_rays
    return out


def bench_sensor(seed: int = 0, progress: bool = True) -> dict:
    """Measure the default sensor (``sim/sensors/wts0614.yaml``) on the test rig;
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    spec = load_sensor_file("wts0614").tactile
    assert spec is not None
    t0 = time.perf_counter()
    with Stages("bench sensor", enabled=progress) as bar:
        # 4 critical-angle sweeps (8 N, frictionless, 4 N, 12 N), 3 force ratios, the frame timing
        step = bar.stage(f"critical angle at {_PAPER_FORCE_N:g} N", total=8, unit="measurements")
        crit, sweep = critical_angle_deg(spec, seed=seed)
        step.advance(description="critical angle without friction")
        crit_mu0, _ = critical_angle_deg(spec, seed=seed, lateral_friction=0.0)
        step.advance()
        by_force = {}
        for f in (4.0, _PAPER_FORCE_N, 12.0):
            if f != _PAPER_FORCE_N:
                step.update(description=f"critical angle at {f:g} N")
            by_force[f"{f:g}"] = _finite(crit if f == _PAPER_FORCE_N
                                         else critical_angle_deg(spec, force_n=f, seed=seed)[0])
            if f != _PAPER_FORCE_N:
                step.advance()
        by_tilt = {}
        for t in (0, 5, 10):
            step.update(description=f"taxel force / F/T force at {t} deg")
            by_tilt[str(t)] = force_ratio(spec, t, seed=seed)
            step.advance()
        worst = max(by_tilt.values(), key=lambda d: abs(d["ratio"] - 1.0))["ratio"]
        step.update(description="frame time")
        frame = _frame_us(spec, seed)
        step.advance()
    return {
        "critical_angle_deg": _finite(crit),
        "critical_angle_target_deg": _PAPER_CRITICAL_DEG,
        "critical_angle_deg_frictionless": _finite(crit_mu0),
        "critical_angle_force_n": _PAPER_FORCE_N,
        "critical_angle_deg_by_force_n": by_force,
        "critical_angle_axis": "pad x (long side): the long edge goes down, lever = l_y/2",
        "critical_angle_sweep": [r for r in sweep if not math.isfinite(crit) or r["tilt_deg"] >= crit - 3.0],
        "taxel_force_over_ft_force": round(worst, 4),
        "taxel_force_over_ft_force_by_tilt": {k: round(v["ratio"], 4) for k, v in by_tilt.items()},
        "sphere_radius_m": _SPHERE_RADIUS_M,
        "press_settle_s_by_tilt": {k: round(v["settle_s"], 3) for k, v in by_tilt.items()},
        "frame_us": frame,
        "spec": spec.model_dump(mode="json"),
        "pad_size_m": list(spec.pad_size_m),
        "seed": seed,
        "bench_wall_s": round(time.perf_counter() - t0, 2),
    }
