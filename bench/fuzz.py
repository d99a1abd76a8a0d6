"""Mutation fuzzing of every YAML loader: ``explore bench fuzz --json`` and ``tests/test_fuzz_loaders.py``.

Each shipped YAML file (``explore.app.cli.shipped_files()``) is mutated by a hypothesis strategy
(:func:`mutants`) — keys deleted, duplicated or renamed, values swapped for other types,
out-of-range, NaN/inf, huge or empty values, lists made shorter or longer, deep nesting,
unknown kinds, dangling references, include cycles (plans), and text damage: truncation,
broken indentation, stray YAML syntax, non-UTF-8 bytes — and handed to the loader of its
``kind:`` (:func:`load_any`, what ``explore validate`` does). An outcome is fine when the
file loads or the loader raises :class:`~explore.errors.ExploreError` with a one-line message
naming ``file:line``. Any other exception is *uncaught*; an ExploreError without
``file:line`` is an *error without location*. Both must stay at zero.

Mutants are written into a copy of the original's folder (so relative references and
includes resolve as they would for the shipped file). Hypothesis runs with a fixed
``@seed`` and no example database, so a run is reproducible.

The second part fuzzes the command line (:func:`cli_cases`, :func:`run_cli_fuzz`): bad
command lines generated from the parser of ``explore`` itself — every option of every
command abbreviated, misspelt, given bad values (wrong types, NaN, ±inf, negative, empty
paths, files where folders go) or no value, unknown and misspelt commands and actions,
missing actions and arguments — each run through ``explore.app.cli.main`` in this process. A
case is fine when it exits 2 with exactly one line on stderr, ``explore: error: ...``, and
no traceback. The work a command would start (a simulated world, batch episodes, a
benchmark) is replaced by :class:`WouldRun` (:func:`no_work`): a bad line that gets that
far was accepted, a wrong exit. ``cli_tracebacks``, ``cli_multiline_errors`` and
``cli_wrong_exit`` must stay at zero; ``cli_failures`` lists every offending case.
"""
from __future__ import annotations

import argparse
import contextlib
import copy
import io
import logging
import os
import random
import re
import shutil
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import yaml
from hypothesis import HealthCheck, Phase, given, seed as hyp_seed, settings
from hypothesis import strategies as st

from explore.errors import ExploreError

__all__ = ["Mutant", "Outcome", "mutants", "load_any", "check", "FuzzReport", "run_fuzz", "bench_fuzz",
           "WouldRun", "no_work", "cli_cases", "CliOutcome", "check_cli", "CliReport", "run_cli_fuzz"]

#: keys whose values name other files (references to break)
REFERENCE_KEYS = ("scene", "robot", "model", "tactile", "force_torque", "urdf", "include",
                  "skill", "mesh", "file", "path", "sensor")

_LOCATED = re.compile(r"[^\s:'\"]+\.ya?ml:\d+")


@dataclass(frozen=True)
class Mutant:
    """A mutated file: its bytes, what was done to it, and sibling files to write next to it."""

    source: Path
    content: bytes
    ops: tuple[str, ...]
    extra_files: tuple[tuple[str, bytes], ...] = ()


@dataclass(frozen=True)
class Outcome:
    """``loaded``, ``located_error``, ``unlocated_error`` (ExploreError without file:line or
    on several lines) or ``uncaught`` (any other exception), with the message."""

    status: str
    message: str = ""


