"""The ``explore`` command line.

Every user error is printed as one line on stderr (``explore: error: file:line: 'key':
reason``) with exit code 2; there are no tracebacks for bad input (``explore bench fuzz``
checks this on generated command lines). Options are spelt out in full (no abbreviations);
``-v`` and ``--version`` may follow the command; a path must not be empty; a command whose
actions are sub-commands (``plan``, ``dataset``, ``skills``) given none prints its own usage
and exits 2. Every command that prints data takes ``--json``: one JSON document on stdout.
``explore validate`` prints every problem of every file it checks (a plan's: each node,
each expression, each skill leaf and each file it names — robot, scene, sensors, skill
files, subtrees, recognizer models), one line each on stdout, and when any file has one,
says how many files are invalid on stderr and exits 2. ``explore run`` exits 0 for a
``success``, 1 for any other status (``degraded``: the tree succeeded but the safety
monitor tripped; ``failure``; ``timeout``: the sim-time limit came first; ``error``: the
run broke), 2 for bad input, 130 for Ctrl-C (status ``interrupted``). ``explore replay``
exits 0 when the whole log was replayed, 2 for bad input (nothing written then).
"""
from __future__ import annotations

import argparse
import functools
import importlib
import json
import logging
import math
import os
import sys
import tempfile
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any, Callable, NoReturn, Sequence

import numpy as np

import explore
from explore.config import ConfigErrors, Problems, ShippedFiles, load_model, load_yaml
from explore.errors import ConfigError, ExploreError, Location, did_you_mean
from explore.io import to_jsonable
from explore.recognize.dataset import read_manifest
from explore.specs import SensorFile

__all__ = ["main", "file_kinds", "validate_file", "shipped_files", "build_parser", "bench_text",
           "package_version"]

log = logging.getLogger("explore")

# The planner, the skills, the simulator and the run wiring take seconds to import: the CLI
# loads them inside the command (or file loader) that needs them, so that `explore --version`
# and `explore --help` start at once. Each such import says "# heavy: loaded only for this command".

Loader = Callable[[Path], object]


def _load_sensor(path: Path) -> object:
    return load_model(path, SensorFile)


def _load_robot(path: Path) -> object:
    from sim.arm import load_robot_file  # heavy: loaded only for this command

    return load_robot_file(path)[0]


def _load_scene(path: Path) -> object:
    from sim.scene import load_scene  # heavy: loaded only for this command

    return load_scene(path)


def _load_object(path: Path) -> object:
    from explore.profile import ObjectModel  # heavy: loaded only for this command

    return load_model(path, ObjectModel)


def _load_skill(path: Path) -> object:
    from skills.library import validate_skill_file  # heavy: loaded only for this command

    return validate_skill_file(path)


def _load_plan(path: Path, warnings: list[str] | None = None) -> object:
    """Every problem of a plan (:func:`planner.plan.check_plan`) and of the files it names
    (:func:`explore.app.run.check_plan_refs`), raised together as one :class:`ConfigErrors`;
    its warnings go to ``warnings`` (printed without one)."""
    from explore.app.run import check_plan_refs  # heavy: loaded only for this command
    from planner.plan import check_plan  # heavy: loaded only for this command
    from skills.library import SkillLibrary  # heavy: loaded only for this command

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
    from planner.plan import load_subtree  # heavy: loaded only for this command

    return load_subtree(path)


def _load_sweep(path: Path) -> object:
    from explore.app.batch.sweep import load_sweep  # heavy: loaded only for this command

    with tempfile.TemporaryDirectory(prefix="explore-sweep-") as tmp:  # a skill sweep's plan
        return load_sweep(path, out_dir=tmp)


@functools.lru_cache(maxsize=1)
def file_kinds() -> dict[str, tuple[Loader, ShippedFiles]]:
    """kind → (loader, the registry of its shipped files), for ``explore validate``."""
    from planner.plan import PLANS, SWEEPS  # heavy: loaded only for this command
    from sim.arm import ROBOT_FILES  # heavy: loaded only for this command
    from sim.scene import OBJECT_FILES, SCENE_FILES  # heavy: loaded only for this command
    from sim.sensor_files import SENSOR_FILES  # heavy: loaded only for this command
    from skills.library import SKILL_FILES  # heavy: loaded only for this command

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
    files: list[dict[str, object]] = []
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
    n_problems = sum(len(f["problems"]) for f in files)  # type: ignore[arg-type]
    if args.json:
        _print_json({"files": files, "valid": len(files) - bad, "invalid": bad, "problems": n_problems})
    else:
        print(f"{len(paths) - bad} valid, {bad} invalid" + (f" ({n_problems} problems)" if n_problems > bad else ""))
    if bad:  # the report is on stdout; the verdict, like every error, one line on stderr
        raise ConfigError(f"{bad} of {len(files)} file{'s' if len(files) > 1 else ''} invalid"
                          + (f" ({n_problems} problems)" if n_problems > bad else ""))
    return 0


