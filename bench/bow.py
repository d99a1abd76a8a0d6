"""``explore bench bow``: the parameter study of seed 004 (sec. IV) on the simulated dataset.

Data: the 18-object dataset of :mod:`explore.app.dataset` (presses: :mod:`sim.bow_collect`) in ``data/bow_sim/`` (collected first
if missing or incomplete; ``collection_s`` is then its wall time, else ``None``). Runs 0-3 of
every object train, run 4 tests.

Protocol (seed 004, III-IV): frames are preprocessed (:func:`explore.recognize.bow.preprocess`)
and described (Tactile-SIFT, dn, sp); one k-means dictionary per repetition (seed = repetition)
from all training descriptors; one training histogram per object; a test trial draws ``m``
frames of the object's test run at random (without replacement) and is classified by 1-NN
histogram intersection; 25 trials per object, accuracy averaged over objects and over 10
repetitions.

Figures (all measured in this run):

- ``accuracy_m15``: dn 8, sp 3, k 50, m 15 (paper: 91.33 %).
- ``accuracy_by_dn`` (sp 3, k 50, m 15), ``accuracy_by_sp`` (dn 8, k 50, m 15),
  ``accuracy_by_k`` (dn 8, sp 3, m 15; ``accuracy_by_k_m`` adds m = 10, 12, 14 as in Fig. 9),
  ``accuracy_by_m`` (dn 8, sp 3, k 50; ``accuracy_by_m_k`` adds k = 40, 60 as in Fig. 10);
  keys are the swept value as a string.
- ``confusion``: 18 × 18, row = true object, column = decided object, fraction of the
  25 × 10 trials (rows sum to 1), at dn 8, sp 3, k 50, m 15; ``objects`` names the rows.
- ``ms_per_frame``: time to get the 3 descriptors (dn 8, sp 3) of one preprocessed frame
  (compiled kernel), from calls of 50 test frames, the fastest of 30 (paper: 2.2 ms, Table 1);
  ``ms_per_frame_by_dn`` the same per dn; ``ms_per_frame_single`` one frame per call (Python
  call overhead included); ``ms_per_frame_numpy`` the vectorised numpy reference path.
- ``rotation_same_codeword``: a synthetic line and corner through the pad centre turned
  0-350° in 10° steps (:mod:`explore.recognize.bow_synthetic`): share of the 36 frames whose
  central sub-patch maps to the most common codeword, with the dataset's dictionary
  (dn 8, sp 3, k 50, repetition 0). Paper: 88.9 % line, 81.5 % corner. The corner's share
  depends on the dictionary's k-means start: ``rotation_same_codeword_by_seed`` gives it for
  the dictionaries of all repetitions (seeds 0..reps-1), ``rotation_same_codeword_mean`` their mean.
- ``plots``: PNG curves written beside ``bow.json`` in ``results/bench_bow/``.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from threadpoolctl import threadpool_limits

from explore.app.dataset import collect, dataset_ready
from explore.app.progress import Stages
from explore.io import write_json
from explore.recognize.bow import Dictionary, histogram_intersection, preprocess
from explore.recognize.bow_synthetic import rotation_sweep
from explore.recognize.dataset import TactileDataset
from explore.recognize.tactile_sift import describe

__all__ = ["bench_bow", "evaluate"]

_DNS = (128, 64, 32, 16, 8, 4)
_SPS = (1, 2, 3, 4, 5)
_KS = tuple(range(10, 101, 10))
_MS = tuple(range(1, 31))
_REPS = 10
_TRIALS = 25
_OUT = Path("results/bench_bow")
_CHUNK = 50  # frames per timed descriptor call
_REPEATS = 30


class _Data:
    """Preprocessed train/test frames per object, descriptors cached per (dn, sp)."""

    def __init__(self, ds: TactileDataset) -> None:
        self.objects = ds.objects
        self.train = [preprocess(ds.frames(o, "train"))[0] for o in self.objects]
        self.test = [preprocess(ds.frames(o, "test"))[0] for o in self.objects]
        self._cache: dict[tuple[int, int], tuple[list[NDArray], list[NDArray]]] = {}

    def descriptors(self, dn: int, sp: int) -> tuple[list[NDArray], list[NDArray]]:
        key = (dn, sp)
        if key not in self._cache:
            self._cache[key] = ([describe(f, dn, sp) for f in self.train], [describe(f, dn, sp) for f in self.test])
        return self._cache[key]


def evaluate(data: _Data, dn: int, sp: int, k: int, ms: tuple[int, ...], *, reps: int = _REPS,
             trials: int = _TRIALS, seed: int = 0, confusion_m: int | None = None) -> dict[str, Any]:
    """Mean accuracy per m over ``reps`` dictionaries × ``trials`` trials per object."""
    train, test = data.descriptors(dn, sp)
    n_obj = len(train)
    acc: dict[int, list[float]] = {m: [] for m in ms}
    conf = np.zeros((n_obj, n_obj))
    all_train = np.concatenate([d.reshape(-1, dn) for d in train])
    for r in range(reps):
        dic = Dictionary(k, seed=seed + r).fit(all_train)
        counts = np.stack([np.bincount(dic.encode(d).ravel(), minlength=k) for d in train]).astype(float)
        H = counts / counts.sum(axis=1, keepdims=True)
        test_codes = [dic.encode(d) for d in test]  # (n_frames, sp)
        rng = np.random.default_rng([seed, r, dn, sp, k])
        for m in ms:
            correct = 0
            for o, codes in enumerate(test_codes):
                n = len(codes)
                picks = np.stack([rng.choice(n, size=min(m, n), replace=False) for _ in range(trials)])
                h = np.zeros((trials, k))
                for t in range(trials):
                    h[t] = np.bincount(codes[picks[t]].ravel(), minlength=k)
                h /= np.maximum(h.sum(axis=1, keepdims=True), 1.0)
                decided = np.argmax(histogram_intersection(h, H), axis=1)
                correct += int((decided == o).sum())
                if m == confusion_m:
                    np.add.at(conf[o], decided, 1.0)
            acc[m].append(correct / (trials * n_obj))
    out: dict[str, Any] = {"accuracy": {m: float(np.mean(v)) for m, v in acc.items()},
                           "accuracy_std": {m: float(np.std(v)) for m, v in acc.items()}}
    if confusion_m is not None:
        out["confusion"] = (conf / np.maximum(conf.sum(axis=1, keepdims=True), 1.0)).tolist()
    return out


def _timing(data: _Data) -> dict[str, Any]:
    """Descriptor CPU time per frame: calls of ``_CHUNK`` frames, the fastest of ``_REPEATS``
    (on a loaded machine a long call is preempted and its wall time mostly measures others)."""
    frames = np.concatenate(data.test)
    chunk = frames[:_CHUNK]
    by_dn = {}
    for dn in _DNS:
        describe(chunk[:2], dn, 3)  # compile / warm the operator cache
        best = np.inf
        for _ in range(_REPEATS):
            t0 = time.perf_counter()
            describe(chunk, dn, 3)
            best = min(best, time.perf_counter() - t0)
        by_dn[str(dn)] = 1e3 * best / len(chunk)
    single = np.inf
    for i in range(_REPEATS * 4):
        t0 = time.perf_counter()
        describe(frames[i % len(frames)], 8, 3)
        single = min(single, time.perf_counter() - t0)
    numpy_best = np.inf
    for _ in range(_REPEATS):
        t0 = time.perf_counter()
        describe(chunk, 8, 3, use_kernel=False)
        numpy_best = min(numpy_best, time.perf_counter() - t0)
    return {"ms_per_frame": by_dn["8"], "ms_per_frame_by_dn": by_dn, "ms_per_frame_single": 1e3 * single,
            "ms_per_frame_numpy": 1e3 * numpy_best / len(chunk), "timing_chunk_frames": int(len(chunk))}


def _rotation(data: _Data, seeds: int = 1) -> dict[str, list[float]]:
    """Same-codeword share of the rotated line and corner, one value per dictionary seed."""
    train, _ = data.descriptors(8, 3)
    X = np.concatenate([d.reshape(-1, 8) for d in train])
    frames = {kind: describe(preprocess(rotation_sweep(kind))[0], 8, 3)[:, 1] for kind in ("line", "corner")}
    out: dict[str, list[float]] = {"line": [], "corner": []}
    for seed in range(seeds):
        dic = Dictionary(50, seed=seed).fit(X)
        for kind, desc in frames.items():
            codes = dic.encode(desc)
            out[kind].append(float(np.bincount(codes).max() / len(codes)))
    return out


def _plots(res: dict[str, Any], out: Path) -> list[str]:
    import matplotlib  # deferred: matplotlib: heavy, loaded only for the plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred: matplotlib: heavy, loaded only for the plots

    paths = []

    def save(fig: Any, name: str) -> None:
        p = out / name
        fig.tight_layout()
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(str(p))

    fig, ax = plt.subplots(figsize=(5, 3.5))
    dns = [str(d) for d in _DNS]
    ax.bar(dns, [100 * res["accuracy_by_dn"][d] for d in dns],
           color=["tab:blue" if d in ("128", "32", "8") else "tab:orange" for d in dns])
    ax.set_xlabel("descriptor dimension dn (blue: 8 bins, orange: 4)")
    ax.set_ylabel("accuracy %")
    ax.set_title("sp 3, k 50, m 15")
    save(fig, "accuracy_by_dn.png")

    fig, ax = plt.subplots(figsize=(5, 3.5))
    sps = [str(s) for s in _SPS]
    ax.plot([int(s) for s in sps], [100 * res["accuracy_by_sp"][s] for s in sps], "o-")
    ax.set_xlabel("sub-patches sp")
    ax.set_ylabel("accuracy %")
    ax.set_title("dn 8, k 50, m 15")
    save(fig, "accuracy_by_sp.png")

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for m, curve in res["accuracy_by_k_m"].items():
        ax.plot(list(_KS), [100 * curve[str(k)] for k in _KS], "o-", label=f"m = {m}")
    ax.set_xlabel("dictionary size k")
    ax.set_ylabel("accuracy %")
    ax.set_title("dn 8, sp 3")
    ax.legend()
    save(fig, "accuracy_by_k.png")

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for k, curve in res["accuracy_by_m_k"].items():
        ax.plot(list(_MS), [100 * curve[str(m)] for m in _MS], "-", label=f"k = {k}")
    ax.set_xlabel("touches m")
    ax.set_ylabel("accuracy %")
    ax.set_title("dn 8, sp 3")
    ax.legend()
    save(fig, "accuracy_by_m.png")

    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    im = ax.imshow(np.array(res["confusion"]), vmin=0, vmax=1, cmap="Blues")
    names = [o.removeprefix("bow_") for o in res["objects"]]
    ax.set_xticks(range(len(names)), names, rotation=90, fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("decided")
    ax.set_ylabel("true")
    ax.set_title(f"dn 8, sp 3, k 50, m 15: {100 * res['accuracy_m15']:.2f} %")
    fig.colorbar(im, ax=ax)
    save(fig, "confusion.png")
    return paths


def bench_bow(data_dir: str | Path = "data/bow_sim", out_dir: str | Path = _OUT, *, reps: int = _REPS,
              progress: bool = True) -> dict[str, Any]:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`),
    the dataset collection's episodes drawn with it."""
    with Stages("bench bow", enabled=progress) as bar:
        return _bench_bow(data_dir, out_dir, reps, bar)


