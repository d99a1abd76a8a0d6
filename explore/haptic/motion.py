"""Arm kinematics (Pinocchio) and a non-blocking Cartesian controller for the pad.

- :class:`ArmModel` wraps a Pinocchio model built from the arm's URDF: forward kinematics,
  the ``LOCAL_WORLD_ALIGNED`` Jacobian (rows ``[v; ω]``, as PyBullet's ``calculateJacobian``),
  gravity torques, the mass matrix and a damped-least-squares inverse kinematics.
- :class:`CartesianController` moves the tool (pad surface) frame towards a target pose or
  along a twist. Call :meth:`CartesianController.update` once per control tick; it sends one
  command to the :class:`~explore.robot.Robot` and never steps it. The arithmetic of a tick
  (commanded-pose profile, the tool's kinematics from the Pinocchio model's joint
  placements, DLS, limits) is compiled with numba in :mod:`explore.haptic._kernels`, whose
  functions are also the readable pure-Python reference (``NUMBA_DISABLE_JIT=1``).

Joint vectors are in the URDF order of the non-fixed joints, which is PyBullet's order and
``Robot.joint_names``. This module talks to an arm only through the ``Robot`` protocol and
never imports the simulator.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Literal, Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explore.errors import ConfigError, UnreachablePoseError, did_you_mean
from explore.haptic import _kernels as _k
from explore.robot import Robot
from explore.types import Pose

__all__ = ["ArmModel", "CartesianController", "move_to", "pose_to_se3", "se3_to_pose"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL

#: commanded joints and IK solutions keep this far (rad) inside the joint limits: a joint
#: commanded onto its limit is held there by the simulator's (or the drive's) limit stop
#: while the position servo pushes into it with its full effort — a one-tick step to the
#: effort limit (an iiwa joint 3 at -120 deg read -300 N·m at a 1.6 N press)
JOINT_LIMIT_MARGIN_RAD = 0.02
#: impedance mode: the limit spring's torque at the joint limit, a fraction of the effort
LIMIT_SPRING_FRACTION = 0.5
#: impedance mode: the limit spring's natural frequency on the joint's own inertia at most
#: this fraction of the control rate (rad per tick): the torque is explicit, computed from
#: the state at the tick's start, and a spring with ``ω·dt`` near 1 (critically damped:
#: ``d·dt/M = 2ω·dt``) drives the joint further than it took it — the iiwa's last joint
#: (``M ≈ 1e-3 kg m²``, 20 N m at the limit over 0.02 rad: ``ω·dt = 1``) was kicked to
#: 6.7 rad/s every few ticks
LIMIT_SPRING_OMEGA_DT = 0.3
#: brake_posture: the null-space pull ramped down over this long (s)
POSTURE_BRAKE_S = 0.2
#: position mode: the joint-space inertia and gravity behind the acceleration torque budget
#: are refreshed every this many ticks (they change little in 10 ms of motion)
DYNAMICS_REFRESH_TICKS = 10
#: position mode: a joint's commanded acceleration may always take this share of its effort
#: limit, whatever gravity takes (a move held up near a limit is slow, never stopped)
ACCEL_TORQUE_FLOOR = 0.1


def _inner_limits(lower: NDArray, upper: NDArray, margin: float) -> tuple[NDArray, NDArray]:
    """``lower``/``upper`` moved ``margin`` inwards where the range is finite and wider than
    four margins (a narrow range keeps its limits)."""
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi - lo > 4.0 * margin)
    lo[ok] += margin
    hi[ok] -= margin
    return lo, hi


_warm = False  # the kernels have been called once in this process (see _warm_up)


def pose_to_se3(pose: Pose) -> pin.SE3:
    return pin.XYZQUATToSE3(np.concatenate([pose.position, pose.quat_xyzw]))


def se3_to_pose(M: pin.SE3) -> Pose:
    return Pose(M.translation.copy(), pin.Quaternion(M.rotation).coeffs().copy())


def _jacobian_and_placement(model: pin.Model, data: pin.Data, q: NDArray, fid: int,
                            rf: pin.ReferenceFrame) -> tuple[NDArray, pin.SE3]:
    """Frame Jacobian and placement at ``q`` (one kinematic pass; the SE3 is a view in data)."""
    pin.computeJointJacobians(model, data, q)
    M = pin.updateFramePlacement(model, data, fid)
    return pin.getFrameJacobian(model, data, fid, rf), M


_JOINT_KINDS = {
    "JointModelRX": (_k.KIND_RX, (1.0, 0.0, 0.0)),
    "JointModelRY": (_k.KIND_RY, (0.0, 1.0, 0.0)),
    "JointModelRZ": (_k.KIND_RZ, (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": (_k.KIND_REVOLUTE, None),
    "JointModelPX": (_k.KIND_PRISMATIC, (1.0, 0.0, 0.0)),
    "JointModelPY": (_k.KIND_PRISMATIC, (0.0, 1.0, 0.0)),
    "JointModelPZ": (_k.KIND_PRISMATIC, (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": (_k.KIND_PRISMATIC, None),
}


def _kinematic_chain(arm: "ArmModel", fid: int) -> tuple[NDArray, NDArray]:
    """The ``(kin, kin_idx)`` description of ``arm``'s joints and frame ``fid`` for the
    compiled kinematics (layout in :mod:`explore.haptic._kernels`)."""
    model = arm.model
    n = model.njoints - 1
    kin = np.zeros((n + 1, 5, 3))
    kin_idx = np.zeros((n + 1, 2), dtype=np.int64)
    for j in range(1, model.njoints):
        jm = model.joints[j]
        kind_axis = _JOINT_KINDS.get(jm.shortname())
        if kind_axis is None or jm.nq != 1 or jm.idx_q != j - 1:
            raise ConfigError(
                f"{arm.urdf_path}: joint '{model.names[j]}' ({jm.shortname()}) is not a 1-DoF "
                "revolute or prismatic joint"
            )
        kind, axis = kind_axis
        M = model.jointPlacements[j]
        kin[j - 1, 0:3] = M.rotation
        kin[j - 1, 3] = M.translation
        kin[j - 1, 4] = axis if axis is not None else jm.extract().axis
        kin_idx[j - 1] = (model.parents[j] - 1, kind)
    frame = model.frames[fid]
    kin[n, 0:3] = frame.placement.rotation
    kin[n, 3] = frame.placement.translation
    kin_idx[n] = (frame.parentJoint - 1, 0)
    return kin, kin_idx


def _fmt_pose(pose: Pose) -> str:
    p = np.array2string(pose.position, precision=4, separator=", ")
    q = np.array2string(pose.quat_xyzw, precision=4, separator=", ")
    return f"position {p} m, quat_xyzw {q}"


class ArmModel:
    """Kinematics and dynamics of an arm from its URDF (no meshes needed).

    ``joint_names``, when given, must equal the URDF order of the non-fixed joints (the order
    of ``Robot.joint_names``); a mismatch raises :class:`~explore.errors.ConfigError`.
    ``gravity`` defaults to ``(0, 0, -9.81)``.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        tool_frame: str,
        joint_names: Sequence[str] | None = None,
        gravity: NDArray | Sequence[float] | None = None,
    ) -> None:
        path = Path(urdf_path)
        if not path.is_file():
            raise ConfigError(f"{path}: URDF file not found")
        try:
            model = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ConfigError(f"{path}: Pinocchio cannot load the URDF: {exc}") from None
        if model.nq != model.nv:
            raise ConfigError(
                f"{path}: only 1-DoF revolute/prismatic joints are supported "
                f"(nq={model.nq} != nv={model.nv}; continuous or floating joints?)"
            )
        names = tuple(model.names[1:])
        if joint_names is not None and tuple(joint_names) != names:
            raise ConfigError(
                f"{path}: joint order {tuple(joint_names)} does not match the URDF's "
                f"non-fixed joints {names}"
            )
        self.urdf_path = path
        self.model = model
        self.data = model.createData()
        self.joint_names: tuple[str, ...] = names
        self.n_joints: int = model.nv
        self.lower = model.lowerPositionLimit.copy()
        self.upper = model.upperPositionLimit.copy()
        #: the range IK solutions stay in (:data:`JOINT_LIMIT_MARGIN_RAD` inside the limits)
        self.ik_lower, self.ik_upper = _inner_limits(self.lower, self.upper, JOINT_LIMIT_MARGIN_RAD)
        self.velocity_limit = model.velocityLimit.copy()
        self.effort_limit = model.effortLimit.copy()
        self._frame_ids: dict[str, int] = {}
        self.tool_frame = tool_frame
        self.tool_frame_id = self.frame_id(tool_frame)
        self.set_gravity(np.array([0.0, 0.0, -9.81]) if gravity is None else gravity)

    @classmethod
    def from_robot(cls, robot: Robot) -> "ArmModel":
        """The model of ``robot``'s URDF and tool frame, with its gravity and joint order."""
        return cls(robot.urdf_path, robot.tool_frame, robot.joint_names, robot.gravity)

    # -- frames --------------------------------------------------------------------------
    def frame_id(self, frame: str | None = None) -> int:
        if frame is None:
            return self.tool_frame_id
        fid = self._frame_ids.get(frame)
        if fid is None:
            if not self.model.existFrame(frame):
                names = [f.name for f in self.model.frames]
                raise ConfigError(f"{self.urdf_path}: no frame '{frame}'" + did_you_mean(frame, names))
            fid = self.model.getFrameId(frame)
            self._frame_ids[frame] = fid
        return fid

    @property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.model.frames)

    @property
    def gravity(self) -> NDArray:
        return self.model.gravity.linear.copy()

    def set_gravity(self, g: NDArray | Sequence[float]) -> None:
        g = np.asarray(g, dtype=float).reshape(3)
        self.model.gravity = pin.Motion(g, np.zeros(3))

    @property
    def mid_range(self) -> NDArray:
        return 0.5 * (self.lower + self.upper)

    def clamp(self, q: NDArray) -> NDArray:
        return np.minimum(np.maximum(q, self.lower), self.upper)

    def _q(self, q: NDArray) -> NDArray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape[0] != self.n_joints:
            raise ValueError(f"q has {q.shape[0]} entries, the arm has {self.n_joints} joints")
        return q

    # -- kinematics ----------------------------------------------------------------------
    def placement(self, q: NDArray, frame: str | None = None) -> pin.SE3:
        """Pose of ``frame`` (default: the tool) in the world as a ``pin.SE3`` (a copy)."""
        fid = self.frame_id(frame)
        pin.forwardKinematics(self.model, self.data, self._q(q))
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, fid))

    def fk(self, q: NDArray, frame: str | None = None) -> Pose:
        """Pose of ``frame`` (default: the tool frame) in the world."""
        return se3_to_pose(self.placement(q, frame))

    def jacobian(self, q: NDArray, frame: str | None = None) -> NDArray:
        """(6, n) Jacobian of ``frame``'s origin, world-aligned axes, rows ``[v; ω]``."""
        fid = self.frame_id(frame)
        return pin.computeFrameJacobian(self.model, self.data, self._q(q), fid, _LWA).copy()

    def gravity_torques(self, q: NDArray) -> NDArray:
        return pin.computeGeneralizedGravity(self.model, self.data, self._q(q)).copy()

    def mass_matrix(self, q: NDArray) -> NDArray:
        M = pin.crba(self.model, self.data, self._q(q))
        return np.triu(M) + np.triu(M, 1).T

    # -- inverse kinematics --------------------------------------------------------------
    def ik(
        self,
        target: Pose,
        q0: NDArray | None = None,
        tol_m: float = 1e-4,
        tol_rad: float = 1e-3,
        max_iters: int = 150,
        frame: str | None = None,
        damping: float = 1e-2,
        max_step_rad: float = 0.5,
        nullspace_gain: float = 0.05,
        restarts: int = 20,
    ) -> NDArray:
        """Joint positions that put ``frame`` (default: the tool) at ``target``.

        Damped least squares on the ``log6`` error, clamped to the joint limits (less
        :data:`JOINT_LIMIT_MARGIN_RAD`, where the controller keeps the joints) at every
        iteration, with a small null-space pull towards ``q0`` (the seed; mid-range if
        ``None``). If the seed does not converge, up to ``restarts`` further seeds drawn from
        a fixed-seed generator are tried (so the answer depends on the inputs only).
        Raises :class:`~explore.errors.UnreachablePoseError` with the best residual.
        """
        fid = self.frame_id(frame)
        model, data = self.model, self.data
        goal = pose_to_se3(target)
        lo, hi = self.ik_lower, self.ik_upper
        q_rest = self.mid_range if q0 is None else np.clip(self._q(q0), lo, hi)
        lam2 = damping * damping
        best_err, best_score = (np.inf, np.inf), np.inf
        rng: np.random.Generator | None = None
        for attempt in range(restarts + 1):
            if attempt == 0:
                q = q_rest.copy()
            else:
                rng = rng or np.random.default_rng(0)
                span = hi - lo
                q = rng.uniform(lo + 0.05 * span, hi - 0.05 * span)
            history: list[float] = []
            for _ in range(max_iters):
                J, M = _jacobian_and_placement(model, data, q, fid, _LOCAL)
                dM = M.actInv(goal)
                err = pin.log6(dM).vector
                e_pos = float(np.linalg.norm(goal.translation - M.translation))
                e_rot = float(np.linalg.norm(err[3:]))
                score = e_pos / tol_m + e_rot / tol_rad
                if score < best_score:
                    best_score, best_err = score, (e_pos, e_rot)
                if e_pos <= tol_m and e_rot <= tol_rad:
                    return q
                A = pin.Jlog6(dM.inverse()) @ J
                # Levenberg-Marquardt-style: damp far from the goal, Gauss-Newton near it
                mu = lam2 * min(1.0, float(err @ err))
                # null-space pull towards the seed while far (the damped projector leaks)
                z = nullspace_gain * (q_rest - q) if score > 100.0 else np.zeros_like(q)
                dq = _bounded_dls_step(A, err, z, mu, lo - q, hi - q)
                m = float(np.max(np.abs(dq)))
                if m > max_step_rad:
                    dq *= max_step_rad / m
                q = np.clip(q + dq, lo, hi)
                history.append(score)
                if len(history) > 40 and score > 0.95 * history[-30]:
                    break  # stalled (limits or out of reach): try another seed
        raise UnreachablePoseError(
            f"IK for frame '{model.frames[fid].name}' did not converge: residual "
            f"{best_err[0] * 1e3:.2f} mm / {np.rad2deg(best_err[1]):.2f} deg "
            f"(tolerance {tol_m * 1e3:.2f} mm / {np.rad2deg(tol_rad):.2f} deg) "
            f"for target {_fmt_pose(target)}"
        )


