"""``explore bench batch``: the same sweep serial, on a 2-process pool, and as Ray tasks.

The shipped sweep ``bench_batch`` (six approach episodes, several seconds each) runs three
times into fresh folders (nothing is resumed): ``workers=1`` (one worker process: the
serial baseline), ``workers=2`` (process pool), and ``workers=2`` through a local Ray
instance started before the clock starts (its start-up is reported apart, ``ray_init_s``).
Each time is the wall time of :func:`explore.app.batch.sweep.run_sweep` — episodes, worker
start-up, writing the records and the table — measured in this process.
``speedup`` = serial / parallel (target ≥ 1.7 on 2 cores); ``ray_overhead_ratio`` = Ray /
process pool (target ≤ 1.3). ``tables_identical``: the three tables agree without their
wall-time column.
"""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

from explore.app.batch.aggregate import TIMING_COLUMNS, read_table
from explore.app.batch.sweep import load_sweep, run_sweep
from explore.app.progress import Stages

__all__ = ["bench_batch"]


def bench_batch(sweep_name: str = "bench_batch", workers: int = 2, progress: bool = True) -> dict:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`),
    the sweep's episodes drawn with it."""
    with Stages(f"bench batch {sweep_name}", enabled=progress) as bar:
        return _bench_batch(sweep_name, workers, bar)


def _bench_batch(sweep_name: str, workers: int, bar: Any) -> dict:
    step = bar.stage("importing ray", total=3, unit="sweeps")
    import ray  # deferred: ray: seconds to import, loaded only when this bench runs

    def table(path: Path) -> list[dict]:
        return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in read_table(path)]

    with tempfile.TemporaryDirectory(prefix="bench-batch-") as tmp:
        root = Path(tmp)
        sweep = load_sweep(sweep_name, out_dir=root / "plan")
        n = len(sweep.episodes(root))
        times: dict[str, float] = {}
        tables = {}
        episode_wall: dict[str, float] = {}
        failed: dict[str, int] = {}
        for label, w in (("serial", 1), ("parallel", workers)):
            step.update(description=f"{label}, {w} worker{'s' if w > 1 else ''}")
            t0 = time.perf_counter()
            out = run_sweep(sweep, root / label, workers=w, progress=bar.enabled)
            times[label] = time.perf_counter() - t0
            tables[label] = table(out.table)
            episode_wall[label] = sum(r.wall_time_s for r in out.records)
            failed[label] = out.failed
            step.advance()
        step.update(description=f"ray, {workers} workers")
        t0 = time.perf_counter()
        ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        ray_init = time.perf_counter() - t0
        try:
            t0 = time.perf_counter()
            out = run_sweep(sweep, root / "ray", workers=workers, ray_address="local", progress=bar.enabled)
            times["ray"] = time.perf_counter() - t0
            tables["ray"] = table(out.table)
            episode_wall["ray"] = sum(r.wall_time_s for r in out.records)
            failed["ray"] = out.failed
            step.advance()
        finally:
            ray.shutdown()
    statuses = sorted({r["status"] for r in tables["serial"]})
    return {
        "sweep": sweep_name,
        "episodes": n,
        "workers": workers,
        "cpu_count": os.cpu_count(),
        "statuses": statuses,
        "failed_episodes": failed,
        "serial_s": round(times["serial"], 2),
        "parallel_s": round(times["parallel"], 2),
        "ray_s": round(times["ray"], 2),
        "ray_init_s": round(ray_init, 2),
        "mean_episode_wall_s_serial": round(episode_wall["serial"] / n, 2),
        "speedup": round(times["serial"] / times["parallel"], 2),
        "ray_overhead_ratio": round(times["ray"] / times["parallel"], 2),
        "tables_identical": tables["serial"] == tables["parallel"] == tables["ray"],
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
