"""A minimal PyBullet test stand for a tactile pad (no arm).

The stand is one generated URDF on a fixed base::

    rig_base --(prismatic "lift", world z)--> carriage
             --(revolute "tilt", about world x = the pad's long axis)--> tilt_link
             --(fixed "ft_joint", z = +t/2, roll = pi)--> ft_plate  (the F/T sensor)
             --(foam springs, sim.foam: normal + rocking, at the sensing surface)--> pad
               (box l_x × l_y × t; its collision face contact_recess_m behind the surface)
             --(fixed "pad_surface_joint", z = +t/2)--> pad_surface

The pad faces down (its outward normal +z_pad is world −z at zero tilt; x_pad = world x,
y_pad = −world y). The tilt axis runs along the pad's long side (x) through the centre of
the pad's contact surface, so tilting leaves the surface centre where it is and lowers the
long edge at ``y_pad = +l_y/2`` (world −y side; the short half-width l_y/2 is the lever):
for a positive tilt α the outward normal is ``(0, sin α, −cos α)`` in the world. The lift
joint is the pad surface centre's height above ``rig_base`` (at ``base_height_m``).

Below the pad the rig can place a flat box (top at world z = 0) and/or a static sphere.
Every rig link is in collision group :data:`ROBOT_GROUP` with mask :data:`WORLD_GROUP`;
objects are in :data:`WORLD_GROUP` and collide with both groups, and the tactile rays use
``collisionFilterMask = WORLD_GROUP`` so they never hit the rig (``docs/conventions.md``).

Pressing uses an admittance loop on the lift joint: every step the lift moves at
``v = gain · (F̃_n − F_target)`` (clamped; a position target integrated from v), where
``F̃_n`` is the F/T normal contact force low-passed over ~10 steps. With the defaults 8 N settles to 1 % in ≈ 0.1 s
(flat or on a sphere: the foam spring is the compliance either way) of sim time at 1 kHz.

The F/T reading is minus the total external wrench on the pad including gravity, in pad
axes (``../shared/notes/platform.md``): the contact wrench is
``F_c = -w[:3] - m_pad · R^T g``; the normal force is the push into the pad, ``-F_c[2]``.
"""
from __future__ import annotations

import math
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np
import pybullet as p
from numpy.typing import NDArray

from explore.specs import TactileSensorSpec
from explore.types import TactileFrame
from sim.foam import EXTRA_MASS_KG, FOAM_JOINTS, FoamSpring, backing_collisions, foam_chain, plate_link
from sim.tactile_array import TactileArray
from sim.world import ROBOT_GROUP, WORLD_GROUP, WORLD_MASK

__all__ = ["WORLD_GROUP", "ROBOT_GROUP", "TestingRig", "PressResult", "rig_urdf"]

_GRAVITY = (0.0, 0.0, -9.81)


def _box_inertia(m: float, lx: float, ly: float, lz: float) -> tuple[float, float, float]:
    return (m * (ly * ly + lz * lz) / 12.0, m * (lx * lx + lz * lz) / 12.0, m * (lx * lx + ly * ly) / 12.0)


def _link(name: str, mass: float, inertia: tuple[float, float, float],
          box: tuple[float, float, float] | None = None, collision: str = "") -> str:
    ixx, iyy, izz = inertia
    geo = ""
    if box is not None:
        size = " ".join(f"{v:.9g}" for v in box)
        geo = f'    <visual><geometry><box size="{size}"/></geometry></visual>\n'
    geo += collision
    return (f'  <link name="{name}">\n'
            f'    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass:.9g}"/>'
            f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/></inertial>\n'
            f'{geo}  </link>\n')


