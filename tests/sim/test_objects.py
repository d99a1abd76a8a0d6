"""sim.objects / sim.scene: shipped models and scenes build, bodies are where the models say,
free bodies settle, malformed YAML gives one located error."""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
from scipy.spatial.transform import Rotation

from explore.errors import ConfigError
from explore.profile import BarShape, ObjectModel
from explore.types import Pose
from sim.objects import MESH_MARGIN_M, ROBOT_GROUP, WORLD_GROUP, TableSpec, build_object, build_table
from sim.scene import OBJECT_FILES, SCENE_FILES, build_scene, load_object, load_scene

DT = 1.0 / 240.0


@pytest.fixture
def client():
    c = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=c)
    p.setTimeStep(DT, physicsClientId=c)
    yield c
    p.disconnect(physicsClientId=c)


def _step(client: int, seconds: float) -> None:
    for _ in range(int(round(seconds / DT))):
        p.stepSimulation(physicsClientId=client)


def _write(tmp_path: Path, name: str, text: str) -> Path:
    f = tmp_path / name
    f.write_text(text)
    return f


# -- everything shipped builds ---------------------------------------------------------

def test_shipped_files_exist():
    for required in ("box_edge", "bent_bar_one_plane", "bent_bar_two_planes", "straight_bar",
                     "d_shape", "rounded_trapezoid"):
        assert required in OBJECT_FILES.names()
    for required in ("default", "box_edge_tilted", "bent_bar", "table_extruded"):
        assert required in SCENE_FILES.names()


@pytest.mark.parametrize("name", OBJECT_FILES.names())
def test_every_shipped_object_builds(client, name):
    model = load_object(name)
    assert model.name == name
    obj = build_object(client, model, Pose.from_xyz_rpy([0.5, 0.0, 0.5], [0.1, 0.2, 0.3]))
    assert obj.body_id >= 0 and obj.name == name
    lo, hi = p.getAABB(obj.body_id, physicsClientId=client)
    assert np.all(np.array(hi) > np.array(lo))
    # in the world group: rays masked to WORLD_GROUP see it, rays masked to ROBOT_GROUP don't
    centre = 0.5 * (np.array(lo) + np.array(hi))
    hit_world = p.rayTest([centre[0], centre[1], 2.0], [centre[0], centre[1], -1.0],
                          collisionFilterMask=WORLD_GROUP, physicsClientId=client)[0]
    hit_robot = p.rayTest([centre[0], centre[1], 2.0], [centre[0], centre[1], -1.0],
                          collisionFilterMask=ROBOT_GROUP, physicsClientId=client)[0]
    assert hit_robot[0] == -1
    if model.shape.type != "bar":  # a bent bar's bounding-box centre may be empty
        assert hit_world[0] == obj.body_id


def test_world_bodies_mask_admits_world_and_arm_groups(client):
    """PyBullet's default filter mode is OR: a pair collides if (gA & mB) or (gB & mA).
    A probe with mask 0 therefore collides exactly when the object's mask has its group."""
    box = build_object(client, load_object("box_edge"), Pose())

    def probe(group: int) -> int:
        col = p.createCollisionShape(p.GEOM_SPHERE, radius=0.02, physicsClientId=client)
        b = p.createMultiBody(0.0, col, basePosition=[0.0, 0.0, 0.075], physicsClientId=client)
        p.setCollisionFilterGroupMask(b, -1, group, 0, physicsClientId=client)
        p.performCollisionDetection(physicsClientId=client)
        n = len(p.getContactPoints(box.body_id, b, physicsClientId=client))
        p.removeBody(b, physicsClientId=client)
        return n

    assert probe(ROBOT_GROUP) > 0  # the arm touches objects
    assert probe(WORLD_GROUP) > 0  # objects touch each other and the table
    assert probe(0x10) == 0  # groups outside the mask do not