def _print_json(doc: object) -> None:
    """``--json``: the command's data as one JSON document on stdout (NaN and ±inf as null)."""
    print(json.dumps(to_jsonable(doc), allow_nan=False))


def _cmd_run(args: argparse.Namespace) -> int:
    from explore.app.kernels import CompileTimer  # heavy: loaded only for this command
    from explore.app.progress import RunBar, RunTimes  # heavy: loaded only for this command
    from explore.app.run import USER_INTERRUPT, RunOptions, run_plan  # heavy: loaded only for this command
    from explore.app.viewers import check_address, keep_serving, serve_web  # heavy: loaded only for this command

    _check_run_options(args)
    if args.connect is not None:
        check_address(args.connect)
    faults = None
    if args.fault:
        from sim.faults import parse_fault_args  # heavy: loaded only for this command

        faults = parse_fault_args(args.fault)
    opts = RunOptions(seed=args.seed, out_dir=Path(args.out), rrd=Path(args.rrd) if args.rrd else None,
                      spawn=args.spawn, connect=args.connect, serve_web=args.serve_web,
                      gui=args.gui, record=not args.no_record,
                      max_sim_time_s=args.max_sim_time, faults=faults, robot=args.robot,
                      summary_png=not args.no_png, png=Path(args.png) if args.png else None,
                      run_times=RunTimes(), log=Path(args.log) if args.log else None)
    if args.serve_web:
        print(f"Rerun web viewer: {serve_web().url}", file=sys.stderr, flush=True)
    # the compile notice comes with numba's first compile, after the plan has been checked
    with CompileTimer(announce=not args.quiet), \
            RunBar(f"run {Path(args.plan).stem}", enabled=not (args.quiet or args.json)) as bar:
        result = run_plan(args.plan, opts, on_progress=bar.update)
    d = result.to_dict()
    if args.json:
        _print_json(d)
    else:
        _print_run_summary(d, Path(args.out))
    if d.get("reason") == USER_INTERRUPT:
        return 130  # the shell's code for SIGINT; result.json holds what was measured
    if args.serve_web:
        sys.stdout.flush()
        keep_serving(sys.stderr)  # the recording stays viewable until Ctrl-C
    return 0 if d["status"] == "success" else 1


def _cmd_replay(args: argparse.Namespace) -> int:
    from explore.app.rawlog.cli import replay_command  # heavy: loaded only for this command

    _writable_folder(Path(args.out), "--out")
    d = replay_command(args.log, sensor=args.sensor, topics=args.topics, out=Path(args.out),
                       record=not args.no_record)
    if args.json:
        _print_json(d)
    else:
        _print_run_summary(d, Path(args.out))
    return 0 if d["status"] == "success" else 1


