"""Bad ``explore`` command lines, generated from its parser (:func:`cli_cases`), each run
through ``explore.app.cli.main`` in this process (:func:`check_cli`) with the real work
replaced by :class:`WouldRun` (:func:`no_work`), and counted (:func:`run_cli_fuzz`)."""
from __future__ import annotations

import argparse
import contextlib
import io
import logging
import os
import random
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence
from unittest import mock

import explore.app.cli as cli
from explore.app.cli import _import_pybullet_quietly, build_parser


class WouldRun(BaseException):
    """A command got past its checks to its real work (:func:`no_work`). A BaseException, so
    that no ``except Exception`` on the way turns it into an ordinary error."""


@contextlib.contextmanager
def no_work() -> Iterator[None]:
    """While inside: every way ``explore`` starts real work raises :class:`WouldRun` — the
    simulated world of a run, the episodes of a batch or a dataset collection, any
    benchmark. What a command checks before that still runs."""
    # deferred: these load PyBullet, whose banner run_cli_fuzz drops by importing it quietly first
    import explore.app.batch.executor as executor

    # deferred: these load PyBullet, whose banner run_cli_fuzz drops by importing it quietly first
    import explore.app.cli.benches as benches

    # deferred: these load PyBullet, whose banner run_cli_fuzz drops by importing it quietly first
    import explore.app.dataset as bow_dataset

    # deferred: these load PyBullet, whose banner run_cli_fuzz drops by importing it quietly first
    import explore.app.run as run

    def stop(what: str) -> Callable[..., Any]:
        def call(*args: Any, **kwargs: Any) -> Any:
            raise WouldRun(what)

        return call

    with contextlib.ExitStack() as stack:
        stack.enter_context(mock.patch.object(run, "World", stop("a simulated run")))
        stack.enter_context(mock.patch.object(executor, "run_episodes", stop("batch episodes")))
        stack.enter_context(mock.patch.object(bow_dataset, "run_episodes", stop("a dataset collection")))
        stack.enter_context(mock.patch.object(
            benches, "_bench_registry", lambda: {n: stop(f"benchmark {n}") for n in benches.BENCHES}))
        yield


#: a command line each command accepts (its required arguments), to which a case adds one bad part
_BASES: dict[tuple[str, ...], list[str]] = {
    (): [],
    ("validate",): ["validate", "{robot}"],
    ("run",): ["run", "default"],
    ("plan", "show"): ["plan", "show", "default"],
    ("skills", "list"): ["skills", "list"],
    ("skills", "show"): ["skills", "show", "approach"],
    ("batch",): ["batch", "approach_force"],
    ("dataset", "collect"): ["dataset", "collect"],
    ("dataset", "info"): ["dataset", "info", "data/bow_sim"],
    ("bench",): ["bench", "sim"],
    ("replay",): ["replay", "{file}"],
}


#: options that belong to some benchmarks: the case runs with one of them
_OPTION_BASES: dict[tuple[tuple[str, ...], str], list[str]] = {
    (("bench",), "--sim-minutes"): ["bench", "soak"],
    (("bench",), "--ft-sensor"): ["bench", "contacts"],
    **{(("bench",), o): ["bench", "edge_anywhere"] for o in ("--seed", "--runs", "--workers", "--max-sim-time")},
}


#: bad values of options whose type says little ({file}: a file, {dir}: a folder)
_BAD_VALUES: dict[str, list[str]] = {
    "out": ["{file}", "{file}/sub"],
    "rrd": ["{dir}", "{file}/x.rrd"],
    "robot": ["nosuch_robot", "missing/robot.yaml", "{file}"],
    "ft_sensor": ["nosuch_sensor", "wts0614"],
    "fault": ["x", "=1", "nosuch=1", "dead_taxels=abc", "tactile_dropout=-0.5"],
    "plot": ["y", ":", "y:nosuch_axis"],
    "objects": ["nosuch_object"],
    "plan": ["nosuch_plan", "missing/plan.yaml", "{file}"],
    "sweep": ["nosuch_sweep", "missing/sweep.yaml", "{file}"],
    "folder": ["nosuch_folder", "{file}"],
    "name": ["nosuch", "SIM"],
    "log": ["{file}", "{dir}", "run.bag", "{file}/run.mcap"],
    "topics": ["missing/map.yaml", "{file}", "{dir}"],
    "sensor": ["nosuch_sensor", "missing/sensor.yaml", "{file}"],
}


