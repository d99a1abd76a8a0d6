"""Robot YAML files and the arm-with-pad URDF generated from them.

A robot file names any URDF with a flange link; the simulator copies the URDF, makes its
mesh paths absolute, removes whatever hangs below the flange (a gripper, say), and appends
the wrist F/T sensor body, the fixed ``ft_joint`` (where PyBullet's joint force-torque
sensor reads), the pad and the massless-in-practice ``pad_surface`` frame link:

``flange --ft_mount_joint--> ft_body --ft_joint--> pad --pad_surface_joint--> pad_surface``

The same generated URDF is what Pinocchio loads, so kinematics and physics agree.
"""
from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Literal

import numpy as np
import pybullet_data
from pydantic import Field, field_validator, model_validator
from scipy.spatial.transform import Rotation

from explore.config import ShippedFiles, StrictModel, load_model
from explore.errors import ConfigError, SimulationError, did_you_mean
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import PadGeometry, Pose
from sim.foam import EXTRA_MASS_KG, FOAM_PLATE_LINK, backing_collisions, foam_chain, plate_link
from sim.sensor_files import SENSOR_FILES, load_sensor_file

__all__ = [
    "PoseSpec",
    "PadMount",
    "RobotFile",
    "ROBOT_FILES",
    "load_robot_file",
    "resolve_urdf",
    "build_arm_urdf",
    "ArmURDF",
]

ROBOT_FILES = ShippedFiles("robot", Path(__file__).resolve().parent / "robots")
_PAD_SURFACE_MASS_KG = 1e-4  # a frame marker; PyBullet needs some mass on a link
FT_JOINT = "ft_joint"
PAD_LINK = "pad"
PAD_SURFACE_LINK = "pad_surface"