@pytest.mark.parametrize("name", SCENE_FILES.names())
def test_every_shipped_scene_builds(client, name):
    scene = load_scene(name)
    bodies = build_scene(client, scene)
    assert len(bodies) == len(scene.objects) + (scene.table is not None)
    if scene.table is not None:
        assert bodies[0].role == "table"
    assert len({b.name for b in bodies}) == len(bodies)
    assert scene.robot_base_pose.distance_to(Pose()) == (0.0, 0.0)
    # nothing overlaps the robot base (a column of ±0.15 m about the origin, 0.4 m high)
    for b in bodies:
        lo, hi = p.getAABB(b.body_id, physicsClientId=client)
        overlaps = all(lo[i] < 0.15 and hi[i] > -0.15 for i in (0, 1)) and lo[2] < 0.4
        assert not overlaps, b.name


def test_on_table_objects_stand_on_the_table(client):
    scene = load_scene("table_profiles")
    bodies = build_scene(client, scene)
    top = scene.table.height
    for b in bodies[1:]:
        lo, _ = b.model.local_bounds()
        z_bottom = b.pose.position[2] + lo[2]
        assert z_bottom == pytest.approx(top, abs=2e-4)


def test_tilted_box_edge_is_reachable_and_oblique():
    scene = load_scene("box_edge_tilted")
    entry = scene.objects[0]
    model = entry.object_model()
    pose = entry.pose.pose()
    half = np.array(model.shape.size) / 2
    edges = []
    for sx in (-1, 1):
        for sz in (-1, 1):  # the long edges run along the box's y axis
            a = pose.transform_point([sx * half[0], -half[1], sz * half[2]])
            b = pose.transform_point([sx * half[0], half[1], sz * half[2]])
            edges.append((a, b))
    a, b = max(edges, key=lambda e: e[0][2] + e[1][2])  # the highest long edge
    for pt in (a, b, 0.5 * (a + b)):
        assert 0.45 <= np.linalg.norm(pt) <= 0.7
        assert 0.45 <= np.linalg.norm(pt[:2]) <= 0.7
        assert 0.2 <= pt[2] <= 0.5
    d = (b - a) / np.linalg.norm(b - a)
    assert abs(d[2]) > 0.2 and min(abs(d[0]), abs(d[1])) > 0.3  # oblique, not axis-aligned


# -- the bodies are where the models say -----------------------------------------------

PROFILES = ["d_shape", "rounded_trapezoid", "saddle_block"]


@pytest.mark.parametrize("name", PROFILES)
def test_rays_hit_fixed_extruded_profiles_where_the_profile_says(client, name):
    model = load_object(name).model_copy(update={"mass_kg": 0.0})
    assert model.collision_kind == "trimesh"
    prof = model.profile()
    tol = model.shape.chord_tol_m
    pose = Pose.from_xyz_rpy([0.55, -0.05, 0.3], [0.0, 0.0, 0.7])
    obj = build_object(client, model, pose)
    # horizontal rays at mid-height from 0.5 m outside toward the centroid
    centroid = prof.centroid
    ang = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    dirs = -np.c_[np.cos(ang), np.sin(ang)]
    start = centroid - 0.5 * dirs
    z = np.zeros((len(ang), 1))
    S = pose.transform_point(np.c_[start, z])
    E = pose.transform_point(np.c_[np.tile(centroid, (len(ang), 1)), z])
    res = p.rayTestBatch(S.tolist(), E.tolist(), collisionFilterMask=WORLD_GROUP, physicsClientId=client)
    assert all(r[0] == obj.body_id for r in res)
    hits = pose.inverse().transform_point(np.array([r[3] for r in res]))
    assert np.abs(hits[:, 2]).max() < 1e-6
    # the hit lies on the outline to the chord tolerance (vertices on the arcs, sagitta ≤ tol)
    sd = prof.signed_distance(hits[:, :2])
    assert np.abs(sd).max() <= tol + 1e-6
    # and the distance along the ray matches the exact crossing within tol / cos(incidence)
    t_exact, _ = prof.ray_cast(start, dirs)
    dist = np.array([r[2] for r in res]) * 0.5
    _, _, normals, _ = prof.closest(hits[:, :2])
    cos_inc = np.abs((normals * dirs).sum(1))
    ok = cos_inc > 0.3
    assert np.all(np.abs(dist - t_exact)[ok] <= tol / cos_inc[ok] + 1e-6)
    # the top face is at +height/2
    top = p.rayTest(pose.transform_point([*centroid, 1.0]).tolist(),
                    pose.transform_point([*centroid, -1.0]).tolist(), physicsClientId=client)[0]
    assert pose.inverse().transform_point(top[3])[2] == pytest.approx(model.shape.height / 2, abs=1e-6)


