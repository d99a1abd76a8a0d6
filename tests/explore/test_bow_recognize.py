"""Tactile-SIFT descriptor, bag of words, dataset files (explore.recognize, seed 004)."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from explore.errors import ConfigError
from explore.recognize.bow import (
    BowClassifier,
    Dictionary,
    PreprocessConfig,
    TouchRecognizer,
    histogram,
    histogram_intersection,
    preprocess,
)
from explore.recognize.bow_synthetic import corner, disc, line, render, rotation_sweep
from explore.recognize.dataset import (
    RunRecorder,
    TactileDataset,
    TactileRun,
    read_manifest,
    read_run,
    write_manifest,
    write_run,
)
from explore.recognize.tactile_sift import DESCRIPTOR_DIMS, TactileSift, describe, patch_length


def _frames(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.integers(0, 3000, size=(n, 6, 14)).astype(float)


@pytest.mark.parametrize("dn", sorted(DESCRIPTOR_DIMS))
def test_descriptor_dimension_and_unit_norm_for_all_six_dn(dn: int) -> None:
    rng = np.random.default_rng(0)
    for sp in (1, 2, 3, 4, 5):
        d = describe(_frames(rng, 4) / 3000.0, dn, sp)
        assert d.shape == (4, sp, dn)
        np.testing.assert_allclose(np.linalg.norm(d, axis=2), 1.0, atol=1e-12)
    assert describe(np.ones((6, 14)), dn, 3).shape == (3, dn)


def test_dims_are_grid_times_bins_and_patch_lengths() -> None:
    assert {dn: g * g * nb for dn, (g, nb) in DESCRIPTOR_DIMS.items()} == {dn: dn for dn in DESCRIPTOR_DIMS}
    assert [patch_length(sp) for sp in (1, 2, 3, 4, 5)] == [6, 9, 12, 15, 18]
    with pytest.raises(ValueError, match="dn=7"):
        describe(np.zeros((6, 14)), 7, 3)
    with pytest.raises(ValueError, match="shape"):
        describe(np.zeros((5, 14)), 8, 3)


def test_flat_and_empty_patches_give_the_zero_vector() -> None:
    assert not describe(np.zeros((6, 14)), 8, 3).any()
    assert not describe(np.full((6, 14), 0.7), 128, 3).any()


def test_edge_gradient_lands_in_its_orientation_bin() -> None:
    # left 7 columns pressed: the pressure falls along +x, so the gradient points along -x,
    # the bin at 180 deg (index 4 of 8, index 2 of 4) with absolute orientation
    f = np.zeros((6, 14))
    f[:, :7] = 1.0
    d8 = describe(f, 8, 1, orientation="absolute")[0]
    d4 = describe(f, 4, 1, orientation="absolute")[0]
    assert int(np.argmax(d8)) == 4 and d8[4] > 0.9
    assert int(np.argmax(d4)) == 2 and d4[2] > 0.9
    # the same edge turned by 90 deg (pressure falling along +y, rows): gradient along -y, 270 deg
    g = np.zeros((6, 14))
    g[:3, :] = 1.0
    assert int(np.argmax(describe(g, 8, 1, orientation="absolute")[0])) == 6


def test_dominant_orientation_makes_a_turned_line_the_same_descriptor() -> None:
    frames, _ = preprocess(rotation_sweep("line"))
    dom = describe(frames, 8, 3)[:, 1]
    ab = describe(frames, 8, 3, orientation="absolute")[:, 1]
    spread = lambda d: float(np.linalg.norm(d - d.mean(axis=0), axis=1).max())  # noqa: E731
    assert spread(dom) < 0.25
    assert spread(ab) > 0.8


def _synthetic_training(rng: np.random.Generator, n: int = 400) -> np.ndarray:
    out = []
    for _ in range(n):
        k = rng.integers(3)
        a = rng.uniform(0, 2 * math.pi)
        cx, cy = rng.uniform(-0.015, 0.015), rng.uniform(-0.006, 0.006)
        shape = (line(a, cx=cx, cy=cy), corner(a, cx=cx, cy=cy), disc(rng.uniform(0.003, 0.012), cx, cy))[k]
        out.append(render(shape, noise_counts=2.0, rng=rng))
    return np.stack(out)


def test_turned_line_and_corner_map_to_one_codeword_at_a_reported_rate() -> None:
    """Seed 004, Fig. 12: 88.9 % (line) and 81.5 % (corner) of 0-350 deg in 10 deg steps.

    The codeword rate depends on where k-means puts its boundaries (a tight cluster of 36
    descriptors split by one boundary halves it), so the descriptors' own spread is asserted
    too; ``explore bench bow`` reports the rate with the dataset's dictionary."""
    rng = np.random.default_rng(1)
    X, _ = preprocess(_synthetic_training(rng))
    rates = {}
    for orientation in ("dominant", "absolute"):
        dic = Dictionary(50, seed=0).fit(describe(X, 8, 3, orientation=orientation).reshape(-1, 8))
        for kind in ("line", "corner"):
            frames, keep = preprocess(rotation_sweep(kind))
            assert keep.all() and len(frames) == 36
            d = describe(frames, 8, 3, orientation=orientation)[:, 1]
            codes = dic.encode(d)
            spread = float(np.linalg.norm(d - d.mean(axis=0), axis=1).max())
            rates[orientation, kind] = (np.bincount(codes).max() / len(codes), spread)
    print("same codeword over 36 turns (rate, descriptor spread):", rates)
    assert rates["dominant", "line"][0] >= 0.85
    assert rates["dominant", "line"][1] < 0.1 and rates["dominant", "corner"][1] < 0.15
    assert rates["absolute", "line"][1] > 0.5 and rates["absolute", "corner"][1] > 0.5
    for kind in ("line", "corner"):
        assert rates["dominant", kind][0] > rates["absolute", kind][0]


