"""``explore bench run``: real-time factor of a whole run, and what recording costs.

The same plan and seed run twice per repeat in one process, interleaved: with the Rerun
recorder writing a ``.rrd`` and without. Figures are medians over the repeats.
``recording_overhead_ratio`` = wall time with the recorder / without (target ≤ 1.2).
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from explore.run import RunOptions, run_plan

__all__ = ["bench_run"]


def bench_run(plan: str = "default", seed: int = 0, repeats: int = 3) -> dict:
    with_rec, without, rtf, sim_times, statuses = [], [], [], [], set()
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            for record in (False, True):
                out = Path(tmp) / f"{k}-{int(record)}"
                r = run_plan(plan, RunOptions(seed=seed, out_dir=out, record=record)).to_dict()
                statuses.add(r["status"])
                wall = r["timings"]["wall_time_s"]
                (with_rec if record else without).append(wall)
                if not record:
                    rtf.append(r["timings"]["real_time_factor"] or 0.0)
                    sim_times.append(r["timings"]["sim_time_s"])
    return {
        "plan": plan,
        "seed": seed,
        "repeats": repeats,
        "statuses": sorted(statuses),
        "sim_time_s": round(float(np.median(sim_times)), 3),
        "wall_time_s_without_recorder": round(float(np.median(without)), 3),
        "wall_time_s_with_recorder": round(float(np.median(with_rec)), 3),
        "real_time_factor": round(float(np.median(rtf)), 2),
        "recording_overhead_ratio": round(float(np.median(with_rec) / np.median(without)), 3),
    }
