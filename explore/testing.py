"""Deterministic fakes that ship with the library, for tests of skills and the haptic layer.

- :class:`KinematicRobot`: a PyBullet-free implementation of the :class:`~explore.robot.Robot`
  protocol for any URDF, through Pinocchio. Position commands are tracked perfectly on the
  next step (optionally limited by the joint velocity limits); torque commands integrate the
  forward dynamics (``pin.aba``, semi-implicit Euler). The F/T sensor reads the pad's weight
  plus an optional scripted external wrench; the tactile matrix reads a scripted callable
  (else zeros), sample-and-hold at the sensor's frame rate. No noise, no contact physics.
- :func:`padded_urdf`: the arm-with-pad URDF of a robot file (built by the simulator's
  URDF generator), for a :class:`KinematicRobot` with the same model as the simulated arm.

Nothing here imports PyBullet; :func:`padded_urdf` uses the simulator's URDF generator.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explore.haptic.motion import ArmModel, se3_to_pose
from explore.robot import JointLimits
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

__all__ = ["KinematicRobot", "padded_urdf", "WrenchScript", "TactileScript"]

#: ``(time_s, tool_pose) -> Wrench``: what the environment applies to the pad, in ``ft`` axes
#: (``frame="ft"``) or world axes (``frame="world"``), about the ``ft`` origin.
WrenchScript = Callable[[float, Pose], Wrench]
#: ``(time_s, tool_pose) -> counts`` of shape ``(rows, cols)``.
TactileScript = Callable[[float, Pose], NDArray]

def _skew(v: NDArray) -> NDArray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class KinematicRobot:
    """A Robot that obeys its commands exactly: for tests, deterministic and fast.

    - ``command_joint_positions(q)``: from the next step on the joints are at ``q`` (clamped
      to the limits); with ``rate_limit=True`` each joint moves at most
      ``velocity_limit * dt_s`` per step. Measured ``dq`` is the finite difference.
    - ``command_joint_torques(tau)``: ``ddq = aba(q, dq, tau + J_ft^T w_ext)``, then
      ``dq += dt ddq; q += dt dq`` (gravity is *not* added, as on the real thing); joints stop
      at their limits.
    - ``raw_wrench()``: the pad's weight as the sensor carries it,
      ``f = m R_world_ft^T g``, ``t = com_in_ft × f``, plus the scripted external wrench and
      the spec's bias, clipped to the sensor range. ``ft`` is ``tool * surface_in_ft^-1``.
    """

    def __init__(
        self,
        urdf_path: str | Path,
        tool_frame: str,
        pad: PadGeometry,
        tactile_spec: TactileSensorSpec | None = None,
        ft_spec: ForceTorqueSensorSpec | None = None,
        q0: NDArray | Sequence[float] | None = None,
        dt_s: float = 0.001,
        gravity: NDArray | Sequence[float] = (0.0, 0.0, -9.81),
        external_wrench: WrenchScript | None = None,
        tactile: TactileScript | None = None,
        rate_limit: bool = False,
        joint_names: Sequence[str] | None = None,
    ) -> None:
        if not dt_s > 0:
            raise ValueError(f"dt_s must be positive, got {dt_s}")
        self.urdf_path = Path(urdf_path)
        self.tool_frame = tool_frame
        self.pad = pad
        self.tactile_spec = tactile_spec if tactile_spec is not None else TactileSensorSpec()
        self.ft_spec = ft_spec if ft_spec is not None else ForceTorqueSensorSpec()
        self.dt_s = float(dt_s)
        self._g = np.asarray(gravity, dtype=float).reshape(3).copy()
        self.arm = ArmModel(self.urdf_path, tool_frame, joint_names, self._g)
        self.joint_names = self.arm.joint_names
        self._limits = JointLimits(self.arm.lower, self.arm.upper, self.arm.velocity_limit,
                                   self.arm.effort_limit)
        n = self.arm.n_joints
        q = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float).reshape(-1)
        if q.shape != (n,):
            raise ValueError(f"q0 has {q.size} entries, the arm has {n} joints {self.joint_names}")
        self._q = self.arm.clamp(q)
        self._dq = np.zeros(n)
        self._tau = self.arm.gravity_torques(self._q)
        self._q_cmd = self._q.copy()
        self._tau_cmd = np.zeros(n)
        self._torque_mode = False
        self._rate_limit = bool(rate_limit)
        self._steps = 0
        self._external = external_wrench
        self._tactile = tactile
        self._ft_in_tool = pad.surface_in_ft.inverse()
        self._cache_step = -1
        self._cache: dict[str, object] = {}
        self._frame_index = 0
        self._frame = self._sample_tactile()

    # -- protocol attributes ---------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    @property
    def gravity(self) -> NDArray:
        return self._g.copy()

    @property
    def joint_limits(self) -> JointLimits:
        return self._limits

    def time_s(self) -> float:
        return self._steps * self.dt_s

    def joint_state(self) -> JointState:
        return JointState(self._q.copy(), self._dq.copy(), self._tau.copy(), self.time_s())

    def _cached(self, key: str, make: Callable[[], object]) -> object:
        if self._cache_step != self._steps:
            self._cache.clear()
            self._cache_step = self._steps
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def tool_pose(self) -> Pose:
        return self._cached("tool", lambda: se3_to_pose(self.arm.placement(self._q)))  # type: ignore[return-value]

    def ft_pose(self) -> Pose:
        return self._cached("ft", lambda: self.tool_pose() @ self._ft_in_tool)  # type: ignore[return-value]

    def _external_ft(self) -> NDArray:
        """Scripted external wrench in ft axes about the ft origin, (6,)."""
        def make() -> NDArray:
            if self._external is None:
                return np.zeros(6)
            w = self._external(self.time_s(), self.tool_pose())
            a = w.as_array()
            if w.frame == "world":
                Rt = self.ft_pose().R.T
                a = np.concatenate([Rt @ a[:3], Rt @ a[3:]])
            elif w.frame != "ft":
                raise ValueError(f"scripted wrench frame must be 'ft' or 'world', got '{w.frame}'")
            return a
        return self._cached("ext", make)  # type: ignore[return-value]

    def raw_wrench(self) -> Wrench:
        R = self.ft_pose().R
        f = self.pad.mass_kg * (R.T @ self._g)
        w = np.concatenate([f, np.cross(self.pad.com_in_ft_m, f)])
        w += self._external_ft() + np.asarray(self.ft_spec.bias, dtype=float)
        rng = self.ft_spec.range
        return Wrench.from_array(np.clip(w, -rng, rng), self.time_s(), "ft")

    def _sample_tactile(self) -> TactileFrame:
        spec = self.tactile_spec
        if self._tactile is None:
            counts = np.zeros((spec.rows, spec.cols), dtype=np.int32)
        else:
            c = np.asarray(self._tactile(self.time_s(), self.tool_pose()), dtype=float)
            counts = np.clip(np.rint(c), 0, spec.max_counts).astype(np.int32)
        return TactileFrame(counts, self.time_s(), spec, self._frame_index)

    def raw_tactile(self) -> TactileFrame:
        return self._frame

    # -- commands ------------------------------------------------------------------------
    def _vector(self, x: NDArray, name: str) -> NDArray:
        a = np.asarray(x, dtype=float).reshape(-1)
        if a.shape != (self.n_joints,):
            raise ValueError(f"{name} has {a.size} entries, the arm has {self.n_joints} joints")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} is not finite: {a}")
        return a

    def command_joint_positions(self, q: NDArray, dq: NDArray | None = None) -> None:
        self._q_cmd = self.arm.clamp(self._vector(q, "q"))
        self._torque_mode = False

    def command_joint_torques(self, tau: NDArray) -> None:
        eff = self._limits.effort
        self._tau_cmd = np.clip(self._vector(tau, "tau"), -eff, eff)
        self._torque_mode = True

    def set_joint_positions(self, q: NDArray) -> None:
        """Teleport (tests only): joints at ``q`` at rest, holding position there."""
        self._q = self.arm.clamp(self._vector(q, "q"))
        self._dq = np.zeros(self.n_joints)
        self._q_cmd = self._q.copy()
        self._torque_mode = False
        self._cache_step = -1

    def _external_joint_torques(self) -> NDArray:
        w = self._external_ft()
        if not np.any(w):
            return np.zeros(self.n_joints)
        ft = self.ft_pose()
        R = ft.R
        J = self.arm.jacobian(self._q)  # tool origin, world axes
        r = ft.position - self.tool_pose().position
        Jv = J[:3] - _skew(r) @ J[3:]  # velocity of the ft origin
        return Jv.T @ (R @ w[:3]) + J[3:].T @ (R @ w[3:])

    def step(self, n: int = 1) -> None:
        model, data = self.arm.model, self.arm.data
        dt = self.dt_s
        for _ in range(int(n)):
            tau_ext = self._external_joint_torques()
            if self._torque_mode:
                ddq = pin.aba(model, data, self._q, self._dq, self._tau_cmd + tau_ext)
                dq = self._dq + dt * ddq
                q = self._q + dt * dq
                lo, hi = self._limits.lower, self._limits.upper
                stop = ((q < lo) & (dq < 0)) | ((q > hi) & (dq > 0))
                dq[stop] = 0.0
                q = np.clip(q, lo, hi)
                self._tau = self._tau_cmd.copy()
            else:
                target = self._q_cmd
                if self._rate_limit:
                    lim = self._limits.velocity * dt
                    target = self._q + np.clip(target - self._q, -lim, lim)
                q = target.copy()
                dq = (q - self._q) / dt
                ddq = (dq - self._dq) / dt
                self._tau = pin.rnea(model, data, q, dq, ddq).copy() - tau_ext
            self._q, self._dq = q, dq
            self._steps += 1
            rate = self.tactile_spec.frame_rate_hz
            k = int(np.floor(self.time_s() * rate + 1e-9))
            if k != self._frame_index:
                self._frame_index = k
                self._frame = self._sample_tactile()


def padded_urdf(robot: str | Path = "iiwa") -> tuple[Path, PadGeometry]:
    """The arm-with-pad URDF the simulator generates for a robot file, and its pad geometry.

    The URDF is built by :func:`sim.arm.build_arm_urdf` (test helpers may use ``sim``), so
    the fake robot and the simulated one share one model of the arm.
    """
    # deferred: PyBullet; the pytest plugin loads this module (via skills.testing) in every test session
    from sim.arm import build_arm_urdf, load_robot_file

    robot_file, folder = load_robot_file(robot)
    arm = build_arm_urdf(robot_file, folder)
    return arm.kinematic_path, arm.pad  # the foam joint fixed: the arm's kinematics only
