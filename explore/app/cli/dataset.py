"""``explore dataset collect`` and ``explore dataset info``: the simulated tactile dataset."""
from __future__ import annotations

import argparse
from pathlib import Path

from explore.app.cli.checks import _check_at_least, _check_seed, _writable_folder
from explore.app.cli.output import _announce_compile, _print_json
from explore.errors import ConfigError, Location
from explore.recognize.dataset import read_manifest


def _cmd_dataset_collect(args: argparse.Namespace) -> int:
    from explore.app.dataset import collect  # deferred: heavy (planner, simulator), loaded only for this command
    from sim.bow_collect import BOW_OBJECT_NAMES  # deferred: heavy (PyBullet), loaded only for this command
    from sim.scene import OBJECT_FILES  # deferred: heavy (PyBullet), loaded only for this command

    if args.presses < 1 or args.runs < 2:
        raise ConfigError("--presses must be >= 1 and --runs >= 2 (the last run is the test run)")
    _check_at_least(args.workers, 1, "--workers")
    _check_seed(args.seed)
    _writable_folder(Path(args.out), "--out")
    if args.objects:
        for name in args.objects:
            OBJECT_FILES.resolve(name, location=Location(key="--objects"))
    if not args.quiet:
        _announce_compile()
    summary = collect(args.out, objects=args.objects or BOW_OBJECT_NAMES, runs=args.runs,
                      n_presses=args.presses, seed=args.seed, workers=args.workers,
                      progress=not (args.quiet or args.json), ray_address=args.ray)
    if args.json:
        _print_json(summary)
    else:
        print(f"{summary['folder']}: {summary['runs']} runs ({summary['skipped']} already there), "
              f"{summary['frames']} frames, {summary['wall_s']:.1f} s")
    return 0


def _cmd_dataset_info(args: argparse.Namespace) -> int:
    from explore.app.dataset import stale_dataset_reason  # deferred: heavy (simulator), loaded only for this command

    doc = read_manifest(args.folder)
    by_object: dict[str, dict[str, int]] = {}
    for e in doc["runs"]:
        d = by_object.setdefault(e["object"], {"train": 0, "test": 0})
        d[e["split"]] += int(e["n_frames"])
    stale = stale_dataset_reason(args.folder)
    model = (doc.get("info") or {}).get("sensor_model")
    if args.json:
        _print_json({"folder": args.folder, "sensor": doc["sensor"], "rows": doc["rows"], "cols": doc["cols"],
                     "sensor_model": model, "stale": stale,
                     "objects": len(doc["objects"]), "runs": len(doc["runs"]), "frames": by_object})
        return 0
    print(f"{args.folder}: sensor {doc['sensor']} ({doc['rows']} x {doc['cols']}"
          f"{f', model {model}' if model else ''}), {len(doc['objects'])} objects, {len(doc['runs'])} runs")
    for name, d in by_object.items():
        print(f"  {name:<24} train {d['train']:>5}  test {d['test']:>5}")
    if stale:
        print(f"warning: {stale}")
    return 0