def _print_run_summary(d: dict[str, Any], out: Path) -> None:
    """The end of ``explore run``: status, contacts, edges, corners, times, force, trips."""
    timings = d["timings"]
    edges = d["estimates"]["edges"]
    trips = d.get("safety_trips") or []
    why = d.get("reason") or (f"{len(trips)} safety trip(s); not a success" if d["status"] == "degraded" else None)
    print(f"status      {d['status']}" + (f" ({why})" if why else ""))
    print(f"contacts    {len(d['contacts'])} (TS {d['counts']['ts']}, FTS {d['counts']['fts']})")
    print(f"edges       {len(edges)}" + "".join(
        f"\n            {e.get('source', '')}: {np.round(e['start'], 4).tolist()} -> {np.round(e['end'], 4).tolist()}"
        + (f"\n              evidence: {_evidence_line(e['evidence'])}" if e.get("evidence") else "")
        for e in edges if 'start' in e and 'end' in e))
    print(f"corners     {len(d['estimates']['corners'])}")
    rtf = timings.get("real_time_factor")
    print(f"time        {timings['sim_time_s']:.2f} s sim, {timings['wall_time_s']:.2f} s wall"
          + (f" ({rtf:.1f}x real time)" if rtf else ""))
    print(f"max force   {d['max_force_n']:.2f} N")
    if trips:
        from explore.app.results import trip_line  # heavy: loaded only for this command (the haptic layer)

        print(f"safety      {len(trips)} trip(s)" + "".join(f"\n            {trip_line(t)}" for t in trips[:3])
              + (f"\n            ... and {len(trips) - 3} more (result.json safety_trips)" if len(trips) > 3 else ""))
    ratio = d["extra"].get("max_joint_torque_over_limit")
    if ratio is not None:
        print(f"joint torque {ratio:.0%} of a joint's effort limit at most")
    detected = (d["extra"].get("sensor_health") or {}).get("detected")
    if detected:
        print(f"sensor faults detected: {', '.join(sorted(detected))}")
    raw_log = d["extra"].get("log") or {}  # explore run --log: the raw log, unless it failed
    print(f"written     {out / 'result.json'}" + (f", {d['extra'].get('rrd')}" if d['extra'].get('rrd') else "")
          + (f", {raw_log['path']}" if raw_log.get("path") and not raw_log.get("error") else "")
          + "".join(f", {p}" for p in d["extra"].get("summary_png") or []))
    if d["extra"].get("summary_png_warning"):
        print(f"warning     {d['extra']['summary_png_warning']}")


def _check_run_options(args: argparse.Namespace) -> None:
    """Bad ``explore run`` option values as one-line errors, before anything is built."""
    _check_seed(args.seed)
    _check_seconds(args.max_sim_time, "--max-sim-time")
    if args.gui and sys.platform.startswith("linux") and not (
            os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigError("--gui needs a display (DISPLAY is not set); run headless without --gui")
    _writable_folder(Path(args.out), "--out")
    if args.rrd:
        rrd = Path(args.rrd)
        if rrd.is_dir():
            raise ConfigError(f"--rrd: '{rrd}' is a folder, expected a file name (e.g. {rrd / 'run.rrd'})")
        _writable_folder(rrd.parent, "--rrd")
    if args.log:
        from explore.app.rawlog.cli import check_log_option  # heavy: loaded only for this command

        check_log_option(Path(args.log))
        _writable_folder(Path(args.log).parent, "--log")
    if args.png:
        png = Path(args.png)
        if png.is_dir():
            raise ConfigError(f"--png: '{png}' is a folder, expected a file name (e.g. {png / 'summary.png'})")
        _writable_folder(png.parent, "--png")


def _check_seed(seed: int | None, option: str = "--seed") -> None:
    if seed is not None and seed < 0:
        raise ConfigError(f"{option} must be a non-negative integer, got {seed}")


def _check_seconds(value: float | None, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{option} must be a positive number of seconds, got {value:g}")


def _check_at_least(value: int | None, least: int, option: str) -> None:
    if value is not None and value < least:
        raise ConfigError(f"{option} must be >= {least}, got {value}")


def _writable_folder(folder: Path, option: str) -> None:
    """``folder`` exists as a writable folder or can be made (nothing is created here)."""
    existing = folder.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{option}: '{existing}' is a file, expected a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"{option}: folder '{existing}' is not writable")


def _cmd_plan_show(args: argparse.Namespace) -> int:
    from planner import load_plan  # heavy: loaded only for this command
    from planner.display import plan_dict, render_dot, render_unicode  # heavy: loaded only for this command
    from skills.library import SkillLibrary  # heavy: loaded only for this command

    plan = load_plan(args.plan, SkillLibrary.default())
    if args.json:
        _print_json(plan_dict(plan))
    else:
        print(render_dot(plan) if args.dot else render_unicode(plan))
    return 0


def _cmd_skills_list(args: argparse.Namespace) -> int:
    from skills.library import SkillLibrary, list_skills  # heavy: loaded only for this command

    if args.json:  # every skill as `explore skills show NAME --json` describes it
        library = SkillLibrary.default()
        _print_json([library.describe(n) for n in library.names()])
    else:
        print(list_skills())
    return 0


def _cmd_skills_show(args: argparse.Namespace) -> int:
    from skills.library import show_skill  # heavy: loaded only for this command

    if not args.name:
        raise ConfigError("'explore skills show' needs a skill name")
    print(show_skill(args.name, as_json=args.json))
    return 0


def _needs_action(parser: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    """The command of a parser whose actions are sub-commands (``explore plan``), given
    none: its own help on stdout, a one-line error (exit 2)."""
    actions = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))

    def call(args: argparse.Namespace) -> int:
        print(parser.format_help(), end="")
        raise ConfigError(f"'{parser.prog}' needs an action: {', '.join(actions.choices)}")

    return call


