"""Tactile datasets on disk: one ``.npz`` per exploration run plus a JSON manifest.

The format (``docs/datasets.md``) is the same for simulated collections
(``explore dataset collect``, :mod:`explore.app.dataset`) and real recordings
(:class:`RunRecorder`): a folder with ``manifest.json`` and one file per (object, run)::

    manifest.json
    <object>/run<r>.npz

A run file holds ``frames`` (uint16, ``[n, rows, cols]``, raw ADC counts), ``poses``
(float64 ``[n, 4]``: pad centre x, y, z in the object frame in metres and the pad's yaw about
the object's z in radians; NaN where unknown), ``force_n`` (float64 ``[n]``, F/T normal force,
NaN where unknown), and scalar fields ``object``, ``label``, ``run``, ``split``, ``sensor``,
``seed``, ``format_version`` and ``meta`` (a JSON string). Files are written atomically.
"""
from __future__ import annotations

import io
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from explore.errors import ConfigError
from explore.io import write_bytes, write_json

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "MANIFEST",
    "RunRecorder",
    "TactileDataset",
    "TactileRun",
    "read_manifest",
    "read_run",
    "write_manifest",
    "write_run",
]

FORMAT = "explore.tactile_dataset"
FORMAT_VERSION = 1
MANIFEST = "manifest.json"
SPLITS = ("train", "test")


@dataclass
class TactileRun:
    """One exploration run of one object: its frames with poses and forces."""

    object: str
    label: int
    run: int
    frames: NDArray  # uint16 (n, rows, cols)
    poses: NDArray  # float64 (n, 4): x, y, z (m), yaw (rad) of the pad in the object frame
    force_n: NDArray  # float64 (n,)
    split: str = "train"
    sensor: str = "wts0614"
    seed: int = -1
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.frames = np.asarray(self.frames)
        if self.frames.ndim != 3:
            raise ValueError(f"frames must be (n, rows, cols), got shape {self.frames.shape}")
        if self.frames.size and (self.frames.min() < 0 or self.frames.max() > np.iinfo(np.uint16).max):
            raise ValueError("frames must be ADC counts in 0..65535")
        self.frames = self.frames.astype(np.uint16)
        n = len(self.frames)
        self.poses = np.asarray(self.poses, dtype=float).reshape(n, 4)
        self.force_n = np.asarray(self.force_n, dtype=float).reshape(n)
        if self.split not in SPLITS:
            raise ValueError(f"split must be one of {SPLITS}, got {self.split!r}")

    @property
    def n_frames(self) -> int:
        return len(self.frames)


def write_run(path: str | Path, run: TactileRun) -> Path:
    """Write ``run`` as a compressed ``.npz`` atomically (temporary file + rename)."""
    buf = io.BytesIO()
    np.savez_compressed(
        buf, frames=run.frames, poses=run.poses, force_n=run.force_n, object=np.array(run.object),
        label=np.array(run.label), run=np.array(run.run), split=np.array(run.split),
        sensor=np.array(run.sensor), seed=np.array(run.seed), format_version=np.array(FORMAT_VERSION),
        meta=np.array(json.dumps(run.meta)),
    )
    p = Path(path)
    write_bytes(p, buf.getvalue())
    return p


def read_run(path: str | Path) -> TactileRun:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{p}: run file not found")
    try:
        with np.load(p, allow_pickle=False) as z:
            version = int(z["format_version"])
            if version != FORMAT_VERSION:
                raise ConfigError(f"{p}: format_version {version} is not {FORMAT_VERSION}")
            return TactileRun(object=str(z["object"]), label=int(z["label"]), run=int(z["run"]),
                              frames=z["frames"], poses=z["poses"], force_n=z["force_n"],
                              split=str(z["split"]), sensor=str(z["sensor"]), seed=int(z["seed"]),
                              meta=json.loads(str(z["meta"])))
    except (KeyError, ValueError, OSError) as exc:
        raise ConfigError(f"{p}: not a tactile run file ({exc})") from None


def run_file(object_name: str, run: int) -> str:
    """Relative path of a run inside a dataset folder."""
    return f"{object_name}/run{run}.npz"


