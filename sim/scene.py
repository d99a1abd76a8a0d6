"""Scene files (``kind: scene``): a table, objects placed on it or anywhere in space, and the
robot base pose.

Object models are shipped in ``sim/objects/*.yaml`` (``model: box_edge``), named by path
(``model: ../my/thing.yaml``, relative to the scene file), or written inline (``shape:``).
A placement is either ``pose: {xyz, rpy_deg}`` (pose of the object frame in world; rpy are
fixed-axis roll, pitch, yaw in degrees, as in URDF) or ``on_table: {xy, yaw_deg}`` (the
object stands upright on the table top, its lowest point on the surface).

Example::

    kind: scene
    description: a table with a box whose top edges can be tracked
    table: {height: 0.1, size: [0.6, 0.8], xy: [0.6, 0.0], friction: 0.6}
    objects:
      - model: box_edge
        on_table: {xy: [0.55, 0.0], yaw_deg: 20}
      - name: puck
        shape: {type: cylinder, radius: 0.03, height: 0.02}
        mass_kg: 0.05
        on_table: {xy: [0.7, 0.25]}
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping

from pydantic import Field, PrivateAttr, ValidationError, ValidationInfo, field_validator, model_validator

from explore.config import ShippedFiles, StrictModel, apply_overrides, load_model, load_yaml, parse_model
from explore.errors import ConfigError, did_you_mean
from explore.profile import Collision, ObjectModel, Shape
from explore.types import Pose
from sim.objects import ROBOT_GROUP, WORLD_GROUP, SimObject, TableSpec, build_object, build_table

__all__ = [
    "PoseSpec",
    "TablePlacement",
    "SceneObject",
    "SceneFile",
    "SCENE_FILES",
    "OBJECT_FILES",
    "placed_objects",
    "load_scene",
    "load_object",
    "build_scene",
    "placed_pose",
    "WORLD_GROUP",
    "ROBOT_GROUP",
    "TABLE_CLEARANCE_M",
]

_SIM_DIR = Path(__file__).resolve().parent
SCENE_FILES = ShippedFiles("scene", _SIM_DIR / "scenes")
OBJECT_FILES = ShippedFiles("object", _SIM_DIR / "objects")

#: gap left under an object placed ``on_table`` so it starts just touching, not penetrating
TABLE_CLEARANCE_M = 1e-4

Vec3 = tuple[float, float, float]


class PoseSpec(StrictModel):
    """A pose in world: position ``xyz`` (m) and fixed-axis roll/pitch/yaw ``rpy_deg``."""

    model_config = {"title": "pose"}
    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy_deg: Vec3 = (0.0, 0.0, 0.0)

    def pose(self) -> Pose:
        return Pose.from_xyz_rpy(self.xyz, [math.radians(a) for a in self.rpy_deg])


class TablePlacement(StrictModel):
    """Upright on the table top at ``xy`` (world), turned by ``yaw_deg`` about z."""

    model_config = {"title": "table placement"}
    xy: tuple[float, float]
    yaw_deg: float = 0.0


Unit = Annotated[float, Field(ge=0.0, le=1.0)]


class SceneObject(StrictModel):
    """One object of a scene: ``model`` (shipped name or path) or an inline ``shape``, a
    placement (``pose`` or ``on_table``) and optional overrides of the model's properties."""

    model_config = {"title": "scene object"}
    model: str | None = None
    shape: Shape | None = None
    name: str | None = None
    description: str = ""
    pose: PoseSpec | None = None
    on_table: TablePlacement | None = None
    mass_kg: Annotated[float, Field(ge=0.0, allow_inf_nan=False)] | None = None
    friction: Annotated[float, Field(ge=0.0, le=10.0)] | None = None
    color: tuple[Unit, Unit, Unit, Unit] | None = None
    collision: Collision | None = None
    _resolved: ObjectModel | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _check(self) -> "SceneObject":
        if (self.model is None) == (self.shape is None):
            raise ValueError("an object needs exactly one of 'model' (a name or file) or 'shape' (inline)")
        if (self.pose is None) == (self.on_table is None):
            raise ValueError("an object needs exactly one of 'pose' or 'on_table'")
        if self.shape is not None:
            self._resolved = self._apply(ObjectModel(name=self.name or "", description=self.description,
                                                     shape=self.shape))
        return self

    def _apply(self, base: ObjectModel) -> ObjectModel:
        upd = {k: getattr(self, k) for k in ("mass_kg", "friction", "color", "collision")
               if getattr(self, k) is not None}
        if self.name:
            upd["name"] = self.name
        if not upd:
            return base
        try:
            return ObjectModel.model_validate({**base.model_dump(exclude={"shape"}), "shape": base.shape, **upd})
        except ValidationError as exc:  # e.g. a mass given to a concave mesh
            raise ValueError(exc.errors(include_url=False)[0]["msg"].replace("Value error, ", "")) from None

    def object_model(self, relative_to: Path | None = None) -> ObjectModel:
        """The resolved object model (loads a named model on first use)."""
        if self._resolved is None:
            assert self.model is not None
            self._resolved = self._apply(load_object(OBJECT_FILES.resolve(self.model, relative_to)))
        return self._resolved

    def placement(self) -> PoseSpec | TablePlacement:
        return self.pose if self.pose is not None else self.on_table  # type: ignore[return-value]


