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

Modules, one concept each (every name is re-exported here, so ``from explore.haptic.motion
import X`` works as before): :mod:`~explore.haptic.motion.arm` (:class:`ArmModel`, the pose
conversions, the kinematic chain for the kernels), :mod:`~explore.haptic.motion.controller`
(:class:`CartesianController`, :func:`move_to`), :mod:`~explore.haptic.motion.joint_moves`
(its joint-space moves), :mod:`~explore.haptic.motion.impedance` (its impedance tick). A test
that replaces a name the controller reads (``monkeypatch.setattr``, e.g.
``DYNAMICS_REFRESH_TICKS``) patches the module that reads it
(:mod:`explore.haptic.motion.controller`), not this package.
"""
from __future__ import annotations

from explore.haptic.motion.arm import (
    _JOINT_KINDS,
    _LOCAL,
    _LWA,
    JOINT_LIMIT_MARGIN_RAD,
    ArmModel,
    _bounded_dls_step,
    _fmt_pose,
    _inner_limits,
    _jacobian_and_placement,
    _kinematic_chain,
    pose_to_se3,
    se3_to_pose,
)
from explore.haptic.motion.controller import (
    ACCEL_TORQUE_FLOOR,
    DYNAMICS_REFRESH_TICKS,
    POSTURE_BRAKE_S,
    CartesianController,
    _Param,
    move_to,
)
from explore.haptic.motion.impedance import LIMIT_SPRING_FRACTION, LIMIT_SPRING_OMEGA_DT
from explore.haptic.motion.joint_moves import _JointMove

__all__ = [
    "ArmModel",
    "CartesianController",
    "move_to",
    "pose_to_se3",
    "se3_to_pose",
    # the rest of the names the package has always offered, re-exported from its modules
    "JOINT_LIMIT_MARGIN_RAD",
    "ACCEL_TORQUE_FLOOR",
    "DYNAMICS_REFRESH_TICKS",
    "POSTURE_BRAKE_S",
    "LIMIT_SPRING_FRACTION",
    "LIMIT_SPRING_OMEGA_DT",
    # private names, re-exported so that the old dotted path keeps working for the code and tests that import them
    "_JOINT_KINDS",
    "_LOCAL",
    "_LWA",
    "_bounded_dls_step",
    "_fmt_pose",
    "_inner_limits",
    "_jacobian_and_placement",
    "_kinematic_chain",
    "_Param",
    "_JointMove",
]
