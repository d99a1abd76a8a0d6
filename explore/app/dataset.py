"""Collecting the simulated bag-of-words tactile dataset (``explore dataset collect``): the
application side of :mod:`sim.bow_collect`, which only presses.

:func:`collect_run` (one object × one run → one ``.npz`` run file, written atomically;
returns a summary) is the episode function of :func:`explore.app.batch.executor.run_episodes`;
:func:`collect` builds the episode list (one process per core by default, progress bar,
resumable: finished runs are skipped) and writes the manifest; :func:`dataset_ready` says
whether a folder holds a complete collection of the current sensor model.

The sensor model: :func:`sensor_model_id`, a hash of the sensor file as the simulator reads
it (every field with its default, and the pad's backing cells as resolved), is kept in each
run's ``meta`` and the manifest's ``info.sensor_model``. Frames pressed with another pad
(another foam, taxel curve, backing layout) are not this sensor's: such a collection is not
ready (it is pressed again, its episodes having other arguments), and
:func:`stale_dataset_reason` says so to ``explore validate`` and ``explore run``.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from explore.app.batch.executor import Episode, run_episodes
from explore.errors import ExploreError
from explore.recognize.dataset import TactileRun, read_manifest, run_file, write_manifest, write_run
from sim.bow_collect import BOW_OBJECT_NAMES, RUNS, press_run
from sim.sensor_files import load_sensor_file

__all__ = ["DEFAULT_DATA_DIR", "collect", "collect_run", "dataset_ready", "sensor_model_id",
           "stale_dataset_reason"]

DEFAULT_DATA_DIR = Path("data/bow_sim")


COLLECTOR = "sim.bow_collect"


def sensor_model_id(sensor: str | Path) -> str:
    """A short hash of the sensor model the simulator builds from ``sensor`` (a shipped name
    or a file): every field of the file with its defaults, and the backing's resolved cells."""
    spec = load_sensor_file(sensor)
    doc: dict[str, Any] = spec.model_dump(mode="json")
    if spec.tactile is not None:
        doc["tactile_backing_grid"] = list(spec.tactile.backing_grid)
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]


def collect_run(object_name: str, label: int, run: int, out_path: str, *, n_presses: int = 80,
                seed: int = 0, sensor: str = "wts0614",
                force_n: float = 8.0, min_relief_m: float = 0.0005, split: str | None = None,
                sensor_model: str | None = None) -> dict[str, Any]:
    """Press the pad ``n_presses`` times on ``object_name`` (:func:`sim.bow_collect.press_run`);
    write the run file ``out_path`` (atomically) and return a summary (the batch episode).
    ``sensor_model``: :func:`sensor_model_id` of ``sensor`` (computed when ``None``), kept in
    the run's ``meta``; as an episode argument it makes a collection of another model run again."""
    t0 = time.perf_counter()
    pr = press_run(object_name, label, run, n_presses=n_presses, seed=seed, sensor=sensor,
                   force_n=force_n, min_relief_m=min_relief_m)
    split = split or ("test" if run == RUNS - 1 else "train")
    meta = {**pr.meta, "sensor_model": sensor_model or sensor_model_id(sensor)}
    result = TactileRun(object=pr.object, label=label, run=run, frames=pr.frames, poses=pr.poses,
                        force_n=pr.force_n, split=split, sensor=sensor, seed=pr.seed, meta=meta)
    write_run(out_path, result)
    f = pr.force_n
    return {"object": result.object, "label": label, "run": run, "split": split, "n_frames": len(pr.frames),
            "file": str(out_path), "force_n_median": float(np.median(f)), "force_n_min": float(f.min()),
            "force_n_max": float(f.max()), "rejected_positions": pr.rejected_positions,
            "wall_s": time.perf_counter() - t0}


