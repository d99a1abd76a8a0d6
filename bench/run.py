"""``explore bench run``: a whole run against its physics floor, what recording costs, cold start.

Per plan and repeat, in one process, interleaved: the plan runs without the recorder (its
joint commands captured and its ticks timed, :mod:`bench.floor`), then the floor replays
those commands on the same world in a bare PyBullet loop (:func:`bench.floor.replay`), then
the plan runs with the Rerun recorder writing a ``.rrd`` (instrumented the same way, so the
ratio is the recorder's alone), after one untimed 0.05 s warm-up run. Figures are medians over the repeats; the per-tick
percentiles are over every tick of the unrecorded runs.

Keys (the default plan at the top level, the others under ``by_plan``):

- ``run_s``: wall time of the run without the recorder (``result.json``'s ``wall_time_s``:
  world, robot and tree built, the loop, the tree halted); ``floor_s``: the floor's (world
  built, the loop); ``run_over_floor`` = run_s / floor_s (target ≤ 1.5);
- ``recorded_over_unrecorded`` = wall time with the recorder / without (target ≤ 1.2);
  ``recording_overhead_ratio`` is the same figure under its old name, kept for one release;
- ``framework_us_per_tick_p50`` / ``_p99``: a control tick's wall time minus its
  ``stepSimulation`` (target: p99 ≤ ``physics_us_per_tick_p50``); ``instrumentation_us_per_tick``:
  what the capture and timing wrappers add to a tick (measured on stand-ins; ~1 µs of it is
  in the framework's figures, all of it in ``run_s``);
- ``tick_wall_us_p50`` / ``_p99`` (framework + physics) beside ``tick_cpu_us_p50`` / ``_p99``
  (the thread's CPU time of the tick): a wall p99 far above the CPU p99 is the machine's
  load (the process waiting for a core), not work;
- ``real_time_factor`` (sim time / run_s), ``floor_real_time_factor`` (sim time / floor_s),
  ``real_time_factor_cpu`` (sim time / the run's process CPU time: it moves less on a loaded
  machine);
- ``floor_replay_max_joint_dev_rad``: the largest joint difference between run and replay
  (every :data:`bench.floor.SAMPLE_EVERY` ticks); ``floor_tactile_frames_free``: frames where
  the floor cast rays the run did not (no contact on the pad);
- ``cold_start_s`` (top level): process start → first control tick of ``explore run PLAN`` in
  a fresh subprocess (``result.json``'s ``timings.first_tick_wall_s``, :mod:`explore.app.startup`),
  after one untimed run of the same command (numba's cache and the OS's file cache warm).

A plan of ``by_plan`` that cannot run (an unknown plan, a dataset that cannot be collected,
a run that ends in ``error``) is reported as ``{"run": false, "reason": ...}``, never dropped.
"""
from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.floor import instrumentation_us_per_tick, instrumented, replay, world_setup
from bench.safety import prepare_plans
from explore.app.progress import RunProgress, Stages
from explore.app.run import RunOptions, run_plan

__all__ = ["bench_run", "cold_start_s", "BY_PLAN"]

#: the plans measured under ``by_plan`` besides the main one
BY_PLAN: tuple[str, ...] = ("edge_continuous", "identify_object")


def _median(xs: list[float]) -> float:
    return float(np.median(xs))