class SceneFile(StrictModel):
    """A scene YAML file."""

    model_config = {"title": "scene"}
    kind: Literal["scene"] = "scene"
    description: str = ""
    table: TableSpec | None = None
    objects: list[SceneObject] = []
    robot_base: PoseSpec = PoseSpec()
    _file: Path | None = PrivateAttr(None)

    @field_validator("objects")
    @classmethod
    def _on_table_needs_table(cls, v: list[SceneObject], info: ValidationInfo) -> list[SceneObject]:
        if info.data.get("table") is None and "table" not in info.data:
            return v  # the table itself failed to validate; that error is reported
        if info.data.get("table") is None:
            for i, o in enumerate(v):
                if o.on_table is not None:
                    raise ValueError(f"objects[{i}] is placed 'on_table' but the scene has no 'table'")
        return v

    @property
    def robot_base_pose(self) -> Pose:
        return self.robot_base.pose()

    @property
    def file(self) -> Path | None:
        return self._file


def load_object(name_or_path: str | Path) -> ObjectModel:
    """Load a shipped object model by name (``box_edge``) or any object YAML by path.

    A model without a ``name`` is named after its file.
    """
    path = OBJECT_FILES.resolve(name_or_path)
    model = load_model(path, ObjectModel)
    if not model.name:
        model = model.model_copy(update={"name": path.stem})
    return model


def load_scene(path_or_name: str | Path, overrides: Mapping[str, Any] | None = None) -> SceneFile:
    """Load a shipped scene by name (``default``) or a scene YAML by path, resolving every
    named object model. Any problem is one located :class:`ConfigError`.

    ``overrides`` (``{"objects.0.pose.xyz": [0.5, 0.1, 0.25], "objects.box_edge.friction":
    0.3}``) replace values before the file is checked; an object may be named by its index,
    its ``name`` or its ``model``.
    """
    path = SCENE_FILES.resolve(path_or_name)
    doc = load_yaml(path)
    if overrides:
        apply_overrides(doc, {_object_index(doc, k): v for k, v in overrides.items()}, "scene override")
    scene = parse_model(SceneFile, doc, context={"file": doc.file, "dir": str(path.resolve().parent)})
    scene._file = path
    names: dict[str, int] = {}
    for i, entry in enumerate(scene.objects):
        if entry.model is not None:
            loc = doc.location(("objects", i, "model"), key=f"objects[{i}].model")
            obj_path = OBJECT_FILES.resolve(entry.model, relative_to=path.resolve().parent, location=loc)
            base = load_object(obj_path)
            try:
                entry._resolved = entry._apply(base)
            except ValueError as exc:  # an override made the model invalid
                raise ConfigError(str(exc),
                                  doc.location(("objects", i), key=f"objects[{i}]")) from None
        nm = entry.name or entry.object_model().name or f"object{i}"
        if entry.name and entry.name in names:
            raise ConfigError(f"object name '{entry.name}' is used twice (also objects[{names[entry.name]}])",
                              doc.location(("objects", i, "name"), key=f"objects[{i}].name"))
        names.setdefault(nm, i)
    return scene


def _object_index(doc: Any, dotted: str) -> str:
    """``objects.NAME.rest`` → ``objects.INDEX.rest`` (by ``name``, else ``model``)."""
    parts = str(dotted).split(".")
    objs = doc.data.get("objects") if isinstance(doc.data, dict) else None
    if len(parts) < 2 or parts[0] != "objects" or parts[1].isdigit() or not isinstance(objs, list):
        return dotted
    for field_ in ("name", "model"):
        for i, o in enumerate(objs):
            if isinstance(o, dict) and o.get(field_) == parts[1]:
                return ".".join(["objects", str(i), *parts[2:]])
    names = [str(o.get("name") or o.get("model")) for o in objs if isinstance(o, dict)]
    raise ConfigError(f"scene override {dotted!r}: no object {parts[1]!r} in the scene"
                      + did_you_mean(parts[1], names), doc.location(("objects",), "objects"))


def placed_pose(model: ObjectModel, placement: PoseSpec | TablePlacement, table: TableSpec | None) -> Pose:
    """World pose of the object frame for a placement."""
    if isinstance(placement, PoseSpec):
        return placement.pose()
    if table is None:
        raise ConfigError("'on_table' needs a table in the scene")
    bounds = model.local_bounds()
    zmin = float(bounds[0][2]) if bounds is not None else 0.0
    z = table.top_z - zmin + TABLE_CLEARANCE_M
    return Pose.from_xyz_rpy([placement.xy[0], placement.xy[1], z], [0.0, 0.0, math.radians(placement.yaw_deg)])


def build_scene(client: int, scene: SceneFile) -> list[SimObject]:
    """Create the table (first, ``role == "table"``) and every object in ``client``.

    Object names are unique: repeated model names get ``_2``, ``_3``, ... suffixes.
    """
    out: list[SimObject] = []
    if scene.table is not None:
        out.append(build_table(client, scene.table))
    for name, model, pose in placed_objects(scene):
        out.append(build_object(client, model, pose, name))
    return out


def placed_objects(scene: SceneFile) -> list[tuple[str, ObjectModel, Pose]]:
    """Every object of ``scene`` as (unique name, model, world pose of the object frame):
    a repeated name gets ``_2``, ``_3``, ...; what :func:`build_scene` builds, and what a
    test's ground truth compares against."""
    out: list[tuple[str, ObjectModel, Pose]] = []
    used: dict[str, int] = {}
    rel = scene.file.resolve().parent if scene.file is not None else None
    for i, entry in enumerate(scene.objects):
        model = entry.object_model(rel)
        name = entry.name or model.name or f"object{i}"
        if name in used:
            used[name] += 1
            name = f"{name}_{used[name]}"
        else:
            used[name] = 1
        out.append((name, model, placed_pose(model, entry.placement(), scene.table)))
    return out
