"""Pinocchio (explore.haptic.motion.ArmModel) against PyBullet: FK, Jacobian, and the
Cartesian position controller on a position-controlled PyBullet arm."""
from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np
import pybullet as p
import pybullet_data
import pytest
from scipy.spatial.transform import Rotation

from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.robot import JointLimits, Robot
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.testing import padded_urdf
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

DATA = Path(pybullet_data.getDataPath())
IIWA = DATA / "kuka_iiwa" / "model.urdf"
PANDA = DATA / "franka_panda" / "panda.urdf"
HOME = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])


@pytest.fixture(scope="module")
def padded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, PadGeometry]:
    return padded_urdf("iiwa")


@pytest.fixture
def client() -> Iterator[int]:
    cid = p.connect(p.DIRECT)
    yield cid
    p.disconnect(cid)


def _load(cid: int, urdf: Path) -> tuple[int, list[tuple]]:
    body = p.loadURDF(str(urdf), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                      physicsClientId=cid)
    info = [p.getJointInfo(body, j, physicsClientId=cid) for j in range(p.getNumJoints(body, physicsClientId=cid))]
    return body, info


def _urdf(name: str, padded: tuple[Path, PadGeometry]) -> Path:
    return {"iiwa": IIWA, "panda": PANDA, "iiwa+pad": padded[0]}[name]


@pytest.mark.parametrize("arm", ["iiwa", "panda", "iiwa+pad"])
def test_fk_and_jacobian_agree_with_pybullet(client: int, arm: str, padded) -> None:
    urdf = _urdf(arm, padded)
    body, info = _load(client, urdf)
    links = {i[12].decode(): i[0] for i in info}
    movable = [i[0] for i in info if i[2] != p.JOINT_FIXED]
    pb_names = [info[j][1].decode() for j in movable]
    model = ArmModel(urdf, next(iter(links)))
    assert sorted(model.joint_names) == sorted(pb_names)
    # map by name: pin index -> pybullet joint index / dof column
    to_pb = [movable[pb_names.index(n)] for n in model.joint_names]
    col = [pb_names.index(n) for n in model.joint_names]
    assert model.joint_names == tuple(pb_names)  # serial arms: the orders coincide
    rng = np.random.default_rng(7)
    worst_p = worst_r = worst_j = 0.0
    for _ in range(50):
        q = rng.uniform(model.lower, model.upper)
        for j, qi in zip(to_pb, q, strict=False):
            p.resetJointState(body, j, float(qi), 0.0, physicsClientId=client)
        q_pb = np.zeros(len(movable))
        q_pb[col] = q
        for name, li in links.items():
            s = p.getLinkState(body, li, computeForwardKinematics=True, physicsClientId=client)
            T = model.fk(q, name)
            dp_, dr = T.distance_to(Pose(np.asarray(s[4]), np.asarray(s[5])))
            worst_p, worst_r = max(worst_p, dp_), max(worst_r, dr)
            # Jacobian at the URDF link origin. Measured with pybullet 3.2.7: calculateJacobian's
            # localPosition is in the URDF link frame (not the CoM frame as the docs say), even
            # for links whose CoM is offset (iiwa link 4: 7 cm): zero is the link origin.
            lin, ang = p.calculateJacobian(body, li, [0.0, 0.0, 0.0], q_pb.tolist(),
                                           [0.0] * len(movable), [0.0] * len(movable),
                                           physicsClientId=client)
            J_pb = np.vstack([np.asarray(lin), np.asarray(ang)])[:, col]
            J = model.jacobian(q, name)
            worst_j = max(worst_j, float(np.max(np.abs(J - J_pb))))
            # and at a point r off the origin (link axes): v = v_o + ω × (R r)
            r = np.array([0.01, -0.02, 0.03])
            lin, _ = p.calculateJacobian(body, li, r.tolist(), q_pb.tolist(), [0.0] * len(movable),
                                         [0.0] * len(movable), physicsClientId=client)
            Rr = T.R @ r
            skew = np.array([[0.0, -Rr[2], Rr[1]], [Rr[2], 0.0, -Rr[0]], [-Rr[1], Rr[0], 0.0]])
            J_r = J[:3] - skew @ J[3:]
            worst_j = max(worst_j, float(np.max(np.abs(J_r - np.asarray(lin)[:, col]))))
    print(f"{arm}: worst FK {worst_p:.1e} m / {worst_r:.1e} rad, Jacobian {worst_j:.1e}")
    assert worst_p < 1e-6 and worst_r < 2e-6
    assert worst_j < 1e-6


