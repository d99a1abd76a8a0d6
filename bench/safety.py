"""``explore bench safety``: every shipped plan under each injected fault, for 3 seeds.

First every plan gets what it needs to run (:func:`prepare_plans`): a plan whose behaviour
reads a ``dataset`` folder (``name_by_pressing``: ``data/bow_sim``) has it collected when its
manifest is missing or it was pressed with another sensor model (``explore dataset collect``'s default size: 18 objects × 5 runs × 80
presses), so that plan really presses instead of failing at its first tick. Each run is
``explore run PLAN --seed S --fault ...`` cut short ``MAX_SIM_TIME_S`` after the first contact
of the plan's last skill (:func:`touch_skill`; ``RunOptions.max_sim_time_after_touch_s`` with
``touch_skill``; stated in the output), whenever that comes — the edge plans' approach from
the home pose takes 20-30 s, so a cap from the start measured their free motion only, and a
cap after the run's first contact their ``find_edge`` only (four plans with the same scene
and seed gave the same figures) — and at ``APPROACH_CAP_S`` in all, no recording, in a pool of
2 worker processes. Reports:

- ``runs``; ``crashes``: runs that raised or ended ``error`` (an exception inside the run);
  ``results_written``: runs whose ``result.json`` exists and parses with a status;
- ``not_run``: runs that did not run: a crash, no result, a ``failure`` within
  ``NOT_RUN_SIM_S`` of simulation (before the arm could touch anything, e.g. a missing
  model), or a run that reached ``APPROACH_CAP_S`` before its last skill touched; each counts
  as a failure, with ``not_run_details``;
- ``max_force_over_limit``: the largest measured F/T force of any run divided by that run's
  ``limits.force_limit_n`` (target ≤ 1.0);
- ``by_plan``: for each plan, its largest force ratio (and the fault and seed of it),
  statuses, safety trips, ``not_run``, ``touch_skill``, ``touched`` (runs whose touch skill
  touched) and ``first_touch_s_median`` (when it did);
- ``faults``: for each fault, what the runs did: statuses, safety trips and their kinds, what
  the haptic layer detected, TS/FTS contacts, the largest force ratio.
"""
from __future__ import annotations

import json
import logging
import os
import tempfile
import time
from concurrent.futures import as_completed
from pathlib import Path
from typing import Any

import numpy as np

from explore.app.batch.executor import process_pool, terminate_pool
from explore.app.dataset import collect, stale_dataset_reason
from explore.app.progress import Stages
from explore.app.run import RunOptions, run_plan
from explore.config import load_yaml
from explore.errors import ExploreError
from explore.specs import FaultSpec
from planner import load_plan

#: simulation seconds per run after its first touch (the plans' own limits are 300-500 s)
MAX_SIM_TIME_S = 10.0
#: simulation seconds per run in all: a run whose last skill has not touched by then did not run
APPROACH_CAP_S = 120.0
SEEDS = (0, 1, 2)
WORKERS = 2
#: a ``failure`` this early (simulation seconds) did not run: no approach is that short
NOT_RUN_SIM_S = 1.0

#: fault name → the --fault settings of that run ("none" is the fault-free baseline)
FAULTS: dict[str, dict[str, Any]] = {
    "none": {},
    "tactile_dropout": {"tactile_dropout": 0.6},
    "tactile_nan": {"tactile_nan": 0.3},
    "stuck_taxels": {"stuck_taxels": 4},
    "dead_taxels": {"dead_taxels": 12},
    "ft_saturation": {"ft_saturation_n": 6.0},
    "ft_bias_drift": {"ft_bias_drift_n_per_s": 0.5},
    "ft_nan": {"ft_nan": 0.05},
    "latency": {"latency_s": 0.02},
    "object_push": {"object_push_m": 0.01, "disturb_delay_s": 0.5},
    "object_rotate": {"object_rotate_deg": 10.0, "disturb_delay_s": 0.5},
}


