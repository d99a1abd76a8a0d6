"""The non-blocking Cartesian controller of the pad: :class:`CartesianController` moves the
tool (pad surface) frame towards a target pose or along a twist. Call
:meth:`CartesianController.update` once per control tick; it sends one command to the
:class:`~explore.robot.Robot` and never steps it. The arithmetic of a position-mode tick
(commanded-pose profile, the tool's kinematics from the Pinocchio model's joint placements,
DLS, limits) is compiled with numba in :mod:`explore.haptic._kernels`; the joint-space moves
are :mod:`explore.haptic.motion.joint_moves`'s, the impedance tick
:mod:`explore.haptic.motion.impedance`'s. :func:`move_to` is the blocking convenience for
tests and benchmarks."""
from __future__ import annotations

import math
from typing import Literal, Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explore.errors import ConfigError
from explore.haptic import _kernels as _k
from explore.haptic.motion.arm import (
    _LWA,
    JOINT_LIMIT_MARGIN_RAD,
    ArmModel,
    _inner_limits,
    _jacobian_and_placement,
    _kinematic_chain,
    se3_to_pose,
)
from explore.haptic.motion.impedance import _Impedance
from explore.haptic.motion.joint_moves import _JointMove, _JointMoves
from explore.robot import Robot
from explore.types import Pose

#: brake_posture: the null-space pull ramped down over this long (s)
POSTURE_BRAKE_S = 0.2
#: position mode: the joint-space inertia and gravity behind the acceleration torque budget
#: are refreshed every this many ticks (they change little in 10 ms of motion)
DYNAMICS_REFRESH_TICKS = 10
#: position mode: a joint's commanded acceleration may always take this share of its effort
#: limit, whatever gravity takes (a move held up near a limit is slow, never stopped)
ACCEL_TORQUE_FLOOR = 0.1

_warm = False  # the kernels have been called once in this process (see _warm_up)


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


class CartesianController(_JointMoves, _Impedance):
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
        """Check every tunable and set up the controller's state for ``robot`` (``model``: its
        kinematic model, by default from the robot).

        Long because it validates each of its many tunables and lays out, once, the state
        arrays the compiled kernels update in place (the attributes are views into them;
        :mod:`explore.haptic._kernels`): one place where the layout is set up."""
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
