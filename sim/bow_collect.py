"""Simulated collection of the bag-of-words tactile dataset (``explore dataset collect``).

Rig. The pad-only stand of :mod:`sim.testing_rig` (a pad on a lift, no arm): a press costs
one physics step instead of a whole arm episode, and the WTS 0614 sensor model
(:mod:`sim.tactile_array`) is the same one the arm carries. The pad stays level, so its
normal is the normal of the objects' base plane (the seed-004 protocol keeps "the sensor
plane normal to the object surface"; the 18 objects are flat plates with a low relief).

One press. The rig cannot move sideways or turn, so the object moves instead: it is placed so
that the object point ``(x, y)`` lies under the pad centre, turned by ``ψ`` (uniform in
[0, 2π)); the pad's pose in the object frame is recorded (yaw = −ψ). Vertical rays over the
pad's footprint find the highest surface point under it, ``z_top``; the pad's rigid backing is
put on it with the foam spring (:mod:`sim.foam`) compressed by ``force_n / k`` (8 N, the
paper's 8 N of seed 003), and two physics steps give the contact forces the tactile model
shares out over the rays: the rigid contact holds the spring's force, and the rays see the
relief's top ``contact_recess_m`` (the foam layer in front of the backing). The rig's force
loop (:meth:`TestingRig.press`) would need 0.3-0.6 s of simulated time per press, ≈ 2 s of wall
time against these triangle meshes (box vs. concave mesh contact ≈ 3.7 ms per step); the
preloaded spring gives the same end state at once. The F/T normal force of every press is
recorded.

Positions. Uniform over the object's bounding box, kept when the ray at the pad centre meets
the relief at least ``min_relief_m`` above the object's base top (so presses sample the
object, not the empty slab around it): the uniform exploration of the paper (sec. II.E).

Episodes. :func:`collect_run` (one object × one run → one ``.npz``, written atomically,
returns a summary) is the episode function of :func:`explore.batch.executor.run_episodes`;
:func:`collect` builds the episode list (one process per core by default, progress bar,
resumable: finished runs are skipped) and writes the manifest.
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from explore.recognize.dataset import TactileRun, read_manifest, run_file, write_manifest, write_run
from explore.specs import load_sensor_file
from explore.types import Pose
from sim.objects import build_object
from sim.scene import load_object
from sim.testing_rig import TestingRig
from sim.world import WORLD_GROUP

__all__ = ["BOW_OBJECT_NAMES", "DEFAULT_DATA_DIR", "collect", "collect_run", "run_seed"]

_OBJECTS_DIR = Path(__file__).resolve().parent / "objects"
DEFAULT_DATA_DIR = Path("data/bow_sim")
#: the 18 objects (label = index), sim/objects/bow_*.yaml
BOW_OBJECT_NAMES: tuple[str, ...] = (
    "bow_bar", "bow_cross", "bow_ring", "bow_disc", "bow_square_hole", "bow_dots", "bow_ridges",
    "bow_dome", "bow_triangle", "bow_l_bracket", "bow_comb", "bow_wave", "bow_holes", "bow_wedge",
    "bow_letter_e", "bow_wrench", "bow_star", "bow_half_cylinder",
)
_RUNS = 5  # seed 004, III: five exploration runs per object, the first four train, the last tests
_RAY_STEP_M = 0.0015
_SAFE_HEIGHT_M = 0.05
_PRESS_STEPS = 2  # physics steps per press (the preloaded spring needs no settling)


def run_seed(seed: int, label: int, run: int) -> int:
    """The seed of one (object, run), derived from the collection seed."""
    return int(np.random.SeedSequence([int(seed), int(label), int(run)]).generate_state(1)[0])


def _down_rays(client: int, xy: np.ndarray, z_from: float = 0.1, z_to: float = -0.05) -> np.ndarray:
    """Height of the first object surface below each (x, y); NaN where nothing is hit."""
    frm = [(float(x), float(y), z_from) for x, y in xy]
    to = [(float(x), float(y), z_to) for x, y in xy]
    res = p.rayTestBatch(frm, to, collisionFilterMask=WORLD_GROUP, physicsClientId=client)
    return np.array([r[3][2] if r[0] >= 0 else np.nan for r in res])


def collect_run(object_name: str, label: int, run: int, out_path: str, *, n_presses: int = 80,
                seed: int = 0, sensor: str = "wts0614",
                force_n: float = 8.0, min_relief_m: float = 0.0005, split: str | None = None) -> dict[str, Any]:
    """Press the pad ``n_presses`` times on ``object_name`` at random poses; write the run file
    ``out_path`` (atomically) and return a summary (the batch episode function)."""
    t0 = time.perf_counter()
    spec = load_sensor_file(sensor).tactile
    if spec is None:
        raise ValueError(f"sensor {sensor!r} has no tactile array")
    model = load_object(_OBJECTS_DIR / f"{object_name}.yaml" if not object_name.endswith(".yaml")
                        else object_name)
    bounds = model.local_bounds()
    if bounds is None:
        raise ValueError(f"object {object_name!r} has no known bounds to sample press positions from")
    lo, hi = bounds
    rs = run_seed(seed, label, run)
    rng = np.random.default_rng(rs)
    frames, poses, forces = [], [], []
    lx, ly = spec.pad_size_m
    gx = np.arange(-lx / 2, lx / 2 + 1e-9, _RAY_STEP_M)
    gy = np.arange(-ly / 2, ly / 2 + 1e-9, _RAY_STEP_M)
    footprint = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    rejected = 0
    with TestingRig(spec, rng=np.random.default_rng(rng.integers(2**63))) as rig:
        obj = build_object(rig.client, model, Pose(np.zeros(3)))
        rig.objects.append(obj.body_id)
        base_top = float(lo[2])  # the lowest top surface, measured below
        grid = np.stack(np.meshgrid(np.linspace(lo[0], hi[0], 25), np.linspace(lo[1], hi[1], 25)), -1)
        tops = _down_rays(rig.client, grid.reshape(-1, 2))
        if np.isfinite(tops).any():
            base_top = float(np.nanmin(tops))
        while len(frames) < n_presses:
            if rejected > 200 * n_presses:
                raise RuntimeError(f"{object_name}: no press position meets the relief")
            x, y = rng.uniform(lo[0], hi[0]), rng.uniform(lo[1], hi[1])
            psi = rng.uniform(0.0, 2.0 * math.pi)
            R = Rotation.from_euler("z", psi)
            rig.set_height(_SAFE_HEIGHT_M)
            p.resetBasePositionAndOrientation(obj.body_id, (-R.apply([x, y, 0.0])).tolist(), R.as_quat().tolist(),
                                              physicsClientId=rig.client)
            centre = _down_rays(rig.client, np.zeros((1, 2)))[0]
            if not np.isfinite(centre) or centre < base_top + min_relief_m:
                rejected += 1
                continue
            z_top = float(np.nanmax(_down_rays(rig.client, footprint)))
            # the pad faces down: the backing's face is contact_recess_m above the sensing surface,
            # and the compressed spring lifts the pad by x_f towards the F/T sensor
            x_f = force_n / spec.foam_stiffness_n_per_m
            z = z_top - spec.contact_recess_m
            rig.set_height(z - x_f)
            rig.foam.set_compression(x_f)
            rig.step(_PRESS_STEPS)
            f = rig.normal_force_n()
            frame = rig.sample()
            frames.append(frame.counts.astype(np.uint16))
            poses.append((x, y, z, math.remainder(-psi, 2.0 * math.pi)))
            forces.append(f)
    split = split or ("test" if run == _RUNS - 1 else "train")
    result = TactileRun(object=model.name or object_name, label=label, run=run, frames=np.stack(frames),
                        poses=np.array(poses), force_n=np.array(forces), split=split, sensor=sensor, seed=rs,
                        meta={"rig": "sim.testing_rig (pad-only, level pad)", "recess_m": spec.contact_recess_m, "force_n": force_n,
                              "min_relief_m": min_relief_m, "rejected_positions": rejected,
                              "collection_seed": seed})
    write_run(out_path, result)
    f = np.array(forces)
    return {"object": result.object, "label": label, "run": run, "split": split, "n_frames": len(frames),
            "file": str(out_path), "force_n_median": float(np.median(f)), "force_n_min": float(f.min()),
            "force_n_max": float(f.max()), "rejected_positions": rejected,
            "wall_s": time.perf_counter() - t0}


def collect(out_dir: str | Path = DEFAULT_DATA_DIR, *, objects: Sequence[str] = BOW_OBJECT_NAMES,
            runs: int = _RUNS, n_presses: int = 80, seed: int = 0, sensor: str = "wts0614",
            workers: int | None = None, progress: bool = True,
            ray_address: str | None = None) -> dict[str, Any]:
    """Collect ``runs`` runs of ``n_presses`` presses for every object into ``out_dir`` in
    parallel (resumable) and write the manifest; returns a summary (time, frames, failures)."""
    from explore.batch.executor import Episode, run_episodes

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    episodes = []
    for label, name in enumerate(objects):
        for r in range(runs):
            split = "test" if r == runs - 1 else "train"
            episodes.append(Episode(
                id=f"{name}-run{r}", fn="sim.bow_collect:collect_run",
                kwargs={"object_name": name, "label": label, "run": r, "out_path": str(out / run_file(name, r)),
                        "n_presses": n_presses, "seed": seed, "sensor": sensor, "split": split},
                tags={"object": name, "run": r}))
    t0 = time.perf_counter()
    records = run_episodes(episodes, out / "batch", workers=workers, ray_address=ray_address, progress=progress)
    wall = time.perf_counter() - t0
    failed = [r.id for r in records if not r.ok]
    if failed:
        raise RuntimeError(f"collection: {len(failed)} runs failed ({', '.join(failed[:5])}); "
                           f"see {out / 'batch' / 'episodes'}; run again to retry them")
    summaries = [r.result for r in records if r.result is not None]
    spec = load_sensor_file(sensor).tactile
    assert spec is not None
    run_wall = sum(float(r.result["wall_s"]) for r in records if r.result is not None and not r.skipped)
    info = {"collector": "sim.bow_collect", "seed": seed, "n_presses": n_presses, "runs_per_object": runs,
            "recess_m": spec.contact_recess_m, "episode_wall_s_sum": run_wall}
    write_manifest(out, summaries, sensor=sensor, rows=spec.rows, cols=spec.cols, info=info)
    return {"folder": str(out), "runs": len(records), "frames": int(sum(s["n_frames"] for s in summaries)),
            "skipped": sum(1 for r in records if r.skipped), "wall_s": wall}


def dataset_ready(out_dir: str | Path, objects: Sequence[str] = BOW_OBJECT_NAMES, runs: int = _RUNS) -> bool:
    """Whether ``out_dir`` holds a complete manifest for these objects and runs."""
    try:
        doc = read_manifest(out_dir)
    except Exception:
        return False
    have = {(e["object"], e["run"]) for e in doc["runs"]}
    return all((o, r) in have for o in objects for r in range(runs)) and all(
        (Path(out_dir) / run_file(o, r)).is_file() for o in objects for r in range(runs))
