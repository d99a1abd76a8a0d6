"""The :class:`~explore.haptic.motion.controller.CartesianController` state its mixins
(:mod:`~explore.haptic.motion.impedance`, :mod:`~explore.haptic.motion.joint_moves`) read and
write: declared once, for the type checker only (it is set in the controller's ``__init__``)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import NDArray

if TYPE_CHECKING:
    from explore.haptic.motion.arm import ArmModel
    from explore.robot import Robot

__all__ = ["_ControllerState"]


class _ControllerState:
    """Annotations only: the controller's arm, commands, limits and Cartesian filter state."""

    robot: Robot
    model: ArmModel
    _q_cmd: NDArray
    _lower: NDArray
    _upper: NDArray
    _posture: NDArray
    _e: NDArray
    _vel: NDArray
    _p_cmd: NDArray
    _R_cmd: NDArray
    _p_f1: NDArray
    _R_f1: NDArray
    _p_sm: NDArray
    _R_sm: NDArray
