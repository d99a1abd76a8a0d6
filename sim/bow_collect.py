"""The presses of the simulated bag-of-words tactile dataset (``explore dataset collect``).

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

This module only presses (:func:`press_run`: the frames, pad poses and forces of one run
as arrays). Writing them as a dataset — run files, the manifest, the parallel and resumable
collection — is the application's (:mod:`explore.app.dataset`): the simulator imports
no recognizer and no batch machinery.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from scipy.spatial.transform import Rotation

from explore.types import Pose
from sim.objects import build_object
from sim.scene import load_object
from sim.sensor_files import load_sensor_file
from sim.testing_rig import TestingRig
from sim.world import WORLD_GROUP

__all__ = ["BOW_OBJECT_NAMES", "RUNS", "PressRun", "press_run", "run_seed"]

_OBJECTS_DIR = Path(__file__).resolve().parent / "objects"
#: the 18 objects (label = index), sim/objects/bow_*.yaml
BOW_OBJECT_NAMES: tuple[str, ...] = (
    "bow_bar", "bow_cross", "bow_ring", "bow_disc", "bow_square_hole", "bow_dots", "bow_ridges",
    "bow_dome", "bow_triangle", "bow_l_bracket", "bow_comb", "bow_wave", "bow_holes", "bow_wedge",
    "bow_letter_e", "bow_wrench", "bow_star", "bow_half_cylinder",
)
RUNS = 5  # seed 004, III: five exploration runs per object, the first four train, the last tests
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


@dataclass(frozen=True)
class PressRun:
    """One run of presses on one object: ``frames`` (n, rows, cols) uint16 raw counts,
    ``poses`` (n, 4) the pad's (x, y, z, yaw) in the object frame, ``force_n`` (n,) the F/T
    normal force of each press, ``seed`` the run's own seed, ``meta`` how it was pressed."""

    object: str
    frames: np.ndarray
    poses: np.ndarray
    force_n: np.ndarray
    seed: int
    rejected_positions: int
    meta: dict[str, Any]


def press_run(object_name: str, label: int, run: int, *, n_presses: int = 80, seed: int = 0,
              sensor: str = "wts0614", force_n: float = 8.0, min_relief_m: float = 0.0005) -> PressRun:
    """Press the pad ``n_presses`` times on ``object_name`` at random poses (module doc)."""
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
    frames: list[np.ndarray] = []
    poses: list[tuple[float, float, float, float]] = []
    forces: list[float] = []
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
    return PressRun(object=model.name or object_name, frames=np.stack(frames), poses=np.array(poses),
                    force_n=np.array(forces), seed=rs, rejected_positions=rejected,
                    meta={"rig": "sim.testing_rig (pad-only, level pad)", "recess_m": spec.contact_recess_m,
                          "force_n": force_n, "min_relief_m": min_relief_m, "rejected_positions": rejected,
                          "collection_seed": seed})