def _commands(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()
              ) -> Iterable[tuple[tuple[str, ...], argparse.ArgumentParser]]:
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _commands(sub, path + (name,))


def _subcommands(parser: argparse.ArgumentParser) -> list[str]:
    return [n for a in parser._actions if isinstance(a, argparse._SubParsersAction) for n in a.choices]


def _typed_bad_values(action: argparse.Action) -> list[str]:
    if action.choices is not None:
        return ["nosuch", ""]
    if action.type is int:
        return ["abc", "1.5", "", "-1", "1e3"]
    if action.type is float:
        return ["x", "", "nan", "inf", "-inf", "-1", "0"]
    return ["", " "]


def _good_value(action: argparse.Action) -> str:
    if action.choices is not None:
        return str(next(iter(action.choices)))
    return {int: "1", float: "1.5"}.get(action.type, "x")  # type: ignore[call-overload]


def _misspelt(option: str) -> list[str]:
    name = option[2:]
    out = [option + option[-1], "--" + name.upper(), "-" + option]
    if "-" in name:
        out.append("--" + name.replace("-", "_"))
    elif len(name) > 2:
        out.append("--" + name[1] + name[0] + name[2:])  # two letters swapped
    return out


def cli_cases() -> list[tuple[str, ...]]:
    """Bad ``explore`` command lines, from the parser itself (module doc); ``{file}``,
    ``{dir}`` and ``{robot}`` stand for an existing file, folder and robot YAML."""
    top = build_parser()
    cases: list[tuple[str, ...]] = []

    def add(*argv: str) -> None:
        if argv not in cases:
            cases.append(argv)

    for path, parser in _commands(top):
        subs = _subcommands(parser)
        if subs and path:
            add(*path)  # an action missing
        for name in subs:
            add(*path, name[:-1] or "x")  # misspelt and unknown commands and actions
            add(*path, name + name[-1])
            add(*path, name.upper())
        add(*path, "frobnicate")
        base = _BASES.get(path)
        if base is None:
            continue
        positionals = [a for a in parser._actions if not a.option_strings
                       and not isinstance(a, argparse._SubParsersAction)]
        for k, action in enumerate(positionals):  # a required argument missing, empty or bad
            given = base[len(path):]
            if action.nargs is None and k < len(given):
                add(*path, *given[:k])
                for bad in ["", " "] + _BAD_VALUES.get(action.dest, []):
                    add(*path, *given[:k], bad, *given[k + 1:])
        add(*base, "-Z")
        add(*base, "stray_argument")
        longs = [(o, a) for a in parser._actions for o in a.option_strings
                 if o.startswith("--") and o not in ("--help",)]
        known = {o for o, _ in longs}
        for option, action in longs:
            start = _OPTION_BASES.get((path, option), base)
            takes_value = action.nargs != 0
            value = [_good_value(action)] if takes_value else []
            cut = sorted({3, 4, len(option) - 1})
            for n in cut:  # abbreviated
                short = option[:n]
                if short not in known and len(short) > 2:
                    add(*start, short, *value)
            for wrong in _misspelt(option):
                if wrong not in known:
                    add(*start, wrong, *value)
            if not takes_value:
                add(*start, f"{option}=1")
                continue
            if action.nargs not in ("?", "*"):
                add(*start, option)  # its value missing
            bad_values = _typed_bad_values(action) + _BAD_VALUES.get(action.dest, [])
            for v in dict.fromkeys(bad_values):
                add(*start, option, v)
    return cases