def _cmd_batch(args: argparse.Namespace) -> int:
    from explore.app.batch.aggregate import summary_text  # heavy: loaded only for this command
    from explore.app.batch.sweep import check_outputs, load_sweep, run_sweep  # heavy: loaded only for this command

    out = Path(args.out) if args.out else None
    plots = []
    for spec in args.plot or []:
        metric, sep, axis = spec.partition(":")
        if not sep or not metric or not axis:
            raise ConfigError(f"--plot {spec!r}: expected METRIC:AXIS")
        plots.append((metric, axis))
    _check_at_least(args.workers, 1, "--workers")
    if out is not None:
        _writable_folder(out, "--out")
    sweep = load_sweep(args.sweep, out_dir=out)
    if out is None:
        out = Path("results") / "batch" / sweep.name
        _writable_folder(out, "--out (default)")
    if sweep.file.skill is not None and not args.out:
        sweep = load_sweep(args.sweep, out_dir=out)  # its one-leaf plan next to the results
    check_outputs(sweep, plots, args.format)  # bad input before the notice: one line on stderr
    if not args.quiet:
        _announce_compile()
    outcome = run_sweep(sweep, out, workers=args.workers, ray_address=args.ray,
                        progress=not (args.quiet or args.json), table_format=args.format, plots=plots)
    if args.json:
        _print_json({"summary": outcome.summary, "written": {
            "table": outcome.table, "summary": outcome.summary_path, "plots": outcome.plots}})
    else:
        print(summary_text(outcome.summary))
        print(f"written     {outcome.table}, {outcome.summary_path}"
              + "".join(f", {p}" for p in outcome.plots))
    return 1 if outcome.failed else 0


#: ``explore bench NAME`` runs ``bench.NAME.bench_NAME()`` (in this order in the help text).
BENCHES: tuple[str, ...] = (
    "sim", "sensor", "features", "contacts", "edge", "combined", "run", "batch", "bow",
    "interpret", "safety", "fuzz", "soak", "edge_anywhere", "calibration", "replay",
)


#: benches that run no simulation (no kernel compile to announce; ``features`` compiles the
#: tactile kernels alone and measures that itself; ``bow`` simulates only to collect a
#: missing dataset)
_BENCHES_WITHOUT_SIM = frozenset({"fuzz", "interpret", "features", "bow"})


def _announce_compile() -> None:
    """A first run's kernel compile, said on stderr before it starts (:mod:`explore.app.kernels`)."""
    from explore.app.kernels import announce_compile  # heavy: loaded only for this command

    announce_compile()


def _bench_registry() -> dict[str, Callable[..., dict]]:
    def runner(name: str) -> Callable[..., dict]:
        def call(**kwargs: object) -> dict:
            return getattr(importlib.import_module(f"bench.{name}"), f"bench_{name}")(**kwargs)

        return call

    return {name: runner(name) for name in BENCHES}


def _evidence_line(ev: dict) -> str:
    """One line of an edge's evidence (``fit_edge``): located contacts by kind and tactile
    type, bounds and face contacts left out, the rms about the line."""
    kinds = ", ".join(f"{k} {v}" for k, v in (ev.get("contacts") or {}).items())
    types = ", ".join(f"{k} {v}" for k, v in (ev.get("types") or {}).items())
    rms = ev.get("curve_rms_m", ev.get("rms_m"))
    return (f"{kinds} ({types}); {ev.get('bounds', 0)} bounds, {ev.get('face_contacts', 0)} face contacts "
            f"left out; rms {rms * 1e3:.1f} mm" if rms is not None else f"{kinds} ({types})")