def collect(out_dir: str | Path = DEFAULT_DATA_DIR, *, objects: Sequence[str] = BOW_OBJECT_NAMES,
            runs: int = RUNS, n_presses: int = 80, seed: int = 0, sensor: str = "wts0614",
            workers: int | None = None, progress: bool = True,
            ray_address: str | None = None) -> dict[str, Any]:
    """Collect ``runs`` runs of ``n_presses`` presses for every object into ``out_dir`` in
    parallel (resumable) and write the manifest; returns a summary (time, frames, failures)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = sensor_model_id(sensor)
    episodes = []
    for label, name in enumerate(objects):
        for r in range(runs):
            split = "test" if r == runs - 1 else "train"
            episodes.append(Episode(
                id=f"{name}-run{r}", fn="explore.app.dataset:collect_run",
                kwargs={"object_name": name, "label": label, "run": r, "out_path": str(out / run_file(name, r)),
                        "n_presses": n_presses, "seed": seed, "sensor": sensor, "split": split,
                        "sensor_model": model},
                tags={"object": name, "run": r}))
    t0 = time.perf_counter()
    records = run_episodes(episodes, out / "batch", workers=workers, ray_address=ray_address, progress=progress)
    wall = time.perf_counter() - t0
    failed = [r.id for r in records if not r.ok]
    if failed:
        raise ExploreError(f"collection: {len(failed)} runs failed ({', '.join(failed[:5])}); "
                           f"see {out / 'batch' / 'episodes'}; run again to retry them")
    summaries = [r.result for r in records if r.result is not None]
    spec = load_sensor_file(sensor).tactile
    assert spec is not None
    run_wall = sum(float(r.result["wall_s"]) for r in records if r.result is not None and not r.skipped)
    info = {"collector": COLLECTOR, "sensor_model": model, "seed": seed, "n_presses": n_presses, "runs_per_object": runs,
            "recess_m": spec.contact_recess_m, "episode_wall_s_sum": run_wall}
    write_manifest(out, summaries, sensor=sensor, rows=spec.rows, cols=spec.cols, info=info)
    return {"folder": str(out), "runs": len(records), "frames": int(sum(s["n_frames"] for s in summaries)),
            "skipped": sum(1 for r in records if r.skipped), "wall_s": wall}


def dataset_ready(out_dir: str | Path, objects: Sequence[str] = BOW_OBJECT_NAMES, runs: int = RUNS) -> bool:
    """Whether ``out_dir`` holds a complete manifest for these objects and runs, collected
    with the current model of its sensor (:func:`stale_dataset_reason`)."""
    try:
        doc = read_manifest(out_dir)
    except Exception:
        return False
    if stale_dataset_reason(out_dir) is not None:
        return False
    have = {(e["object"], e["run"]) for e in doc["runs"]}
    return all((o, r) in have for o in objects for r in range(runs)) and all(
        (Path(out_dir) / run_file(o, r)).is_file() for o in objects for r in range(runs))


def stale_dataset_reason(folder: str | Path) -> str | None:
    """Why the simulated collection in ``folder`` is not of the current sensor model, or
    ``None`` (it is; or ``folder`` is no collection of :mod:`sim.bow_collect`, e.g. a real
    recording, or its sensor is not known here)."""
    try:
        doc = read_manifest(folder)
    except ExploreError:
        return None
    info = doc.get("info") or {}
    if info.get("collector") != COLLECTOR:
        return None
    try:
        now = sensor_model_id(doc["sensor"])
    except ExploreError:
        return None
    was = info.get("sensor_model")
    if was == now:
        return None
    what = f"model {was}" if was else "a model from before models were recorded"
    cmd = f"explore dataset collect --out {folder}"
    for key, opt in (("n_presses", "--presses"), ("runs_per_object", "--runs"), ("seed", "--seed")):
        if info.get(key) is not None:
            cmd += f" {opt} {info[key]}"
    if list(doc["objects"]) != list(BOW_OBJECT_NAMES):
        cmd += " --objects " + " ".join(doc["objects"])
    return (f"dataset '{folder}' was pressed with {what} of sensor '{doc['sensor']}', which is now "
            f"model {now} (the pad or taxel model changed): press it again with '{cmd}'")