@pytest.mark.parametrize("name", PROFILES)
def test_free_extruded_profiles_are_convex_compounds_of_the_right_shape(client, name):
    model = load_object(name).model_copy(update={"mass_kg": 0.3})
    assert model.collision_kind == "convex"
    prof = model.profile()
    tol = model.shape.chord_tol_m
    pose = Pose.from_xyz_rpy([0.55, -0.05, 0.3], [0.0, 0.0, 0.7])
    obj = build_object(client, model, pose)
    n_children = len(p.getCollisionShapeData(obj.body_id, -1, physicsClientId=client))
    assert n_children == len(prof.convex_pieces(tol))
    # distance from a small probe sphere 4 mm out along the outward normals (GJK distance is
    # precise, unlike PyBullet's convex ray cast)
    smp = prof.sample(1e-3)
    probe_r = 0.001
    col = p.createCollisionShape(p.GEOM_SPHERE, radius=probe_r, physicsClientId=client)
    probe = p.createMultiBody(0.0, col, basePosition=[5, 5, 5], physicsClientId=client)
    errors = []
    for q in smp.points + 0.004 * smp.normals:
        p.resetBasePositionAndOrientation(probe, pose.transform_point([q[0], q[1], 0.0]).tolist(),
                                          [0, 0, 0, 1], physicsClientId=client)
        d = min(c[8] for c in p.getClosestPoints(obj.body_id, probe, 0.05, physicsClientId=client))
        errors.append(d - (prof.distance(q[None])[0] - probe_r))
    p.removeBody(probe, physicsClientId=client)
    errors = np.array(errors)
    assert errors.min() >= -(tol + MESH_MARGIN_M) - 1e-5 and errors.max() <= tol + 1e-5
    # rays along the inward normals from 5 mm outside hit within tolerance
    P, N = smp.points, smp.normals
    z = np.zeros((len(P), 1))
    res = p.rayTestBatch(pose.transform_point(np.c_[P + 0.005 * N, z]).tolist(),
                         pose.transform_point(np.c_[P - 0.005 * N, z]).tolist(), physicsClientId=client)
    assert all(r[0] == obj.body_id for r in res)
    hits = pose.inverse().transform_point(np.array([r[3] for r in res]))
    assert np.abs(prof.signed_distance(hits[:, :2])).max() <= tol + MESH_MARGIN_M + 1e-5


@pytest.mark.parametrize("name", ["straight_bar", "bent_bar_one_plane", "bent_bar_two_planes", "fine"])
def test_rays_hit_bar_top_edges_along_the_centre_line(client, name):
    if name == "fine":  # 29 segments: more than the 16 shapes a PyBullet shape array could keep
        base = load_object("bent_bar_two_planes")
        model = base.model_copy(update={"shape": base.shape.model_copy(update={"chord_tol_m": 1e-4})})
        assert len(model.shape.boxes()) > 16
    else:
        model = load_object(name)
    shape = model.shape
    assert isinstance(shape, BarShape)
    margin = MESH_MARGIN_M  # convex segments carry their collision margin outside
    pose = Pose.from_xyz_rpy([0.5, 0.2, 0.3], [0.0, 0.0, -math.pi / 2])
    obj = build_object(client, model, pose)
    pts, frames = shape.centreline(chord_tol=1e-4)
    # points inside each centre-line chord (the ends of a straight run are the bar's end faces)
    u = np.array([0.25, 0.5, 0.75])
    pts = (pts[:-1, None, :] + u[None, :, None] * (pts[1:] - pts[:-1])[:, None, :]).reshape(-1, 3)
    frames = np.repeat(frames[:-1], len(u), axis=0)
    # from 2 cm outside each face (top, bottom, both sides) onto the centre line: the chain
    # of boxes has no gaps and its faces are within the chord tolerance of the true bar
    half_w, half_h = shape.section[0] / 2, shape.section[1] / 2
    for axis, half in ((2, half_h), (1, half_w)):
        for sign in (1, -1):
            out = sign * frames[:, :, axis]
            S = pose.transform_point(pts + out * (half + 0.02))
            E = pose.transform_point(pts)
            res = p.rayTestBatch(S.tolist(), E.tolist(), physicsClientId=client)
            assert all(r[0] == obj.body_id for r in res), (axis, sign)
            dist = np.array([r[2] for r in res]) * (half + 0.02)
            assert np.abs(dist - 0.02).max() <= shape.chord_tol_m + margin + 1e-5, (axis, sign)