def write_manifest(folder: str | Path, runs: Sequence[TactileRun] | Sequence[dict], *, sensor: str,
                   rows: int, cols: int, info: dict[str, Any] | None = None) -> Path:
    """Write ``folder/manifest.json`` listing ``runs`` (run objects or their summary dicts with
    keys object, label, run, split, n_frames)."""
    entries = []
    for r in runs:
        d: dict[str, Any] = r if isinstance(r, dict) else {"object": r.object, "label": r.label, "run": r.run,
                                           "split": r.split, "n_frames": r.n_frames}
        entries.append({"file": run_file(d["object"], int(d["run"])), "object": d["object"],
                        "label": int(d["label"]), "run": int(d["run"]), "split": d["split"],
                        "n_frames": int(d["n_frames"])})
    entries.sort(key=lambda e: (e["label"], e["run"]))
    objects = sorted({(e["label"], e["object"]) for e in entries})
    doc = {"format": FORMAT, "format_version": FORMAT_VERSION, "sensor": sensor, "rows": int(rows),
           "cols": int(cols), "objects": [name for _, name in objects], "runs": entries,
           "info": info or {}}
    return write_json(Path(folder) / MANIFEST, doc)


def read_manifest(folder: str | Path) -> dict[str, Any]:
    p = Path(folder) / MANIFEST
    if not p.is_file():
        raise ConfigError(f"{p}: no dataset manifest (collect one with 'explore dataset collect')")
    try:
        doc = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{p}:{exc.lineno}: not JSON ({exc.msg})") from None
    if doc.get("format") != FORMAT:
        raise ConfigError(f"{p}: 'format' is {doc.get('format')!r}, expected {FORMAT!r}")
    for key in ("sensor", "rows", "cols", "objects", "runs"):
        if key not in doc:
            raise ConfigError(f"{p}: missing key {key!r}")
    return doc


class TactileDataset:
    """A dataset folder loaded into memory: runs by object, train and test frames."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self.manifest = read_manifest(self.folder)
        self.objects: list[str] = list(self.manifest["objects"])
        self.runs = [read_run(self.folder / e["file"]) for e in self.manifest["runs"]]

    def frames(self, object_name: str, split: str) -> NDArray:
        """All raw frames of one object in one split, runs in order: (n, rows, cols)."""
        parts = [r.frames for r in sorted(self.runs, key=lambda r: r.run)
                 if r.object == object_name and r.split == split]
        if not parts:
            return np.zeros((0, self.manifest["rows"], self.manifest["cols"]), dtype=np.uint16)
        return np.concatenate(parts)

    @property
    def n_frames(self) -> int:
        return sum(r.n_frames for r in self.runs)


class RunRecorder:
    """Collect frames of one run as they come (a real sensor or a log) and save them.

    ``rec = RunRecorder("mug", label=3, run=0, split="train", sensor="wts0614")``;
    ``rec.add(counts, pose=(x, y, z, yaw), force_n=f)`` per frame; ``rec.save(folder)`` writes
    ``folder/mug/run0.npz``; :func:`write_manifest` lists the runs of the folder.
    """

    def __init__(self, object_name: str, *, label: int, run: int, split: str = "train",
                 sensor: str = "wts0614", seed: int = -1, meta: dict[str, Any] | None = None) -> None:
        self.object = object_name
        self.label, self.run, self.split, self.sensor, self.seed = label, run, split, sensor, seed
        self.meta = dict(meta or {})
        self._frames: list[NDArray] = []
        self._poses: list[Iterable[float]] = []
        self._forces: list[float] = []

    def add(self, counts: NDArray, pose: Iterable[float] | None = None, force_n: float = float("nan")) -> None:
        self._frames.append(np.asarray(counts))
        self._poses.append(tuple(pose) if pose is not None else (np.nan,) * 4)
        self._forces.append(float(force_n))

    def to_run(self) -> TactileRun:
        frames = np.stack(self._frames) if self._frames else np.zeros((0, 0, 0), dtype=np.uint16)
        return TactileRun(self.object, self.label, self.run, frames, np.array(self._poses, dtype=float),
                          np.array(self._forces), split=self.split, sensor=self.sensor, seed=self.seed,
                          meta=self.meta)

    def save(self, folder: str | Path) -> Path:
        return write_run(Path(folder) / run_file(self.object, self.run), self.to_run())
