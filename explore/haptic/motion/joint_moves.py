"""Joint-space moves of the :class:`~explore.haptic.motion.controller.CartesianController`
(:meth:`~_JointMoves.set_joint_target`): a free-space transit along the straight line in joint
space, its speed- and acceleration-limited path parameter, smoothed like the Cartesian
motion, and the hand-back to the Cartesian motion at its end."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from explore.errors import ConfigError, UnreachablePoseError
from explore.haptic import _kernels as _k
from explore.haptic.motion.state import _ControllerState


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


class _JointMoves(_ControllerState):
    """The joint-space moves of :class:`~explore.haptic.motion.controller.CartesianController`
    (a base class of it: the state it reads and writes is the controller's)."""

    # the rest of the controller's state read and written here (the shared part:
    # _ControllerState; set in CartesianController.__init__, declared for the type checker only)
    mode: str
    _params: NDArray
    _dq_cmd: NDArray
    _vel_limit: NDArray
    _posture_goal: NDArray
    _posture_moving: bool
    _has_posture: bool
    _arrived: NDArray
    _p_tgt: NDArray
    _R_tgt: NDArray
    _twist: tuple[NDArray, NDArray, str] | None
    _jmove: _JointMove | None

    if TYPE_CHECKING:
        def _release_posture(self) -> None: ...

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
