"""``explore validate``: the loader of each file kind (:func:`file_kinds`), the shipped
files (:func:`shipped_files`), one file checked by its ``kind:`` (:func:`validate_file`).

The planner, the skills and the simulator take seconds to import: each loader imports
what it needs when called ("# deferred: heavy ..., loaded only for this file kind").
"""
from __future__ import annotations

import argparse
import functools
import tempfile
from pathlib import Path
from typing import Any, Callable

from explore.app.cli.output import _print_json
from explore.config import ConfigErrors, Problems, ShippedFiles, load_model, load_yaml
from explore.errors import ConfigError, ExploreError, did_you_mean
from explore.specs import SensorFile
from sim.sensor_files import SENSOR_FILES

Loader = Callable[[Path], object]


def _load_sensor(path: Path) -> object:
    return load_model(path, SensorFile)


def _load_robot(path: Path) -> object:
    from sim.arm import load_robot_file  # deferred: heavy (PyBullet), loaded only for this file kind

    return load_robot_file(path)[0]


def _load_scene(path: Path) -> object:
    from sim.scene import load_scene  # deferred: heavy (PyBullet), loaded only for this file kind

    return load_scene(path)


def _load_object(path: Path) -> object:
    # deferred: explore.profile's schemas add 50 ms to explore --help, loaded only for this file kind
    from explore.profile import ObjectModel

    return load_model(path, ObjectModel)


def _load_skill(path: Path) -> object:
    # deferred: heavy (the skills' numba kernels), loaded only for this file kind
    from skills.library import validate_skill_file

    return validate_skill_file(path)


def _load_plan(path: Path, warnings: list[str] | None = None) -> object:
    """Every problem of a plan (:func:`planner.plan.check_plan`) and of the files it names
    (:func:`explore.app.run.check_plan_refs`), raised together as one :class:`ConfigErrors`;
    its warnings go to ``warnings`` (printed without one)."""
    from explore.app.run import check_plan_refs  # deferred: heavy (planner, simulator), loaded only for this file kind
    from planner.plan import check_plan  # deferred: heavy (the planner's numba kernels), loaded only for this file kind

    # deferred: heavy (the skills' numba kernels), loaded only for this file kind
    from skills.library import SkillLibrary

    plan, found = check_plan(path, SkillLibrary.default())
    problems = Problems()
    for err in found:
        problems.add(err)
    found_warnings = check_plan_refs(plan, problems) if plan is not None else []
    if warnings is not None:
        warnings.extend(found_warnings)
    else:
        for w in found_warnings:
            print(f"warning {w}")
    problems.errors.sort(key=lambda e: (str(e.location.file), e.location.line or 0))
    problems.raise_any()
    return plan


def _load_subtree(path: Path) -> object:
    # deferred: heavy (the planner's numba kernels), loaded only for this file kind
    from planner.plan import load_subtree

    return load_subtree(path)


def _load_sweep(path: Path) -> object:
    # deferred: heavy (planner, simulator), loaded only for this file kind
    from explore.app.batch.sweep import load_sweep

    with tempfile.TemporaryDirectory(prefix="explore-sweep-") as tmp:  # a skill sweep's plan
        return load_sweep(path, out_dir=tmp)


@functools.lru_cache(maxsize=1)
def file_kinds() -> dict[str, tuple[Loader, ShippedFiles]]:
    """kind → (loader, the registry of its shipped files), for ``explore validate``."""
    # deferred: heavy (the planner's numba kernels), loaded only for explore validate
    from planner.plan import PLANS, SWEEPS
    from sim.arm import ROBOT_FILES  # deferred: heavy (PyBullet), loaded only for explore validate
    from sim.scene import OBJECT_FILES, SCENE_FILES  # deferred: heavy (PyBullet), loaded only for explore validate

    # deferred: heavy (the skills' numba kernels), loaded only for explore validate
    from skills.library import SKILL_FILES

    return {
        "sensor": (_load_sensor, SENSOR_FILES),
        "robot": (_load_robot, ROBOT_FILES),
        "scene": (_load_scene, SCENE_FILES),
        "object": (_load_object, OBJECT_FILES),
        "skill": (_load_skill, SKILL_FILES),
        "plan": (_load_plan, PLANS),
        "subtree": (_load_subtree, PLANS),
        "sweep": (_load_sweep, SWEEPS),
    }


def shipped_files() -> list[Path]:
    """Every shipped YAML file, from the registries of :func:`file_kinds`."""
    out: list[Path] = []
    for _, files in file_kinds().values():
        for path in files.paths():
            if path not in out:
                out.append(path)
    return out


def validate_file(path: Path, kinds: dict[str, tuple[Loader, ShippedFiles]] | None = None, *,
                  warnings: list[str] | None = None) -> str:
    """Load ``path`` with the loader of its ``kind:`` (from ``kinds``, default
    :func:`file_kinds`); returns the kind. ``warnings`` collects what the shipped plan
    loader warns about (a dataset folder not collected yet); without it they are printed."""
    kinds = file_kinds() if kinds is None else kinds
    doc = load_yaml(path)
    if not isinstance(doc.data, dict):
        raise ConfigError("expected a mapping with a 'kind' key", doc.location(()))
    kind = doc.data.get("kind")
    if kind is None:
        raise ConfigError("missing 'kind' (expected one of: " + ", ".join(sorted(kinds)) + ")",
                          doc.location(()))
    if not isinstance(kind, str) or kind not in kinds:
        raise ConfigError(f"unknown kind {kind!r}" + did_you_mean(str(kind), kinds),
                          doc.location(("kind",), "kind"))
    loader = kinds[kind][0]
    if loader is _load_plan and warnings is not None:
        _load_plan(path, warnings)
    else:
        loader(path)
    return str(kind)


def _cmd_validate(args: argparse.Namespace) -> int:
    paths = [Path(p) for p in args.paths]
    if args.all:
        paths.extend(shipped_files())
    if not paths:
        raise ConfigError("give one or more files to validate, or --all")
    files: list[dict[str, Any]] = []
    for path in paths:
        warnings: list[str] = []
        try:
            kind: str | None = validate_file(path, warnings=warnings)
            problems: list[str] = []
        except ExploreError as exc:
            kind = None
            problems = [str(p) for p in (exc.problems if isinstance(exc, ConfigErrors) else [exc])]
        files.append({"path": str(path), "kind": kind, "ok": not problems, "problems": problems,
                      "warnings": warnings})
        if not args.json:
            for w in warnings:
                print(f"warning {w}")
            for p in problems:
                print(f"error   {p}")
            if not problems:
                print(f"ok      {kind:<7} {path}")
    bad = sum(1 for f in files if not f["ok"])
    n_problems = sum(len(f["problems"]) for f in files)
    if args.json:
        _print_json({"files": files, "valid": len(files) - bad, "invalid": bad, "problems": n_problems})
    else:
        print(f"{len(paths) - bad} valid, {bad} invalid" + (f" ({n_problems} problems)" if n_problems > bad else ""))
    if bad:  # the report is on stdout; the verdict, like every error, one line on stderr
        raise ConfigError(f"{bad} of {len(files)} file{'s' if len(files) > 1 else ''} invalid"
                          + (f" ({n_problems} problems)" if n_problems > bad else ""))
    return 0
