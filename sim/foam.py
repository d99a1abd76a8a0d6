"""The pad's foam: springs between the F/T sensor and the pad's rigid backing.

The arm-with-pad URDF (:mod:`sim.arm`) and the test rig (:mod:`sim.testing_rig`) mount the
pad on three joints in a chain at the centre of its sensing surface, :data:`FOAM_JOINTS`:
a prismatic one along the outward normal (q < 0: pressed in) and two revolute ones about
the pad's x and y axes (the pad rocking on its foam). Every physics step
:meth:`FoamSpring.apply` sets each joint's force ``-k q - c q̇`` from the joints' state. The
pad's collision shape, its backing, is rigid (PyBullet's default contact): a box, or with
``edge_radius_m`` > 0 a convex hull with rounded edges (:func:`backing_mesh`), whose face lies
``contact_recess_m`` behind the sensing surface that the tactile rays end on, so an object
pressed against the backing shows an imprint up to that deep. The box backing is built of
cells side by side (``backing_cells``, :func:`backing_collisions`): PyBullet keeps at most 4
contact points per pair of shapes, and one box pressed on a triangle mesh sank in between
them and was pushed out into its own spring (``docs/safety.md``). A rigid backing does not give
way to a step: the pad sliding along a bar built of lengthened chord boxes stopped against
a joint between two of them (100 N), which is why bars are mitred segments now
(:func:`sim.objects.mitred_bar_parts`); rounded edges ride over small steps, but change how
the pad meets an edge (the shipped presets keep the box).

Why not PyBullet's soft contact (``contactStiffness`` per contact point) as before: its force
is ``k × depth`` *per manifold point*, and box–box contact reports 4 points for a flat pad
but 1 point in its edge–edge case, which it takes for a pad lying across an object's edge
with a degree or so of yaw and roll. Coming back to 4 points under a pressed pad, the force
stepped by up to 4× in one tick (``docs/safety.md``). With the springs in series with a rigid
contact, the F/T sensor reads the springs' force and moments, which follow the pad's pose
and so are continuous whatever the number of points. The tilt springs give the pad the
rocking a foam has: a level pad on a face carries no moment, and the moment grows with the
tilt, so the F/T sensor locates the centre of pressure.

The joints are not part of the arm's kinematics: :class:`sim.robot.SimRobot` leaves them out
of its joints, and the URDF it gives Pinocchio and the recorder has them fixed.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pybullet as p

from explore.errors import ConfigError
from explore.specs import TactileSensorSpec
from sim.objects import _box_part, write_obj

__all__ = ["FOAM_JOINTS", "FOAM_PLATE_LINK", "FoamSpring", "backing_collisions", "backing_mesh", "foam_chain", "plate_link"]

#: (name, type, axis) of the foam joints, parent to child
FOAM_JOINTS: tuple[tuple[str, str, str], ...] = (
    ("foam_joint", "prismatic", "0 0 1"),
    ("foam_tilt_x_joint", "revolute", "1 0 0"),
    ("foam_tilt_y_joint", "revolute", "0 1 0"),
)
FOAM_PLATE_LINK = "ft_plate"  # the F/T sensor's tool plate the foam sits on
_LINK_MASS_KG = 1e-4  # the plate and the links between the foam joints: frame markers
_MAX_TILT_RAD = 0.3


def foam_chain(spec: TactileSensorSpec, surface_z_m: float, child: str) -> list[tuple[ET.Element, ET.Element | None]]:
    """URDF ``(joint, link)`` elements from :data:`FOAM_PLATE_LINK` to ``child`` (the pad).

    The joints sit at the sensing surface's centre, ``surface_z_m`` along z from the plate
    (which is at the pad box's centre), and the last one puts ``child`` back at the plate's
    origin, so at q = 0 the pad is where a fixed joint would put it. The last tuple's link
    is ``None`` (``child`` is built by the caller).
    """
    travel = spec.foam_thickness_m - spec.contact_recess_m  # bottoms out: the rays' reach
    out = []
    parent = FOAM_PLATE_LINK
    for i, (name, kind, axis) in enumerate(FOAM_JOINTS):
        last = i == len(FOAM_JOINTS) - 1
        link_name = child if last else f"{name[:-6]}_link"
        j = ET.Element("joint", name=name, type=kind)
        z = surface_z_m if i == 0 else (-surface_z_m if last else 0.0)
        ET.SubElement(j, "origin", xyz=f"0 0 {z:.9g}", rpy="0 0 0")
        ET.SubElement(j, "parent", link=parent)
        ET.SubElement(j, "child", link=link_name)
        ET.SubElement(j, "axis", xyz=axis)
        lim = travel if kind == "prismatic" else _MAX_TILT_RAD
        ET.SubElement(j, "limit", lower=f"{-lim:.9g}", upper=f"{lim:.9g}", effort="1000", velocity="10")
        out.append((j, None if last else _marker_link(link_name)))
        parent = link_name
    return out


def _marker_link(name: str) -> ET.Element:
    """A URDF link with a token mass at its origin (PyBullet needs some mass on a link)."""
    link = ET.Element("link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=f"{_LINK_MASS_KG:.9g}")
    ET.SubElement(inertial, "inertia", ixx="1e-9", iyy="1e-9", izz="1e-9", ixy="0", ixz="0", iyz="0")
    return link


def plate_link() -> ET.Element:
    """The URDF link of the F/T sensor's tool plate (massless in practice)."""
    return _marker_link(FOAM_PLATE_LINK)


def backing_collisions(spec: TactileSensorSpec, pad_thickness_m: float) -> list[ET.Element]:
    """The URDF ``<collision>`` elements of the pad's rigid backing in the pad link's frame:
    the pad box less the foam layer in front (``contact_recess_m``); a box split into
    :attr:`~explore.specs.TactileSensorSpec.backing_grid` cells side by side (each cell is its
    own shape, with its own up to 4 contact points: one box pressed on a triangle mesh sank into
    it between its 4), or with ``edge_radius_m`` > 0 the convex hull of :func:`backing_mesh`
    (its edges rounded by the collision margin; one hull: seams would be grooves)."""
    if spec.edge_radius_m > 0.0:
        col = ET.Element("collision")
        ET.SubElement(col, "origin", xyz="0 0 0", rpy="0 0 0")
        ET.SubElement(ET.SubElement(col, "geometry"), "mesh", filename=str(backing_mesh(spec, pad_thickness_m)))
        return [col]
    lx, ly = spec.pad_size_m
    nx, ny = spec.backing_grid
    depth = pad_thickness_m - spec.contact_recess_m
    out = []
    for i in range(nx):
        for k in range(ny):
            col = ET.Element("collision")
            x, y = (i + 0.5) * lx / nx - lx / 2, (k + 0.5) * ly / ny - ly / 2
            ET.SubElement(col, "origin", xyz=f"{x:.9g} {y:.9g} {-spec.contact_recess_m / 2:.9g}", rpy="0 0 0")
            ET.SubElement(ET.SubElement(col, "geometry"), "box", size=f"{lx / nx:.9g} {ly / ny:.9g} {depth:.9g}")
            out.append(col)
    return out


def backing_mesh(spec: TactileSensorSpec, pad_thickness_m: float) -> Path:
    """OBJ file of the pad's rigid backing in the pad link's frame: the pad box less the foam
    layer in front (``contact_recess_m``), shrunk by ``edge_radius_m`` on every side, because
    PyBullet inflates a convex hull by its collision margin (set to ``edge_radius_m``): the
    backing is the box with rounded edges, whose contact normal turns smoothly round an edge
    and which rides over steps smaller than the radius."""
    lx, ly = spec.pad_size_m
    m = spec.edge_radius_m
    depth = pad_thickness_m - spec.contact_recess_m
    half = np.array([lx / 2 - m, ly / 2 - m, depth / 2 - m])
    if np.any(half <= 0.0):
        raise ConfigError(f"sensor '{spec.name}': edge_radius_m {m} is too large for the pad backing "
                          f"{lx * 1e3:.1f} x {ly * 1e3:.1f} x {depth * 1e3:.1f} mm")
    centre = np.array([0.0, 0.0, -spec.contact_recess_m / 2])
    return write_obj([_box_part(centre, np.eye(3), half)], "pad backing (rounded by the collision margin)")


#: mass behind the F/T sensor that is not the pad's (plate + the foam joints' links)
EXTRA_MASS_KG = _LINK_MASS_KG * len(FOAM_JOINTS)


class FoamSpring:
    """Spring-dampers on the foam joints of ``body``; call :meth:`apply` before every step."""

    def __init__(self, client: int, body: int, joints: Sequence[int], spec: TactileSensorSpec) -> None:
        self.client = client
        self.body = body
        self.joints = list(joints)
        kx, ky = spec.foam_tilt_stiffness_nm_per_rad
        cx, cy = spec.foam_tilt_damping_nms_per_rad
        self.k = (spec.foam_stiffness_n_per_m, kx, ky)
        self.c = (spec.foam_damping_n_s_per_m, cx, cy)
        n = len(self.joints)
        # free the joints from PyBullet's default velocity motors (platform notes: torque control)
        p.setJointMotorControlArray(body, self.joints, p.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=client)
        for j in self.joints:
            p.changeDynamics(body, j, jointDamping=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=client)
        if spec.edge_radius_m > 0.0:  # the pad (the last joint's link): its hull inflated to the rounded box
            p.changeDynamics(body, self.joints[-1], collisionMargin=spec.edge_radius_m, physicsClientId=client)

    def reset(self) -> None:
        """Unloaded and at rest (setup only)."""
        for j in self.joints:
            p.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=self.client)

    def set_compression(self, x_m: float) -> None:
        """Teleport the pad ``x_m`` in, level (setup only: a preloaded press of ``k x``)."""
        self.reset()
        p.resetJointState(self.body, self.joints[0], -float(x_m), 0.0, physicsClientId=self.client)

    def compression_m(self) -> float:
        """How far the pad is pushed in (m, > 0 pressed)."""
        return -float(p.getJointState(self.body, self.joints[0], physicsClientId=self.client)[0])

    def apply(self) -> None:
        """Set the joints' forces for the next step from their state."""
        (q0, v0, *_), (q1, v1, *_), (q2, v2, *_) = p.getJointStates(self.body, self.joints, self.client)
        k, c = self.k, self.c
        p.setJointMotorControlArray(self.body, self.joints, p.TORQUE_CONTROL,
                                    forces=[-k[0] * q0 - c[0] * v0, -k[1] * q1 - c[1] * v1, -k[2] * q2 - c[2] * v2],
                                    physicsClientId=self.client)
