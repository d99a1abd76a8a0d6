"""The physics floor of a run: its joint commands replayed on the same world by a bare PyBullet loop.

:func:`instrumented` wraps, for the runs made inside it, three methods at class level
(restored on exit; what they do is unchanged, the wrappers only look):

- ``SimRobot.command_joint_positions`` / ``command_joint_torques``: every command the arm
  receives, in order — position targets (and velocities when given), or the torques as
  applied (clipped to the effort limits, ``SimRobot._tau_cmd``);
- ``SimRobot.step``: one control tick ends there. The commands since the last step are that
  tick's; every :data:`SAMPLE_EVERY` ticks the joint positions after the step are kept for the
  replay check; its wall time is stamped (``time.perf_counter_ns``);
- ``World.step``: the wall time of ``stepSimulation`` (the physics step).

A tick's wall time is from the end of one ``SimRobot.step`` to the end of the next, so it
holds everything the loop of :mod:`explore.app.run` does per tick (haptic layer, tree, skill,
controller, the simulated sensors' models, the loop's own bookkeeping) whatever calls
``Runtime.tick`` (the run's loop, ``settle``, ``run_skill``). ``framework`` = tick − physics
step. The wrappers' own work after the step (bookkeeping, the joint sample) is left out of
both; the command wrappers' (~1 µs per tick, :func:`instrumentation_us_per_tick`) is in the
framework's time.

:func:`replay` is the floor: it builds the same world again (``World(seed)``,
``build_scene``, ``SimRobot`` from the same robot, scene and sensor files) and then, per
captured tick, applies that tick's commands with the same ``setJointMotorControlArray`` call
as ``SimRobot`` (position control with the robot file's gains and effort limits; torque
control after freeing the velocity motors once, as ``SimRobot`` does) and per physics step:

- the foam springs (``FoamSpring.apply``: two PyBullet calls; they are the simulation's, so
  both loops pay them), ``stepSimulation``;
- the F/T joint read (``getJointState``) at the F/T sensor's rate, as ``SimRobot.step``;
- at the tactile frame rate, the tactile model's PyBullet work: the pad's contact points
  (``getContactPoints``), the pad's orientation when there are any (``getLinkState``), and
  the ray batch over the pad face (``rayTestBatch``, the same rays, parent link and mask as
  :class:`sim.tactile_array.TactileArray`) **every frame**, as the issue defines the floor.
  The tactile model casts its rays only for frames with a pressing contact, so in free
  motion the floor does more PyBullet work than the run (``floor_tactile_frames_free``
  counts those frames).

It does not: read joint states or link poses other than those (the framework's reads),
add sensor noise, calibration or quantisation (numpy work of the sensor models, counted as
the framework's), model sensor faults (``FaultyRobot``: a plan with faults is replayed
without them), or run the controller, planner or recorder. The world's state follows from
the commands alone, so the replayed arm follows the run's joint trajectory
(``floor_replay_max_joint_dev_rad``, 0 when PyBullet is deterministic, which it is here).
Its wall time (``floor_s``) covers building the world and the loop, as the run's
``wall_time_s`` covers building its world, robot, tree and the loop.
"""
from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p

from explore.app.run import resolve_plan_files
from planner import load_plan
from sim.arm import load_robot_file
from sim.robot import SimRobot
from sim.scene import build_scene, load_scene
from sim.sensor_files import load_sensor_file
from sim.tactile_array import ray_grid
from sim.world import WORLD_GROUP, World

__all__ = ["Capture", "FloorResult", "SAMPLE_EVERY", "WorldSetup", "instrumented", "instrumentation_us_per_tick",
           "replay", "world_setup"]

#: joint positions are compared between run and replay every this many control ticks
SAMPLE_EVERY = 10


@dataclass
class Capture:
    """What one run's arm received and how long its ticks took (filled by :func:`instrumented`)."""

    #: per control tick: the commands before its step, ``("p", q, dq | None)`` or ``("t", tau)``
    ticks: list[tuple[tuple, ...]] = field(default_factory=list)
    #: per control tick: ``SimRobot.step(n)``'s n
    steps: list[int] = field(default_factory=list)
    #: joint positions after tick i, for i % SAMPLE_EVERY == 0
    q: dict[int, list[float]] = field(default_factory=dict)
    framework_ns: list[int] = field(default_factory=list)
    physics_ns: list[int] = field(default_factory=list)
    _pending: list[tuple] = field(default_factory=list)
    _phys: int = 0
    _last_end: int | None = None