class PoseSpec(StrictModel):
    """A pose in YAML: position in metres and fixed-axis roll-pitch-yaw in degrees."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_pose(self) -> Pose:
        return Pose.from_xyz_rpy(self.xyz, np.deg2rad(self.rpy_deg))


class PadMount(StrictModel):
    """The F/T sensor + pad stack on the flange."""

    model_config = {"title": "pad"}

    mount: PoseSpec = PoseSpec()
    thickness_m: float = Field(0.012, gt=0.0, le=0.1, description="pad box: backing + foam")
    mass_kg: float = Field(0.05, gt=0.0, le=5.0)
    ft_body_radius_m: float = Field(0.025, gt=0.0, le=0.2)


class WorkspaceSpec(StrictModel):
    """The box (robot base frame) the pad surface must stay in; the safety monitor stops the
    arm outside it. Default: beyond the reach of an iiwa/Panda-class arm, above the base."""

    model_config = {"title": "workspace"}

    min_m: tuple[float, float, float] = (-1.3, -1.3, 0.0)
    max_m: tuple[float, float, float] = (1.3, 1.3, 1.6)

    @model_validator(mode="after")
    def _ordered(self) -> "WorkspaceSpec":
        for k in range(3):
            if self.min_m[k] >= self.max_m[k]:
                raise ValueError(f"min_m {list(self.min_m)} must be below max_m {list(self.max_m)} on every axis")
        return self


class RobotFile(StrictModel):
    """A robot YAML file: URDF, flange, base pose, home posture, pad, sensors, workspace."""

    model_config = {"title": "robot"}

    kind: Literal["robot"] = "robot"
    name: str
    description: str = ""
    urdf: str = Field(description="path, or 'pybullet_data:<relative path>'")
    flange_link: str
    base: PoseSpec = PoseSpec()
    home_q_deg: list[float]
    pad: PadMount = PadMount()
    tactile: TactileSensorSpec | str = Field("wts0614", validate_default=True,
                                             description="shipped sensor name, path, or inline spec")
    force_torque: ForceTorqueSensorSpec | str = Field("ftc50_40", validate_default=True)
    position_gain: float = Field(0.3, gt=0.0, le=1.0)
    velocity_gain: float = Field(1.0, gt=0.0, le=10.0)
    workspace: WorkspaceSpec = WorkspaceSpec()

    @field_validator("urdf")
    @classmethod
    def _urdf_exists(cls, v: str, info) -> str:  # type: ignore[no-untyped-def]
        base = Path((info.context or {}).get("dir", "."))
        path = resolve_urdf(v, base)
        if not path.exists():
            raise ValueError(f"URDF '{v}' not found (looked at {path})")
        _urdf_structure(str(path), path.stat().st_mtime_ns)  # readable, every joint named and linked
        return v

    @field_validator("flange_link")
    @classmethod
    def _flange_in_urdf(cls, v: str, info) -> str:  # type: ignore[no-untyped-def]
        urdf = info.data.get("urdf")
        if urdf is None:  # the URDF itself was bad: that error is reported
            return v
        path = resolve_urdf(urdf, Path((info.context or {}).get("dir", ".")))
        links = _urdf_links(str(path), path.stat().st_mtime_ns)
        if v not in links:
            raise ValueError(f"link '{v}' is not in {path.name}" + did_you_mean(v, links))
        return v

    @field_validator("home_q_deg")
    @classmethod
    def _one_angle_per_joint(cls, v: list[float], info) -> list[float]:  # type: ignore[no-untyped-def]
        urdf, flange = info.data.get("urdf"), info.data.get("flange_link")
        if urdf is None or flange is None:  # reported already
            return v
        n = _movable_above(resolve_urdf(urdf, Path((info.context or {}).get("dir", "."))), flange)
        if len(v) != n:
            raise ValueError(f"expected {n} angles (one per movable joint up to '{flange}'), got {len(v)}")
        return v

    @field_validator("tactile", "force_torque")
    @classmethod
    def _sensor_known(cls, v, info):  # type: ignore[no-untyped-def]
        if isinstance(v, str):
            base = Path((info.context or {}).get("dir", "."))
            try:
                f = load_sensor_file(SENSOR_FILES.resolve(v, relative_to=base))
            except ConfigError as exc:
                raise ValueError(exc.reason) from None
            section = f.tactile if info.field_name == "tactile" else f.force_torque
            if section is None:
                raise ValueError(f"sensor file '{v}' has no '{info.field_name}' section")
            return section
        return v

    def urdf_path(self, relative_to: Path | None = None) -> Path:
        return resolve_urdf(self.urdf, relative_to or Path.cwd())

    def tactile_spec(self) -> TactileSensorSpec:
        assert isinstance(self.tactile, TactileSensorSpec)  # resolved by the validator
        return self.tactile

    def ft_spec(self) -> ForceTorqueSensorSpec:
        assert isinstance(self.force_torque, ForceTorqueSensorSpec)
        return self.force_torque


@functools.lru_cache(maxsize=32)
def _urdf_structure(path: str, _mtime_ns: int) -> tuple[tuple[str, ...], tuple[tuple[str, str, str], ...]]:
    """Link names and (type, parent, child) of every joint of a URDF file (``ValueError``
    if it is not readable XML)."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ValueError(f"the URDF {Path(path).name} is not readable: {exc}") from None
    joints = []
    for k, j in enumerate(root.findall("joint")):
        parent, child = j.find("parent"), j.find("child")
        given = (("name", j.get("name")),
                 ("<parent link=...>", parent.get("link") if parent is not None else None),
                 ("<child link=...>", child.get("link") if child is not None else None))
        missing = [what for what, value in given if not value]
        if missing:
            name = f"'{j.get('name')}'" if j.get("name") else f"number {k + 1}"
            raise ValueError(f"the URDF {Path(path).name}: joint {name} has no {' and no '.join(missing)}")
        joints.append((str(j.get("type")), str(parent.get("link") if parent is not None else ""),
                       str(child.get("link") if child is not None else "")))
    return tuple(str(el.get("name")) for el in root.findall("link")), tuple(joints)