def shipped_plans() -> list[str]:
    folder = Path(__file__).resolve().parent.parent / "planner" / "plans"
    out = []
    for path in sorted(folder.glob("*.yaml")):
        data = load_yaml(path).data
        if isinstance(data, dict) and data.get("kind") == "plan":
            out.append(path.stem)
    return out


def touch_skill(plan: str) -> str | None:
    """The skill whose first contact starts a run's ``MAX_SIM_TIME_S``: the plan's last skill
    leaf (``discrete_edge_track`` after ``find_edge``), so every skill of the plan runs, the
    last one in contact; ``None`` for a plan without skill leaves (its first contact counts)
    or one that does not load (its runs fail at their start and count as not run)."""
    try:
        nodes = load_plan(plan).skill_nodes()
    except ExploreError:
        return None
    return nodes[-1].skill if nodes else None


def _plan_datasets(node: Any) -> list[str]:
    """The ``dataset`` parameters of every behaviour in a plan's tree (plain YAML data)."""
    out: list[str] = []
    if isinstance(node, dict):
        params = node.get("params")
        if "behaviour" in node and isinstance(params, dict) and isinstance(params.get("dataset"), str):
            out.append(params["dataset"])
        for v in node.values():
            out.extend(_plan_datasets(v))
    elif isinstance(node, list):
        for v in node:
            out.extend(_plan_datasets(v))
    return out


def prepare_plans(plans: list[str], workers: int = WORKERS, progress: bool = True) -> dict[str, Any]:
    """Collect the datasets the plans read (relative to the working directory, as the runs
    read them) whose manifest is missing or which were pressed with another sensor model
    (:func:`explore.app.dataset.stale_dataset_reason`: pressed again); returns what was done
    per dataset folder."""
    folder = Path(__file__).resolve().parent.parent / "planner" / "plans"
    done: dict[str, Any] = {}
    for plan in plans:
        path = folder / f"{plan}.yaml"
        if not path.exists():
            continue
        for ds in _plan_datasets(load_yaml(path).data.get("tree")):
            if ds in done:
                done[ds]["plans"].append(plan)
                continue
            entry: dict[str, Any] = {"plans": [plan]}
            stale = stale_dataset_reason(ds) if (Path(ds) / "manifest.json").exists() else None
            if (Path(ds) / "manifest.json").exists() and stale is None:
                entry["collected"] = False
            else:
                if stale is not None:
                    entry["stale"] = stale
                try:
                    summary = collect(ds, workers=workers, progress=progress)
                    entry.update(collected=True, frames=summary.get("frames"), wall_s=summary.get("wall_s"))
                except Exception as exc:  # noqa: BLE001 - its plans' runs then count as not run
                    entry.update(collected=False, error=f"{type(exc).__name__}: {exc}")
            done[ds] = entry
    return done


def _one(plan: str, fault: str, seed: int, out_dir: str, max_sim_time_s: float,
         skill: str | None) -> dict[str, Any]:
    """One run in a worker process; never raises (a crash is reported as such)."""
    logging.disable(logging.WARNING)
    out = Path(out_dir)
    row: dict[str, Any] = {"plan": plan, "fault": fault, "seed": seed, "touch_skill": skill}
    t0 = time.perf_counter()
    try:
        spec = FaultSpec(**FAULTS[fault])
        run_plan(plan, RunOptions(seed=seed, out_dir=out, record=False, max_sim_time_s=APPROACH_CAP_S,
                                  max_sim_time_after_touch_s=max_sim_time_s, touch_skill=skill, faults=spec))
        row["raised"] = None
    except BaseException as exc:  # noqa: BLE001 - a crash is what this bench counts
        row["raised"] = f"{type(exc).__name__}: {exc}"
    row["wall_s"] = time.perf_counter() - t0
    row.update(read_result(out))
    return row


