"""Mutants through the loader of their ``kind:`` (:func:`load_any`, what ``explore validate``
does): each outcome classified (:func:`check`), every shipped file fuzzed and counted
(:func:`run_fuzz`, :class:`FuzzReport`)."""
from __future__ import annotations

import re
import shutil
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

import yaml
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hyp_seed

from bench.fuzz.mutate import Mutant, _adds_nonfinite, mutants
from explore.app.cli import file_kinds, shipped_files, validate_file
from explore.errors import ExploreError
from planner import load_plan
from skills.library import SkillLibrary

_LOCATED = re.compile(r"[^\s:'\"]+\.ya?ml:\d+")


@dataclass(frozen=True)
class Outcome:
    """``loaded``, ``located_error``, ``unlocated_error`` (ExploreError without file:line or
    on several lines) or ``uncaught`` (any other exception), with the message."""

    status: str
    message: str = ""


_LIBRARY: Any = None


def _library() -> Any:
    global _LIBRARY
    if _LIBRARY is None:
        _LIBRARY = SkillLibrary.default()
    return _LIBRARY


def load_any(path: Path) -> str:
    """Load ``path`` with the loader of its ``kind:`` (``explore validate``'s dispatch), the
    shipped skill library loaded once for plans. Returns the kind."""
    kinds = dict(file_kinds())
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
    files = list(files) if files is not None else shipped_files()
    report = FuzzReport()
    seen: set[int] = set()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="explore-fuzz-") as tmp:
        work = Path(tmp)

        def fuzz_file(n: int, path: Path) -> None:
            """The examples of one file (a function: ``one`` binds this file's ``path`` and ``counts``)."""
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

        for n, path in enumerate(files):
            if on_file is not None:
                on_file(n, len(files), path)
            fuzz_file(n, path)
    report.unique_inputs = len(seen)
    report.wall_time_s = time.perf_counter() - t0
    return report