def _urdf_links(path: str, mtime_ns: int) -> tuple[str, ...]:
    return _urdf_structure(path, mtime_ns)[0]


def _movable_above(path: Path, flange: str) -> int:
    """Movable joints left once the sub-tree below ``flange`` is cut off (as :func:`build_arm_urdf`)."""
    _, joints = _urdf_structure(str(path), path.stat().st_mtime_ns)
    below, stack = set(), [flange]
    while stack:
        name = stack.pop()
        for _, parent, child in joints:
            if parent == name and child not in below:
                below.add(child)
                stack.append(child)
    return sum(1 for kind, _, child in joints
               if child not in below and kind not in ("fixed", "floating", "planar"))


def resolve_urdf(ref: str, relative_to: Path) -> Path:
    if ref.startswith("pybullet_data:"):
        return Path(pybullet_data.getDataPath()) / ref.split(":", 1)[1]
    p = Path(ref)
    return p if p.is_absolute() else (relative_to / p)


def load_robot_file(name_or_path: str | Path) -> tuple[RobotFile, Path]:
    """Load a shipped robot (``iiwa``) or any robot YAML; returns it and its folder."""
    path = ROBOT_FILES.resolve(name_or_path)
    rf = load_model(path, RobotFile)
    folder = path.resolve().parent
    return rf, folder


class ArmURDF:
    """The generated URDF and what the simulator and kinematics need to know about it."""

    def __init__(self, path: Path, flange_link: str, pad: PadGeometry, pad_thickness_m: float,
                 movable_joints: tuple[str, ...], kinematic_path: Path | None = None) -> None:
        self.path = path  # what PyBullet loads: with the foam joint (sim.foam)
        self.kinematic_path = kinematic_path or path  # the same with the foam joint fixed
        self.flange_link = flange_link
        self.pad = pad
        self.pad_thickness_m = pad_thickness_m
        self.movable_joints = movable_joints


def _fmt(v: object) -> str:
    return " ".join(f"{x:.9g}" for x in np.asarray(v, dtype=float).ravel())


def _origin(parent: ET.Element, pose: Pose) -> None:
    rpy = Rotation.from_quat(pose.quat_xyzw).as_euler("xyz")
    ET.SubElement(parent, "origin", xyz=_fmt(pose.position), rpy=_fmt(rpy))


def _inertial(link: ET.Element, mass: float, box: tuple[float, float, float] | None = None,
              cyl: tuple[float, float] | None = None) -> None:
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")  # CoM at the link origin (platform notes)
    ET.SubElement(inertial, "mass", value=f"{mass:.9g}")
    if box is not None:
        a, b, c = box
        ixx, iyy, izz = (mass / 12 * (b * b + c * c), mass / 12 * (a * a + c * c), mass / 12 * (a * a + b * b))
    elif cyl is not None:
        r, h = cyl
        ixx = iyy = mass / 12 * (3 * r * r + h * h)
        izz = mass / 2 * r * r
    else:
        ixx = iyy = izz = 1e-9
    ET.SubElement(inertial, "inertia", ixx=f"{ixx:.9g}", iyy=f"{iyy:.9g}", izz=f"{izz:.9g}",
                  ixy="0", ixz="0", iyz="0")


def _geometry(parent: ET.Element, kind: str, pose: Pose, box=None, cyl=None, rgba=None) -> None:
    el = ET.SubElement(parent, kind)
    _origin(el, pose)
    geom = ET.SubElement(el, "geometry")
    if box is not None:
        ET.SubElement(geom, "box", size=_fmt(box))
    else:
        ET.SubElement(geom, "cylinder", radius=f"{cyl[0]:.9g}", length=f"{cyl[1]:.9g}")
    if rgba is not None and kind == "visual":
        mat = ET.SubElement(el, "material", name=f"mat_{abs(hash(tuple(rgba))) % 10**6}")
        ET.SubElement(mat, "color", rgba=_fmt(rgba))