def _bounded_dls_step(A: NDArray, err: NDArray, z: NDArray, mu: float, lo: NDArray,
                      hi: NDArray) -> NDArray:
    """``dq = z + Aᵀ (A Aᵀ + μ I)⁻¹ (err − A z)`` with the joints whose step would leave
    ``[lo, hi]`` held at that bound and the rest solved again without them (the other
    joints take their share; a plain clamp of the step leaves the error of the clamped
    joints to later iterations, which then creep). As the controller's tick
    (:func:`explore.haptic._kernels.dls_iteration`)."""
    n = A.shape[1]
    free = np.ones(n, dtype=bool)
    dq = np.zeros(n)
    rhs = err.copy()
    for _ in range(n):
        Af = A[:, free]
        AAt = Af @ Af.T
        AAt[np.diag_indices(AAt.shape[0])] += mu
        dq[free] = z[free] + Af.T @ np.linalg.solve(AAt, rhs - Af @ z[free])
        out = free & ((dq < lo) | (dq > hi))
        if not out.any():
            break
        dq[out] = np.clip(dq[out], lo[out], hi[out])
        rhs -= A[:, out] @ dq[out]
        free &= ~out
        if not free.any():
            break
    return dq


@dataclass
class _JointMove:
    """State of a :meth:`CartesianController.set_joint_target` move: the path
    ``start + s · delta``, ``s`` in [0, 1] at speed ``sd`` (1/s) within ``vmax``/``amax``,
    and the two smoothing stages ``f1``/``sm`` of the commanded joints."""

    start: NDArray
    delta: NDArray
    vmax: float
    amax: float
    f1: NDArray
    sm: NDArray
    s: float = 0.0
    sd: float = 0.0
    stopping: bool = False
    done: bool = False
    pending: Callable[[], None] | None = None   # a pose target or twist asked while moving


