"""The 18 bag-of-words objects, their presses (sim.bow_collect) and the dataset collection (explore.app.dataset)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from explore.app.dataset import collect, collect_run, dataset_ready, sensor_model_id, stale_dataset_reason
from explore.recognize.dataset import TactileDataset, read_run, run_file
from sim.bow_collect import BOW_OBJECT_NAMES
from sim.bow_objects import BOW_OBJECTS, heightmap, mesh_text
from sim.scene import load_object


def test_eighteen_objects_load_and_match_their_designs() -> None:
    assert len(BOW_OBJECT_NAMES) == 18 == len(set(BOW_OBJECT_NAMES))
    assert [d.name for d in BOW_OBJECTS] == list(BOW_OBJECT_NAMES)
    for d in BOW_OBJECTS:
        model = load_object(d.name)
        lo, hi = model.local_bounds()
        _, _, z = heightmap(d)
        assert model.fixed and model.shape.concave
        assert lo[2] == pytest.approx(-0.002) and hi[2] == pytest.approx(z.max(), abs=1e-5)
        assert 0.003 <= z.max() <= 0.016, d.name  # a low relief, pressable from above
        assert hi[0] - lo[0] <= 0.15 and hi[1] - lo[1] <= 0.15


def test_committed_meshes_are_what_the_designs_generate() -> None:
    from pathlib import Path

    folder = Path(__file__).resolve().parents[2] / "sim" / "objects" / "bow_meshes"
    for d in BOW_OBJECTS[:3]:
        assert (folder / f"{d.name}.obj").read_text() == mesh_text(d)


def test_collect_run_presses_the_object_and_writes_a_run(tmp_path) -> None:
    out = tmp_path / "bow_star" / "run4.npz"
    s = collect_run("bow_star", 16, 4, str(out), n_presses=4, seed=3)
    r = read_run(out)
    assert s["n_frames"] == 4 and r.split == "test" and r.object == "bow_star" and r.label == 16
    assert r.frames.shape == (4, 6, 14) and r.frames.dtype == np.uint16
    assert (r.frames.reshape(4, -1).max(axis=1) >= 100).all()  # every press reads a contact
    assert (np.abs(r.poses[:, :2]) <= 0.05).all() and (np.abs(r.poses[:, 3]) <= math.pi).all()
    assert (r.force_n > 2.0).all() and (r.force_n < 16.0).all()
    # same seed, same frames
    s2 = collect_run("bow_star", 16, 4, str(tmp_path / "again.npz"), n_presses=4, seed=3)
    np.testing.assert_array_equal(read_run(tmp_path / "again.npz").frames, r.frames)
    assert s2["n_frames"] == 4


def test_collect_is_parallel_resumable_and_writes_the_manifest(tmp_path) -> None:
    objects = ("bow_dots", "bow_ridges")
    first = collect(tmp_path, objects=objects, runs=2, n_presses=2, workers=2, progress=False)
    assert first["runs"] == 4 and first["frames"] == 8 and first["skipped"] == 0
    assert dataset_ready(tmp_path, objects, runs=2)
    again = collect(tmp_path, objects=objects, runs=2, n_presses=2, workers=2, progress=False)
    assert again["skipped"] == 4
    ds = TactileDataset(tmp_path)
    assert ds.objects == list(objects)
    assert [(r.object, r.run, r.split) for r in ds.runs] == [
        ("bow_dots", 0, "train"), ("bow_dots", 1, "test"), ("bow_ridges", 0, "train"), ("bow_ridges", 1, "test")]


def test_a_collection_of_another_sensor_model_is_stale(tmp_path) -> None:
    """The manifest and each run keep the sensor model; a changed model (here: the manifest
    says another) makes the collection not ready, named by validate's reason, and collect
    presses it again instead of skipping its runs."""
    objects = ("bow_dots", "bow_ridges")
    collect(tmp_path, objects=objects, runs=2, n_presses=1, workers=1, progress=False)
    doc = json.loads((tmp_path / "manifest.json").read_text())
    assert doc["info"]["sensor_model"] == sensor_model_id("wts0614")
    assert read_run(tmp_path / run_file("bow_dots", 0)).meta["sensor_model"] == sensor_model_id("wts0614")
    assert dataset_ready(tmp_path, objects, runs=2) and stale_dataset_reason(tmp_path) is None
    doc["info"]["sensor_model"] = "0123456789abcdef"
    (tmp_path / "manifest.json").write_text(json.dumps(doc))
    why = stale_dataset_reason(tmp_path)
    assert why is not None and "model 0123456789abcdef" in why and sensor_model_id("wts0614") in why
    assert f"explore dataset collect --out {tmp_path} --presses 1 --runs 2 --seed 0 --objects bow_dots bow_ridges" in why
    assert not dataset_ready(tmp_path, objects, runs=2)
    # episodes of the old model (recorded without its id) are pressed again
    for rec in (tmp_path / "batch" / "episodes").glob("*.json"):
        d = json.loads(rec.read_text())
        d["kwargs"].pop("sensor_model")
        rec.write_text(json.dumps(d))
    again = collect(tmp_path, objects=objects, runs=2, n_presses=1, workers=1, progress=False)
    assert again["skipped"] == 0 and stale_dataset_reason(tmp_path) is None


def test_the_sensor_model_id_follows_the_pad_model(tmp_path) -> None:
    base = (Path(__file__).resolve().parents[2] / "sim" / "sensors" / "wts0614.yaml").read_text()
    assert "backing_cells: [1, 5]" in base
    other = tmp_path / "wts_one_box.yaml"
    other.write_text(base.replace("backing_cells: [1, 5]", "backing_cells: [1, 1]"))
    same = tmp_path / "wts_copy.yaml"
    same.write_text(base)
    assert sensor_model_id(same) == sensor_model_id("wts0614") != sensor_model_id(other)