def _absolute_mesh_paths(root: ET.Element, src: Path) -> None:
    """Every mesh file name of the URDF ``src`` made absolute (``package://`` dropped)."""
    for mesh in root.iter("mesh"):
        fn = mesh.get("filename", "")
        if fn.startswith("package://"):
            fn = fn[len("package://"):]
        if not os.path.isabs(fn):
            fn = str((src.parent / fn).resolve())
        mesh.set("filename", fn)


def _remove_below(root: ET.Element, links: dict[str | None, ET.Element], flange_link: str) -> None:
    """Remove the joints and links below ``flange_link`` (the gripper, fingers, ...)."""
    children: dict[str | None, list[ET.Element]] = {}
    for j in root.findall("joint"):
        # every joint has its <parent> and <child>: RobotFile's urdf check (_urdf_structure)
        children.setdefault(j.find("parent").get("link"), []).append(j)  # type: ignore[union-attr]
    stack: list[str | None] = [flange_link]
    while stack:
        name = stack.pop()
        for j in children.get(name, []):
            child = j.find("child").get("link")  # type: ignore[union-attr]  # see above
            root.remove(j)
            if child in links:
                root.remove(links[child])
            stack.append(child)


def _add_sensor_stack(root: ET.Element, robot: RobotFile, tactile: TactileSensorSpec, ft: ForceTorqueSensorSpec,
                      lx: float, ly: float, t_pad: float) -> list:
    """Mount the sensor stack on the flange: the F/T body, the tool plate, the foam springs, the
    pad and its sensing surface; returns the foam chain's ``(joint, link)`` pairs."""
    t_ft = ft.thickness_m
    r_ft = robot.pad.ft_body_radius_m

    j = ET.SubElement(root, "joint", name="ft_mount_joint", type="fixed")
    _origin(j, robot.pad.mount.to_pose() @ Pose(np.array([0.0, 0.0, t_ft / 2])))
    ET.SubElement(j, "parent", link=robot.flange_link)
    ET.SubElement(j, "child", link="ft_body")
    body = ET.SubElement(root, "link", name="ft_body")
    _inertial(body, max(ft.mass_kg, 1e-3), cyl=(r_ft, t_ft))
    _geometry(body, "visual", Pose(), cyl=(r_ft, t_ft), rgba=(0.6, 0.6, 0.65, 1))
    _geometry(body, "collision", Pose(), cyl=(r_ft, t_ft))

    # F/T sensor (fixed joint, its frame at the pad centre) -> tool plate -> foam springs
    # (sim.foam: along the normal and rocking, at the sensing surface's centre) -> pad (rigid
    # backing; its collision face contact_recess_m behind the sensing surface) -> pad_surface
    j = ET.SubElement(root, "joint", name=FT_JOINT, type="fixed")
    _origin(j, Pose(np.array([0.0, 0.0, t_ft / 2 + t_pad / 2])))
    ET.SubElement(j, "parent", link="ft_body")
    ET.SubElement(j, "child", link=FOAM_PLATE_LINK)
    root.append(plate_link())
    chain = foam_chain(tactile, t_pad / 2, PAD_LINK)
    for joint, link in chain:
        root.append(joint)
        if link is not None:
            root.append(link)
    pad = ET.SubElement(root, "link", name=PAD_LINK)
    _inertial(pad, robot.pad.mass_kg, box=(lx, ly, t_pad))
    _geometry(pad, "visual", Pose(), box=(lx, ly, t_pad), rgba=(0.15, 0.15, 0.18, 1))
    pad.extend(backing_collisions(tactile, t_pad))  # the rigid backing (sim.foam)

    j = ET.SubElement(root, "joint", name="pad_surface_joint", type="fixed")
    _origin(j, Pose(np.array([0.0, 0.0, t_pad / 2])))
    ET.SubElement(j, "parent", link=PAD_LINK)
    ET.SubElement(j, "child", link=PAD_SURFACE_LINK)
    surf = ET.SubElement(root, "link", name=PAD_SURFACE_LINK)
    _inertial(surf, _PAD_SURFACE_MASS_KG)
    return chain