def test_table_top_height_and_legs(client):
    t = build_table(client, TableSpec(height=0.4, size=(0.6, 0.8), xy=(0.6, 0.0)))
    hit = p.rayTest([0.6, 0.0, 1.0], [0.6, 0.0, 0.0], physicsClientId=client)[0]
    assert hit[0] == t.body_id and hit[3][2] == pytest.approx(0.4, abs=1e-6)
    # a leg under a corner, none in the middle below the top
    leg = p.rayTest([1.2, 0.36, 0.2], [0.6, 0.36, 0.2], physicsClientId=client)[0]
    mid = p.rayTest([1.2, 0.0, 0.2], [0.6, 0.0, 0.2], physicsClientId=client)[0]
    assert leg[0] == t.body_id and leg[3][0] == pytest.approx(0.6 + 0.3 - 0.02, abs=1e-6)
    assert mid[0] == -1


# -- free bodies -----------------------------------------------------------------------

def test_free_object_falls_onto_the_table_and_rests(client):
    build_table(client, TableSpec(height=0.1, size=(0.6, 0.8), xy=(0.6, 0.0)))
    model = ObjectModel.model_validate({"name": "cube", "shape": {"type": "box", "size": [0.05, 0.05, 0.05]},
                                        "mass_kg": 0.2})
    obj = build_object(client, model, Pose.from_xyz_rpy([0.6, 0.0, 0.25], [0.3, 0.2, 0.1]))
    _step(client, 2.0)
    v, w = obj.velocity()
    assert np.linalg.norm(v) < 1e-3 and np.linalg.norm(w) < 1e-2
    now = obj.current_pose()
    assert now.position[2] == pytest.approx(0.1 + 0.025, abs=1e-3)
    up = now.R[:, 2]
    assert max(abs(up)) == pytest.approx(1.0, abs=1e-3)  # lies on a face


def test_free_profile_object_rests_upright_with_its_frame_where_it_was(client):
    scene = load_scene("table_profiles")
    bodies = build_scene(client, scene)
    block = next(b for b in bodies if b.name == "saddle_block")
    assert not block.fixed
    # the base frame PyBullet reports is the centre of mass; current_pose undoes it
    assert block.current_pose().distance_to(block.pose)[0] < 1e-9
    _step(client, 1.0)
    dp, dr = block.current_pose().distance_to(block.pose)
    assert dp < 1e-3 and dr < 1e-2
    assert np.linalg.norm(block.velocity()[0]) < 1e-3


# -- malformed YAML --------------------------------------------------------------------

def _one_line(err: ConfigError) -> str:
    s = str(err)
    assert "\n" not in s
    return s


