"""Impedance mode of the :class:`~explore.haptic.motion.controller.CartesianController`: the
joint torques of a tick (``tau = J^T K e + N^T k_n (q_posture - q) - D (dq - J^+ v_cmd) +
g(q)``, the damping chosen every tick for a constant damping ratio on every mode of the
linearised loop, a spring pushing a joint back out of the margin inside its limits) and the
bumpless switch into it (the commanded pose offset for the load the servo carried)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explore.haptic.motion.arm import _LWA, JOINT_LIMIT_MARGIN_RAD, _jacobian_and_placement
from explore.haptic.motion.state import _ControllerState

#: impedance mode: the limit spring's torque at the joint limit, a fraction of the effort
LIMIT_SPRING_FRACTION = 0.5
#: impedance mode: the limit spring's natural frequency on the joint's own inertia at most
#: this fraction of the control rate (rad per tick): the torque is explicit, computed from
#: the state at the tick's start, and a spring with ``ω·dt`` near 1 (critically damped:
#: ``d·dt/M = 2ω·dt``) drives the joint further than it took it — the iiwa's last joint
#: (``M ≈ 1e-3 kg m²``, 20 N m at the limit over 0.02 rad: ``ω·dt = 1``) was kicked to
#: 6.7 rad/s every few ticks
LIMIT_SPRING_OMEGA_DT = 0.3


class _Impedance(_ControllerState):
    """The impedance tick of :class:`~explore.haptic.motion.controller.CartesianController`
    (a base class of it: the state it reads and writes is the controller's)."""

    # the rest of the controller's state read and written here (the shared part:
    # _ControllerState; set in CartesianController.__init__, declared for the type checker only)
    K: NDArray
    damping_ratio: float
    nullspace_stiffness: float
    _fid: int
    _lam2I: NDArray
    _effort: NDArray

    if TYPE_CHECKING:
        def hold(self) -> None: ...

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