def build_arm_urdf(robot: RobotFile, folder: Path, cache_dir: Path | None = None) -> ArmURDF:
    """Write (or reuse) the arm-with-pad URDF for ``robot``; content-addressed, atomic."""
    src = robot.urdf_path(folder)
    try:
        tree = ET.parse(src)
    except (ET.ParseError, OSError) as exc:
        raise SimulationError(f"{src}: cannot parse URDF: {exc}") from None
    root = tree.getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    if robot.flange_link not in links:
        raise ConfigError(
            f"flange link '{robot.flange_link}' is not in {src.name}" + did_you_mean(robot.flange_link, links)
        )
    _absolute_mesh_paths(root, src)
    _remove_below(root, links, robot.flange_link)  # gripper, fingers, ...
    movable = tuple(
        j.get("name") for j in root.findall("joint") if j.get("type") not in ("fixed", "floating", "planar")
    )
    # sensor stack
    tactile = robot.tactile_spec()
    ft = robot.ft_spec()
    lx, ly = tactile.pad_size_m
    t_pad = robot.pad.thickness_m
    if t_pad <= tactile.foam_thickness_m:
        raise ConfigError(
            f"pad thickness_m {t_pad} must exceed the foam thickness {tactile.foam_thickness_m} "
            "(else the contact reaches the rigid link behind the foam)"
        )
    chain = _add_sensor_stack(root, robot, tactile, ft, lx, ly, t_pad)

    out_dir = cache_dir or Path(tempfile.gettempdir()) / "explore-urdf"
    out_dir.mkdir(parents=True, exist_ok=True)
    text = ET.tostring(root, encoding="unicode")
    digest = hashlib.sha1(text.encode()).hexdigest()[:16]
    out = _write_once(out_dir / f"{robot.name}-{digest}.urdf", text)
    for joint, _ in chain:  # the kinematic twin: Pinocchio and the recorder see the arm's joints only
        joint.set("type", "fixed")
        joint.remove(joint.find("axis"))
        joint.remove(joint.find("limit"))
    kinematic = _write_once(out_dir / f"{robot.name}-{digest}-kinematic.urdf", ET.tostring(root, encoding="unicode"))
    # Everything the pad-surface link weighs is carried by the F/T sensor too.
    # (the tool plate and the foam links sit on the pad's axis: they add mass; their moment
    # arm is at most t_pad / 2, 0.3 g at 6 mm: left out)
    com_surface = np.array([0.0, 0.0, t_pad / 2])
    total = robot.pad.mass_kg + _PAD_SURFACE_MASS_KG + EXTRA_MASS_KG
    geometry = PadGeometry(
        size_m=(lx, ly),
        surface_in_ft=Pose(np.array([0.0, 0.0, t_pad / 2])),
        mass_kg=total,
        com_in_ft_m=com_surface * _PAD_SURFACE_MASS_KG / total,
    )
    # every joint is named: RobotFile's urdf check (_urdf_structure); ET's get may say None
    return ArmURDF(out, robot.flange_link, geometry, t_pad, movable, kinematic)  # type: ignore[arg-type]


def _write_once(out: Path, text: str) -> Path:
    """Write ``text`` to ``out`` atomically unless it is there (content-addressed names)."""
    if not out.exists():
        fd, tmp = tempfile.mkstemp(dir=out.parent, suffix=".urdf.tmp")
        with os.fdopen(fd, "w") as fh:
            fh.write('<?xml version="1.0"?>\n' + text)
        os.replace(tmp, out)
    return out


