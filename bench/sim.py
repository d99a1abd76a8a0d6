"""``explore bench sim``: the framework's simulation loop against a bare PyBullet loop.

Both loops simulate the same work in the same process: the iiwa with pad on a table box,
physics at 1 kHz, the F/T joint sensor read every step, one tactile ray frame at the
sensor's frame rate. The framework loop goes through the Robot protocol with the Cartesian
controller running at 1 kHz (a slow circular motion over the box) and the full tactile model
(rays + force distribution + spread + noise + quantisation). Figures are per simulated ms.

The tactile model casts its rays only for frames with a pressing contact on the pad (it asks
PyBullet for the pad's contact points first; without a push the frame is noise only). So
the bare loop that does the same sensor work per frame asks for the contact points and casts
only then (``raw_us_per_ms``, ``overhead_ratio``); the bare loop that casts every frame
(issue 2's floor) gives ``raw_rays_every_frame_us_per_ms`` and its ratio.
"""
from __future__ import annotations

import time

import numpy as np
import pybullet as p

from explore.app.progress import Stages
from explore.haptic.motion import ArmModel, CartesianController
from explore.types import Pose
from sim.robot import SimRobot
from sim.tactile_array import ray_grid
from sim.world import WORLD_GROUP, WORLD_MASK, World

__all__ = ["bench_sim"]


def _add_box(world: World) -> None:
    c = world.client
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.15, 0.15, 0.1], physicsClientId=c)
    body = p.createMultiBody(0, col, -1, [0.6, 0.0, 0.1], physicsClientId=c)
    p.setCollisionFilterGroupMask(body, -1, WORLD_GROUP, WORLD_MASK, physicsClientId=c)


def _raw_loop(sim_ms: int, tactile_every: int, rays_on_contact_only: bool = False) -> tuple[float, float]:
    """Bare PyBullet: step + F/T read + one batched ray frame (the model's rays) every
    ``tactile_every`` steps; with ``rays_on_contact_only`` the frame first reads the pad's
    contact points and casts the rays only if one pushes (normal force > 0)."""
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")  # same bodies; the loop below bypasses the framework
        _add_box(world)
        c, body, joint, link = world.client, robot.body, robot.ft_joint, robot.pad_link
        spec = robot.tactile_spec
        # the same ray set as the tactile model casts (taxel cells + the blind border cells,
        # 128 rays for the WTS 0614), not only the 84 taxel centres: the same simulated work
        xy, _, _ = ray_grid(spec, robot.tactile.subsamples)
        z0 = robot.arm.pad_thickness_m / 2
        start = np.column_stack([xy, np.full(len(xy), z0 - spec.foam_thickness_m)]).tolist()
        end = np.column_stack([xy, np.full(len(xy), z0)]).tolist()
        t0, c0 = time.perf_counter(), time.process_time()
        foam = robot.foam  # the pad's foam springs are simulation, not framework: in the loop too
        for k in range(sim_ms):
            foam.apply()
            p.stepSimulation(physicsClientId=c)
            p.getJointState(body, joint, physicsClientId=c)
            if k % tactile_every == 0:
                if rays_on_contact_only and not any(
                        cp[9] > 0.0 for cp in p.getContactPoints(bodyA=body, linkIndexA=link,
                                                                 physicsClientId=c)):
                    continue
                p.rayTestBatch(start, end, parentObjectUniqueId=body, parentLinkIndex=link,
                               collisionFilterMask=WORLD_GROUP, physicsClientId=c)
        return ((time.perf_counter() - t0) * 1e6 / sim_ms, (time.process_time() - c0) * 1e6 / sim_ms)


def _framework_loop(sim_ms: int) -> tuple[float, float]:
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")
        _add_box(world)
        model = ArmModel(robot.urdf_path, robot.tool_frame, robot.joint_names)
        ctrl = CartesianController(robot, model, mode="position")
        start = robot.tool_pose()
        t0, c0 = time.perf_counter(), time.process_time()
        for k in range(sim_ms):
            phase = 2 * np.pi * k / max(sim_ms, 1)
            if k % 10 == 0:
                offset = 0.03 * np.array([np.cos(phase) - 1.0, np.sin(phase), 0.0])
                ctrl.set_target_pose(Pose(start.position + offset, start.quat_xyzw))
            ctrl.update()
            robot.step()
            robot.raw_wrench()
            robot.raw_tactile()
        return ((time.perf_counter() - t0) * 1e6 / sim_ms, (time.process_time() - c0) * 1e6 / sim_ms)


def bench_sim(sim_seconds: float = 4.0, repeats: int = 3, progress: bool = True) -> dict:
    """Median over ``repeats`` interleaved runs of each loop (noisy machines); ``progress``:
    a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    sim_ms = int(sim_seconds * 1000)
    runs: dict[str, list[tuple[float, float]]] = {"raw": [], "raw_all": [], "fw": []}
    with Stages("bench sim", enabled=progress) as bar:
        loops = bar.stage("loading the arm", total=3 * repeats, unit="loops")
        with World() as w:
            r = SimRobot(w, "iiwa")
            every = int(round(w.physics_hz / r.tactile_spec.frame_rate_hz))
            rate = r.tactile_spec.frame_rate_hz
        for k in range(repeats):
            loops.update(description=f"repeat {k + 1}/{repeats}: bare PyBullet, rays on contact")
            runs["raw"].append(_raw_loop(sim_ms, every, rays_on_contact_only=True))
            loops.advance(description=f"repeat {k + 1}/{repeats}: bare PyBullet, rays every frame")
            runs["raw_all"].append(_raw_loop(sim_ms, every))
            loops.advance(description=f"repeat {k + 1}/{repeats}: framework loop")
            runs["fw"].append(_framework_loop(sim_ms))
            loops.advance()
    raw, raw_all, fw = ([w for w, _ in runs[k]] for k in ("raw", "raw_all", "fw"))
    cpu = {k: float(np.median([c for _, c in v])) for k, v in runs.items()}
    raw_us, raw_all_us, fw_us = float(np.median(raw)), float(np.median(raw_all)), float(np.median(fw))
    return {
        "raw_us_per_ms": round(raw_us, 2),
        "framework_us_per_ms": round(fw_us, 2),
        "overhead_ratio": round(fw_us / raw_us, 3),
        # per repeat: the two loops ran back to back, so their ratio sees the same load
        "overhead_ratio_paired_median": round(float(np.median(np.array(fw) / np.array(raw))), 3),
        "raw_rays_every_frame_us_per_ms": round(raw_all_us, 2),
        "overhead_ratio_vs_rays_every_frame": round(fw_us / raw_all_us, 3),
        # the same from the process's CPU time (less moved by other work on the machine)
        "framework_cpu_us_per_ms": round(cpu["fw"], 2),
        "overhead_ratio_cpu": round(cpu["fw"] / cpu["raw"], 3),
        "overhead_ratio_cpu_vs_rays_every_frame": round(cpu["fw"] / cpu["raw_all"], 3),
        "real_time_factor": round(1000.0 / fw_us, 2),
        "physics_hz": 1000.0,
        "control_hz": 1000.0,
        "tactile_hz": rate,
        "sim_seconds_per_run": sim_seconds,
        "repeats": repeats,
    }