def _measure(plan: str, seed: int | None, repeats: int, max_sim_time_s: float | None, tmp: Path,
             step: Any, bar_enabled: bool) -> dict[str, Any]:
    """The keys of the module docstring for one plan (raises if a run ends in ``error``)."""
    setup = world_setup(plan, seed)
    # untimed warm-up (with the recorder: both paths): lazy imports, numba's cache loads, the
    # first compile of a cold cache (~1 min) stay out of the figures
    run_plan(plan, RunOptions(seed=setup.seed, out_dir=tmp / f"{plan}-warm-up", max_sim_time_s=0.05))
    run_s, rec_s, floor_s, sim_s, cpu_s, floor_sim_s = [], [], [], [], [], []
    fw_ns: list[int] = []
    phys_ns: list[int] = []
    cpu_ns: list[int] = []
    dev, frames, free, statuses = 0.0, 0, 0, set()
    for k in range(repeats):
        for record in (False, True):
            what = f"{plan} {k + 1}/{repeats} {'with' if record else 'without'} the recorder"

            def on_progress(pr: RunProgress, what: str = what) -> None:
                step.update(description=f"{what}, {pr.time_s:.0f} s sim")

            cpu0 = time.process_time()
            with instrumented() as caps:
                r = run_plan(plan, RunOptions(seed=setup.seed, out_dir=tmp / f"{plan}-{k}-{int(record)}",
                                              record=record, max_sim_time_s=max_sim_time_s),
                             on_progress=on_progress if bar_enabled else None).to_dict()
            cpu = time.process_time() - cpu0
            step.advance()
            if r["status"] == "error":
                raise RuntimeError(f"the run ended in error: {r['reason']}")
            statuses.add(r["status"])
            if record:
                rec_s.append(r["timings"]["wall_time_s"])
                continue
            run_s.append(r["timings"]["wall_time_s"])
            sim_s.append(r["timings"]["sim_time_s"])
            cpu_s.append(cpu)
            cap = caps[0]
            fw_ns += cap.framework_ns
            phys_ns += cap.physics_ns
            cpu_ns += cap.tick_cpu_ns
            step.update(description=f"{plan} {k + 1}/{repeats}: the floor")
            fl = replay(setup, cap)
            floor_s.append(fl.wall_s)
            floor_sim_s.append(fl.sim_time_s)
            dev = max(dev, fl.max_joint_dev_rad)
            frames, free = frames + fl.tactile_frames, free + fl.tactile_frames_free
    run, floor, sim = _median(run_s), _median(floor_s), _median(sim_s)
    ratio_rec = _median(rec_s) / run
    fw, ph, cpu_t = np.asarray(fw_ns) / 1e3, np.asarray(phys_ns) / 1e3, np.asarray(cpu_ns) / 1e3
    wall_t = fw + ph
    return {
        "run": True,
        "plan": plan,
        "seed": setup.seed,
        "repeats": repeats,
        "statuses": sorted(statuses),
        "sim_time_s": round(sim, 3),
        "floor_sim_time_s": round(_median(floor_sim_s), 3),
        "run_s": round(run, 3),
        "floor_s": round(floor, 3),
        "run_over_floor": round(run / floor, 3),
        "recorded_s": round(_median(rec_s), 3),
        "recorded_over_unrecorded": round(ratio_rec, 3),
        "recording_overhead_ratio": round(ratio_rec, 3),  # old name of recorded_over_unrecorded
        "framework_us_per_tick_p50": round(float(np.percentile(fw, 50)), 1),
        "framework_us_per_tick_p99": round(float(np.percentile(fw, 99)), 1),
        "physics_us_per_tick_p50": round(float(np.percentile(ph, 50)), 1),
        "tick_wall_us_p50": round(float(np.percentile(wall_t, 50)), 1),
        "tick_wall_us_p99": round(float(np.percentile(wall_t, 99)), 1),
        "tick_cpu_us_p50": round(float(np.percentile(cpu_t, 50)), 1),
        "tick_cpu_us_p99": round(float(np.percentile(cpu_t, 99)), 1),
        "ticks": int(fw.size),
        "real_time_factor": round(sim / run, 2),
        "floor_real_time_factor": round(sim / floor, 2),
        "real_time_factor_cpu": round(_median([s / c for s, c in zip(sim_s, cpu_s, strict=False) if c > 0]), 2),
        "floor_replay_max_joint_dev_rad": float(dev),
        "floor_tactile_frames": frames,
        "floor_tactile_frames_free": free,
    }


def cold_start_s(plan: str = "default", out_dir: Path | None = None) -> float:
    """Process start → first control tick of ``explore run PLAN --no-record --no-png`` in a
    fresh subprocess (the second of two: the first warms the caches), from its ``result.json``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(out_dir or tmp)
        cmd = [sys.executable, "-m", "explore.app.cli", "run", plan, "--no-record", "--no-png",
               "--max-sim-time", "0.01", "--out", str(out)]
        for _ in range(2):
            done = subprocess.run(cmd, capture_output=True, text=True)
            result = out / "result.json"
            if not result.is_file():
                raise RuntimeError(f"'{' '.join(cmd[2:])}' wrote no result.json (exit {done.returncode}): "
                                   f"{(done.stderr.strip().splitlines() or [''])[-1]}")
            first = json.loads(result.read_text())["timings"].get("first_tick_wall_s")
            if first is None:
                raise RuntimeError("result.json has no timings.first_tick_wall_s (no /proc on this system?)")
            result.unlink()
        return round(float(first), 3)


def bench_run(plan: str = "default", seed: int | None = None, repeats: int = 3, progress: bool = True,
              by_plan: tuple[str, ...] = BY_PLAN, by_plan_repeats: int = 1,
              max_sim_time_s: float | None = None, cold_start: bool = True) -> dict:
    """The module docstring's figures for ``plan`` (``repeats`` times) and each of ``by_plan``
    (``by_plan_repeats`` times); ``max_sim_time_s`` cuts every run; ``seed`` ``None``: each
    plan's own. ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    others = [p for p in dict.fromkeys(by_plan) if p != plan]
    prepared = prepare_plans([plan, *others], progress=progress)
    total = 2 * repeats + 2 * by_plan_repeats * len(others)
    with tempfile.TemporaryDirectory() as tmp, Stages(f"bench run {plan}", enabled=progress) as bar:
        step = bar.stage("starting", total=total, unit="runs")
        out = _measure(plan, seed, repeats, max_sim_time_s, Path(tmp), step, bar.enabled)
        out["by_plan"] = {}
        for name in others:
            missing = [f"dataset {ds}: {e['error']}" for ds, e in prepared.items()
                       if name in e["plans"] and e.get("error")]
            if missing:
                out["by_plan"][name] = {"run": False, "reason": "; ".join(missing)}
                continue
            try:
                out["by_plan"][name] = _measure(name, seed, by_plan_repeats, max_sim_time_s, Path(tmp),
                                                step, bar.enabled)
            except Exception as exc:  # noqa: BLE001 - a plan that cannot run is reported, not dropped
                out["by_plan"][name] = {"run": False, "reason": f"{type(exc).__name__}: {exc}"}
    out["instrumentation_us_per_tick"] = round(instrumentation_us_per_tick(), 2)
    if cold_start:
        out["cold_start_s"] = cold_start_s(plan)
    return out
