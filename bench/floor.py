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
both; the command wrapper's (~1 µs per tick) is in the framework's time; all of it is in
the run's wall time (:func:`instrumentation_us_per_tick` measures it on stand-ins).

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
from array import array
from collections.abc import Iterator
from dataclasses import dataclass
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

__all__ = ["Capture", "FloorResult", "POSITION", "POSITION_VELOCITY", "SAMPLE_EVERY", "TORQUE", "WorldSetup", "instrumented", "instrumentation_us_per_tick",
           "replay", "world_setup"]

#: joint positions are compared between run and replay every this many control ticks
SAMPLE_EVERY = 10


class _Rows:
    """A growing float array of fixed-width rows: no Python object per row, so the garbage
    collector does not scan the run's capture (lists of tuples made it ~20 µs a tick)."""

    def __init__(self) -> None:
        self.data = np.empty((0, 0))
        self.n = 0

    def next_row(self, width: int) -> np.ndarray:
        if self.n == len(self.data):
            grown = np.empty((max(4096, 2 * len(self.data)), width))
            if self.n:
                grown[: self.n] = self.data[: self.n]
            self.data = grown
        self.n += 1
        return self.data[self.n - 1]

    def rows(self) -> np.ndarray:
        return self.data[: self.n]


#: command kinds (column 0 of :meth:`Capture.commands`)
POSITION, POSITION_VELOCITY, TORQUE = 0, 1, 2


class Capture:
    """What one run's arm received and how long its ticks took (filled by :func:`instrumented`).

    ``commands()`` rows: ``[kind, values (n), velocities (n)]`` in the order they were given
    (``kind`` :data:`POSITION`, :data:`POSITION_VELOCITY` or :data:`TORQUE`; torques as
    applied, clipped to the effort limits); ``tick_commands[i]`` of them came before tick i's
    step, ``steps[i]`` is that step's ``n``. ``q_samples()``: the joint positions after the
    ticks ``i % SAMPLE_EVERY == 0``. ``framework_ns`` / ``physics_ns``: per tick from the second;
    ``tick_cpu_ns``: the thread's CPU time from one step's end to the next (the whole tick,
    physics included): where it stays far below the tick's wall time, the process was waiting
    for a core, not working.
    """

    def __init__(self) -> None:
        self.steps = array("q")
        self.tick_commands = array("q")
        self.framework_ns = array("q")
        self.physics_ns = array("q")
        self.tick_cpu_ns = array("q")
        self.q_ticks = array("q")
        self._commands, self._q = _Rows(), _Rows()
        self._pending = 0
        self._phys = 0
        self._last_end: int | None = None
        self._last_cpu = 0

    @property
    def n_ticks(self) -> int:
        return len(self.steps)

    def add_command(self, kind: int, values: Any, velocities: Any = None) -> None:
        values = np.asarray(values, dtype=float)
        n = values.shape[0]
        row = self._commands.next_row(1 + 2 * n)
        row[0] = kind
        row[1:1 + n] = values
        if velocities is not None:
            row[1 + n:] = velocities
        self._pending += 1

    def end_tick(self, n_steps: int) -> None:
        self.tick_commands.append(self._pending)
        self._pending = 0
        self.steps.append(n_steps)

    def sample_q(self, q: np.ndarray) -> None:
        self.q_ticks.append(self.n_ticks - 1)
        self._q.next_row(q.shape[0])[:] = q

    def commands(self) -> np.ndarray:
        return self._commands.rows()

    def q_samples(self) -> np.ndarray:
        return self._q.rows()


@contextlib.contextmanager
def instrumented() -> Iterator[list[Capture]]:
    """Within it, every ``SimRobot`` made gets a :class:`Capture` (appended to the yielded
    list in the order the robots are made); the methods are restored on exit."""
    with _wrapped(SimRobot, World) as captures:
        yield captures