# ------------------------------------------------------------------------ mutation helpers
def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path to a value inside ``data`` (mapping keys and list indices)."""
    out: list[tuple] = []
    if isinstance(data, dict):
        for k, v in data.items():
            out.append(prefix + (k,))
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            out.append(prefix + (i,))
            out.extend(_paths(v, prefix + (i,)))
    return out


def _get(data: Any, path: tuple) -> Any:
    for p in path:
        data = data[p]
    return data


def _deep(depth: int, leaf: Any, as_list: bool) -> Any:
    v = leaf
    for _ in range(depth):
        v = [v] if as_list else {"a": v}
    return v


#: values a field should not accept (or must handle): other types, edge numbers, odd strings
_ODD_VALUES: tuple[Any, ...] = (
    None, "", " ", "x", "not a number", True, False, 0, -1, 1, 0.0, -0.0, -1e-9, 1e-300,
    1e308, -1e308, 1e400, float("nan"), float("inf"), float("-inf"), 2 ** 64, -(2 ** 63) - 1,
    10 ** 30, 10 ** 400, [], {}, [1, 2], [1, 2, 3, 4, 5, 6, 7], {"a": 1}, [None], [float("nan")] * 3,
    ["x", "y", "z"], "a" * 5000, "../../etc/passwd", "nonexistent_name", "/no/such/file.yaml",
    "\u00e9\u4e2d\U0001f600", "a\nb", "{{", "$(rm -rf /)",
)


def _odd_value(draw: Callable, original: Any) -> Any:
    choice = draw(st.integers(0, 9))
    if choice <= 5:
        # a copy: later mutations of the same mutant change lists and mappings in place, and
        # a changed _ODD_VALUES would make hypothesis' replay draw differently (flaky strategy)
        return copy.deepcopy(draw(st.sampled_from(_ODD_VALUES)))
    if choice == 6 and isinstance(original, (int, float)) and not isinstance(original, bool):
        factor = draw(st.sampled_from([-1, 0, 1e-12, 1e6, 1e12, 1e300, -1e300]))
        try:
            return original * factor
        except OverflowError:
            return float("inf")
    if choice == 7 and isinstance(original, list):
        n = draw(st.integers(0, len(original) + 3))
        return (original * 3 + [0] * 3)[:n]
    if choice == 8:
        return _deep(draw(st.sampled_from([5, 50, 300])), original, draw(st.booleans()))
    return draw(st.one_of(st.integers(), st.floats(), st.text(max_size=20), st.booleans(), st.none()))


def _rename(draw: Callable, key: Any) -> Any:
    k = str(key)
    how = draw(st.integers(0, 5))
    if how == 0:
        return k + "s"
    if how == 1:
        return k[:-1] if len(k) > 1 else k + k
    if how == 2:
        return k.upper()
    if how == 3:
        return k.replace("_", "-") if "_" in k else "_" + k
    if how == 4:
        return draw(st.text(st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=8))
    return draw(st.sampled_from([1, 2.5, True, "kind", "name", "tree", "params", "description"]))


def _structural(draw: Callable, data: Any, ops: list[str]) -> Any:
    """One mutation of the parsed data (data is changed in place where possible)."""
    paths = _paths(data)
    op = draw(st.sampled_from(["delete", "retype", "retype", "rename", "list_len", "kind",
                               "reference", "nest", "root"]))
    if op == "root" or not paths:
        ops.append("root")
        return draw(st.sampled_from([None, [], "text", 42, [data], {"kind": data}]))
    if op == "kind" and isinstance(data, dict):
        new = draw(st.sampled_from(["robot", "sensor", "scene", "object", "skill", "plan",
                                    "subtree", "robto", "", None, 7, ["plan"]]))
        ops.append(f"kind={new!r}")
        data["kind"] = new
        return data
    if op == "reference":
        refs = [p for p in paths if isinstance(p[-1], str) and p[-1] in REFERENCE_KEYS]
        if refs:
            p = draw(st.sampled_from(refs))
            new = draw(st.sampled_from(["no_such_thing", "missing/file.yaml", "/nonexistent.yaml",
                                        "pybullet_data:nope.urdf", "", "."]))
            _get(data, p[:-1])[p[-1]] = new
            ops.append(f"reference {p}={new!r}")
            return data
    if op == "list_len":
        lists = [p for p in paths if isinstance(_get(data, p), list)]
        if lists:
            p = draw(st.sampled_from(lists))
            lst = _get(data, p)
            if lst and draw(st.booleans()):
                del lst[draw(st.integers(0, len(lst) - 1))]
                ops.append(f"shorten {p}")
            else:
                lst.append(draw(st.sampled_from([lst[0] if lst else 0, 0, "x", None, {}])))
                ops.append(f"lengthen {p}")
            return data
    p = draw(st.sampled_from(paths))
    parent = _get(data, p[:-1])
    key = p[-1]
    if op == "delete":
        del parent[key]
        ops.append(f"delete {p}")
    elif op == "rename" and isinstance(parent, dict):
        new = _rename(draw, key)
        if new not in parent:
            parent[new] = parent.pop(key)
        ops.append(f"rename {p}->{new!r}")
    elif op == "nest":
        parent[key] = _deep(draw(st.sampled_from([3, 40, 200])), parent[key], draw(st.booleans()))
        ops.append(f"nest {p}")
    else:
        parent[key] = _odd_value(draw, parent[key])
        ops.append(f"retype {p}" + (" (nonfinite)" if _has_nonfinite(parent[key]) else ""))
    return data


_KEY_LINE = re.compile(r"^(\s*)([A-Za-z_][\w-]*):", re.M)


def _textual(draw: Callable, text: str, ops: list[str]) -> str | bytes:
    """One mutation of the text (or its bytes)."""
    lines = text.splitlines(keepends=True) or [""]
    op = draw(st.sampled_from(["truncate", "indent", "dedent", "delete_line", "dup_key", "syntax",
                               "bytes", "tab", "bom", "crlf", "huge_int", "alias", "swap_lines"]))
    i = draw(st.integers(0, len(lines) - 1))
    ops.append(f"text:{op}@{i + 1}")
    if op == "truncate":
        return text[: draw(st.integers(0, max(0, len(text) - 1)))]
    if op == "indent":
        lines[i] = " " * draw(st.integers(1, 5)) + lines[i]
    elif op == "dedent":
        lines[i] = lines[i].lstrip(" ")
    elif op == "delete_line":
        del lines[i]
    elif op == "swap_lines" and len(lines) > 1:
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "dup_key":
        keyed = [k for k, ln in enumerate(lines) if _KEY_LINE.match(ln)]
        if keyed:
            k = draw(st.sampled_from(keyed))
            lines.insert(k + 1, lines[k] if lines[k].endswith("\n") else lines[k] + "\n")
    elif op == "syntax":
        junk = draw(st.sampled_from([": :", "[", "]", "{", "}", "&a", "*undefined", "!!python/object:os.system",
                                     "!!binary zz", "? ", "- ", "%YAML 9.9\n", "---\n", "...\n", "'", '"',
                                     "!!set {a, b}", "!!timestamp 2001-12-14", "!!timestamp ", "!!bool ", "!!int ",
                                     "!!float ", "!!null ", "!!str ", "!!map ", "!!seq ", "<<: 3", "@", "`", "|"]))
        pos = draw(st.integers(0, len(lines[i])))
        lines[i] = lines[i][:pos] + junk + lines[i][pos:]
    elif op == "bytes":
        raw = text.encode("utf-8")
        pos = draw(st.integers(0, len(raw)))
        junk = draw(st.sampled_from([b"\xff", b"\xfe\xff", b"\x80\x81", b"\xc3\x28", b"\x00", b"\xed\xa0\x80"]))
        return raw[:pos] + junk + raw[pos:]
    elif op == "tab":
        lines[i] = "\t" + lines[i].lstrip(" ")
    elif op == "bom":
        return "\ufeff" + text
    elif op == "crlf":
        return text.replace("\n", "\r\n")
    elif op == "huge_int":
        nums = [m for m in re.finditer(r"(?<![\w.])\d+(\.\d+)?(?![\w.])", text)
                if "#" not in text[text.rfind("\n", 0, m.start()) + 1: m.start()]]  # not in comments
        if nums:
            m = draw(st.sampled_from(nums))
            big = draw(st.sampled_from(["9" * 5000, "1e999", "-1e999", "0x" + "f" * 40, "1" + "0" * 400 + ".5"]))
            return text[: m.start()] + big + text[m.end():]
    elif op == "alias":
        # an alias bomb (exponential expansion) or a recursive alias
        if draw(st.booleans()):
            bomb = "bomb_a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
                f"bomb_{chr(98 + k)}: &{chr(98 + k)} [{', '.join(['*' + chr(97 + k)] * 9)}]\n" for k in range(8))
        else:
            bomb = "loop: &r [*r]\n"
        lines.insert(i, bomb)
    return "".join(lines)


def _include_cycle(draw: Callable, data: Any, ops: list[str]) -> tuple[Any, list[tuple[str, bytes]]]:
    """Replace a tree node by an include of a subtree that (eventually) includes itself."""
    if not isinstance(data, dict) or "tree" not in data:
        return data, []
    self_loop = draw(st.booleans())
    if self_loop:
        extra = [("fuzz_cycle_a.yaml", b"kind: subtree\ntree:\n  include: fuzz_cycle_a\n")]
    else:
        extra = [("fuzz_cycle_a.yaml", b"kind: subtree\ntree:\n  include: fuzz_cycle_b\n"),
                 ("fuzz_cycle_b.yaml", b"kind: subtree\ntree:\n  sequence:\n    memory: true\n"
                                       b"    children:\n      - include: fuzz_cycle_a.yaml\n")]
    data["tree"] = {"include": "fuzz_cycle_a"}
    ops.append("include_cycle" + (" (self)" if self_loop else ""))
    return data, extra


@st.composite
def mutants(draw: Callable, source: Path) -> Mutant:
    """A hypothesis strategy of mutated versions of the YAML file ``source``."""
    text = Path(source).read_text(encoding="utf-8")
    ops: list[str] = []
    extra: list[tuple[str, bytes]] = []
    n_struct = draw(st.integers(0, 3))
    n_text = draw(st.integers(0 if n_struct else 1, 1))
    if n_struct:
        data = yaml.safe_load(text)
        for _ in range(n_struct):
            if draw(st.integers(0, 11)) == 0:
                data, extra = _include_cycle(draw, data, ops)
            else:
                data = _structural(draw, data, ops)
        try:
            text = yaml.safe_dump(data, sort_keys=False, allow_unicode=True, width=1 << 16)
        except (yaml.YAMLError, RecursionError, ValueError):  # unrepresentable: keep the text
            ops.append("(undumpable)")
    content: str | bytes = text
    for _ in range(n_text):
        content = _textual(draw, content if isinstance(content, str) else content.decode("utf-8", "replace"), ops)
    raw = content.encode("utf-8") if isinstance(content, str) else content
    return Mutant(Path(source), raw, tuple(ops), tuple(extra))


# ------------------------------------------------------------------------------- checking
_LIBRARY: Any = None


def _library() -> Any:
    global _LIBRARY
    if _LIBRARY is None:
        from skills.library import SkillLibrary

        _LIBRARY = SkillLibrary.default()
    return _LIBRARY


def load_any(path: Path) -> str:
    """Load ``path`` with the loader of its ``kind:`` (``explore validate``'s dispatch), the
    shipped skill library loaded once for plans. Returns the kind."""
    from explore.app.cli import file_kinds, validate_file

    kinds = dict(file_kinds())
    from planner import load_plan

    kinds["plan"] = (lambda p: load_plan(p, _library()), kinds["plan"][1])
    return validate_file(path, kinds=kinds)


def check(mutant: Mutant, workdir: Path) -> Outcome:
    """Write ``mutant`` into ``workdir`` (a copy of its source folder) and load it."""
    folder = workdir / mutant.source.parent.name
    if not folder.exists():
        shutil.copytree(mutant.source.parent, folder)
    target = folder / mutant.source.name
    written = [target]
    target.write_bytes(mutant.content)
    for name, content in mutant.extra_files:
        (folder / name).write_bytes(content)
        written.append(folder / name)
    try:
        load_any(target)
        return Outcome("loaded")
    except ExploreError as exc:
        msg = str(exc)
        if "\n" in msg or not _LOCATED.search(msg):
            return Outcome("unlocated_error", msg)
        return Outcome("located_error", msg)
    except BaseException as exc:  # noqa: BLE001 - counting is the point
        if isinstance(exc, KeyboardInterrupt):
            raise
        tb = traceback.extract_tb(exc.__traceback__)
        where = f"{Path(tb[-1].filename).name}:{tb[-1].lineno}" if tb else "?"
        return Outcome("uncaught", f"{type(exc).__name__} at {where}: {str(exc)[:200]}")
    finally:
        shutil.copy2(mutant.source, target)
        for p in written[1:]:
            p.unlink(missing_ok=True)


# ------------------------------------------------------------------------------- the bench
@dataclass
class FuzzReport:
    inputs_tried: int = 0
    unique_inputs: int = 0
    loaded: int = 0
    located_errors: int = 0
    uncaught_exceptions: int = 0
    errors_without_location: int = 0
    nonfinite_accepted: int = 0
    per_kind: dict[str, Counter] = field(default_factory=dict)
    failures: list[dict[str, Any]] = field(default_factory=list)
    wall_time_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "inputs_tried": self.inputs_tried,
            "unique_inputs": self.unique_inputs,
            "loaded": self.loaded,
            "located_errors": self.located_errors,
            "uncaught_exceptions": self.uncaught_exceptions,
            "errors_without_location": self.errors_without_location,
            "nonfinite_accepted": self.nonfinite_accepted,
            "per_kind": {k: dict(v) for k, v in sorted(self.per_kind.items())},
            "failures": self.failures[:50],
            "wall_time_s": round(self.wall_time_s, 2),
        }


def _has_nonfinite(v: Any) -> bool:
    if isinstance(v, float):
        return v != v or v in (float("inf"), float("-inf"))
    if isinstance(v, list):
        return any(_has_nonfinite(x) for x in v)
    if isinstance(v, dict):
        return any(_has_nonfinite(x) for x in v.values())
    return False


def _adds_nonfinite(m: Mutant) -> bool:
    """Whether a structural mutation put a NaN or an infinity into a value of the file."""
    return any(op.endswith("(nonfinite)") for op in m.ops)


def _kind_of(path: Path) -> str:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        return str(data.get("kind"))
    except Exception:  # pragma: no cover - shipped files parse
        return "?"


def run_fuzz(examples_per_file: int = 70, files: Iterable[Path] | None = None, seed: int = 0,
             on_file: Callable[[int, int, Path], None] | None = None) -> FuzzReport:
    """Fuzz every file in ``files`` (default: every shipped YAML) with ``examples_per_file``
    hypothesis examples each; returns the counts and the first failures."""
    from explore.app.cli import shipped_files

    files = list(files) if files is not None else shipped_files()
    report = FuzzReport()
    seen: set[int] = set()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="explore-fuzz-") as tmp:
        work = Path(tmp)
        for n, path in enumerate(files):
            if on_file is not None:
                on_file(n, len(files), path)
            kind = _kind_of(path)
            counts = report.per_kind.setdefault(kind, Counter())

            @hyp_seed(seed * 1000 + n)
            @settings(max_examples=examples_per_file, database=None, deadline=None,
                      phases=(Phase.generate,), suppress_health_check=list(HealthCheck))
            @given(mutants(path))
            def one(m: Mutant) -> None:
                out = check(m, work)
                report.inputs_tried += 1
                seen.add(hash((m.source, m.content, m.extra_files)))
                counts["inputs"] += 1
                counts[out.status] += 1
                if out.status == "loaded":
                    report.loaded += 1
                    if _adds_nonfinite(m):
                        report.nonfinite_accepted += 1
                        counts["nonfinite_accepted"] += 1
                        report.failures.append({"file": path.name, "status": "nonfinite_accepted",
                                                "ops": list(m.ops), "message": ""})
                elif out.status == "located_error":
                    report.located_errors += 1
                else:
                    if out.status == "uncaught":
                        report.uncaught_exceptions += 1
                    else:
                        report.errors_without_location += 1
                    report.failures.append({"file": path.name, "status": out.status, "ops": list(m.ops),
                                            "message": out.message[:300]})

            one()
    report.unique_inputs = len(seen)
    report.wall_time_s = time.perf_counter() - t0
    return report


# ----------------------------------------------------------------- command-line arguments
class WouldRun(BaseException):
    """A command got past its checks to its real work (:func:`no_work`). A BaseException, so
    that no ``except Exception`` on the way turns it into an ordinary error."""


@contextlib.contextmanager
def no_work() -> Iterable[None]:
    """While inside: every way ``explore`` starts real work raises :class:`WouldRun` — the
    simulated world of a run, the episodes of a batch or a dataset collection, any
    benchmark. What a command checks before that still runs."""
    from unittest import mock

    import explore.app.dataset as bow_dataset
    import explore.app.batch.executor as executor
    import explore.app.cli.benches as benches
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
    from explore.app.cli import build_parser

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
            bad = _typed_bad_values(action) + _BAD_VALUES.get(action.dest, [])
            for v in dict.fromkeys(bad):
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
    import explore.app.cli as cli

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
    from explore.app.cli import _import_pybullet_quietly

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
        robot = Path(__file__).resolve().parent.parent / "sim" / "robots" / "iiwa.yaml"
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


def bench_fuzz(examples_per_file: int = 70, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """``explore bench fuzz``: every shipped YAML file, mutated, through its loader; then
    every bad command line of :func:`cli_cases` through ``explore.app.cli.main``.
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`;
    its console keeps the stderr it was made on, so the command lines' captured stderr, which
    :func:`check_cli` redirects, gets none of it)."""
    from explore.app.cli import shipped_files
    from explore.app.progress import Stages

    with Stages("bench fuzz", enabled=progress) as bar:
        step = bar.stage("listing the shipped files", total=None, unit="files")
        files = shipped_files()
        step.update(total=len(files), description="loaders")
        report = run_fuzz(examples_per_file, files, seed,
                          on_file=lambda n, total, p: step.update(
                              completed=n, description=f"loaders: {p.parent.name}/{p.name}"))
        out = report.to_dict()
        out["files"] = len(files)
        out["examples_per_file"] = examples_per_file
        out["seed"] = seed
        cli = bar.stage("command lines", total=None, unit="cases")
        out.update(run_cli_fuzz(seed=seed, on_case=lambda n, total: cli.update(completed=n, total=total)).to_dict())
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(bench_fuzz(), indent=1))