def _cmd_bench(args: argparse.Namespace) -> int:
    benches = _bench_registry()
    if args.name not in benches:
        raise ConfigError(f"unknown benchmark {args.name!r}" + did_you_mean(args.name, benches))
    kwargs = {}
    if args.sim_minutes is not None:
        if args.name != "soak":
            raise ConfigError(f"--sim-minutes applies to 'explore bench soak', not {args.name!r}")
        if not (math.isfinite(args.sim_minutes) and args.sim_minutes > 0):
            raise ConfigError(f"--sim-minutes must be a positive number, got {args.sim_minutes:g}")
        kwargs["sim_minutes"] = args.sim_minutes
    if args.ft_sensor is not None:
        if args.name not in ("contacts", "edge"):
            raise ConfigError(f"--ft-sensor applies to 'explore bench contacts' and 'edge', not {args.name!r}")
        from sim.sensor_files import load_sensor_file  # heavy: loaded only for this command

        if load_sensor_file(args.ft_sensor).force_torque is None:
            raise ConfigError(f"--ft-sensor {args.ft_sensor!r}: the sensor file has no force_torque section")
        kwargs["ft_sensor"] = args.ft_sensor
    runs = {"seed": args.seed, "runs": args.runs, "workers": args.workers, "max_sim_time_s": args.max_sim_time}
    if args.name == "replay" and args.max_sim_time is not None:  # replay: the logged run's cap only
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs["max_sim_time_s"] = args.max_sim_time
        runs["max_sim_time_s"] = None
    if args.name == "run" and args.max_sim_time is not None:  # bench run: every run cut short
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs["max_sim_time_s"] = runs.pop("max_sim_time_s")
    if any(v is not None for v in runs.values()):  # the options of the run-many benches
        if args.name != "edge_anywhere":
            raise ConfigError(f"--seed, --runs, --workers, --max-sim-time apply to 'explore bench edge_anywhere' "
                              f"(--max-sim-time to 'run' and 'replay' too), not {args.name!r}")
        _check_seed(args.seed)
        _check_at_least(args.runs, 1, "--runs")
        _check_at_least(args.workers, 1, "--workers")
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs.update({k: v for k, v in runs.items() if v is not None})
    kwargs["progress"] = not args.json  # a bar on stderr when it is a terminal (explore.app.progress)
    if args.name not in _BENCHES_WITHOUT_SIM:
        _announce_compile()
    result = benches[args.name](**kwargs)
    if args.json:
        _print_json(result)
    else:
        print("\n".join(bench_text(result)))
    return 0


#: the widest line ``explore bench NAME`` prints without ``--json``
TEXT_WIDTH = 100
_TABLE_ROWS = 12


def _scalar_text(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        text = f"{v:.6g}"
        return text + ".0" if text.lstrip("-").isdigit() else text  # 18.0, not 18
    if isinstance(v, (list, tuple)) and all(not isinstance(x, (dict, list, tuple)) for x in v):
        return "[" + ", ".join(_scalar_text(x) for x in v) + "]"
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, separators=(",", ":"), default=str)
    return str(v)


def _clip(line: str, width: int, more: str = "") -> str:
    """``line`` cut to ``width`` characters; what was cut is said by ``…`` and ``more``."""
    if len(line) <= width:
        return line
    tail = "…" + (f" ({more})" if more else "")
    return line[: max(0, width - len(tail))] + tail


def bench_text(result: dict, width: int = TEXT_WIDTH) -> list[str]:
    """A benchmark's result as short readable lines: nested mappings as dotted keys, a list
    of rows as a small table (the first :data:`_TABLE_ROWS`), every line at most ``width``
    characters (``--json`` has everything)."""
    items: list[tuple[str, object]] = []

    def flatten(key: str, v: object) -> None:
        if isinstance(v, dict) and v:
            for k, x in v.items():
                flatten(f"{key}.{k}" if key else str(k), x)
        else:
            items.append((key, v))

    flatten("", result)
    key_w = min(40, max((len(k) for k, v in items if not _is_rows(v)), default=0))
    lines: list[str] = []
    for key, v in items:
        if _is_rows(v):
            lines.append(f"{key}: {len(v)} rows")  # type: ignore[arg-type]
            lines.extend(_table(v, width, indent="  "))  # type: ignore[arg-type]
            continue
        n = len(v) if isinstance(v, (list, tuple)) else 0
        lines.append(_clip(f"{key:<{key_w}}  {_scalar_text(v)}", width, f"{n} values, --json" if n else "--json"))
    return lines


def _is_rows(v: object) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(r, dict) for r in v)


