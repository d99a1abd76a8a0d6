"""``SimRobot``: the PyBullet arm that implements :class:`explore.robot.Robot`.

It loads the arm-with-pad URDF generated from a robot YAML file, puts every arm link in
the robot collision group, and serves joint state, tool pose, the raw F/T wrench (sampled at
the sensor's rate) and the raw tactile frame (sample-and-hold at the sensor's frame rate).
Commands are joint positions (PyBullet's position servo) or joint torques.
"""
from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Literal

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from explore.errors import SimulationError
from explore.robot import JointLimits
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench
from sim.arm import FT_JOINT, PAD_LINK, PAD_SURFACE_LINK, ArmURDF, RobotFile, build_arm_urdf, load_robot_file
from sim.foam import FOAM_JOINTS, FOAM_PLATE_LINK, FoamSpring
from sim.ft_sensor import ForceTorqueSensor
from sim.tactile_array import TactileArray
from sim.world import ROBOT_GROUP, WORLD_GROUP, World

__all__ = ["SimRobot"]

log = logging.getLogger(__name__)

_FOAM_NAMES = tuple(name for name, _, _ in FOAM_JOINTS)


class SimRobot:
    """A simulated arm with a wrist F/T sensor and a tactile pad (see :class:`explore.robot.Robot`)."""

    tool_frame = PAD_SURFACE_LINK

    def __init__(self, world: World, robot: RobotFile | str | Path = "iiwa",
                 folder: Path | None = None,
                 tactile_spec: TactileSensorSpec | None = None,
                 ft_spec: ForceTorqueSensorSpec | None = None,
                 control_hz: float | None = None) -> None:
        """Load ``robot`` (a robot file, shipped name or path; ``folder`` for its relative
        files) into ``world`` with its sensors (default: the robot file's).

        Long because it loads the arm, checks its links and joints, builds the motor-command
        lists once, and wires the sensors in a fixed order (their random streams depend on
        it): the constructor reads as the order things are built in."""
        if isinstance(robot, RobotFile):
            self.robot_file, self.folder = robot, folder or Path.cwd()
        else:
            self.robot_file, self.folder = load_robot_file(robot)
        if tactile_spec is not None or ft_spec is not None:
            update: dict[str, TactileSensorSpec | ForceTorqueSensorSpec] = {}
            if tactile_spec is not None:
                update["tactile"] = tactile_spec
            if ft_spec is not None:
                update["force_torque"] = ft_spec
            self.robot_file = self.robot_file.model_copy(update=update)
        self.world = world
        self.client = world.client
        self.tactile_spec = self.robot_file.tactile_spec()
        self.ft_spec = self.robot_file.ft_spec()
        self.arm: ArmURDF = build_arm_urdf(self.robot_file, self.folder)
        self.urdf_path = self.arm.kinematic_path  # for Pinocchio and the recorder: no foam joint
        self.pad: PadGeometry = self.arm.pad

        control_hz = control_hz or world.physics_hz
        ratio = world.physics_hz / control_hz
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise SimulationError(
                f"control period 1/{control_hz} s is not a multiple of the physics period 1/{world.physics_hz} s"
            )
        self._substeps = int(round(ratio))
        self.dt_s = self._substeps * world.dt_s

        base = self.robot_file.base.to_pose()
        try:
            self.body = p.loadURDF(
                str(self.arm.path), base.position.tolist(), base.quat_xyzw.tolist(),
                useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=self.client,
            )
        except p.error as exc:
            raise SimulationError(f"PyBullet could not load {self.arm.path}: {exc}") from None

        c = self.client
        self._link_index: dict[str, int] = {}
        self._joint_index: dict[str, int] = {}
        movable: list[int] = []
        lower, upper, vel, effort = [], [], [], []
        for j in range(p.getNumJoints(self.body, physicsClientId=c)):
            info = p.getJointInfo(self.body, j, physicsClientId=c)
            jname, jtype, lname = info[1].decode(), info[2], info[12].decode()
            self._link_index[lname] = j
            self._joint_index[jname] = j
            if jtype in (p.JOINT_REVOLUTE, p.JOINT_PRISMATIC) and jname not in _FOAM_NAMES:
                movable.append(j)
                lo, hi = info[8], info[9]
                if hi < lo:  # continuous joint
                    lo, hi = -np.pi * 4, np.pi * 4
                lower.append(lo)
                upper.append(hi)
                vel.append(info[11] if info[11] > 0 else 2.0)
                effort.append(info[10] if info[10] > 0 else 100.0)
            p.setCollisionFilterGroupMask(self.body, j, ROBOT_GROUP, WORLD_GROUP, physicsClientId=c)
            p.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        p.setCollisionFilterGroupMask(self.body, -1, ROBOT_GROUP, WORLD_GROUP, physicsClientId=c)
        self._movable = movable
        self.joint_names = tuple(p.getJointInfo(self.body, j, physicsClientId=c)[1].decode() for j in movable)
        self._limits = JointLimits(np.array(lower), np.array(upper), np.array(vel), np.array(effort))
        # effort and servo gains are fixed: their lists for setJointMotorControlArray are built
        # once here, not per command
        n_mov, rf = len(movable), self.robot_file
        self._motor_lists = (self._limits.effort.tolist(), [rf.position_gain] * n_mov,
                             [rf.velocity_gain] * n_mov)
        self._q_shape = (n_mov,)
        self.pad_link = self._link_index[PAD_LINK]
        self.surface_link = self._link_index[PAD_SURFACE_LINK]
        self.ft_joint = self._joint_index[FT_JOINT]
        self.ft_link = self._link_index[FOAM_PLATE_LINK]  # the F/T sensor's frame
        self._pose_links = [self.surface_link, self.ft_link]
        ts = self.tactile_spec
        self.foam = FoamSpring(c, self.body, [self._joint_index[n] for n in _FOAM_NAMES], ts)

        q_home = np.deg2rad(np.asarray(self.robot_file.home_q_deg, dtype=float))
        if q_home.shape != (len(movable),):
            raise SimulationError(
                f"home_q_deg has {q_home.size} values but {self.robot_file.name} has {len(movable)} movable joints"
            )
        self.q_home = q_home
        self.reset(q_home)
        self._check_pad_is_outermost()  # at home: some arms fold over the flange at q = 0
        self._check_home_is_clear()

        # sensors get child generators in a fixed order: F/T first, then tactile
        self.ft = ForceTorqueSensor(c, self.body, self.ft_joint, self.ft_spec, world.spawn_rng())
        self.tactile = TactileArray(c, self.body, self.pad_link, self.tactile_spec,
                                    self.arm.pad_thickness_m, world.spawn_rng(), ray_mask=WORLD_GROUP)
        self._ft_period_steps = max(1, int(round(world.physics_hz / self.ft_spec.rate_hz)))
        self._tactile_period_steps = max(1, int(round(world.physics_hz / self.tactile_spec.frame_rate_hz)))
        self._frame_seq = 0
        self._wrench = self.ft.read(world.time_s)
        self._frame = self.tactile.sample(world.time_s)
        self._mode: Literal["position", "torque"] = "position"
        self._hold_position(q_home)

    def _check_pad_is_outermost(self) -> None:
        """Fail early if an arm link reaches past the pad surface (it would take the contact).

        A probe box fills the space in front of the pad surface (from 0.5 mm out, over the
        pad's footprint plus 2 cm); any arm link but the pad touching it is an error that
        names the link and how far it protrudes.
        """
        c = self.client
        tool = self.tool_pose()
        lx, ly = self.pad.size_m
        half = [lx / 2 + 0.02, ly / 2 + 0.02, 0.05]
        centre = tool.transform_point([0.0, 0.0, 0.0005 + half[2]])
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=c)
        probe = p.createMultiBody(0, shape, -1, centre.tolist(), tool.quat_xyzw.tolist(), physicsClientId=c)
        try:
            worst: dict[str, float] = {}
            for link in range(p.getNumJoints(self.body, physicsClientId=c)):
                if link in (self.pad_link, self.surface_link):
                    continue
                for pt in p.getClosestPoints(probe, self.body, 0.0, linkIndexB=link, physicsClientId=c):
                    depth = -pt[8] + 0.0005
                    name = p.getJointInfo(self.body, link, physicsClientId=c)[12].decode()
                    worst[name] = max(worst.get(name, 0.0), depth)
        finally:
            p.removeBody(probe, physicsClientId=c)
        if worst:
            name, depth = max(worst.items(), key=lambda kv: kv[1])
            raise SimulationError(
                f"robot '{self.robot_file.name}': link '{name}' reaches {depth * 1e3:.1f} mm past the pad "
                "surface and would take the contacts; move the pad out with pad.mount.xyz in the robot file"
            )

    def _check_home_is_clear(self) -> None:
        """Fail early if the arm at ``home_q_deg`` overlaps a body already in the world.

        The arm starts there: a link inside an object is pushed out by the contact solver
        with every joint at its effort limit from the first step on, and the F/T sensor
        reads that contact (tens of N) long before any skill touches anything. The error
        names the link, the body and the depth.
        """
        c = self.client
        worst: tuple[float, str, str] | None = None
        for k in range(p.getNumBodies(physicsClientId=c)):
            other = p.getBodyUniqueId(k, physicsClientId=c)
            if other == self.body:
                continue
            for pt in p.getClosestPoints(self.body, other, 0.0, physicsClientId=c):
                depth = -float(pt[8])
                if worst is None or depth > worst[0]:
                    link = pt[3]
                    lname = (p.getJointInfo(self.body, link, physicsClientId=c)[12].decode() if link >= 0
                             else p.getBodyInfo(self.body, physicsClientId=c)[0].decode())
                    info = p.getBodyInfo(other, physicsClientId=c)
                    name = info[1].decode() or info[0].decode()
                    at = np.round(p.getBasePositionAndOrientation(other, physicsClientId=c)[0], 3).tolist()
                    worst = (depth, lname, f"body {other}{f' {name!r}' if name else ''} at {at} m")
        if worst is not None:
            depth, lname, body = worst
            raise SimulationError(
                f"robot '{self.robot_file.name}': at home_q_deg {list(self.robot_file.home_q_deg)} link "
                f"'{lname}' is {max(depth, 0.0) * 1e3:.1f} mm inside {body}; the arm "
                "must start clear of the objects: change home_q_deg in the robot file or move the object"
            )

    # --- Robot protocol: description -------------------------------------------------
    @property
    def n_joints(self) -> int:
        return len(self._movable)

    @property
    def gravity(self) -> NDArray:
        return self.world.gravity

    @property
    def joint_limits(self) -> JointLimits:
        return self._limits

    def time_s(self) -> float:
        return self.world.time_s

    # --- state --------------------------------------------------------------------
    def reset(self, q: NDArray) -> None:
        """Teleport the joints to ``q`` at rest (setup only; never during a run)."""
        self._link_cache: dict[int, Pose] = {}  # link → its pose at the cached step
        self._link_cache_steps = -1  # world step the cache holds
        for j, qi in zip(self._movable, np.asarray(q, dtype=float), strict=False):
            p.resetJointState(self.body, j, float(qi), 0.0, physicsClientId=self.client)
        if hasattr(self, "foam"):
            self.foam.reset()
        if hasattr(self, "_mode"):
            self._hold_position(np.asarray(q, dtype=float))

    def joint_state(self) -> JointState:
        states = p.getJointStates(self.body, self._movable, physicsClientId=self.client)
        q = np.fromiter((s[0] for s in states), float, len(states))
        dq = np.fromiter((s[1] for s in states), float, len(states))
        if self._mode == "torque":
            # PyBullet reports a TORQUE_CONTROL joint's applied torque as that of its
            # (disabled) velocity motor, not the torque it applies: the joints carry what
            # was commanded (clipped to the effort limits)
            tau = self._tau_cmd.copy()
        else:
            tau = np.fromiter((s[3] for s in states), float, len(states))
        return JointState(q, dq, tau, self.world.time_s)

    def _link_pose(self, link: int) -> Pose:
        # The link frame only moves when the world steps (or on reset): getLinkState runs once
        # per link and step; every call still gets its own Pose (fresh arrays).
        steps = self.world.steps
        if self._link_cache_steps != steps:
            self._link_cache.clear()
            self._link_cache_steps = steps
        pose = self._link_cache.get(link)
        if pose is None:
            # a tick reads both the tool and the F/T pose: one query for the two links
            links = self._pose_links if link in self._pose_links else [link]
            states = p.getLinkStates(self.body, links, computeForwardKinematics=True,
                                     physicsClientId=self.client)
            for j, s in zip(links, states, strict=False):
                self._link_cache[j] = Pose(np.asarray(s[4]), np.asarray(s[5]))
            pose = self._link_cache[link]
        return Pose._trusted(pose.position.copy(), pose.quat_xyzw.copy())

    def tool_pose(self) -> Pose:
        return self._link_pose(self.surface_link)

    def ft_pose(self) -> Pose:
        return self._link_pose(self.ft_link)

    def raw_wrench(self) -> Wrench:
        return self._wrench

    def raw_tactile(self) -> TactileFrame:
        return self._frame

    # --- commands -------------------------------------------------------------------
    def _hold_position(self, q: NDArray) -> None:
        self._mode = "position"
        self.command_joint_positions(q)

    def command_joint_positions(self, q: NDArray, dq: NDArray | None = None) -> None:
        q = np.asarray(q, dtype=float)
        q_list = q.tolist()
        # finite check on the list's sum: any inf/nan makes the sum non-finite, so the exact
        # per-element test only runs then (~1.5 µs less than np.all(np.isfinite(q)) per tick)
        if q.shape != self._q_shape or (not math.isfinite(sum(q_list)) and not np.all(np.isfinite(q))):
            raise SimulationError(f"joint position command must be {self.n_joints} finite values, got {q}")
        forces, kp, kd = self._motor_lists
        self._mode = "position"
        if dq is None:
            p.setJointMotorControlArray(self.body, self._movable, p.POSITION_CONTROL,
                                        targetPositions=q_list, forces=forces, positionGains=kp,
                                        velocityGains=kd, physicsClientId=self.client)
        else:
            # positional arguments (targetPositions, targetVelocities, forces, positionGains,
            # velocityGains, physicsClientId): keyword parsing costs ~0.5 µs of the ~1.3
            p.setJointMotorControlArray(self.body, self._movable, p.POSITION_CONTROL, q_list,
                                        np.asarray(dq, dtype=float).tolist(), forces, kp, kd,
                                        self.client)

    def command_joint_torques(self, tau: NDArray) -> None:
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.n_joints,) or not np.all(np.isfinite(tau)):
            raise SimulationError(f"joint torque command must be {self.n_joints} finite values, got {tau}")
        if self._mode != "torque":
            # free the joints from PyBullet's default velocity motors (platform notes)
            p.setJointMotorControlArray(self.body, self._movable, p.VELOCITY_CONTROL,
                                        forces=[0.0] * self.n_joints, physicsClientId=self.client)
            self._mode = "torque"
        tau = np.clip(tau, -self._limits.effort, self._limits.effort)
        self._tau_cmd = tau
        p.setJointMotorControlArray(self.body, self._movable, p.TORQUE_CONTROL, forces=tau.tolist(),
                                    physicsClientId=self.client)

    def step(self, n: int = 1) -> None:
        w = self.world
        ft_every, tactile_every = self._ft_period_steps, self._tactile_period_steps
        foam = self.foam
        for _ in range(n * self._substeps):
            foam.apply()
            w.step()
            k = w.steps
            if k % ft_every == 0:
                self._wrench = self.ft.read(w.time_s)
            if k % tactile_every == 0:
                self._frame_seq += 1
                self._frame = self.tactile.sample(w.time_s)

    # --- helpers for tests and tools (not part of the protocol) ----------------------
    def true_contact_wrench(self) -> NDArray:
        """Noise-free contact wrench on the pad in the F/T frame (ground truth for tests)."""
        R = self.ft_pose().R
        return self.ft.true_wrench() - np.concatenate(
            [self.pad.mass_kg * R.T @ self.gravity,
             np.cross(self.pad.com_in_ft_m, self.pad.mass_kg * R.T @ self.gravity)])