def test_misspelt_key_in_an_object(tmp_path):
    f = _write(tmp_path, "thing.yaml", "kind: object\nshape:\n  type: box\n  size: [0.1, 0.1, 0.1]\nfrction: 0.4\n")
    with pytest.raises(ConfigError) as ei:
        load_object(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*thing\.yaml:5: 'frction': ", s), s
    assert "did you mean 'friction'" in s


def test_bad_shape_type_in_an_object(tmp_path):
    f = _write(tmp_path, "thing.yaml", "kind: object\nshape:\n  type: cylnder\n  radius: 0.1\n  height: 0.2\n")
    with pytest.raises(ConfigError) as ei:
        load_object(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*thing\.yaml:[23]: 'shape(\.type)?': ", s), s
    assert "'cylnder' is not a known type" in s and "did you mean 'cylinder'" in s


def test_open_profile_in_an_object(tmp_path):
    f = _write(tmp_path, "open.yaml", "\n".join([
        "kind: object", "shape:", "  type: profile", "  height: 0.05", "  start: [0, 0]", "  path:",
        "    - {type: line, to: [0.1, 0]}", "    - {type: line, to: [0.1, 0.1]}", ""]))
    with pytest.raises(ConfigError) as ei:
        load_object(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*open\.yaml:2: 'shape': ", s), s
    assert "not closed" in s and "141.4 mm" in s


def test_unknown_object_name_in_a_scene(tmp_path):
    f = _write(tmp_path, "s.yaml", "\n".join([
        "kind: scene", "table: {height: 0.1, size: [0.6, 0.8]}", "objects:",
        "  - model: box_egde", "    on_table: {xy: [0.5, 0.0]}", ""]))
    with pytest.raises(ConfigError) as ei:
        load_scene(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*s\.yaml:4: 'objects\[0\]\.model': unknown object 'box_egde'", s), s
    assert "did you mean 'box_edge'" in s


def test_misspelt_key_in_a_scene(tmp_path):
    f = _write(tmp_path, "s.yaml", "\n".join([
        "kind: scene", "objects:", "  - model: box_edge", "    pose: {xyz: [0.5, 0, 0.2], rpy: [0, 0, 0]}", ""]))
    with pytest.raises(ConfigError) as ei:
        load_scene(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*s\.yaml:4: 'objects\[0\]\.pose\.rpy': ", s), s
    assert "did you mean 'rpy_deg'" in s


def test_on_table_without_a_table(tmp_path):
    f = _write(tmp_path, "s.yaml", "kind: scene\nobjects:\n  - model: box_edge\n    on_table: {xy: [0.5, 0.0]}\n")
    with pytest.raises(ConfigError, match=r"s\.yaml:2: 'objects': objects\[0\] is placed 'on_table' but .*no 'table'"):
        load_scene(f)


def test_errors_inside_a_named_object_file_point_at_that_file(tmp_path):
    _write(tmp_path, "bad.yaml", "kind: object\nshape: {type: sphere, radius: -1}\n")
    f = _write(tmp_path, "s.yaml", "kind: scene\nobjects:\n  - model: bad.yaml\n    pose: {xyz: [0.5, 0, 0.2]}\n")
    with pytest.raises(ConfigError) as ei:
        load_scene(f)
    s = _one_line(ei.value)
    assert re.match(r"^.*bad\.yaml:2: 'shape\.radius': ", s), s


def test_inline_shapes_and_overrides(client, tmp_path):
    f = _write(tmp_path, "s.yaml", "\n".join([
        "kind: scene", "table: {height: 0.2, size: [0.6, 0.8]}", "objects:",
        "  - name: puck", "    shape: {type: cylinder, radius: 0.03, height: 0.02}", "    mass_kg: 0.05",
        "    on_table: {xy: [0.6, 0.1]}",
        "  - model: box_edge", "    mass_kg: 1.0", "    on_table: {xy: [0.6, -0.1]}",
        "  - model: box_edge", "    pose: {xyz: [0.5, 0.3, 0.5], rpy_deg: [0, 0, 90]}", ""]))
    scene = load_scene(f)
    bodies = build_scene(client, scene)
    assert [b.name for b in bodies] == ["table", "puck", "box_edge", "box_edge_2"]
    assert not bodies[1].fixed and not bodies[2].fixed and bodies[3].fixed
    np.testing.assert_allclose(bodies[3].pose.R, Rotation.from_euler("z", 90, degrees=True).as_matrix(), atol=1e-12)
    assert bodies[1].pose.position[2] == pytest.approx(0.2 + 0.01, abs=2e-4)


def test_mesh_objects_resolve_relative_paths_and_refuse_free_concave(client, tmp_path):
    (tmp_path / "tet.obj").write_text("v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    f = _write(tmp_path, "tet.yaml", "kind: object\nshape: {type: mesh, file: tet.obj}\nmass_kg: 0.1\n")
    model = load_object(f)
    obj = build_object(client, model, Pose())
    assert obj.body_id >= 0
    bad = _write(tmp_path, "tet2.yaml", "kind: object\nshape: {type: mesh, file: tet.obj, concave: true}\nmass_kg: 0.1\n")
    with pytest.raises(ConfigError, match="concave mesh can only be a fixed body"):
        load_object(bad)
    missing = _write(tmp_path, "tet3.yaml", "kind: object\nshape: {type: mesh, file: nope.obj}\n")
    with pytest.raises(ConfigError, match=r"tet3\.yaml:2: 'shape\.file': mesh file 'nope\.obj' not found"):
        load_object(missing)


def test_trimesh_collision_gives_exact_rays_near_the_surface(client, tmp_path):
    f = _write(tmp_path, "box.yaml", "kind: object\nshape: {type: box, size: [0.12, 0.3, 0.15]}\ncollision: trimesh\n")
    model = load_object(f)
    assert model.collision_kind == "trimesh"
    obj = build_object(client, model, Pose.from_xyz_rpy([0.5, 0.0, 0.3], [0.0, 0.0, 0.4]))
    rng = np.random.default_rng(3)
    local = np.c_[rng.uniform(-0.055, 0.06, 100), rng.uniform(-0.14, 0.14, 100), np.full(100, 0.075)]
    for start in (0.0005, 0.005):  # PyBullet's convex ray cast reports rays starting within ~1 mm as hits at the start
        S = obj.pose.transform_point(local + [0, 0, start])
        E = obj.pose.transform_point(local - [0, 0, 0.003])
        res = p.rayTestBatch(S.tolist(), E.tolist(), physicsClientId=client)
        assert all(r[0] == obj.body_id for r in res)
        hits = obj.pose.inverse().transform_point(np.array([r[3] for r in res]))
        assert np.abs(hits[:, 2] - 0.075).max() < 1e-7


def test_collision_option_errors_point_at_the_key(tmp_path):
    f = _write(tmp_path, "o.yaml", "kind: object\nshape: {type: sphere, radius: 0.1}\ncollision: trimesh\n")
    with pytest.raises(ConfigError, match=r"o\.yaml:3: 'collision': collision 'trimesh' does not apply to a sphere"):
        load_object(f)
    f = _write(tmp_path, "o2.yaml", "kind: object\nshape: {type: box, size: [1, 1, 1]}\nmass_kg: 1\ncollision: trimesh\n")
    with pytest.raises(ConfigError, match=r"o2\.yaml:4: 'collision': .*fixed bodies only"):
        load_object(f)
    f = _write(tmp_path, "o3.yaml", "kind: object\nshape: {type: box, size: [1, 1, 1]}\ncollision: trimsh\n")
    with pytest.raises(ConfigError, match=r"o3\.yaml:3: 'collision': 'trimsh' is not a valid choice \(did you mean 'trimesh'\?\)"):
        load_object(f)


@pytest.mark.parametrize("name", ["bent_bar_one_plane", "bent_bar_two_planes"])
def test_a_bent_bar_is_one_surface_across_its_joints(client, name):
    """The mitred segments share their end faces: rays onto each face of the bar, at every
    joint and 1-3 mm either side of it, find one surface within the chord tolerance."""
    model = load_object(name)
    shape = model.shape
    obj = build_object(client, model, Pose())
    pts, frames = shape.centreline()
    half = {1: shape.section[0] / 2, 2: shape.section[1] / 2}
    for j in range(1, len(pts) - 1):
        for s in (-3e-3, -1e-3, 0.0, 1e-3, 3e-3):
            q = pts[j] + s * frames[j][:, 0]
            for axis in (1, 2):
                for sign in (1.0, -1.0):
                    out = sign * frames[j][:, axis]
                    hit = p.rayTest((q + out * (half[axis] + 0.02)).tolist(), q.tolist(), physicsClientId=client)[0]
                    assert hit[0] == obj.body_id
                    dist = hit[2] * (half[axis] + 0.02)
                    assert abs(dist - 0.02) <= shape.chord_tol_m + MESH_MARGIN_M + 1e-5, (j, s, axis, sign, dist)
