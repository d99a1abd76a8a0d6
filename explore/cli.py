"""The ``explore`` command line.

Every user error is printed as one line (``file:line: 'key': reason``) with exit code 2;
there are no tracebacks for bad input.
"""
from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path
from typing import Callable, Sequence

from explore.config import load_yaml
from explore.errors import ConfigError, ExploreError, Location, did_you_mean

__all__ = ["main", "FILE_KINDS", "validate_file", "shipped_files"]

log = logging.getLogger("explore")

_ROOT = Path(__file__).resolve().parent.parent


def _load_sensor(path: Path) -> object:
    from explore.specs import SensorFile
    from explore.config import load_model

    return load_model(path, SensorFile)


def _load_robot(path: Path) -> object:
    from sim.arm import load_robot_file

    return load_robot_file(path)[0]


def _load_scene(path: Path) -> object:
    from sim.scene import load_scene

    return load_scene(path)


def _load_object(path: Path) -> object:
    from explore.config import load_model
    from explore.profile import ObjectModel

    return load_model(path, ObjectModel)


# kind → (loader, shipped folder)
FILE_KINDS: dict[str, tuple[Callable[[Path], object], Path]] = {
    "sensor": (_load_sensor, _ROOT / "sim" / "sensors"),
    "robot": (_load_robot, _ROOT / "sim" / "robots"),
    "scene": (_load_scene, _ROOT / "sim" / "scenes"),
    "object": (_load_object, _ROOT / "sim" / "objects"),
}


def shipped_files() -> list[Path]:
    out: list[Path] = []
    for _, folder in FILE_KINDS.values():
        out.extend(sorted(folder.glob("*.yaml")))
    return out


def validate_file(path: Path) -> str:
    """Load ``path`` with the loader of its ``kind:``; returns the kind."""
    doc = load_yaml(path)
    if not isinstance(doc.data, dict):
        raise ConfigError("expected a mapping with a 'kind' key", doc.location(()))
    kind = doc.data.get("kind")
    if kind is None:
        raise ConfigError("missing 'kind' (expected one of: " + ", ".join(sorted(FILE_KINDS)) + ")",
                          doc.location(()))
    if kind not in FILE_KINDS:
        raise ConfigError(f"unknown kind {kind!r}" + did_you_mean(str(kind), FILE_KINDS),
                          doc.location(("kind",), "kind"))
    FILE_KINDS[kind][0](path)
    return str(kind)


def _cmd_validate(args: argparse.Namespace) -> int:
    paths = [Path(p) for p in args.paths]
    if args.all:
        paths.extend(shipped_files())
    if not paths:
        raise ConfigError("give one or more files to validate, or --all")
    bad = 0
    for path in paths:
        try:
            kind = validate_file(path)
            print(f"ok      {kind:<7} {path}")
        except ExploreError as exc:
            bad += 1
            print(f"error   {exc}")
    print(f"{len(paths) - bad} valid, {bad} invalid")
    return 1 if bad else 0


def _bench_registry() -> dict[str, Callable[[], dict]]:
    def sim() -> dict:
        from bench.sim import bench_sim

        return bench_sim()

    def sensor() -> dict:
        from bench.sensor import bench_sensor

        return bench_sensor()

    def features() -> dict:
        from bench.features import bench_features

        return bench_features()

    def contacts() -> dict:
        from bench.contacts import bench_contacts

        return bench_contacts()

    return {"sim": sim, "sensor": sensor, "features": features, "contacts": contacts}


def _cmd_bench(args: argparse.Namespace) -> int:
    benches = _bench_registry()
    if args.name not in benches:
        raise ConfigError(f"unknown benchmark {args.name!r}" + did_you_mean(args.name, benches))
    result = benches[args.name]()
    if args.json:
        print(json.dumps(result))
    else:
        for k, v in result.items():
            print(f"{k:>40}: {v}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="explore", description=__doc__.splitlines()[0])
    parser.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    v = sub.add_parser("validate", help="check declarative YAML files (robot, sensor, scene, object)")
    v.add_argument("paths", nargs="*", help="files to check")
    v.add_argument("--all", action="store_true", help="also check every shipped file")
    v.set_defaults(func=_cmd_validate)

    b = sub.add_parser("bench", help="benchmarks that print measured figures")
    b.add_argument("name", help="sim | sensor | features | contacts")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.set_defaults(func=_cmd_bench)
    return parser


class _ArgumentError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        raise _ArgumentError(message)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    parser.__class__ = _Parser
    for action in parser._subparsers._group_actions if parser._subparsers else []:
        for sp in getattr(action, "choices", {}).values():
            sp.__class__ = _Parser
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        print(f"explore: error: {exc} (see 'explore --help')", file=sys.stderr)
        return 2
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except ExploreError as exc:
        print(f"explore: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("explore: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