@dataclass(frozen=True)
class CliOutcome:
    """What ``explore.app.cli.main(argv)`` did: its exit code, what it printed, an exception
    that left it (``raised``), the work it would have started (``ran``)."""

    argv: tuple[str, ...]
    code: int | None
    stdout: str
    stderr: str
    raised: str | None = None
    ran: str | None = None

    @property
    def problems(self) -> list[str]:
        """``traceback``, ``wrong_exit``, ``multiline_error``: what is wrong, or nothing."""
        out = []
        if self.raised is not None or "Traceback (most recent call last)" in self.stdout + self.stderr:
            out.append("traceback")
        if self.ran is not None or (self.raised is None and self.code != 2):
            out.append("wrong_exit")
        lines = [ln for ln in self.stderr.splitlines() if ln.strip()]
        if self.raised is None and self.ran is None and (
                len(lines) != 1 or not lines[0].startswith("explore: error: ")):
            out.append("multiline_error")
        return out


def check_cli(argv: Sequence[str]) -> CliOutcome:
    """Run ``explore.app.cli.main(argv)`` here, its stdout, stderr and warnings logged captured,
    under :func:`no_work`."""
    out, err = io.StringIO(), io.StringIO()
    handler = logging.StreamHandler(err)
    handler.setLevel(logging.WARNING)
    root = logging.getLogger()
    root.addHandler(handler)
    code: int | None = None
    raised = ran = None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), no_work():
            code = cli.main(list(argv))
    except WouldRun as exc:
        ran = str(exc)
    except BaseException as exc:  # noqa: BLE001 - counting is the point
        if isinstance(exc, KeyboardInterrupt):
            raise
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"
        raised = f"{type(exc).__name__} at {where}: {str(exc)[:200]}"
    finally:
        root.removeHandler(handler)
    return CliOutcome(tuple(argv), code, out.getvalue(), err.getvalue(), raised, ran)


@dataclass
class CliReport:
    cli_cases: int = 0
    cli_tracebacks: int = 0
    cli_multiline_errors: int = 0
    cli_wrong_exit: int = 0
    cli_failures: list[dict[str, Any]] = field(default_factory=list)
    cli_wall_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"cli_cases": self.cli_cases, "cli_tracebacks": self.cli_tracebacks,
                "cli_multiline_errors": self.cli_multiline_errors, "cli_wrong_exit": self.cli_wrong_exit,
                "cli_failures": list(self.cli_failures), "cli_wall_time_s": round(self.cli_wall_time_s, 2)}


def run_cli_fuzz(max_cases: int | None = None, seed: int = 0,
                 cases: Iterable[Sequence[str]] | None = None,
                 on_case: Callable[[int, int], None] | None = None) -> CliReport:
    """Every case of :func:`cli_cases` (or ``cases``; a seeded sample of ``max_cases`` of
    them) through :func:`check_cli`, in a scratch working directory holding a file, a
    folder and a robot file for the placeholders; returns the counts and every offender.
    ``on_case(done, total)`` after each case."""
    todo = [tuple(c) for c in (cases if cases is not None else cli_cases())]
    if max_cases is not None and max_cases < len(todo):
        todo = random.Random(seed).sample(todo, max_cases)
    _import_pybullet_quietly()
    report = CliReport()
    t0 = time.perf_counter()
    here = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="explore-cli-fuzz-") as tmp:
        work = Path(tmp)
        (work / "a_file").write_text("x\n")
        (work / "a_dir").mkdir()
        robot = Path(__file__).resolve().parents[2] / "sim" / "robots" / "iiwa.yaml"
        names = {"file": "a_file", "dir": "a_dir", "robot": str(robot)}
        os.chdir(work)
        try:
            for case in todo:
                argv = [a.format(**names) for a in case]
                out = check_cli(argv)
                report.cli_cases += 1
                if on_case is not None:
                    on_case(report.cli_cases, len(todo))
                problems = out.problems
                report.cli_tracebacks += "traceback" in problems
                report.cli_wrong_exit += "wrong_exit" in problems
                report.cli_multiline_errors += "multiline_error" in problems
                if problems:
                    report.cli_failures.append({
                        "argv": argv, "problems": problems, "code": out.code, "raised": out.raised,
                        "ran": out.ran, "stderr": out.stderr[:300]})
        finally:
            os.chdir(here)
    report.cli_wall_time_s = time.perf_counter() - t0
    return report
