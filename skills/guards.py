"""Checks a skill runs every tick besides the force limit (``skills.engine.RunnerBase``).

:class:`OutsideContactGuard` — the arm touching something *outside the pad*. The wrist F/T
sensor feels only what pushes on the pad; a link, the wrist or the sensor's own housing
pressed against the object is invisible to it, and a primitive that moves until the pad
feels a force goes on pushing with the arm: on a drawn box pose the F/T housing met the
box's face while the pad touched it at 1.7 N, and the iiwa's joint 2 torque rose 25 N·m per
millisecond to its 300 N·m limit (the safety monitor's trip). The joint torques tell: the
torque the arm's own dynamics and the pad's contact wrench explain is the inverse dynamics
``τ = RNEA(q, dq, ddq) − J_padᵀ w_pad`` (Pinocchio; ``w_pad`` the F/T sensor's compensated
contact wrench on the pad, in the world about the pad surface, ``J_pad`` the pad surface
frame's world-aligned Jacobian, ``ddq`` the measured joint velocity's difference quotient).
Where the measured torque departs from it by more than ``fraction`` of a joint's effort
limit for ``hold_s``, something else pushes on the arm: the skill stops with that reason —
a failure the plan can react to, before the effort limit is a safety trip. (A momentum
observer would not need ``ddq``; in simulation the measured velocities are clean.) A robot
that measures no joint torques reports them as NaN (``JointState.tau``): then this guard
never stops anything.
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from explore.haptic.motion import ArmModel
from explore.robot import Robot

__all__ = ["OutsideContactGuard", "OUTSIDE_CONTACT_FRACTION", "OUTSIDE_CONTACT_HOLD_S"]

#: unexplained joint torque, as a fraction of the joint's effort limit, that counts
OUTSIDE_CONTACT_FRACTION = 0.10
#: ... held this long (a single tick can be a contact solver's impulse)
OUTSIDE_CONTACT_HOLD_S = 0.005

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class OutsideContactGuard:
    """Per-tick comparison of the measured joint torques with those the arm's dynamics
    and the pad's contact wrench explain (module doc)."""

    def __init__(self, robot: Robot, model: ArmModel, fraction: float = OUTSIDE_CONTACT_FRACTION,
                 hold_s: float = OUTSIDE_CONTACT_HOLD_S) -> None:
        self.robot, self.model = robot, model
        effort = np.asarray(robot.joint_limits.effort, dtype=float)
        # |r| · scale > 1: above the threshold (a joint without an effort limit never is)
        self._scale = np.divide(1.0, fraction * effort, out=np.zeros_like(effort), where=effort > 0)
        self.fraction = float(fraction)
        self.hold_s = float(hold_s)
        self._fid = model.tool_frame_id
        self._last: tuple[float, np.ndarray] | None = None
        self._since: float | None = None
        #: the largest unexplained torque seen, as a fraction of the effort limit
        self.peak_ratio = 0.0
        #: the unexplained joint torque (N·m) of the last check, ``None`` before the second
        self.last_residual: np.ndarray | None = None

    def reset(self) -> None:
        self._last = None
        self._since = None
        self.last_residual = None

    def outside_wrench_w(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """The wrench on the arm that the last check's unexplained torque is best explained
        by, as one wrench at the pad surface frame (least squares, ``J_padᵀ w = −r``): force
        (world, N) and torque about the pad surface frame's origin (N·m), saying from where
        something outside the pad pushes. ``None`` before the second check."""
        r = self.last_residual
        if r is None:
            return None
        J = pin.computeFrameJacobian(self.model.model, self.model.data, np.asarray(q, dtype=float),
                                     self._fid, _LWA)
        # measured − explained = τ_cmd − (M q̈ + h) = −Jᵀ w for a push w on the arm
        w, *_ = np.linalg.lstsq(J.T, -r, rcond=1e-3)
        return np.asarray(w[:3], dtype=float), np.asarray(w[3:], dtype=float)

    def unexplained(self, contact_force_w: np.ndarray, contact_torque_w: np.ndarray) -> np.ndarray | None:
        """Measured minus explained joint torque (N·m) at this tick; ``None`` on the first."""
        js = self.robot.joint_state()
        t = self.robot.time_s()
        q = np.asarray(js.q, dtype=float)
        dq = np.asarray(js.dq, dtype=float)
        last, self._last = self._last, (t, dq)
        if last is None or not t > last[0]:
            return None
        ddq = (dq - last[1]) / (t - last[0])
        m, d = self.model.model, self.model.data
        tau = pin.rnea(m, d, q, dq, ddq).copy()
        J = pin.computeFrameJacobian(m, d, q, self._fid, _LWA)
        tau -= J.T @ np.concatenate([contact_force_w, contact_torque_w])
        return np.asarray(js.tau, dtype=float) - tau

    def check(self, contact_force_w: np.ndarray, contact_torque_w: np.ndarray) -> str | None:
        """The reason to stop, once the unexplained torque has been above the threshold
        for ``hold_s``; else ``None``."""
        r = self.unexplained(contact_force_w, contact_torque_w)
        self.last_residual = r
        if r is None:
            return None
        ratio = np.abs(r) * self._scale
        k = int(np.argmax(ratio))
        worst = float(ratio[k]) * self.fraction
        if math.isfinite(worst):
            self.peak_ratio = max(self.peak_ratio, worst)
        if not ratio[k] > 1.0:
            self._since = None
            return None
        t = self.robot.time_s()
        self._since = t if self._since is None else self._since
        if t - self._since < self.hold_s:
            return None
        return (f"the arm pushes on something outside the pad: joint {k} torque {r[k]:+.1f} N·m "
                f"({worst:.0%} of its limit) not explained by the F/T sensor's wrench (a link, the "
                "wrist or the sensor housing against the object)")