def test_preprocess_drops_weak_frames_and_normalises_by_the_maximum() -> None:
    f = np.zeros((3, 6, 14))
    f[0, 2, 3] = 90  # max below 100
    f[1, :, :] = 4  # max below 100, sum above
    f[2, 1, 1], f[2, 1, 2] = 800, 400
    kept, keep = preprocess(f, PreprocessConfig(min_max_counts=100, min_sum_counts=400))
    assert keep.tolist() == [False, False, True]
    assert kept.shape == (1, 6, 14) and kept.max() == 1.0 and kept[0, 1, 2] == 0.5


def test_histogram_and_intersection() -> None:
    h = histogram(np.array([0, 0, 1, 3]), 4)
    np.testing.assert_allclose(h, [0.5, 0.25, 0.0, 0.25])
    H = np.array([[0.5, 0.25, 0.0, 0.25], [0.0, 0.0, 1.0, 0.0]])
    np.testing.assert_allclose(histogram_intersection(h, H), [1.0, 0.0])
    np.testing.assert_allclose(histogram_intersection(np.stack([h, H[1]]), H), [[1.0, 0.0], [0.0, 1.0]])


def _two_class(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    lines = [render(line(rng.uniform(0, 2 * math.pi), cx=rng.uniform(-0.01, 0.01)), noise_counts=2, rng=rng)
             for _ in range(n)]
    discs = [render(disc(0.004, rng.uniform(-0.015, 0.015), rng.uniform(-0.004, 0.004)), noise_counts=2, rng=rng)
             for _ in range(n)]
    return np.stack(lines), np.stack(discs)


def test_tiny_two_class_dataset_is_classified_correctly() -> None:
    rng = np.random.default_rng(3)
    train = _two_class(rng, 40)
    test = _two_class(rng, 30)
    clf = BowClassifier(TactileSift(8, 3), k=10, seed=0).fit(["line", "bump"], list(train))
    results = []
    for name, frames in zip(["line", "bump"], test, strict=False):
        for t in range(6):
            results.append(clf.predict(frames[5 * t:5 * t + 5]) == name)
    assert all(results)


def test_touch_recognizer_gets_confident_on_the_right_class() -> None:
    rng = np.random.default_rng(4)
    train = _two_class(rng, 40)
    clf = BowClassifier(TactileSift(8, 3), k=10, seed=0).fit(["line", "bump"], list(train))
    rec = TouchRecognizer(clf)
    assert rec.best() == ("", 0.0)
    assert not rec.add_frame(np.zeros((6, 14)))  # dropped by preprocessing
    _, bumps = _two_class(rng, 10)
    history = []
    for f in bumps:
        assert rec.add_frame(f)
        history.append(rec.probabilities[1])
        np.testing.assert_allclose(rec.probabilities.sum(), 1.0)
    assert rec.best()[0] == "bump"
    assert history[-1] > 0.99 and rec.confident(0.99)
    rec.reset()
    assert rec.touches == 0 and not rec.confident(0.5)


def _run(label: int, run: int, n: int = 3, split: str = "train") -> TactileRun:
    rng = np.random.default_rng(run)
    return TactileRun(object=f"obj{label}", label=label, run=run,
                      frames=rng.integers(0, 4096, size=(n, 6, 14)), poses=rng.normal(size=(n, 4)),
                      force_n=rng.uniform(4, 9, n), split=split, seed=7, meta={"note": "x"})


def test_run_files_round_trip_and_manifest(tmp_path) -> None:
    runs = [_run(0, 0), _run(0, 1, split="test"), _run(1, 0, n=5), _run(1, 1, split="test")]
    for r in runs:
        write_run(tmp_path / f"obj{r.label}" / f"run{r.run}.npz", r)
    write_manifest(tmp_path, runs, sensor="wts0614", rows=6, cols=14, info={"by": "test"})
    back = read_run(tmp_path / "obj1" / "run0.npz")
    assert back.frames.dtype == np.uint16 and back.frames.shape == (5, 6, 14)
    np.testing.assert_array_equal(back.frames, runs[2].frames)
    np.testing.assert_allclose(back.poses, runs[2].poses)
    assert (back.object, back.label, back.run, back.split, back.seed, back.meta) == ("obj1", 1, 0, "train", 7,
                                                                                    {"note": "x"})
    ds = TactileDataset(tmp_path)
    assert ds.objects == ["obj0", "obj1"] and ds.n_frames == 14
    assert ds.frames("obj1", "train").shape == (5, 6, 14) and ds.frames("obj0", "test").shape == (3, 6, 14)
    assert not list(tmp_path.rglob(".*"))  # no temporary files left


def test_recorder_writes_a_real_recording(tmp_path) -> None:
    rec = RunRecorder("mug", label=0, run=2, split="test", sensor="wts0614")
    rec.add(np.full((6, 14), 100), pose=(0.01, 0.0, 0.0, 0.5), force_n=8.0)
    rec.add(np.full((6, 14), 200))
    path = rec.save(tmp_path)
    r = read_run(path)
    assert path == tmp_path / "mug" / "run2.npz" and r.n_frames == 2 and r.split == "test"
    assert np.isnan(r.poses[1]).all() and np.isnan(r.force_n[1]) and r.force_n[0] == 8.0


def test_bad_dataset_files_are_one_line_errors(tmp_path) -> None:
    with pytest.raises(ConfigError, match="no dataset manifest"):
        read_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ConfigError, match="'format' is 'other'"):
        read_manifest(tmp_path)
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(ConfigError, match="not a tactile run file"):
        read_run(tmp_path / "x.npz")
    with pytest.raises(ValueError, match="split"):
        _run(0, 0, split="validation")


def test_compiled_kernel_matches_the_numpy_reference() -> None:
    rng = np.random.default_rng(9)
    f = rng.random((40, 6, 14))
    f[:5] = 0.0
    f[5:8] = 0.4
    f = np.concatenate([f, rotation_sweep("line") / 2000.0, rotation_sweep("corner") / 2000.0])
    for dn in sorted(DESCRIPTOR_DIMS):
        for sp in (1, 3, 4):
            for orientation in ("dominant", "absolute"):
                for binning in ("interpolate", "project"):
                    a = describe(f, dn, sp, orientation=orientation, binning=binning)
                    b = describe(f, dn, sp, orientation=orientation, binning=binning, use_kernel=False)
                    np.testing.assert_allclose(a, b, atol=1e-9, err_msg=f"{dn} {sp} {orientation} {binning}")