@contextlib.contextmanager
def _wrapped(robot_cls: type[Any], world_cls: type[Any]) -> Iterator[list[Capture]]:
    """:func:`instrumented` on any robot and world classes (the overhead is measured on stand-ins)."""
    captures: list[Capture] = []
    init, cmd_q, cmd_tau = robot_cls.__init__, robot_cls.command_joint_positions, robot_cls.command_joint_torques
    robot_step, world_step = robot_cls.step, world_cls.step
    ns, cpu_ns = time.perf_counter_ns, time.thread_time_ns
    by_world: dict[int, Capture] = {}

    def _init(self: Any, *args: Any, **kwargs: Any) -> None:
        cap = Capture()
        self._bench_capture = cap  # before __init__: its own holding commands are tick 0's
        by_world[id(args[0] if args else kwargs["world"])] = cap
        captures.append(cap)
        init(self, *args, **kwargs)

    def _cmd_q(self: Any, q: Any, dq: Any = None) -> None:
        cmd_q(self, q, dq)
        self._bench_capture.add_command(POSITION if dq is None else POSITION_VELOCITY, q, dq)

    def _cmd_tau(self: Any, tau: Any) -> None:
        cmd_tau(self, tau)
        self._bench_capture.add_command(TORQUE, self._tau_cmd)

    def _step(self: Any, n: int = 1) -> None:
        t0 = ns()
        cap = self._bench_capture
        cap._phys = 0
        robot_step(self, n)
        t1, c1 = ns(), cpu_ns()
        if cap._last_end is not None:
            cap.framework_ns.append((t0 - cap._last_end) + (t1 - t0 - cap._phys))
            cap.physics_ns.append(cap._phys)
            cap.tick_cpu_ns.append(c1 - cap._last_cpu)
        cap._last_cpu = c1
        cap.end_tick(n)
        if (cap.n_ticks - 1) % SAMPLE_EVERY == 0:
            cap.sample_q(self.joint_state().q)
        cap._last_end = ns()

    def _world_step(self: Any) -> None:
        t0 = ns()
        world_step(self)
        cap = by_world.get(id(self))
        if cap is not None:
            cap._phys += ns() - t0

    patches = ((robot_cls, "__init__", _init, init), (robot_cls, "command_joint_positions", _cmd_q, cmd_q),
               (robot_cls, "command_joint_torques", _cmd_tau, cmd_tau), (robot_cls, "step", _step, robot_step),
               (world_cls, "step", _world_step, world_step))
    for cls, name, fn, _ in patches:
        setattr(cls, name, fn)
    try:
        yield captures
    finally:
        for cls, name, _, fn in patches:
            setattr(cls, name, fn)


class _StandInWorld:
    def step(self) -> None:
        pass


class _StandInRobot:
    """The methods :func:`instrumented` wraps, doing nothing (for :func:`instrumentation_us_per_tick`)."""

    class _State:
        q = np.zeros(7)

    def __init__(self, world: _StandInWorld) -> None:
        self.world = world
        self._tau_cmd = np.zeros(7)

    def command_joint_positions(self, q: Any, dq: Any = None) -> None:
        pass

    def command_joint_torques(self, tau: Any) -> None:
        pass

    def step(self, n: int = 1) -> None:
        self.world.step()

    def joint_state(self) -> Any:
        return self._State


def instrumentation_us_per_tick(ticks: int = 20_000) -> float:
    """Wall µs the wrappers add to a tick of position control with velocities (a command and a
    step), wrapped minus bare, on stand-ins that do nothing (best of 3). Most of it falls
    outside the per-tick figures (it is in ``run_s``); the command wrapper's (~1 µs) is
    inside ``framework``. The joint sample's PyBullet query (every :data:`SAMPLE_EVERY` ticks)
    is not in it."""
    q, dq = np.zeros(7), np.zeros(7)

    def loop() -> int:
        robot = _StandInRobot(_StandInWorld())
        best = None
        for _ in range(3):
            t0 = time.perf_counter_ns()
            for _ in range(ticks):
                robot.command_joint_positions(q, dq)
                robot.step()
            t = time.perf_counter_ns() - t0
            best = t if best is None else min(best, t)
            cap = getattr(robot, "_bench_capture", None)
            if cap is not None:  # a fresh capture per round: no growing lists
                robot._bench_capture = Capture()  # type: ignore[attr-defined]  # instrumented() adds it
        assert best is not None
        return best

    bare = loop()
    with _wrapped(_StandInRobot, _StandInWorld):
        wrapped = loop()
    return max(0.0, (wrapped - bare) / ticks / 1e3)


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
        cmds = capture.commands()
        kinds = cmds[:, 0].astype(int).tolist()
        values, velocities = cmds[:, 1:1 + n_mov], cmds[:, 1 + n_mov:]
        sampled = set(capture.q_ticks)
        q_floor = np.empty((len(capture.q_ticks), n_mov))
        j = m = 0
        for i, (n_cmd, n) in enumerate(zip(capture.tick_commands, capture.steps, strict=False)):
            last = j + n_cmd
            while j < last:
                kind = kinds[j]
                if kind == TORQUE:
                    if not torque_mode:
                        p.setJointMotorControlArray(body, movable, VEL, forces=[0.0] * n_mov, physicsClientId=c)
                        torque_mode = True
                    p.setJointMotorControlArray(body, movable, TAU, forces=values[j].tolist(), physicsClientId=c)
                else:
                    torque_mode = False
                    if kind == POSITION:
                        p.setJointMotorControlArray(body, movable, POS, targetPositions=values[j].tolist(),
                                                    forces=forces, positionGains=kp, velocityGains=kd,
                                                    physicsClientId=c)
                    else:
                        p.setJointMotorControlArray(body, movable, POS, values[j].tolist(),
                                                    velocities[j].tolist(), forces, kp, kd, c)
                j += 1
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
            if i in sampled:
                q_floor[m] = [s[0] for s in p.getJointStates(body, movable, physicsClientId=c)]
                m += 1
        sim_time = k * world.dt_s
    wall = time.perf_counter() - t0
    dev = float(np.max(np.abs(q_floor - capture.q_samples()), initial=0.0))
    return FloorResult(wall, sim_time, dev, frames, free)