def rig_urdf(spec: TactileSensorSpec, pad_thickness_m: float, pad_mass_kg: float) -> str:
    """URDF text of the stand (see the module docstring for the layout)."""
    lx, ly = spec.pad_size_m
    t = pad_thickness_m
    return (
        '<?xml version="1.0"?>\n<robot name="tactile_rig">\n'
        + _link("rig_base", 0.0, (0.0, 0.0, 0.0))
        + _link("carriage", 0.1, (1e-4, 1e-4, 1e-4))
        + _link("tilt_link", 0.05, (1e-5, 1e-5, 1e-5))
        + f"  {ET.tostring(plate_link(), encoding='unicode')}\n"
        + "".join(f"  {ET.tostring(el, encoding='unicode')}\n"
                  for pair in foam_chain(spec, t / 2, "pad") for el in pair if el is not None)
        + _link("pad", pad_mass_kg, _box_inertia(pad_mass_kg, lx, ly, t), (lx, ly, t),
                "".join(f"    {ET.tostring(c, encoding='unicode')}\n" for c in backing_collisions(spec, t)))
        + _link("pad_surface", 1e-6, (1e-12, 1e-12, 1e-12))
        + '  <joint name="lift" type="prismatic"><parent link="rig_base"/><child link="carriage"/>'
          '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
          '<limit lower="-1" upper="1" effort="1000" velocity="1"/></joint>\n'
        + '  <joint name="tilt" type="revolute"><parent link="carriage"/><child link="tilt_link"/>'
          '<origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>'
          '<limit lower="-1.5" upper="1.5" effort="1000" velocity="10"/></joint>\n'
        + f'  <joint name="ft_joint" type="fixed"><parent link="tilt_link"/><child link="ft_plate"/>'
          f'<origin xyz="0 0 {t / 2:.9g}" rpy="{math.pi:.12g} 0 0"/></joint>\n'
        + f'  <joint name="pad_surface_joint" type="fixed"><parent link="pad"/><child link="pad_surface"/>'
          f'<origin xyz="0 0 {t / 2:.9g}" rpy="0 0 0"/></joint>\n'
        + "</robot>\n"
    )


@dataclass(frozen=True)
class PressResult:
    """Outcome of :meth:`TestingRig.press`."""

    target_n: float
    normal_force_n: float  # F/T normal contact force at the end
    settle_time_s: float  # first time after which |F_n − target| stayed within tol (nan if never)
    elapsed_s: float
    tilt_rad: float


