"""sim.bodies: the scene's shapes as plain data for the recorder."""
from __future__ import annotations

from pathlib import Path

from sim.bodies import body_shapes
from sim.scene import build_scene, load_scene
from sim.world import World


def test_a_concave_trimesh_object_keeps_its_mesh_file():
    """PyBullet's collision data names a concave trimesh 'unknown_file'; body_shapes looks up
    the visual shape's file so the recording shows the object (no Asset3D warning)."""
    with World(seed=0) as world:
        objects = build_scene(world.client, load_scene("rec_lying"))
        entries = {e["name"]: e for e in body_shapes(world.client, objects)}
    mesh = entries["rec_notch"]
    assert mesh["kind"] == "mesh" and Path(mesh["path"]).is_file()


def test_a_box_is_described_by_its_half_extents_and_world_pose():
    with World(seed=0) as world:
        scene = load_scene("box_edge_tilted")
        objects = build_scene(world.client, scene)
        entries = body_shapes(world.client, objects)
    boxes = [e for e in entries if e["kind"] == "box"]
    assert boxes, entries
    for e in boxes:
        assert len(e["size"]) == 3 and all(v > 0 for v in e["size"])
        assert e["pose"].position.shape == (3,)
