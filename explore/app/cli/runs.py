"""``explore run`` (one plan, simulated) and ``explore replay`` (the haptic layer over a raw
log), and the checks of their options."""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from explore.app.cli.checks import _check_seconds, _check_seed, _writable_folder
from explore.app.cli.output import _print_json, _print_run_summary
from explore.app.rawlog.cli import check_log_option, replay_command
from explore.errors import ConfigError


def _cmd_run(args: argparse.Namespace) -> int:
    # deferred: rich (via explore.app.progress) adds to explore --help, loaded only for this command
    from explore.app.kernels import CompileTimer

    # deferred: rich adds to explore --help, loaded only for this command
    from explore.app.progress import RunBar, RunTimes

    # deferred: heavy (planner, simulator), loaded only for this command
    from explore.app.run import USER_INTERRUPT, RunOptions, run_plan

    # deferred: heavy (rerun's web viewer), loaded only for this command
    from explore.app.viewers import check_address, keep_serving, serve_web

    _check_run_options(args)
    if args.connect is not None:
        check_address(args.connect)
    faults = None
    if args.fault:
        from sim.faults import parse_fault_args  # deferred: heavy (PyBullet), loaded only for this command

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
    _writable_folder(Path(args.out), "--out")
    d = replay_command(args.log, sensor=args.sensor, topics=args.topics, out=Path(args.out),
                       record=not args.no_record)
    if args.json:
        _print_json(d)
    else:
        _print_run_summary(d, Path(args.out))
    return 0 if d["status"] == "success" else 1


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
        check_log_option(Path(args.log))
        _writable_folder(Path(args.log).parent, "--log")
    if args.png:
        png = Path(args.png)
        if png.is_dir():
            raise ConfigError(f"--png: '{png}' is a folder, expected a file name (e.g. {png / 'summary.png'})")
        _writable_folder(png.parent, "--png")