@contextlib.contextmanager
def instrumented() -> Iterator[list[Capture]]:
    """Within it, every ``SimRobot`` made gets a :class:`Capture` (appended to the yielded
    list in the order the robots are made); the methods are restored on exit."""
    captures: list[Capture] = []
    init, cmd_q, cmd_tau = SimRobot.__init__, SimRobot.command_joint_positions, SimRobot.command_joint_torques
    robot_step, world_step = SimRobot.step, World.step
    ns = time.perf_counter_ns
    by_world: dict[int, Capture] = {}

    def _init(self: SimRobot, *args: Any, **kwargs: Any) -> None:
        cap = Capture()
        self._bench_capture = cap  # before __init__: its own holding commands are tick 0's
        by_world[id(args[0] if args else kwargs["world"])] = cap
        captures.append(cap)
        init(self, *args, **kwargs)

    def _cmd_q(self: SimRobot, q: Any, dq: Any = None) -> None:
        cmd_q(self, q, dq)
        self._bench_capture._pending.append(
            ("p", np.asarray(q, dtype=float).tolist(), None if dq is None else np.asarray(dq, dtype=float).tolist()))

    def _cmd_tau(self: SimRobot, tau: Any) -> None:
        cmd_tau(self, tau)
        self._bench_capture._pending.append(("t", self._tau_cmd.tolist()))

    def _step(self: SimRobot, n: int = 1) -> None:
        t0 = ns()
        cap = self._bench_capture
        cap._phys = 0
        robot_step(self, n)
        t1 = ns()
        if cap._last_end is not None:
            cap.framework_ns.append((t0 - cap._last_end) + (t1 - t0 - cap._phys))
            cap.physics_ns.append(cap._phys)
        k = len(cap.ticks)
        cap.ticks.append(tuple(cap._pending))
        cap.steps.append(n)
        cap._pending.clear()
        if k % SAMPLE_EVERY == 0:
            cap.q[k] = self.joint_state().q.tolist()
        cap._last_end = ns()

    def _world_step(self: World) -> None:
        t0 = ns()
        world_step(self)
        cap = by_world.get(id(self))
        if cap is not None:
            cap._phys += ns() - t0

    SimRobot.__init__ = _init  # type: ignore[method-assign]
    SimRobot.command_joint_positions = _cmd_q  # type: ignore[method-assign]
    SimRobot.command_joint_torques = _cmd_tau  # type: ignore[method-assign]
    SimRobot.step = _step  # type: ignore[method-assign]
    World.step = _world_step  # type: ignore[method-assign]
    try:
        yield captures
    finally:
        SimRobot.__init__ = init  # type: ignore[method-assign]
        SimRobot.command_joint_positions = cmd_q  # type: ignore[method-assign]
        SimRobot.command_joint_torques = cmd_tau  # type: ignore[method-assign]
        SimRobot.step = robot_step  # type: ignore[method-assign]
        World.step = world_step  # type: ignore[method-assign]


def instrumentation_us_per_tick(ticks: int = 20_000) -> float:
    """Wall µs the command wrapper adds to a tick (in the framework's time): one position
    command with velocities, wrapped minus bare, on a stand-in robot without PyBullet."""
    class _Stub:
        def __init__(self) -> None:
            self._bench_capture = Capture()

        def command_joint_positions(self, q: Any, dq: Any = None) -> None:
            np.asarray(q, dtype=float).tolist()

    stub, q, dq = _Stub(), np.zeros(7), np.zeros(7)
    bare = _Stub.command_joint_positions
    pending = stub._bench_capture._pending

    def wrapped(self: Any, q: Any, dq: Any = None) -> None:
        bare(self, q, dq)
        self._bench_capture._pending.append(
            ("p", np.asarray(q, dtype=float).tolist(), None if dq is None else np.asarray(dq, dtype=float).tolist()))

    best = []
    for fn in (bare, wrapped):
        runs = []
        for _ in range(3):
            t0 = time.perf_counter_ns()
            for _ in range(ticks):
                fn(stub, q, dq)
            runs.append(time.perf_counter_ns() - t0)
            pending.clear()
        best.append(min(runs))
    return max(0.0, (best[1] - best[0]) / ticks / 1e3)


@dataclass(frozen=True)
class WorldSetup:
    """What :func:`explore.app.run.run_plan` builds its world from."""

    seed: int
    scene: Any
    robot_file: Any
    robot_folder: Path
    tactile: Any
    force_torque: Any