def _bench_bow(data_dir: str | Path, out_dir: str | Path, reps: int, bar: Any) -> dict[str, Any]:
    collection_s = None
    step = bar.stage("checking the dataset", total=None)
    if not dataset_ready(data_dir):
        step.update(description=f"collecting {data_dir}")
        t0 = time.perf_counter()
        collect(data_dir, progress=bar.enabled)
        collection_s = time.perf_counter() - t0
    step.update(description="loading the dataset")
    t_start = time.perf_counter()
    data = _Data(TactileDataset(data_dir))
    base_ms = tuple(sorted(set(_MS) | {10, 12, 14, 15}))
    jobs: list[tuple[str, Any]] = [("base", None)]
    jobs += [("dn", dn) for dn in _DNS if dn != 8] + [("sp", sp) for sp in _SPS if sp != 3]
    jobs += [("k", k) for k in _KS if k != 50] + [("mk", 40), ("mk", 60)]
    results: dict[tuple[str, Any], dict] = {}
    # one BLAS/OpenMP thread: k-means' own threads fight over a loaded machine (14.5 s vs
    # 3.0 s for one k = 50 fit of 17k descriptors on 2 busy cores)
    step.update(completed=0, total=len(jobs) + 2, description="parameter study")
    with threadpool_limits(1):
        for kind, v in jobs:
            step.update(description=f"parameter study: {kind} {'' if v is None else v}".rstrip())
            if kind == "base":
                results[(kind, v)] = evaluate(data, 8, 3, 50, base_ms, reps=reps, confusion_m=15)
            elif kind == "dn":
                results[(kind, v)] = evaluate(data, v, 3, 50, (15,), reps=reps)
            elif kind == "sp":
                results[(kind, v)] = evaluate(data, 8, v, 50, (15,), reps=reps)
            elif kind == "k":
                results[(kind, v)] = evaluate(data, 8, 3, v, (10, 12, 14, 15), reps=reps)
            else:
                results[(kind, v)] = evaluate(data, 8, 3, v, _MS, reps=reps)
            step.advance()
    base = results[("base", None)]
    acc = base["accuracy"]
    by_dn = {str(dn): (acc[15] if dn == 8 else results[("dn", dn)]["accuracy"][15]) for dn in _DNS}
    by_sp = {str(sp): (acc[15] if sp == 3 else results[("sp", sp)]["accuracy"][15]) for sp in _SPS}
    by_k_m = {str(m): {str(k): (acc[m] if k == 50 else results[("k", k)]["accuracy"][m]) for k in _KS}
              for m in (10, 12, 14, 15)}
    by_m_k = {str(k): {str(m): (acc[m] if k == 50 else results[("mk", k)]["accuracy"][m]) for m in _MS}
              for k in (40, 50, 60)}
    res: dict[str, Any] = {
        "accuracy_m15": acc[15],
        "accuracy_m15_std": base["accuracy_std"][15],
        "paper_accuracy_m15": 0.9133,
        "accuracy_by_dn": by_dn,
        "accuracy_by_sp": by_sp,
        "accuracy_by_k": by_k_m["15"],
        "accuracy_by_k_m": by_k_m,
        "accuracy_by_m": by_m_k["50"],
        "accuracy_by_m_k": by_m_k,
        "confusion": base["confusion"],
        "objects": data.objects,
        "eight_bins_beat_four": bool(by_dn["128"] > by_dn["64"] and by_dn["32"] > by_dn["16"]
                                     and by_dn["8"] > by_dn["4"]),
        "study_s": time.perf_counter() - t_start,
        "collection_s": collection_s,
        "train_frames": int(sum(len(f) for f in data.train)),
        "test_frames": int(sum(len(f) for f in data.test)),
        "repetitions": reps,
        "trials_per_object": _TRIALS,
    }
    step.update(description="timing")
    res.update(_timing(data))
    step.advance(description="rotation")
    by_seed = _rotation(data, reps)
    step.advance()
    res["rotation_same_codeword"] = {kind: v[0] for kind, v in by_seed.items()}
    # one dictionary's figure swings with its k-means start: the spread over the repetitions'
    res["rotation_same_codeword_by_seed"] = by_seed
    res["rotation_same_codeword_mean"] = {kind: float(np.mean(v)) for kind, v in by_seed.items()}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res["plots"] = _plots(res, out)
    write_json(out / "bow.json", res)
    return res