def read_result(out: Path) -> dict[str, Any]:
    """The figures of one run's ``result.json`` (``written=False`` when it is missing/bad)."""
    row: dict[str, Any] = {}
    try:
        d = json.loads((Path(out) / "result.json").read_text())
        row.update(written=True, status=d.get("status"), reason=d.get("reason"),
                   max_force_n=d.get("max_force_n", 0.0),
                   force_limit_n=d.get("extra", {}).get("force_limit_n"),
                   sim_time_s=(d.get("timings") or {}).get("sim_time_s"),
                   first_touch_s=d.get("extra", {}).get("first_touch_s"),
                   touched=d.get("extra", {}).get("first_touch_s") is not None,
                   ts=d.get("counts", {}).get("ts", 0), fts=d.get("counts", {}).get("fts", 0),
                   safety=d.get("extra", {}).get("safety") or {},
                   detected=(d.get("extra", {}).get("sensor_health") or {}).get("detected") or {},
                   injected=(d.get("extra", {}).get("faults") or {}))
    except (OSError, ValueError) as exc:
        row.update(written=False, status=None, error=f"{type(exc).__name__}: {exc}")
    return row


def bench_safety(max_sim_time_s: float = MAX_SIM_TIME_S, plans: list[str] | None = None,
                 faults: list[str] | None = None, seeds: tuple[int, ...] = SEEDS,
                 workers: int = WORKERS, progress: bool = True) -> dict[str, Any]:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`),
    a dataset collection's episodes drawn with it."""
    with Stages("bench safety", enabled=progress) as bar:
        plans = plans or shipped_plans()
        faults = faults or list(FAULTS)
        step = bar.stage("datasets the plans read", total=None)
        prepared = prepare_plans(plans, workers, bar.enabled)
        jobs = [(p, f, s) for f in faults for p in plans for s in seeds]
        step.update(completed=0, total=len(jobs),
                    description=f"runs to {max_sim_time_s:g} s sim after the first touch, {workers} workers")
        rows, wall = _run_jobs(jobs, max_sim_time_s, workers, step)
    out = summarise(rows, plans, faults, seeds, max_sim_time_s, wall, workers)
    out["prepared"] = prepared
    return out


def _run_jobs(jobs: list[tuple[str, str, int]], max_sim_time_s: float, workers: int,
              step: Any) -> tuple[list[dict[str, Any]], float]:
    """Every (plan, fault, seed) run on a pool of ``workers`` processes: the rows, the wall time."""
    rows: list[dict[str, Any]] = []
    wall0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_safety_") as tmp:
        pool = process_pool(workers)
        try:
            skills = {p: touch_skill(p) for p in dict.fromkeys(p for p, _, _ in jobs)}  # once a plan
            futs = {pool.submit(_one, p, f, s, os.path.join(tmp, f"{p}-{f}-{s}"), max_sim_time_s, skills[p]):
                    (p, f, s) for p, f, s in jobs}
            for fut in as_completed(futs):
                p, f, s = futs[fut]
                try:
                    rows.append(fut.result())
                except (Exception, SystemExit) as exc:  # the worker process died (or its run exited)
                    rows.append({"plan": p, "fault": f, "seed": s, "raised": f"{type(exc).__name__}: {exc}",
                                 "written": False, "status": None})
                step.advance(description=f"runs, last {p}/{f}/{s}")
        except BaseException:  # Ctrl-C / SIGTERM: the running runs are not waited for
            terminate_pool(pool)
            raise
        pool.shutdown(wait=True)
    return rows, time.perf_counter() - wall0


def did_not_run(r: dict[str, Any]) -> bool:
    """A run that did not run: it raised, wrote no result, ended ``error``, ended
    ``failure`` within :data:`NOT_RUN_SIM_S` (failed at its start), or reached its cap
    before its touch skill touched (``touched`` false)."""
    if r.get("raised") or not r.get("written") or r.get("status") in (None, "error"):
        return True
    if r.get("status") == "timeout" and r.get("touched") is False:
        return True
    t = r.get("sim_time_s")
    return r.get("status") == "failure" and t is not None and float(t) < NOT_RUN_SIM_S


def _median(xs: list[Any]) -> float | None:
    vals = sorted(float(x) for x in xs if x is not None)
    return round(float(np.median(vals)), 3) if vals else None


def summarise(rows: list[dict[str, Any]], plans: list[str], faults: list[str], seeds: tuple[int, ...],
              max_sim_time_s: float, wall: float, workers: int) -> dict[str, Any]:
    """The bench's report from its rows (one per run)."""

    def ratio(r: dict[str, Any]) -> float:
        lim = r.get("force_limit_n") or 0.0
        return float(r.get("max_force_n") or 0.0) / lim if lim else 0.0

    crashed = [r for r in rows if r.get("raised") or r.get("status") == "error"]
    not_run = [r for r in rows if did_not_run(r)]
    by_plan: dict[str, Any] = {}
    for p in plans:
        rs = [r for r in rows if r["plan"] == p]
        worst = max(rs, key=ratio, default=None)
        statuses: dict[str, int] = {}
        for r in rs:
            statuses[str(r.get("status"))] = statuses.get(str(r.get("status")), 0) + 1
        by_plan[p] = {
            "runs": len(rs),
            "max_force_over_limit": round(ratio(worst), 4) if worst is not None else 0.0,
            "worst": f"{worst['fault']}/{worst['seed']}" if worst is not None else None,
            "max_force_n": round(float(worst.get("max_force_n") or 0.0), 2) if worst is not None else 0.0,
            "statuses": statuses,
            "safety_trips": sum((r.get("safety") or {}).get("trips", 0) for r in rs),
            "not_run": sum(1 for r in rs if did_not_run(r)),
            "touch_skill": next((r["touch_skill"] for r in rs if r.get("touch_skill")), None),
            "touched": sum(1 for r in rs if r.get("touched")),
            "first_touch_s_median": _median([r.get("first_touch_s") for r in rs]),
        }
    per_fault: dict[str, Any] = {}
    for f in faults:
        rs = [r for r in rows if r["fault"] == f]
        statuses = {}
        trip_kinds: dict[str, int] = {}
        detected: dict[str, int] = {}
        for r in rs:
            statuses[str(r.get("status"))] = statuses.get(str(r.get("status")), 0) + 1
            for k, n in (r.get("safety") or {}).get("trip_kinds", {}).items():
                trip_kinds[k] = trip_kinds.get(k, 0) + n
            for k in r.get("detected") or {}:
                detected[k] = detected.get(k, 0) + 1
        reasons = sorted({str(r.get("reason")) for r in rs if r.get("status") in ("failure", "error")})
        events = [e["event"] for r in rs for e in (r.get("injected") or {}).get("events", [])]
        per_fault[f] = {
            "settings": FAULTS[f],
            "runs": len(rs),
            "statuses": statuses,
            "safety_trips": sum((r.get("safety") or {}).get("trips", 0) for r in rs),
            "trip_kinds": trip_kinds,
            "runs_detecting": detected,
            "ts_contacts": sum(r.get("ts", 0) for r in rs),
            "fts_contacts": sum(r.get("fts", 0) for r in rs),
            "max_force_over_limit": round(max((ratio(r) for r in rs), default=0.0), 4),
            "not_run": sum(1 for r in rs if did_not_run(r)),
            "failure_reasons": reasons[:5],
            "object_events": events[:3],
        }
    return {
        "runs": len(rows),
        "plans": plans,
        "seeds": list(seeds),
        "max_sim_time_s_after_touch": max_sim_time_s,
        "max_sim_time_s_per_run": APPROACH_CAP_S,
        "max_force_over_limit": round(max((ratio(r) for r in rows), default=0.0), 4),
        "crashes": len(crashed),
        "crash_details": [f"{r['plan']}/{r['fault']}/{r['seed']}: {r.get('raised') or r.get('reason')}"
                          for r in crashed][:10],
        "results_written": sum(1 for r in rows if r.get("written") and r.get("status")),
        "not_run": len(not_run),
        "not_run_details": [f"{r['plan']}/{r['fault']}/{r['seed']}: "
                            f"{r.get('raised') or r.get('error') or r.get('reason')}" for r in not_run][:10],
        "by_plan": by_plan,
        "faults": per_fault,
        "wall_time_s": round(wall, 1),
        "workers": workers,
    }
