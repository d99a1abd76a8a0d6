"""The argument parser of ``explore``: every command, its arguments and options, the global
``-v`` and ``--version``; a usage error is one line (:class:`_ArgumentError`)."""
from __future__ import annotations

import argparse
import functools
from importlib.metadata import PackageNotFoundError, version
from typing import Any, Callable, NoReturn

import explore
from explore.app.cli.batch import _cmd_batch
from explore.app.cli.benches import _bench_registry, _cmd_bench
from explore.app.cli.dataset import _cmd_dataset_collect, _cmd_dataset_info
from explore.app.cli.runs import _cmd_replay, _cmd_run
from explore.app.cli.show import _cmd_plan_show, _cmd_skills_list, _cmd_skills_show
from explore.app.cli.validate import _cmd_validate
from explore.errors import ConfigError


def _needs_action(parser: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    """The command of a parser whose actions are sub-commands (``explore plan``), given
    none: its own help on stdout, a one-line error (exit 2)."""
    actions = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))

    def call(args: argparse.Namespace) -> int:
        print(parser.format_help(), end="")
        raise ConfigError(f"'{parser.prog}' needs an action: {', '.join(actions.choices)}")

    return call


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


def _add_validate(sub: argparse._SubParsersAction) -> None:
    """``explore validate``: the files to check."""
    v = sub.add_parser("validate", help="check YAML files (robot, sensor, scene, object, skill, plan)")
    v.add_argument("paths", nargs="*", type=_PATH, help="files to check")
    v.add_argument("--all", action="store_true", help="also check every shipped file")
    v.add_argument("--json", action="store_true", help="print one JSON object: every file's kind, problems, warnings")
    v.set_defaults(func=_cmd_validate)


def _add_run(sub: argparse._SubParsersAction) -> None:
    """``explore run``: the plan, its overrides and the outputs."""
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


def _add_replay(sub: argparse._SubParsersAction) -> None:
    """``explore replay``: the raw log, its sensor and topics, the outputs."""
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


def _add_plan(sub: argparse._SubParsersAction) -> None:
    """``explore plan show``."""
    pl = sub.add_parser("plan", help="inspect plans")
    plsub = pl.add_subparsers(dest="plan_command", metavar="ACTION")
    pl.set_defaults(func=_needs_action(pl))
    ps = plsub.add_parser("show", help="print a plan's tree")
    ps.add_argument("plan", type=_PATH, help="shipped plan name (see planner/plans) or a plan file")
    form = ps.add_mutually_exclusive_group()
    form.add_argument("--dot", action="store_true", help="Graphviz dot instead of unicode")
    form.add_argument("--json", action="store_true", help="print one JSON object: the header and the tree")
    ps.set_defaults(func=_cmd_plan_show)


def _add_skills(sub: argparse._SubParsersAction) -> None:
    """``explore skills list|show``."""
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


def _add_batch(sub: argparse._SubParsersAction) -> None:
    """``explore batch``: the sweep, its workers and outputs."""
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


def _add_dataset(sub: argparse._SubParsersAction) -> None:
    """``explore dataset collect|info``."""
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


def _add_bench(sub: argparse._SubParsersAction) -> None:
    """``explore bench``: the bench's name and the options some benches take."""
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
    b.add_argument("--seeds", type=int, nargs="+", default=None, metavar="SEED",
                   help="safety: the seeds each plan runs under each fault (default 0 1 2)")
    b.add_argument("--plans", nargs="+", default=None, metavar="PLAN",
                   help="safety: the shipped plans to run (default: every one)")
    b.set_defaults(func=_cmd_bench)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``explore``: the global options and every command, one ``_add_*`` each
    (``explore calibrate`` from its own module), in the order ``--help`` lists them."""
    parser = _Parser(prog="explore", description="Autonomous haptic exploration with a robot arm.")
    _global_options(parser, top=True)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    _add_validate(sub)
    _add_run(sub)
    _add_replay(sub)
    _add_plan(sub)
    _add_skills(sub)
    _add_batch(sub)
    _add_dataset(sub)

    # deferred: explore.app.calibrate (scipy.stats) loads when the parser is built, not on import
    from explore.app.calibrate import add_parser as _add_calibrate

    _add_calibrate(sub, _PATH)

    _add_bench(sub)
    return parser