def test_mass_matrix_and_gravity_agree_with_pybullet(client: int, padded) -> None:
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    body, info = _load(client, padded[0])
    movable = [i[0] for i in info if i[2] != p.JOINT_FIXED]
    model = ArmModel(padded[0], "pad_surface")
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(model.lower, model.upper)
        M_pb = np.asarray(p.calculateMassMatrix(body, q.tolist(), physicsClientId=client))
        g_pb = np.asarray(p.calculateInverseDynamics(body, q.tolist(), [0.0] * 7, [0.0] * 7,
                                                     physicsClientId=client))
        np.testing.assert_allclose(model.mass_matrix(q), M_pb, atol=1e-5)
        np.testing.assert_allclose(model.gravity_torques(q), g_pb, atol=1e-4)
    assert len(movable) == 7


class _PositionControlledArm:
    """The least Robot a PyBullet position-controlled arm can be (no sensors)."""

    def __init__(self, cid: int, urdf: Path, tool: str, pad: PadGeometry, q0: np.ndarray,
                 dt_s: float = 1e-3, position_gain: float = 0.3) -> None:
        self.client, self.urdf_path, self.tool_frame, self.pad, self.dt_s = cid, urdf, tool, pad, dt_s
        self.tactile_spec, self.ft_spec = TactileSensorSpec(), ForceTorqueSensorSpec()
        p.setGravity(0, 0, -9.81, physicsClientId=cid)
        p.setTimeStep(dt_s, physicsClientId=cid)
        self.body, info = _load(cid, urdf)
        self._movable = [i[0] for i in info if i[2] != p.JOINT_FIXED]
        self.joint_names = tuple(info[j][1].decode() for j in self._movable)
        self._tool = next(i[0] for i in info if i[12].decode() == tool)
        col = lambda k: np.array([info[j][k] for j in self._movable])  # noqa: E731
        self._limits = JointLimits(col(8), col(9), col(11), col(10))
        self._gain = position_gain
        self._steps = 0
        for j, qi in zip(self._movable, q0, strict=False):
            p.resetJointState(self.body, j, float(qi), 0.0, physicsClientId=cid)
        self.command_joint_positions(q0)

    n_joints = property(lambda self: len(self._movable))
    gravity = property(lambda self: np.array([0.0, 0.0, -9.81]))
    joint_limits = property(lambda self: self._limits)

    def time_s(self) -> float:
        return self._steps * self.dt_s

    def joint_state(self) -> JointState:
        st = p.getJointStates(self.body, self._movable, physicsClientId=self.client)
        return JointState([s[0] for s in st], [s[1] for s in st], [s[3] for s in st], self.time_s())

    def tool_pose(self) -> Pose:
        s = p.getLinkState(self.body, self._tool, computeForwardKinematics=True, physicsClientId=self.client)
        return Pose(np.asarray(s[4]), np.asarray(s[5]))

    def ft_pose(self) -> Pose:
        return self.tool_pose() @ self.pad.surface_in_ft.inverse()

    def raw_wrench(self) -> Wrench:
        return Wrench(np.zeros(3), np.zeros(3), self.time_s())

    def raw_tactile(self) -> TactileFrame:
        return TactileFrame(np.zeros((6, 14), dtype=int), self.time_s(), self.tactile_spec)

    def command_joint_positions(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        n = self.n_joints
        kw = dict(targetPositions=list(map(float, q)), forces=self._limits.effort.tolist(),
                  positionGains=[self._gain] * n, velocityGains=[1.0] * n)
        if dq is not None:
            kw["targetVelocities"] = list(map(float, dq))
        p.setJointMotorControlArray(self.body, self._movable, p.POSITION_CONTROL,
                                    physicsClientId=self.client, **kw)

    def command_joint_torques(self, tau: np.ndarray) -> None:  # pragma: no cover - unused
        raise NotImplementedError

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.client)
            self._steps += 1


@pytest.mark.parametrize("gain", [0.3, 0.05])
def test_position_controller_on_a_pybullet_position_controlled_arm(client: int, padded, gain: float) -> None:
    """Commanded and measured q differ on a real servo; the commanded path must not care."""
    urdf, pad = padded
    robot = _PositionControlledArm(client, urdf, "pad_surface", pad, HOME, position_gain=gain)
    assert isinstance(robot, Robot)
    robot.step(200)
    ctrl = CartesianController(robot)
    start = robot.tool_pose()
    for dp, axis, deg in [((0.1, 0.0, 0.0), "x", 20.0), ((0.0, -0.08, 0.05), "y", -20.0)]:
        rot = start.rotation * Rotation.from_euler(axis, deg, degrees=True)
        target = Pose(start.position + np.asarray(dp), rot.as_quat())
        assert move_to(robot, ctrl, target, timeout_s=4.0, tol_m=5e-4, tol_rad=np.deg2rad(0.5)), ctrl.error()
        for _ in range(300):
            ctrl.update()
            robot.step()
        e_m, e_rad = ctrl.error()
        assert e_m < 1e-4 and e_rad < np.deg2rad(0.05)