class _Param:
    """A controller tunable kept in ``CartesianController._params`` (read by the compiled
    tick, so always stored as a float64; ``as_int`` reads it back as an int)."""

    def __init__(self, index: int, as_int: bool = False) -> None:
        self.index, self.as_int = index, as_int

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, obj: "CartesianController | None", owner: type | None = None):  # noqa: ANN204
        if obj is None:
            return self
        v = float(obj._params[self.index])
        return int(v) if self.as_int else v

    def __set__(self, obj: "CartesianController", value: float) -> None:
        obj._params[self.index] = max(1, int(value)) if self.as_int else float(value)


class CartesianController:
    """Moves the tool frame of ``robot`` towards a target pose or along a twist.

    A *commanded* pose moves towards the target with a speed- and acceleration-limited
    profile (translation and rotation separately, each as a vector); the final target may
    jump, the commanded pose and its velocity do not. The arm tracks the commanded pose
    smoothed by two first-order stages of ``smoothing_time_s`` (a critically damped filter,
    no overshoot, a lag of ``2 · smoothing_time_s`` times the speed): the profile's
    acceleration steps, which would be joint-torque steps, reach the arm as ramps.

    Every change of what the arm is told — a new target in mid-motion, a twist set point,
    :meth:`hold`, :meth:`reset`, :meth:`set_mode`, :meth:`set_posture` — bends the
    commanded motion at the acceleration limits: a step in the commanded joint velocity is
    a step in joint torque (the position servo stops or starts the arm within one physics
    step), enough to trip an arm with real effort limits.

    - ``mode="position"``: differential IK (DLS, ``ik_iterations`` steps) from the last
      *commanded* joint positions — not the measured ones, so a position-controlled arm's
      tracking error does not feed back into the command and nothing drifts or sags —
      then ``robot.command_joint_positions(q, dq)``. The measured state is read only by
      :meth:`reset`.
    - ``mode="impedance"``: ``tau = J^T K e + N^T k_n (q_posture - q) - D (dq - J^+ v_cmd)
      + g(q)`` (+ a spring pushing a joint back out of ``joint_limit_margin_rad`` inside its
      limits) with ``e`` the measured-to-commanded pose error (world axes, ``[p; rotvec]``),
      ``N`` the null-space projector and ``D`` chosen every tick for a constant damping
      ratio on every mode of the linearised loop (so the light last link and the heavy
      shoulder are both damped without a per-arm tuning), then
      ``robot.command_joint_torques``. Gravity comes from the model: a wrong pad mass or a
      model/arm mismatch shows up as a static offset ``K^-1 * wrench``.

    Call :meth:`update` once per control tick (it never steps the robot). After commanding
    the arm by other means, call :meth:`reset` to re-synchronise with the measured state.
    A new null-space posture is approached at ``posture_rate_rad_s`` per joint.

    Joint limits: the commanded joints stay ``joint_limit_margin_rad`` inside the limits (a
    joint commanded onto its limit stop is pushed into it with the servo's full effort), and
    the commanded joint speed within ``joint_speed_fraction`` of the velocity limits (the
    servo's tracking overshoots a command at the limit itself, which the safety monitor
    trips on). A joint that starts inside the margin is not pushed out of it in one tick:
    it may stay, or move away from its limit. A joint that reaches its range is held there
    and the other joints take over its share of the motion (position mode). The commanded
    joint velocity changes by at most ``joint_accel_limit_rad_s2 · dt`` per tick (``None``:
    no limit), and by no more than asks each joint for ``joint_torque_share`` of its effort
    limit, gravity's torque included (``M(q) q'' + g(q)``, the inertia refreshed every
    :data:`DYNAMICS_REFRESH_TICKS` ticks; ``None``: no such limit): a velocity step is a
    torque step of the servo, and near a singularity, a joint limit or a new target the IK
    asks for exactly such steps; the commanded pose is
    then caught up over the next ticks, each IK step correcting at most ``ik_error_ticks``
    ticks of motion at the speed limits (0: the whole error at once). Near a singularity
    (the Jacobian's smallest singular value below ``singular_value_threshold``, estimated
    every tick) the IK's damping grows to ``singular_damping`` (singularity-robust
    inverse): the joints do not whip round to make a motion the arm can hardly make;
    :attr:`singular_value` reads the estimate.

    Gains (impedance mode): ``stiffness`` = (N/m for translation, N·m/rad for rotation),
    ``damping_ratio`` (1 = critical), ``nullspace_stiffness`` in N·m/rad. The fastest mode
    ``sqrt(K / I)`` must stay well below the control rate: with the iiwa's last link
    (``I ≈ 1e-3 kg·m²``) 50 N·m/rad gives 220 rad/s at 1 kHz.
    """

    max_linear_speed_m_s = _Param(_k.PAR_VMAX_LIN)
    max_linear_accel_m_s2 = _Param(_k.PAR_AMAX_LIN)
    max_angular_speed_rad_s = _Param(_k.PAR_VMAX_ANG)
    max_angular_accel_rad_s2 = _Param(_k.PAR_AMAX_ANG)
    posture_gain = _Param(_k.PAR_POSTURE_GAIN)
    ik_step_tol_rad = _Param(_k.PAR_STEP_TOL)
    ik_iterations = _Param(_k.PAR_N_ITER, as_int=True)

    def __init__(
        self,
        robot: Robot,
        model: ArmModel | None = None,
        mode: Literal["position", "impedance"] = "position",
        max_linear_speed_m_s: float = 0.1,
        max_angular_speed_rad_s: float = 0.5,
        max_linear_accel_m_s2: float = 1.0,
        max_angular_accel_rad_s2: float = 5.0,
        stiffness: tuple[float, float] = (1000.0, 50.0),
        damping_ratio: float = 1.0,
        nullspace_stiffness: float = 2.0,
        posture: NDArray | None = None,
        posture_gain: float = 1.0,
        ik_damping: float = 1e-3,
        ik_iterations: int = 2,
        ik_step_tol_rad: float = 1e-3,
        posture_rate_rad_s: float = 0.25,
        smoothing_time_s: float = 0.005,
        joint_limit_margin_rad: float = JOINT_LIMIT_MARGIN_RAD,
        joint_speed_fraction: float = 0.9,
        joint_accel_limit_rad_s2: float | None = 30.0,
        joint_torque_share: float | None = 0.6,
        ik_error_ticks: float = 2.0,
        singular_value_threshold: float = 0.06,
        singular_damping: float = 0.04,
    ) -> None:
        if mode not in ("position", "impedance"):
            raise ValueError(f"mode must be 'position' or 'impedance', got {mode!r}")
        for name, v in (("max_linear_speed_m_s", max_linear_speed_m_s),
                        ("max_angular_speed_rad_s", max_angular_speed_rad_s),
                        ("max_linear_accel_m_s2", max_linear_accel_m_s2),
                        ("max_angular_accel_rad_s2", max_angular_accel_rad_s2)):
            if not v > 0:
                raise ValueError(f"{name} must be positive, got {v}")
        self.robot = robot
        self.model = model if model is not None else ArmModel.from_robot(robot)
        if self.model.n_joints != robot.n_joints:
            raise ConfigError(
                f"model has {self.model.n_joints} joints, robot has {robot.n_joints}"
            )
        self.model.set_gravity(robot.gravity)
        self.mode: str = mode
        self._params = np.zeros(_k.N_PARAMS)  # the tunables the kernels read (see _Param)
        self.max_linear_speed_m_s = max_linear_speed_m_s
        self.max_angular_speed_rad_s = max_angular_speed_rad_s
        self.max_linear_accel_m_s2 = max_linear_accel_m_s2
        self.max_angular_accel_rad_s2 = max_angular_accel_rad_s2
        self.K = np.repeat(np.asarray(stiffness, dtype=float), 3)
        self.damping_ratio = float(damping_ratio)
        self.nullspace_stiffness = float(nullspace_stiffness)
        self.posture_gain = posture_gain
        self.ik_iterations = ik_iterations
        self.ik_step_tol_rad = ik_step_tol_rad
        self._lam2 = float(ik_damping) ** 2
        self._params[_k.PAR_LAM2] = self._lam2
        if not ik_error_ticks >= 0:
            raise ValueError(f"ik_error_ticks must be >= 0, got {ik_error_ticks}")
        self._params[_k.PAR_ERR_TICKS] = float(ik_error_ticks)
        if not (singular_value_threshold >= 0 and singular_damping >= 0):
            raise ValueError("singular_value_threshold and singular_damping must be >= 0, got "
                             f"{singular_value_threshold}, {singular_damping}")
        self.singular_value_threshold = float(singular_value_threshold)
        self._params[_k.PAR_SING_EPS] = float(singular_value_threshold)
        self._params[_k.PAR_SING_LAM2] = float(singular_damping) ** 2
        if not smoothing_time_s >= 0:
            raise ValueError(f"smoothing_time_s must be >= 0, got {smoothing_time_s}")
        self.smoothing_time_s = float(smoothing_time_s)
        self._params[_k.PAR_SMOOTH] = (1.0 - math.exp(-float(robot.dt_s) / smoothing_time_s)
                                       if smoothing_time_s > 0 else 1.0)
        self._lam2I = self._lam2 * np.eye(6)
        # The tick's state lives in three arrays that the compiled kernels update in place
        # (layout in explore.haptic._kernels); the attributes below are views into them.
        n = self.model.n_joints
        self._cart = cart = np.zeros((_k.N_CART, 3))
        self._joints = joints = np.zeros((_k.N_JOINT_ROWS, n))
        self._arrived = cart[_k.ARRIVED, :2]  # commanded pose at the target: (linear, angular)
        self._p_cmd, self._R_cmd = cart[_k.P_CMD], cart[_k.R_CMD:_k.R_CMD + 3]
        self._p_tgt, self._R_tgt = cart[_k.P_TGT], cart[_k.R_TGT:_k.R_TGT + 3]
        self._p_f1, self._R_f1 = cart[_k.P_F1], cart[_k.R_F1:_k.R_F1 + 3]
        self._p_sm, self._R_sm = cart[_k.P_SM], cart[_k.R_SM:_k.R_SM + 3]  # what the arm tracks
        self._vel = cart[_k.VEL_LIN:_k.VEL_ANG + 1].reshape(6)  # commanded twist, world axes, [v; ω]
        self._e = cart[_k.ERR_LIN:_k.ERR_ANG + 1].reshape(6)  # last IK step's pose error
        self._q_cmd, self._dq_cmd = joints[_k.Q_CMD], joints[_k.DQ_CMD]
        self._lower, self._upper = joints[_k.LOWER], joints[_k.UPPER]
        self._posture = joints[_k.POSTURE]
        self._posture_goal = self._posture.copy()  # set_posture's; _posture moves to it
        self._posture_step = float(posture_rate_rad_s) * float(robot.dt_s)
        self._posture_moving = False
        limits = robot.joint_limits
        if not 0.0 < joint_speed_fraction <= 1.0:
            raise ValueError(f"joint_speed_fraction must be in (0, 1], got {joint_speed_fraction}")
        lower = np.maximum(limits.lower, self.model.lower)
        upper = np.minimum(limits.upper, self.model.upper)
        self._lower[:], self._upper[:] = _inner_limits(lower, upper, joint_limit_margin_rad)
        vel = np.asarray(limits.velocity, dtype=float) * float(joint_speed_fraction)
        self._vel_limit = np.where(vel > 0, vel, np.inf)
        joints[_k.INV_VEL_STEP] = 1.0 / (self._vel_limit * float(robot.dt_s))
        self._inv_vel_step = joints[_k.INV_VEL_STEP]
        if joint_accel_limit_rad_s2 is not None and not joint_accel_limit_rad_s2 > 0:
            raise ValueError(f"joint_accel_limit_rad_s2 must be positive or None, got {joint_accel_limit_rad_s2}")
        self.joint_accel_limit_rad_s2 = joint_accel_limit_rad_s2
        joints[_k.ACC_STEP] = (np.inf if joint_accel_limit_rad_s2 is None
                               else float(joint_accel_limit_rad_s2) * float(robot.dt_s) ** 2)
        self._effort = np.where(limits.effort > 0, limits.effort, np.inf)
        if joint_torque_share is not None and not 0.0 < joint_torque_share <= 1.0:
            raise ValueError(f"joint_torque_share must be in (0, 1] or None, got {joint_torque_share}")
        self.joint_torque_share = joint_torque_share
        # M(q) and each joint's torque budget for its commanded acceleration (the kernels'
        # ``dyn``); inf budgets until the first refresh, and always without a share
        self._dyn = np.zeros((n + 1, n))
        self._dyn[n] = np.inf
        self._dyn_countdown = 0
        self._fid = self.model.tool_frame_id
        # the kinematic chain to the tool, taken from the Pinocchio model once, for the
        # compiled position tick (the impedance tick calls Pinocchio)
        self._kin, self._kin_idx = _kinematic_chain(self.model, self._fid)
        self._has_posture = posture is not None
        if posture is not None:
            self._posture[:] = np.asarray(posture, dtype=float)
            self._posture_goal[:] = self._posture
        self._twist: tuple[NDArray, NDArray, str] | None = None
        self._jmove: _JointMove | None = None
        self._posture_goal_saved: NDArray | None = None  # set_mode's, for the way back
        self._posture_brake: tuple[float, float] | None = None  # brake_posture's (gain, step)
        self.reset()
        self._warm_up()

    # -- state ---------------------------------------------------------------------------
    def reset(self) -> None:
        """Synchronise with the measured arm state and stop there.

        The commanded pose and joints become the measured ones, with the measured velocity
        (the tool's twist clipped to the speed limits): an arm that moves is braked at the
        acceleration limits (:meth:`hold`), not stopped within one tick.
        """
        self._jmove = None
        self._dyn_countdown = 0  # the inertia and budgets at the new state on the next tick
        self._release_posture()
        js = self.robot.joint_state()
        q = self.model.clamp(np.asarray(js.q, dtype=float))
        dq = np.asarray(js.dq, dtype=float)
        self._q_cmd[:] = q
        self._dq_cmd[:] = dq
        if not self._has_posture:
            self._posture[:] = q
            self._posture_goal[:] = q
            self._has_posture = True
        J, M = _jacobian_and_placement(self.model.model, self.model.data, q, self._fid, _LWA)
        vel = J @ dq  # the measured twist, within the controller's speed limits
        for part, vmax in ((vel[:3], self.max_linear_speed_m_s), (vel[3:], self.max_angular_speed_rad_s)):
            n = math.sqrt(float(part @ part))
            if n > vmax:
                part *= vmax / n
        self._vel[:] = vel
        # the smoothing stages as in a steady motion at that twist: the arm's pose is the
        # smoothed one, each stage leads the next by tau · twist
        tau = self.smoothing_time_s
        self._p_sm[:] = M.translation
        self._R_sm[:] = M.rotation
        self._p_f1[:] = M.translation + tau * vel[:3]
        self._R_f1[:] = pin.exp3(tau * vel[3:]) @ M.rotation
        self._p_cmd[:] = M.translation + 2.0 * tau * vel[:3]
        self._R_cmd[:] = pin.exp3(2.0 * tau * vel[3:]) @ M.rotation
        self._twist = None
        self.hold()

    def set_mode(self, mode: Literal["position", "impedance"]) -> None:
        """Switch between position and impedance control, bumplessly.

        The controller re-synchronises with the measured state (:meth:`reset`). Into
        impedance mode the commanded pose is then offset by ``K⁻¹`` times the wrench that
        the joint torques measured now hold against (beyond gravity), so the spring takes
        over the load the position servo carried (a press keeps its force) instead of
        dropping it in one tick; into position mode the servo holds the measured pose,
        which carries the same load.
        """
        if mode not in ("position", "impedance"):
            raise ValueError(f"mode must be 'position' or 'impedance', got {mode!r}")
        if mode != self.mode:
            self.mode = mode
            self.reset()
            if mode == "impedance":
                # the null space held where the servo held it: a pull towards another posture
                # is a null-space motion the Cartesian twist does not carry, which the servo,
                # handed the arm back, would stop within one tick (a joint-torque step: 1.3
                # N m, 11 % of the Panda's wrist effort, at 0.01 rad/s)
                self._posture_goal_saved = self._posture_goal.copy()
                q = self._q_cmd
                self._posture[:] = q
                self._posture_goal[:] = q
                self._posture_moving = False
                self._offset_for_measured_load()
            elif self._posture_goal_saved is not None:
                # back to the posture the servo pulled to, from where the arm is, at the rate
                self._posture[:] = self._q_cmd
                self.set_posture(self._posture_goal_saved)
                self._posture_goal_saved = None

    def _offset_for_measured_load(self) -> None:
        """Offset the commanded (and smoothed) pose so that ``J^T K e`` is the measured
        joint torque beyond gravity (least squares, the IK's damping)."""
        js = self.robot.joint_state()
        q = np.asarray(js.q, dtype=float)
        model, data = self.model.model, self.model.data
        J, M = _jacobian_and_placement(model, data, q, self._fid, _LWA)
        tau_load = np.asarray(js.tau, dtype=float) - pin.computeGeneralizedGravity(model, data, q)
        wrench = np.linalg.solve(J @ J.T + self._lam2I, J @ tau_load)  # J^T w = tau_load
        e = wrench / self.K
        for p_row, R_row in ((self._p_cmd, self._R_cmd), (self._p_f1, self._R_f1),
                             (self._p_sm, self._R_sm)):
            p_row[:] = M.translation + e[:3]
            R_row[:] = pin.exp3(e[3:]) @ M.rotation
        self.hold()

    def brake_posture(self, time_s: float = POSTURE_BRAKE_S) -> None:
        """Ramp the null-space pull towards the posture down to nothing over ``time_s``
        (position mode), so that an arm whose pose is held comes to rest.

        :meth:`hold` stops the tool; the pull towards the posture goes on moving the joints
        in the null space (0.07 rad/s on the Panda with the pad held still), and a joint-space
        move started from the commanded joints then stops that motion within one tick (44 N m
        on the Panda's joint 1, its wrist at its 12 N m effort). The pull comes back with the
        next :meth:`set_joint_target` (which ends on a posture of its own), :meth:`reset` or
        :meth:`set_mode`.
        """
        if self._posture_brake is None:
            gain = float(self.posture_gain)
            self._posture_brake = (gain, gain * float(self.robot.dt_s) / max(float(time_s), float(self.robot.dt_s)))

    def _release_posture(self) -> None:
        if self._posture_brake is not None:
            self.posture_gain = self._posture_brake[0]
            self._posture_brake = None

    def set_posture(self, q: NDArray) -> None:
        """Null-space posture the arm is pulled towards (default: q at construction).

        The posture the controller pulls to moves to ``q`` at ``posture_rate_rad_s`` per
        joint: a jump of it would be a jump of the pull's joint velocity (position mode) or
        torque (impedance mode).
        """
        self._posture_goal[:] = np.asarray(q, dtype=float)
        self._posture_moving = bool(np.any(self._posture_goal != self._posture))
        self._has_posture = True

    def _move_posture(self) -> None:
        d = self._posture_goal - self._posture
        np.clip(d, -self._posture_step, self._posture_step, out=d)
        self._posture += d
        self._posture_moving = bool(np.any(self._posture_goal != self._posture))

    def set_target_pose(self, pose: Pose) -> None:
        """Move (speed-limited) to ``pose`` of the tool frame in the world (after a joint
        move under way has braked to rest: its null-space motion cannot be continued)."""
        if self._jmove is not None:
            self._jmove.stopping = True
            self._jmove.pending = lambda: self.set_target_pose(pose)
            return
        self._p_tgt[:] = pose.position
        # quaternion → matrix in Eigen (~1 µs) instead of pose.R through scipy (~12 µs);
        # Pose keeps its quaternion normalised, equal to pose.R to ~1e-16
        self._R_tgt[:] = pin.Quaternion(pose.quat_xyzw).toRotationMatrix()
        self._twist = None
        self._arrived[:] = False

    def set_twist(self, linear: NDArray | Sequence[float], angular: NDArray | Sequence[float] = (0.0, 0.0, 0.0),
                  frame: Literal["world", "tool"] = "world") -> None:
        """Velocity mode: move the tool at ``linear`` (m/s) and ``angular`` (rad/s).

        ``frame="tool"`` reads both vectors in the tool axes (re-evaluated every tick, so the
        direction turns with the tool); the angular velocity is about the tool origin.
        Speeds are clipped to the controller's limits; the change of speed is
        acceleration-limited.
        """
        if frame not in ("world", "tool"):
            raise ValueError(f"frame must be 'world' or 'tool', got {frame!r}")
        if self._jmove is not None:  # after the joint move has braked to rest
            self._jmove.stopping = True
            self._jmove.pending = lambda: self.set_twist(linear, angular, frame)
            return
        v = np.asarray(linear, dtype=float).reshape(3).copy()
        w = np.asarray(angular, dtype=float).reshape(3).copy()
        nv, nw = np.linalg.norm(v), np.linalg.norm(w)
        if nv > self.max_linear_speed_m_s:
            v *= self.max_linear_speed_m_s / nv
        if nw > self.max_angular_speed_rad_s:
            w *= self.max_angular_speed_rad_s / nw
        self._twist = (v, w, frame)
        self._cart[_k.TWIST_LIN] = v
        self._cart[_k.TWIST_ANG] = w
        self._arrived[:] = False

    def hold(self) -> None:
        """Stop as soon as the acceleration limits allow, and hold there.

        The target becomes the pose where the commanded pose comes to rest braking along
        its twist at the limits (``v |v| / 2a`` ahead; 0.2 mm from 2 cm/s at 1 m/s²): the
        commanded joint velocity goes down at a bounded rate, where an immediate stop would
        ask the position servo for the deceleration of one physics step. At rest, the
        commanded pose is held as it is.
        """
        if self._jmove is not None:  # brake along the joint path, then hold there
            self._jmove.stopping = True
            self._jmove.pending = None
            return
        v, w = self._vel[:3], self._vel[3:]
        a_lin, a_ang = self.max_linear_accel_m_s2, self.max_angular_accel_rad_s2
        dt = float(self.robot.dt_s)
        sv, sw = math.sqrt(float(v @ v)), math.sqrt(float(w @ w))
        self._twist = None
        if sv <= a_lin * dt and sw <= a_ang * dt:  # stops within one tick's acceleration
            self._p_tgt[:] = self._p_cmd
            self._R_tgt[:] = self._R_cmd
            self._vel[:] = 0.0
            self._arrived[:] = True
            return
        self._p_tgt[:] = self._p_cmd + v * (sv / (2.0 * a_lin))
        self._R_tgt[:] = pin.exp3(w * (sw / (2.0 * a_ang))) @ self._R_cmd
        self._arrived[:] = False

    def stop(self) -> None:
        """Emergency stop: the commanded motion ends at once where the arm is tracking now.

        Unlike :meth:`hold` nothing brakes: the commanded pose, its smoothing stages and the
        target all become the smoothed pose the arm follows, with zero velocity, so the
        position servo stops the arm within one physics step — a joint-torque transient,
        the price of stopping short. For a safety trip (``skills.runtime.Runtime`` calls it
        when the monitor trips: at 90 % of the force limit the remaining 10 % must not be
        used up by a braking distance), never for a hand-over between primitives.
        """
        self._dq_cmd[:] = 0.0  # no acceleration limit carries the motion on
        if self._jmove is not None:
            self._jmove = None
            self._sync_cartesian()
        for p_row, R_row in ((self._p_cmd, self._R_cmd), (self._p_f1, self._R_f1),
                             (self._p_tgt, self._R_tgt)):
            p_row[:] = self._p_sm
            R_row[:] = self._R_sm
        self._twist = None
        self._vel[:] = 0.0
        self._arrived[:] = True

    @property
    def singular_value(self) -> float:
        """The estimate of the tool Jacobian's smallest singular value at the last IK step
        (position mode; one step of inverse iteration per IK step, warm-started: it follows
        the arm's motion within a few ticks)."""
        return math.sqrt(float(self._cart[_k.SIGMA2, 0]))

    @property
    def target_pose(self) -> Pose:
        return se3_to_pose(pin.SE3(self._R_tgt, self._p_tgt))

    @property
    def commanded_pose(self) -> Pose:
        if self._jmove is not None:  # where the commanded joints put the tool
            return se3_to_pose(self.model.placement(self._q_cmd))
        return se3_to_pose(pin.SE3(self._R_cmd, self._p_cmd))

    @property
    def commanded_q(self) -> NDArray:
        return self._q_cmd.copy()

    @property
    def commanded_twist(self) -> NDArray:
        """Commanded tool twist ``[v; ω]`` in world axes."""
        return self._vel.copy()

    def ik_residual(self) -> tuple[float, float]:
        """(m, rad) the last differential-IK step started from (position mode).

        Stays near zero while the arm can follow; grows when the commanded pose runs into a
        joint limit, a singularity or out of reach (then :meth:`at_target` never comes).
        """
        e = self._e
        return math.sqrt(float(e[:3] @ e[:3])), math.sqrt(float(e[3:] @ e[3:]))

    def error(self) -> tuple[float, float]:
        """(m, rad) from the measured tool pose to the final target."""
        return self.robot.tool_pose().distance_to(self.target_pose)

    def at_target(self, tol_m: float = 5e-4, tol_rad: float = float(np.deg2rad(0.5))) -> bool:
        """The commanded pose has arrived and the measured tool pose is within tolerance."""
        if self._twist is not None or self._jmove is not None or not self._arrived.all():
            return False
        e_m, e_rad = self.error()
        return e_m <= tol_m and e_rad <= tol_rad

    # -- joint-space moves ---------------------------------------------------------------
    def set_joint_target(self, q: NDArray | Sequence[float], speed_rad_s: float = 0.5,
                         accel_rad_s2: float = 1.0) -> None:
        """Move the joints to ``q`` along the straight line in joint space (position mode).

        A free-space transit, where the tool's straight line is the wrong path: it may pass
        the base column, a singularity or a joint limit, and turn the last joint by a full
        turn; the joint line goes where the IK solution was checked. The path parameter
        follows a speed- and acceleration-limited profile (every joint arrives at the same
        time; the fastest at ``speed_rad_s``, within the joints' velocity limits, at most
        ``accel_rad_s2``), smoothed like the Cartesian motion. The move starts from the
        commanded joints: call it with the arm at rest (after :meth:`hold` has stopped it).
        :meth:`hold` brakes along the path, :meth:`stop` ends the move at once, a new pose
        target or twist brakes it along the path and starts from rest there. Done when :attr:`joint_move_active` is false;
        then the commanded and target pose are the tool pose at ``q``, and the null-space
        posture is the configuration reached (not pulled back to the one before).
        """
        if self.mode != "position":
            raise ConfigError("set_joint_target needs position mode (the impedance controller "
                              "follows a Cartesian pose)")
        goal = np.asarray(q, dtype=float).reshape(-1)
        if goal.shape[0] != self.model.n_joints:
            raise ValueError(f"q has {goal.shape[0]} entries, the arm has {self.model.n_joints} joints")
        if not (speed_rad_s > 0 and accel_rad_s2 > 0):
            raise ValueError(f"speed and acceleration must be positive, got {speed_rad_s}, {accel_rad_s2}")
        if np.any(goal < self._lower - 1e-9) or np.any(goal > self._upper + 1e-9):
            k = int(np.argmax(np.maximum(self._lower - goal, goal - self._upper)))
            raise UnreachablePoseError(
                f"joint target {k} at {goal[k]:.3f} rad is outside [{self._lower[k]:.3f}, "
                f"{self._upper[k]:.3f}] (the limits less the controller's margin)")
        self._release_posture()  # the move ends on its own posture: the configuration reached
        start = self._q_cmd.copy()
        d = goal - start
        span = float(np.max(np.abs(d)))
        self._twist = None
        self._e[:] = 0.0
        if span < 1e-9:
            self._jmove = None
            self._sync_cartesian(goal)
            return
        # the path speed (1/s) at which the fastest joint moves at speed_rad_s, and no joint
        # beyond its velocity limit
        vmax = min(speed_rad_s / span, float(np.min(self._vel_limit / np.maximum(np.abs(d), 1e-12))))
        self._jmove = _JointMove(start=start, delta=d, vmax=vmax, amax=accel_rad_s2 / span,
                                 f1=start.copy(), sm=start.copy())
        self._arrived[:] = False
        goal_pose = self.model.placement(goal)
        self._p_tgt[:] = goal_pose.translation
        self._R_tgt[:] = goal_pose.rotation

    @property
    def joint_move_active(self) -> bool:
        """A :meth:`set_joint_target` move is under way (braking included)."""
        return self._jmove is not None

    def _update_joint_move(self) -> None:
        jm = self._jmove
        assert jm is not None
        dt = float(self.robot.dt_s)
        if not jm.done:
            if jm.stopping:
                sd = max(0.0, jm.sd - jm.amax * dt)
            else:
                rest = max(0.0, 1.0 - jm.s)
                sd = min(jm.sd + jm.amax * dt, jm.vmax, math.sqrt(2.0 * jm.amax * rest))
            jm.s = min(1.0, jm.s + sd * dt)
            jm.sd = sd
            if jm.s >= 1.0 - 1e-12 or (jm.stopping and sd == 0.0):
                jm.done = True
                jm.sd = 0.0
        raw = jm.start + jm.s * jm.delta
        a = float(self._params[_k.PAR_SMOOTH])
        jm.f1 += a * (raw - jm.f1)
        q = jm.sm + a * (jm.f1 - jm.sm)
        self._dq_cmd[:] = (q - self._q_cmd) / dt
        self._q_cmd[:] = q
        jm.sm = q
        self.robot.command_joint_positions(self._q_cmd.copy(), self._dq_cmd.copy())
        if jm.done and float(np.max(np.abs(q - raw))) < 1e-7:
            self._jmove = None
            self._q_cmd[:] = raw
            self._dq_cmd[:] = 0.0
            self._sync_cartesian(raw)
            if jm.pending is not None:
                jm.pending()

    def _adopt_posture(self) -> None:
        """After a joint move the null-space posture is the configuration it went to: a pull
        back to the old one would start at ``posture_gain`` times the whole move at once."""
        self._posture[:] = self._q_cmd
        self._posture_goal[:] = self._q_cmd
        self._posture_moving = False
        self._has_posture = True

    def _sync_cartesian(self, q: NDArray | None = None) -> None:
        """The commanded pose, its smoothing stages and the target become the tool pose at
        ``q`` (default: the commanded joints), at rest."""
        M = self.model.placement(self._q_cmd if q is None else q)
        self._adopt_posture()
        for p_row, R_row in ((self._p_cmd, self._R_cmd), (self._p_f1, self._R_f1),
                             (self._p_sm, self._R_sm), (self._p_tgt, self._R_tgt)):
            p_row[:] = M.translation
            R_row[:] = M.rotation
        self._vel[:] = 0.0
        self._arrived[:] = True

    # -- the control tick ----------------------------------------------------------------
    # The arithmetic of a tick runs in compiled kernels (explore.haptic._kernels: readable
    # Python that doubles as the reference, NUMBA_DISABLE_JIT=1 runs it as such). A
    # position-mode tick is one kernel call (commanded-pose step, then per IK iteration the
    # tool placement and Jacobian, pose error, DLS step and clamp; the speed limit) and the
    # command.

    def _pose_mode(self) -> int:
        twist = self._twist
        if twist is None:
            return _k.MODE_TARGET
        return _k.MODE_TWIST_TOOL if twist[2] == "tool" else _k.MODE_TWIST_WORLD

    def update(self) -> None:
        """One control tick: advance the commanded pose and send one command."""
        if self._jmove is not None:
            self._update_joint_move()
            return
        mode = _k.MODE_TARGET if self._twist is None else self._pose_mode()
        if self._posture_moving:
            self._move_posture()
        if self._posture_brake is not None and self.posture_gain > 0.0:
            self.posture_gain = max(0.0, float(self.posture_gain) - self._posture_brake[1])
        if self.mode == "position":
            self._refresh_dynamics()
            _k.position_tick(self._cart, self._joints, self._dyn, self._kin, self._kin_idx,
                             self._params, mode, float(self.robot.dt_s))
            # fresh arrays to the robot: it may keep them, and the buffers change next tick
            self.robot.command_joint_positions(self._q_cmd.copy(), self._dq_cmd.copy())
        else:
            _k.advance(self._cart, self._params, mode, float(self.robot.dt_s))
            self._update_impedance()

    def _refresh_dynamics(self) -> None:
        """Every :data:`DYNAMICS_REFRESH_TICKS` ticks: the joint-space inertia at the
        commanded joints and each joint's budget for the torque of its commanded
        acceleration, ``joint_torque_share`` of its effort less what gravity takes there (at
        least :data:`ACCEL_TORQUE_FLOOR` of it). The position servo makes a commanded
        acceleration in one step, so ``M(q) q''`` is torque the drive must give: on the
        Panda's shoulder (``M ≈ 3 kg m²``, 87 N·m) the 30 rad/s² joint-acceleration limit
        alone allows its whole effort."""
        if self.joint_torque_share is None:
            return
        self._dyn_countdown -= 1
        if self._dyn_countdown > 0:
            return
        self._dyn_countdown = DYNAMICS_REFRESH_TICKS
        q = self._q_cmd
        n = q.size
        self._dyn[:n] = self.model.mass_matrix(q)
        g = np.abs(self.model.gravity_torques(q))
        share = float(self.joint_torque_share)
        self._dyn[n] = np.maximum(ACCEL_TORQUE_FLOOR * self._effort, share * self._effort - g)

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) the kernels for this controller's array
        types now, on copies of the state, so that no tick pays for it."""
        global _warm
        if _warm:
            return
        for mode in (_k.MODE_TARGET, _k.MODE_TWIST_WORLD):
            cart, joints = self._cart.copy(), self._joints.copy()
            _k.position_tick(cart, joints, self._dyn.copy(), self._kin, self._kin_idx, self._params,
                             mode, 1e-3)
            _k.advance(cart, self._params, mode, 1e-3)
        _warm = True

    def _update_impedance(self) -> None:
        model, data, fid = self.model.model, self.model.data, self._fid
        js = self.robot.joint_state()
        q = np.asarray(js.q, dtype=float)
        dq = np.asarray(js.dq, dtype=float)
        J, M = _jacobian_and_placement(model, data, q, fid, _LWA)
        R = M.rotation
        e = self._e
        e[:3] = self._p_sm - M.translation
        e[3:] = R @ pin.log3(R.T @ self._R_sm)
        A = J @ J.T
        A += self._lam2I
        Jpinv = np.linalg.solve(A, J).T  # (n, 6) damped pseudo-inverse
        N = np.eye(q.size) - Jpinv @ J  # null-space projector
        kn = self.nullspace_stiffness
        tau = J.T @ (self.K * e) + N.T @ (kn * (self._posture - q))
        # Damping with a constant damping ratio on every mode of the linearised closed loop
        # M x'' + D x' + Kq x = 0, Kq = J^T K J + kn N^T N: with M = L L^T and
        # L^-1 Kq L^-T = V diag(w^2) V^T, D = 2 zeta L V diag(w) V^T L^T.
        Mq = pin.crba(model, data, q)
        Mq = np.triu(Mq) + np.triu(Mq, 1).T
        Kq = (J.T * self.K) @ J + kn * (N.T @ N)
        L = np.linalg.cholesky(Mq)
        Li = np.linalg.inv(L)
        w2, V = np.linalg.eigh(Li @ Kq @ Li.T)
        LV = L @ V
        Dq = (LV * (2.0 * self.damping_ratio * np.sqrt(np.maximum(w2, 0.0)))) @ LV.T
        dq_ref = Jpinv @ self._vel  # follow the commanded pose's velocity
        tau -= Dq @ (dq - dq_ref)
        tau += pin.computeGeneralizedGravity(model, data, q)
        # the joint limits: a torque controller knows no limit stop, and a joint pressed
        # into its stop carries a torque nothing in the model explains (the Panda's panda_joint2
        # held 15 N m there after a touch); within the margin a spring pushes the joint back,
        # half its effort at the limit itself (at most LIMIT_SPRING_OMEGA_DT on the joint's
        # inertia: a light wrist joint gets a softer spring), damped critically
        lo, hi = self._lower, self._upper
        into = np.where(q < lo, lo - q, np.where(q > hi, hi - q, 0.0))
        if into.any():
            k = np.where(np.isfinite(self._effort), LIMIT_SPRING_FRACTION * self._effort, 100.0) / JOINT_LIMIT_MARGIN_RAD
            m_jj = np.diag(Mq)
            k = np.minimum(k, (LIMIT_SPRING_OMEGA_DT / float(self.robot.dt_s)) ** 2 * m_jj)
            d = 2.0 * np.sqrt(k * m_jj)
            tau += np.where(into != 0.0, k * into - d * dq, 0.0)
        np.clip(tau, -self._effort, self._effort, out=tau)
        self._q_cmd[:] = q
        self.robot.command_joint_torques(tau)


def move_to(
    robot: Robot,
    controller: CartesianController,
    target: Pose,
    timeout_s: float = 10.0,
    tol_m: float = 5e-4,
    tol_rad: float = float(np.deg2rad(0.5)),
) -> bool:
    """Blocking convenience for tests and benchmarks: step until at ``target`` or timeout."""
    controller.set_target_pose(target)
    t_end = robot.time_s() + timeout_s
    while robot.time_s() < t_end:
        controller.update()
        robot.step()
        if controller.at_target(tol_m, tol_rad):
            return True
    return False
