"""The arm's kinematics and dynamics from its URDF (Pinocchio): :class:`ArmModel` (forward
kinematics, the ``LOCAL_WORLD_ALIGNED`` Jacobian, gravity torques, the mass matrix, a
damped-least-squares inverse kinematics within the joint limits less
:data:`JOINT_LIMIT_MARGIN_RAD`), the ``Pose``/``pin.SE3`` conversions, and the description of
the kinematic chain the compiled controller tick reads (:mod:`explore.haptic._kernels`)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from explore.errors import ConfigError, UnreachablePoseError, did_you_mean
from explore.haptic import _kernels as _k
from explore.robot import Robot
from explore.types import Pose

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LOCAL = pin.ReferenceFrame.LOCAL

#: commanded joints and IK solutions keep this far (rad) inside the joint limits: a joint
#: commanded onto its limit is held there by the simulator's (or the drive's) limit stop
#: while the position servo pushes into it with its full effort — a one-tick step to the
#: effort limit (an iiwa joint 3 at -120 deg read -300 N·m at a 1.6 N press)
JOINT_LIMIT_MARGIN_RAD = 0.02


def _inner_limits(lower: NDArray, upper: NDArray, margin: float) -> tuple[NDArray, NDArray]:
    """``lower``/``upper`` moved ``margin`` inwards where the range is finite and wider than
    four margins (a narrow range keeps its limits)."""
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi - lo > 4.0 * margin)
    lo[ok] += margin
    hi[ok] -= margin
    return lo, hi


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