def _table(rows: list[dict], width: int, indent: str) -> list[str]:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    shown = rows[:_TABLE_ROWS]
    cells = [[_scalar_text(r.get(c)) for c in columns] for r in shown]
    widths = [max(len(str(c)), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    out = [_clip(indent + "  ".join(f"{c:<{w}}" for c, w in zip(columns, widths, strict=False)).rstrip(), width)]
    out += [_clip(indent + "  ".join(f"{x:<{w}}" for x, w in zip(row, widths, strict=False)).rstrip(), width) for row in cells]
    if len(rows) > len(shown):
        out.append(f"{indent}... and {len(rows) - len(shown)} more (--json)")
    return out


def _cmd_dataset_collect(args: argparse.Namespace) -> int:
    from explore.app.dataset import collect  # heavy: loaded only for this command
    from sim.bow_collect import BOW_OBJECT_NAMES  # heavy: loaded only for this command
    from sim.scene import OBJECT_FILES  # heavy: loaded only for this command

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
    doc = read_manifest(args.folder)
    by_object: dict[str, dict[str, int]] = {}
    for e in doc["runs"]:
        d = by_object.setdefault(e["object"], {"train": 0, "test": 0})
        d[e["split"]] += int(e["n_frames"])
    if args.json:
        _print_json({"folder": args.folder, "sensor": doc["sensor"], "rows": doc["rows"], "cols": doc["cols"],
                     "objects": len(doc["objects"]), "runs": len(doc["runs"]), "frames": by_object})
        return 0
    print(f"{args.folder}: sensor {doc['sensor']} ({doc['rows']} x {doc['cols']}), "
          f"{len(doc['objects'])} objects, {len(doc['runs'])} runs")
    for name, d in by_object.items():
        print(f"  {name:<24} train {d['train']:>5}  test {d['test']:>5}")
    return 0


class _ArgumentError(Exception):
    pass


def _nonempty(what: str) -> Callable[[str], str]:
    """An argparse ``type`` for a path or name: an empty (or blank) one is a usage error;
    ``--out ""`` would otherwise write into the working directory."""

    def check(value: str) -> str:
        if not value.strip():
            raise argparse.ArgumentTypeError(f"expected a non-empty {what}, got {value!r}")
        return value

    check.__name__ = what
    return check


_PATH = _nonempty("path")


class _Parser(argparse.ArgumentParser):
    """Every parser of ``explore`` (sub-parsers inherit the class): an option is spelt out in
    full (``--se`` is not taken for ``--seed``), a usage error is one line, and every
    command's parser takes the global options too (:class:`_Commands`)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)
        self.register("action", "parsers", _Commands)

    def error(self, message: str) -> NoReturn:  # one line, no usage dump
        raise _ArgumentError(message)


class _Commands(argparse._SubParsersAction):
    """Sub-commands whose parsers also take ``-v`` and ``--version``."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        parser = super().add_parser(name, **kwargs)
        _global_options(parser, top=False)
        return parser


@functools.lru_cache(maxsize=1)
def package_version() -> str:
    """The installed package's version (its metadata); the source tree's when not installed."""
    try:
        return version("explore")
    except PackageNotFoundError:
        return explore.__version__


def _global_options(parser: argparse.ArgumentParser, *, top: bool) -> None:
    """``-v`` and ``--version``, on the top parser and on every command's, so that
    ``explore run default -v`` is ``explore -v run default``. Below the top their default is
    left out of the namespace: a command's parser must not reset a ``-v`` given before it."""
    default = False if top else argparse.SUPPRESS
    parser.add_argument("-v", "--verbose", action="store_true", default=default, help="log at INFO level")
    parser.add_argument("--version", action="version", version=f"explore {package_version()}",
                        help="print the version and exit")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="explore", description="Autonomous haptic exploration with a robot arm.")
    _global_options(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    v = sub.add_parser("validate", help="check YAML files (robot, sensor, scene, object, skill, plan)")
    v.add_argument("paths", nargs="*", type=_PATH, help="files to check")
    v.add_argument("--all", action="store_true", help="also check every shipped file")
    v.add_argument("--json", action="store_true", help="print one JSON object: every file's kind, problems, warnings")
    v.set_defaults(func=_cmd_validate)

    r = sub.add_parser("run", help="run an exploration plan (headless by default)")
    r.add_argument("plan", type=_PATH, help="shipped plan name (see planner/plans) or a plan file")
    r.add_argument("--seed", type=int, default=None, help="override the plan's seed")
    r.add_argument("--out", default="results", type=_PATH, help="output folder for result.json (default: results)")
    r.add_argument("--rrd", default=None, type=_PATH, help="Rerun recording file (default: OUT/run.rrd)")
    r.add_argument("--spawn", action="store_true", help="also stream to a spawned Rerun viewer")
    r.add_argument("--connect", default=None, type=_nonempty("address"), metavar="ADDRESS",
                   help="also stream to a Rerun viewer running at this gRPC address "
                        "(e.g. rerun+http://127.0.0.1:9876/proxy)")
    r.add_argument("--serve-web", action="store_true",
                   help="also serve Rerun's web viewer from this process (its address is printed; "
                        "it serves on after the run until Ctrl-C)")
    r.add_argument("--no-record", action="store_true", help="write no .rrd")
    r.add_argument("--png", default=None, type=_PATH, metavar="FILE",
                   help="also write the run's picture (OUT/summary.png) to FILE")
    r.add_argument("--no-png", action="store_true", help="write no OUT/summary.png (the picture costs ~1 s)")
    r.add_argument("--gui", action="store_true", help="open the PyBullet GUI (needs a display)")
    r.add_argument("--max-sim-time", type=float, default=None, help="override the plan's sim-time limit, s")
    r.add_argument("--robot", default=None, type=_nonempty("robot name or file"), metavar="NAME|FILE",
                   help="run with this arm instead of the plan's: a shipped robot (sim/robots: "
                        "iiwa, panda) or a robot YAML file")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no compile notice")
    r.add_argument("--json", action="store_true", help="print result.json's content instead of the summary")
    r.add_argument("--fault", action="append", default=[], metavar="NAME=VALUE",
                   help="inject a fault (repeatable), e.g. tactile_dropout=0.3; see docs/safety.md")
    r.add_argument("--log", default=None, type=_PATH, metavar="FILE.mcap",
                   help="also write the raw log: every tick's readings and commands as ROS 2 messages "
                        "(docs/real_data.md)")
    r.set_defaults(func=_cmd_run)

    rp = sub.add_parser("replay", help="run the haptic layer over a raw log (MCAP or rosbag2), offline")
    rp.add_argument("log", type=_PATH, help="an MCAP file (explore run --log) or a rosbag2 bag")
    rp.add_argument("--sensor", default=None, type=_nonempty("sensor name or file"), metavar="SENSOR",
                    help="the sensor file (shipped name or path) instead of the log's sensor specs")
    rp.add_argument("--topics", default=None, type=_PATH, metavar="MAP.yaml",
                    help="topic map: the robot's own topic and frame names (docs/real_data.md)")
    rp.add_argument("--out", default="results", type=_PATH, help="output folder (default: results)")
    rp.add_argument("--no-record", action="store_true", help="write no OUT/replay.rrd")
    rp.add_argument("--json", action="store_true", help="print result.json's content instead of the summary")
    rp.set_defaults(func=_cmd_replay)

    pl = sub.add_parser("plan", help="inspect plans")
    plsub = pl.add_subparsers(dest="plan_command", metavar="ACTION")
    pl.set_defaults(func=_needs_action(pl))
    ps = plsub.add_parser("show", help="print a plan's tree")
    ps.add_argument("plan", type=_PATH, help="shipped plan name (see planner/plans) or a plan file")
    form = ps.add_mutually_exclusive_group()
    form.add_argument("--dot", action="store_true", help="Graphviz dot instead of unicode")
    form.add_argument("--json", action="store_true", help="print one JSON object: the header and the tree")
    ps.set_defaults(func=_cmd_plan_show)

    sk = sub.add_parser("skills", help="the skill library")
    sksub = sk.add_subparsers(dest="skills_command", metavar="ACTION")
    sk.set_defaults(func=_needs_action(sk))
    skl = sksub.add_parser("list", help="one line per skill: name, kind, what it does")
    skl.add_argument("--json", action="store_true", help="print one JSON list: every skill as 'show --json'")
    skl.set_defaults(func=_cmd_skills_list)
    sks = sksub.add_parser("show", help="a skill's parameters (type, unit, default, range) and outputs")
    sks.add_argument("name", nargs="?", help="the skill's name")
    sks.add_argument("--json", action="store_true", help="print one JSON object")
    sks.set_defaults(func=_cmd_skills_show)

    bt = sub.add_parser("batch", help="run a sweep (kind: sweep) on local processes or Ray")
    bt.add_argument("sweep", type=_PATH, help="shipped sweep name (see planner/sweeps) or a sweep file")
    bt.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    bt.add_argument("--ray", nargs="?", const="local", default=None, type=_nonempty("address"),
                    metavar="ADDRESS",
                    help="run episodes as Ray tasks: a local Ray instance, or a cluster ADDRESS")
    bt.add_argument("--out", default=None, type=_PATH, help="output folder (default: results/batch/SWEEP); "
                    "finished episodes in it are not run again")
    bt.add_argument("--format", choices=["csv", "parquet"], default="csv", help="table format")
    bt.add_argument("--plot", action="append", metavar="METRIC:AXIS",
                    help="also plot METRIC against AXIS as PNG (repeatable)")
    bt.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    bt.add_argument("--json", action="store_true", help="print one JSON object: the summary and the files written")
    bt.set_defaults(func=_cmd_batch)

    ds = sub.add_parser("dataset", help="tactile datasets (docs/datasets.md)")
    dssub = ds.add_subparsers(dest="dataset_command", metavar="ACTION")
    ds.set_defaults(func=_needs_action(ds))
    dc = dssub.add_parser("collect", help="collect the simulated 18-object bag-of-words dataset (resumable)")
    dc.add_argument("--out", default="data/bow_sim", type=_PATH, help="dataset folder (default: data/bow_sim)")
    dc.add_argument("--workers", type=int, default=None, help="processes (default: one per core)")
    dc.add_argument("--presses", type=int, default=80, help="presses per exploration run (default: 80)")
    dc.add_argument("--runs", type=int, default=5, help="runs per object, the last is the test run (default: 5)")
    dc.add_argument("--seed", type=int, default=0, help="collection seed (default: 0)")
    dc.add_argument("--objects", nargs="+", default=None, type=_nonempty("object name"),
                    help="object names (default: the 18 bow_* objects)")
    dc.add_argument("--ray", default=None, type=_nonempty("address"), metavar="ADDRESS",
                    help="run the episodes on Ray ('local', 'auto', ...)")
    dc.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    dc.add_argument("--json", action="store_true", help="print one JSON object: folder, runs, frames, time")
    dc.set_defaults(func=_cmd_dataset_collect)
    di = dssub.add_parser("info", help="summarise a dataset folder")
    di.add_argument("folder", nargs="?", default="data/bow_sim", type=_PATH,
                    help="the dataset folder (default: data/bow_sim)")
    di.add_argument("--json", action="store_true", help="print one JSON object: sensor, runs, frames per object")
    di.set_defaults(func=_cmd_dataset_info)

    from explore.app.calibrate import add_parser as _add_calibrate  # explore calibrate (its own module)

    _add_calibrate(sub, _PATH)

    b = sub.add_parser("bench", help="benchmarks that print measured figures")
    b.add_argument("name", help=" | ".join(_bench_registry()))
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--sim-minutes", type=float, default=None,
                   help="soak: simulated minutes to run (default 30)")
    b.add_argument("--ft-sensor", default=None, type=_nonempty("sensor name or file"), metavar="SENSOR",
                   help="contacts, edge: the F/T sensor file (shipped name or path; "
                        "default: ftc50_40 for contacts, ftc50_40_drift for edge)")
    b.add_argument("--seed", type=int, default=None, help="edge_anywhere: seed of the drawn poses (default 0)")
    b.add_argument("--runs", type=int, default=None, help="edge_anywhere: poses per case (default 40)")
    b.add_argument("--workers", type=int, default=None, help="edge_anywhere: processes (default: one per core)")
    b.add_argument("--max-sim-time", type=float, default=None,
                   help="edge_anywhere, replay, run: sim-time cap of each run, s (default: the plan's limit)")
    b.set_defaults(func=_cmd_bench)
    return parser


def _import_pybullet_quietly() -> None:
    """Import PyBullet with its banner dropped: its C module writes ``pybullet build time:
    ...`` to file descriptor 2 when first imported, a second line on stderr next to a
    one-line error."""
    if "pybullet" in sys.modules:
        return
    sys.stderr.flush()
    saved = os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except _ArgumentError as exc:
        print(f"explore: error: {exc} (see 'explore --help')", file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help, --version: printed, nothing to run
        return exc.code if isinstance(exc.code, int) else 0
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        _import_pybullet_quietly()
        code = int(args.func(args) or 0)
        sys.stdout.flush()  # a reader that has left is found here, inside the try
        return code
    except ExploreError as exc:
        print(f"explore: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("explore: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `explore ... | head`: the reader left; no traceback, no flush error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # the shell's code for SIGPIPE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