def world_setup(plan_ref: str | Path, seed: int | None = None) -> WorldSetup:
    """The plan's scene, robot and sensor files loaded as ``run_plan`` loads them (no overrides)."""
    plan = load_plan(plan_ref)
    paths = resolve_plan_files(plan)
    assert paths is not None  # resolve_plan_files raises otherwise
    robot_file, folder = load_robot_file(paths.robot)
    return WorldSetup(
        seed=plan.seed if seed is None else int(seed),
        scene=load_scene(paths.scene),
        robot_file=robot_file, robot_folder=folder,
        tactile=load_sensor_file(paths.tactile).tactile if paths.tactile else None,
        force_torque=load_sensor_file(paths.force_torque).force_torque if paths.force_torque else None,
    )


@dataclass(frozen=True)
class FloorResult:
    wall_s: float
    sim_time_s: float
    max_joint_dev_rad: float
    tactile_frames: int
    tactile_frames_free: int  # frames whose contact query found nothing on the pad


def replay(setup: WorldSetup, capture: Capture) -> FloorResult:
    """The bare loop of the module docstring over ``capture``'s ticks."""
    t0 = time.perf_counter()
    with World(seed=setup.seed) as world:
        c = world.client
        build_scene(c, setup.scene)
        robot = SimRobot(world, setup.robot_file, folder=setup.robot_folder,
                         tactile_spec=setup.tactile, ft_spec=setup.force_torque)
        body, ft_joint, pad = robot.body, robot.ft_joint, robot.pad_link
        names = {p.getJointInfo(body, j, physicsClientId=c)[1].decode(): j
                 for j in range(p.getNumJoints(body, physicsClientId=c))}
        movable = [names[n] for n in robot.joint_names]
        n_mov = len(movable)
        forces = robot.joint_limits.effort.tolist()
        kp = [robot.robot_file.position_gain] * n_mov
        kd = [robot.robot_file.velocity_gain] * n_mov
        substeps = int(round(robot.dt_s / world.dt_s))
        ft_every = max(1, int(round(world.physics_hz / robot.ft_spec.rate_hz)))
        tactile_every = max(1, int(round(world.physics_hz / robot.tactile_spec.frame_rate_hz)))
        spec = robot.tactile_spec
        xy, _, _ = ray_grid(spec, robot.tactile.subsamples)
        z0 = robot.arm.pad_thickness_m / 2
        ray_from = np.column_stack([xy, np.full(len(xy), z0 - spec.foam_thickness_m)]).tolist()
        ray_to = np.column_stack([xy, np.full(len(xy), z0)]).tolist()
        foam = robot.foam
        POS, TAU, VEL = p.POSITION_CONTROL, p.TORQUE_CONTROL, p.VELOCITY_CONTROL
        torque_mode = False
        k = frames = free = 0
        dev = 0.0
        q_run = capture.q
        for i, (ops, n) in enumerate(zip(capture.ticks, capture.steps)):
            for op in ops:
                if op[0] == "p":
                    torque_mode = False
                    if op[2] is None:
                        p.setJointMotorControlArray(body, movable, POS, targetPositions=op[1], forces=forces,
                                                    positionGains=kp, velocityGains=kd, physicsClientId=c)
                    else:
                        p.setJointMotorControlArray(body, movable, POS, op[1], op[2], forces, kp, kd, c)
                else:
                    if not torque_mode:
                        p.setJointMotorControlArray(body, movable, VEL, forces=[0.0] * n_mov, physicsClientId=c)
                        torque_mode = True
                    p.setJointMotorControlArray(body, movable, TAU, forces=op[1], physicsClientId=c)
            for _ in range(n * substeps):
                foam.apply()
                p.stepSimulation(physicsClientId=c)
                k += 1
                if k % ft_every == 0:
                    p.getJointState(body, ft_joint, c)
                if k % tactile_every == 0:
                    frames += 1
                    if p.getContactPoints(bodyA=body, linkIndexA=pad, physicsClientId=c):
                        p.getLinkState(body, pad, physicsClientId=c)
                    else:
                        free += 1
                    p.rayTestBatch(ray_from, ray_to, parentObjectUniqueId=body, parentLinkIndex=pad,
                                   collisionFilterMask=WORLD_GROUP, physicsClientId=c)
            if i in q_run:
                q = [s[0] for s in p.getJointStates(body, movable, physicsClientId=c)]
                dev = max(dev, float(np.max(np.abs(np.subtract(q, q_run[i])))))
        sim_time = k * world.dt_s
    return FloorResult(time.perf_counter() - t0, sim_time, dev, frames, free)
