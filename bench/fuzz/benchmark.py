"""``explore bench fuzz``: the loaders' part (:func:`~bench.fuzz.loaders.run_fuzz`), then the
command line's (:func:`~bench.fuzz.command_line.run_cli_fuzz`)."""
from __future__ import annotations

from typing import Any

from bench.fuzz.command_line import run_cli_fuzz
from bench.fuzz.loaders import run_fuzz
from explore.app.cli import shipped_files
from explore.app.progress import Stages


def bench_fuzz(examples_per_file: int = 70, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """``explore bench fuzz``: every shipped YAML file, mutated, through its loader; then
    every bad command line of :func:`cli_cases` through ``explore.app.cli.main``.
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`;
    its console keeps the stderr it was made on, so the command lines' captured stderr, which
    :func:`check_cli` redirects, gets none of it)."""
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