class TestingRig:
    """A pad on a lift + tilt stand above a flat box and/or a sphere (one PyBullet client).

    ``TestingRig(spec)`` loads the stand with the pad sized for ``spec``; call
    :meth:`add_floor` / :meth:`add_sphere`, then :meth:`press`. ``tactile`` is the
    :class:`sim.tactile_array.TactileArray` on the pad (built from a child of the rig's
    generator), or ``None`` with ``with_tactile=False``.
    """

    __test__ = False  # not a pytest test class

    def __init__(
        self,
        spec: TactileSensorSpec | None = None,
        *,
        pad_thickness_m: float = 0.012,
        pad_mass_kg: float = 0.05,
        base_height_m: float = 0.1,
        dt_s: float = 1.0 / 1000.0,
        seed: int = 0,
        rng: np.random.Generator | None = None,
        lateral_friction: float = 0.5,
        with_tactile: bool = True,
        subsamples: int = 1,
    ) -> None:
        self.spec = spec if spec is not None else TactileSensorSpec()
        self.pad_thickness_m = float(pad_thickness_m)
        self.pad_mass_kg = float(pad_mass_kg)
        self.base_height_m = float(base_height_m)
        self.dt_s = float(dt_s)
        self.lateral_friction = float(lateral_friction)
        self._rng = rng if rng is not None else np.random.default_rng(seed)
        self.client = p.connect(p.DIRECT)
        self._closed = False
        self._tmp = tempfile.TemporaryDirectory(prefix="tactile_rig_")
        try:
            cid = self.client
            p.setGravity(*_GRAVITY, physicsClientId=cid)
            p.setTimeStep(self.dt_s, physicsClientId=cid)
            urdf = Path(self._tmp.name) / "rig.urdf"
            urdf.write_text(rig_urdf(self.spec, self.pad_thickness_m, self.pad_mass_kg))
            self.urdf_path = urdf
            self.body = p.loadURDF(str(urdf), basePosition=(0.0, 0.0, self.base_height_m),
                                   useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                                   physicsClientId=cid)
            names = {p.getJointInfo(self.body, j, physicsClientId=cid)[1].decode(): j
                     for j in range(p.getNumJoints(self.body, physicsClientId=cid))}
            self.lift_joint = names["lift"]
            self.tilt_joint = names["tilt"]
            self.ft_joint = names["ft_joint"]
            self.pad_link = names[FOAM_JOINTS[-1][0]]  # a link's index is its parent joint's index
            self.pad_surface_link = names["pad_surface_joint"]
            for link in range(-1, len(names)):
                p.setCollisionFilterGroupMask(self.body, link, ROBOT_GROUP, WORLD_GROUP, physicsClientId=cid)
                p.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0,
                                 jointDamping=0.0, physicsClientId=cid)
            p.changeDynamics(self.body, self.pad_link, lateralFriction=self.lateral_friction,
                             physicsClientId=cid)
            p.enableJointForceTorqueSensor(self.body, self.ft_joint, True, physicsClientId=cid)
            self._load_mass_kg = self.pad_mass_kg + 1e-6 + EXTRA_MASS_KG  # all behind ft_joint
            self.foam = FoamSpring(cid, self.body, [names[n] for n, _, _ in FOAM_JOINTS], self.spec)
            self.objects: list[int] = []
            self._floor_top_z: float | None = None
            self._floor_body: int | None = None
            self.time_s = 0.0
            self.tilt_rad = 0.0
            self.filter_beta = 0.1
            self._f_filtered = 0.0
            self.tactile = (
                TactileArray(cid, self.body, self.pad_link, self.spec, self.pad_thickness_m,
                             self._rng.spawn(1)[0], ray_mask=WORLD_GROUP, subsamples=subsamples)
                if with_tactile else None
            )
            self._lift_target = 0.0
            self.set_tilt(0.0)
            self._command_velocity(0.0)
        except Exception:
            self.close()
            raise

    # --- lifecycle ---------------------------------------------------------------------

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            try:
                p.disconnect(physicsClientId=self.client)
            finally:
                self._tmp.cleanup()

    def __enter__(self) -> "TestingRig":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- scene -------------------------------------------------------------------------

    def _add_object(self, shape: int, position: Sequence[float]) -> int:
        cid = self.client
        body = p.createMultiBody(0.0, shape, basePosition=position, physicsClientId=cid)
        p.setCollisionFilterGroupMask(body, -1, WORLD_GROUP, WORLD_MASK, physicsClientId=cid)
        p.changeDynamics(body, -1, lateralFriction=self.lateral_friction, physicsClientId=cid)
        self.objects.append(body)
        return body

    def add_floor(self, half_extent_m: float = 0.2) -> int:
        """A static flat box with its top face at world z = 0."""
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=(half_extent_m, half_extent_m, 0.02),
                                       physicsClientId=self.client)
        self._floor_top_z = 0.0
        self._floor_body = self._add_object(shape, (0.0, 0.0, -0.02))
        return self._floor_body

    def add_sphere(self, radius_m: float = 0.02, surface_point_m: tuple[float, float] = (0.0, 0.0),
                   gap_m: float = 0.002) -> int:
        """A static sphere touching-to-be the pad surface point ``surface_point_m`` (pad x, y).

        It is placed on the pad normal through that point at the current tilt, ``gap_m``
        below the surface; the lift then presses straight down (world −z), which slides the
        contact by ``depth · tan(tilt)`` along pad y (≈ 0.6 mm at 10°, 8 N).
        """
        shape = p.createCollisionShape(p.GEOM_SPHERE, radius=radius_m, physicsClientId=self.client)
        pos, R = self.pad_surface_pose()
        point = pos + R @ np.array([surface_point_m[0], surface_point_m[1], 0.0])
        centre = point + (radius_m + gap_m) * R[:, 2]
        body = self._add_object(shape, tuple(float(v) for v in centre))
        return body

    def remove_object(self, body: int) -> None:
        """Take an object added with :meth:`add_floor` or :meth:`add_sphere` out of the scene."""
        if body not in self.objects:
            raise ValueError(f"body {body} is not an object of this rig")
        p.removeBody(body, physicsClientId=self.client)
        self.objects.remove(body)
        if self._floor_body == body:
            self._floor_top_z = None
            self._floor_body = None

    # --- state -------------------------------------------------------------------------

    def set_tilt(self, tilt_rad: float) -> None:
        """Set and hold the tilt about the pad's long (x) axis."""
        self.tilt_rad = float(tilt_rad)
        p.resetJointState(self.body, self.tilt_joint, self.tilt_rad, 0.0, physicsClientId=self.client)
        p.setJointMotorControl2(self.body, self.tilt_joint, p.POSITION_CONTROL, targetPosition=self.tilt_rad,
                                targetVelocity=0.0, positionGain=1.0, velocityGain=1.0, force=1000.0,
                                physicsClientId=self.client)

    def set_height(self, surface_centre_z_m: float) -> None:
        """Put the pad surface centre at world height ``z`` (teleport, zero velocity)."""
        q = surface_centre_z_m - self.base_height_m
        p.resetJointState(self.body, self.lift_joint, q, 0.0, physicsClientId=self.client)
        self.foam.reset()
        self._lift_target = q
        self._command_velocity(0.0)

    def lowest_surface_z(self) -> float:
        """World height of the lowest point of the pad's contact face."""
        pos, R = self.pad_surface_pose()
        lx, ly = self.spec.pad_size_m
        corners = np.array([[sx * lx / 2, sy * ly / 2, 0.0] for sx in (-1, 1) for sy in (-1, 1)])
        return float((pos + corners @ R.T)[:, 2].min())

    def pad_surface_pose(self) -> tuple[NDArray, NDArray]:
        """(position (3,), rotation (3, 3)) of the pad surface frame in the world."""
        st = p.getLinkState(self.body, self.pad_surface_link, computeForwardKinematics=True,
                            physicsClientId=self.client)
        R = np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
        return np.array(st[4]), R

    def pad_rotation(self) -> NDArray:
        st = p.getLinkState(self.body, self.pad_link, computeForwardKinematics=True, physicsClientId=self.client)
        return np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)

    def in_contact(self) -> bool:
        """Whether the pad touches any object now (geometric query, valid after a teleport)."""
        return any(
            p.getClosestPoints(self.body, obj, 0.0, linkIndexA=self.pad_link, physicsClientId=self.client)
            for obj in self.objects
        )

    def raw_wrench(self) -> NDArray:
        """The joint F/T reading at ``ft_joint`` (pad axes, about the pad centre)."""
        return np.array(p.getJointState(self.body, self.ft_joint, physicsClientId=self.client)[2])

    def contact_wrench(self) -> NDArray:
        """Contact wrench on the pad in pad axes: ``F_c = -w[:3] - m R^T g``, ``M_c = -w[3:]``."""
        w = self.raw_wrench()
        R = self.pad_rotation()
        f = -w[:3] - self._load_mass_kg * (R.T @ np.array(_GRAVITY))
        return np.concatenate([f, -w[3:]])

    def normal_force_n(self) -> float:
        """The push of the contact into the pad along its normal (positive when pressing)."""
        return float(-self.contact_wrench()[2])

    # --- motion ------------------------------------------------------------------------

    def _command_velocity(self, v: float, max_force_n: float = 200.0) -> None:
        """Move the lift at ``v`` (m/s, + = up) by integrating a position target.

        A position target (PyBullet POSITION_CONTROL with a feed-forward velocity) rather than
        VELOCITY_CONTROL: the bare velocity motor was seen to stall at half the force against
        a cylinder (a box-cylinder manifold of 3 one-sided points) while this one does not.
        """
        self._lift_target += v * self.dt_s
        p.setJointMotorControl2(self.body, self.lift_joint, p.POSITION_CONTROL, targetPosition=self._lift_target,
                                targetVelocity=v, positionGain=0.2, velocityGain=1.0, force=max_force_n,
                                physicsClientId=self.client)

    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.foam.apply()
            p.stepSimulation(physicsClientId=self.client)
            self.time_s += self.dt_s

    def approach(self, clearance_m: float = 0.001) -> None:
        """Teleport the pad so its lowest face point is ``clearance_m`` above the floor top.

        With a sphere (and no floor) the pad is left where it is (the sphere was placed
        ``gap_m`` below it).
        """
        if self._floor_top_z is not None:
            pos, _ = self.pad_surface_pose()
            drop = self.lowest_surface_z() - (self._floor_top_z + clearance_m)
            self.set_height(float(pos[2]) - drop)

    def _admittance_step(self, force_n: float, gain_m_per_ns: float, max_speed_m_s: float) -> float:
        """One control step: filter the F/T normal force, command the lift, step; returns F_n."""
        self._f_filtered += self.filter_beta * (self.normal_force_n() - self._f_filtered)
        v = float(np.clip(gain_m_per_ns * (self._f_filtered - force_n), -max_speed_m_s, max_speed_m_s))
        self._command_velocity(v)
        self.step()
        return self.normal_force_n()

    def press(
        self,
        force_n: float,
        tilt_rad: float | None = None,
        *,
        max_time_s: float = 1.0,
        tol: float = 0.01,
        hold_s: float = 0.1,
        gain_m_per_ns: float = 6e-3,
        max_speed_m_s: float = 0.05,
        approach: bool = True,
    ) -> PressResult:
        """Press to ``force_n`` (F/T normal force) at ``tilt_rad`` with the admittance loop.

        The lift moves at ``gain · (F̃_n − force_n)`` where ``F̃_n`` is the
        F/T normal force through a first-order filter (``filter_beta`` per step; unfiltered
        the loop rings on a flat 4-corner contact because the contact damping makes the
        reading follow the commanded velocity). Out of contact and with ``approach``, first
        teleports the pad to 1 mm above the floor (:meth:`approach`). Runs until the force
        has stayed within ``tol`` (relative) for ``hold_s``, or for ``max_time_s``.
        """
        if tilt_rad is not None and tilt_rad != self.tilt_rad:
            self.set_tilt(tilt_rad)
        if self.in_contact():
            self._f_filtered = self.normal_force_n()
        else:
            if approach:
                self.approach()
            self._f_filtered = 0.0  # the F/T reading is stale until the next step
        t0 = self.time_s
        settled_at = math.nan
        n_max = int(round(max_time_s / self.dt_s))
        n_hold = max(1, int(round(hold_s / self.dt_s)))
        inside = 0
        for _ in range(n_max):
            f = self._admittance_step(force_n, gain_m_per_ns, max_speed_m_s)
            if abs(f - force_n) <= tol * abs(force_n):
                inside += 1
                if inside == 1:
                    settled_at = self.time_s - t0
                if inside >= n_hold:
                    break
            else:
                inside = 0
                settled_at = math.nan
        return PressResult(force_n, f, settled_at, self.time_s - t0, self.tilt_rad)

    def hold(self, force_n: float, duration_s: float, gain_m_per_ns: float = 6e-3,
             max_speed_m_s: float = 0.05) -> float:
        """Keep the admittance loop running for ``duration_s``; returns the last F_n."""
        f = self.normal_force_n()
        for _ in range(int(round(duration_s / self.dt_s))):
            f = self._admittance_step(force_n, gain_m_per_ns, max_speed_m_s)
        return f

    def retract(self, height_m: float = 0.02) -> None:
        """Lift the pad clear (teleport) and stop the lift."""
        pos, _ = self.pad_surface_pose()
        self.set_height(float(pos[2]) + height_m)

    def sample(self) -> TactileFrame:
        """A tactile frame now (requires ``with_tactile``)."""
        if self.tactile is None:
            raise RuntimeError("this rig was built with with_tactile=False")
        return self.tactile.sample(self.time_s)
