"""``explore bench soak``: a long exploration in one process, watching its memory.

The plan (default: the shipped ``default`` plan, recorded to a ``.rrd`` as ``explore run``
does) runs again and again in one process, seeds 0, 1, 2, …, until ``sim_minutes`` of
simulation time have passed (the last run is cut to what is left). The resident set size
(RSS, after a ``gc.collect()``) is sampled every simulated minute; ``rss_growth_ratio`` =
RSS at the end / RSS after the first simulated minute (target ≤ 1.1), ``rss_peak_ratio`` the
largest sample over the first-minute one. A leak in anything a run leaves behind (PyBullet
clients, recorder streams, the py_trees blackboard, contact lists) shows as growth from run
to run.
"""
from __future__ import annotations

import gc
import os
import tempfile
import time
from pathlib import Path
from typing import Any, Callable

from explore.app.progress import RunProgress, Stages
from explore.app.run import RunOptions, run_plan
from planner import load_plan

__all__ = ["bench_soak", "rss_bytes"]


def rss_bytes() -> int:
    """Resident set size of this process, bytes (``/proc/self/statm``; psutil elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        import psutil  # deferred: psutil is optional (not a dependency), needed only off Linux

        return int(psutil.Process().memory_info().rss)


def bench_soak(sim_minutes: float = 30.0, plan: str = "default", seed: int = 0, record: bool = True,
               progress: bool = True) -> dict[str, Any]:
    total_s = float(sim_minutes) * 60.0
    if not total_s > 0:
        raise ValueError(f"sim_minutes must be positive, got {sim_minutes}")
    plan_limit_s = load_plan(plan).limits.max_sim_time_s
    first_minute_s = min(60.0, total_s / 2)  # a short soak samples at its middle instead
    samples: list[tuple[float, int]] = []    # (cumulative sim s, RSS bytes)
    statuses: dict[str, int] = {}
    contacts = 0
    done_s = 0.0
    runs = 0
    next_sample_s = first_minute_s
    wall0 = time.perf_counter()

    def sample(now_s: float) -> None:
        gc.collect()
        samples.append((round(now_s, 2), rss_bytes()))

    with tempfile.TemporaryDirectory(prefix="explore-soak-") as tmp, \
            Stages(f"bench soak {plan}", enabled=progress) as bar:
        task = bar.stage("run 1", total=total_s, unit="s sim")

        def progress_of(base_s: float, run_no: int) -> Callable[[RunProgress], None]:
            """The progress callback of run ``run_no`` (from 1), which starts at ``base_s`` of the soak."""
            def on_progress(p: RunProgress) -> None:
                nonlocal next_sample_s
                now = base_s + p.time_s
                task.update(completed=now, description=f"run {run_no}, {p.skill or 'starting'}")
                if now >= next_sample_s:
                    sample(now)
                    next_sample_s += 60.0
            return on_progress

        while done_s < total_s - 1e-6:
            left_s = total_s - done_s
            opts = RunOptions(seed=seed + runs, out_dir=Path(tmp) / "run", record=record,
                              max_sim_time_s=left_s if left_s < plan_limit_s else None)
            result = run_plan(plan, opts, on_progress=progress_of(done_s, runs + 1))
            runs += 1
            statuses[result.status] = statuses.get(result.status, 0) + 1
            contacts += len(result.contacts)
            if not result.sim_time_s > 0:  # a run that cannot start would loop forever
                raise RuntimeError(f"soak: run {runs} of '{plan}' advanced no time ({result.reason})")
            done_s += result.sim_time_s
        sample(done_s)
    wall = time.perf_counter() - wall0
    first = samples[0][1]
    mib = 1024.0 * 1024.0
    return {
        "plan": plan,
        "sim_minutes": round(done_s / 60.0, 3),
        "runs": runs,
        "statuses": statuses,
        "contacts": contacts,
        "record": record,
        "rss_first_minute_mib": round(first / mib, 1),
        "rss_end_mib": round(samples[-1][1] / mib, 1),
        "rss_growth_ratio": round(samples[-1][1] / first, 4),
        "rss_peak_ratio": round(max(r for _, r in samples) / first, 4),
        "rss_samples_mib": [[t, round(r / mib, 1)] for t, r in samples],
        "wall_time_s": round(wall, 1),
        "real_time_factor": round(done_s / wall, 2) if wall > 0 else None,
    }


if __name__ == "__main__":  # pragma: no cover
    import argparse
    import json

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-minutes", type=float, default=30.0)
    ap.add_argument("--plan", default="default")
    ap.add_argument("--no-record", action="store_true")
    a = ap.parse_args()
    print(json.dumps(bench_soak(a.sim_minutes, a.plan, record=not a.no_record)))
