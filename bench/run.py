"""``explore bench run``: real-time factor of a whole run, and what recording costs.

The same plan and seed run twice per repeat in one process, interleaved: with the Rerun
recorder writing a ``.rrd`` and without. Figures are medians over the repeats.
``recording_overhead_ratio`` = wall time with the recorder / without (target ≤ 1.2).
``real_time_factor_cpu`` = sim time / the process's CPU time of the run without the recorder:
on a machine shared with other work the CPU time moves far less than the wall time.
"""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

from explore.app.run import RunOptions, run_plan

__all__ = ["bench_run"]


def bench_run(plan: str = "default", seed: int = 0, repeats: int = 3, progress: bool = True) -> dict:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    from explore.app.progress import RunProgress, Stages

    with_rec, without, rtf, rtf_cpu, sim_times, statuses = [], [], [], [], [], set()
    with tempfile.TemporaryDirectory() as tmp, Stages(f"bench run {plan}", enabled=progress) as bar:
        step = bar.stage("starting", total=2 * repeats, unit="runs")
        for k in range(repeats):
            for record in (False, True):
                out = Path(tmp) / f"{k}-{int(record)}"
                what = f"repeat {k + 1}/{repeats} {'with' if record else 'without'} the recorder"

                def on_progress(p: RunProgress, what: str = what) -> None:
                    step.update(description=f"{what}, {p.time_s:.0f} s sim")

                cpu0 = time.process_time()
                r = run_plan(plan, RunOptions(seed=seed, out_dir=out, record=record),
                             on_progress=on_progress if bar.enabled else None).to_dict()
                cpu = time.process_time() - cpu0
                step.advance()
                statuses.add(r["status"])
                wall = r["timings"]["wall_time_s"]
                (with_rec if record else without).append(wall)
                if not record:
                    rtf.append(r["timings"]["real_time_factor"] or 0.0)
                    sim_times.append(r["timings"]["sim_time_s"])
                    rtf_cpu.append(r["timings"]["sim_time_s"] / cpu if cpu > 0 else 0.0)
    return {
        "plan": plan,
        "seed": seed,
        "repeats": repeats,
        "statuses": sorted(statuses),
        "sim_time_s": round(float(np.median(sim_times)), 3),
        "wall_time_s_without_recorder": round(float(np.median(without)), 3),
        "wall_time_s_with_recorder": round(float(np.median(with_rec)), 3),
        "real_time_factor": round(float(np.median(rtf)), 2),
        "real_time_factor_cpu": round(float(np.median(rtf_cpu)), 2),
        "recording_overhead_ratio": round(float(np.median(with_rec) / np.median(without)), 3),
    }
