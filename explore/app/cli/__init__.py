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

The planner, the skills, the simulator and the run wiring take seconds to import: the CLI
loads them inside the command (or file loader) that needs them, so that `explore --version`
and `explore --help` start at once. Each such import says why ("# deferred: heavy ...").

Modules, one concept each (every name is re-exported here, so ``from explore.app.cli import
X`` works as before): :mod:`~explore.app.cli.entry` (:func:`main`),
:mod:`~explore.app.cli.parser` (:func:`build_parser`, the global options),
:mod:`~explore.app.cli.validate` (the file kinds and their loaders, ``explore validate``),
:mod:`~explore.app.cli.runs` (``explore run``, ``explore replay``),
:mod:`~explore.app.cli.show` (``explore plan show``, ``explore skills list|show``),
:mod:`~explore.app.cli.batch` (``explore batch``), :mod:`~explore.app.cli.dataset`
(``explore dataset collect|info``), :mod:`~explore.app.cli.benches` (``explore bench``),
:mod:`~explore.app.cli.checks` (option values), :mod:`~explore.app.cli.output` (JSON, the run
summary, :func:`bench_text`). ``python -m explore.app.cli`` runs :mod:`~explore.app.cli.__main__`.
A test that replaces a name a command uses (``monkeypatch.setattr``) patches the module that
uses it, not this package.
"""
from __future__ import annotations

from explore.app.cli.batch import _cmd_batch
from explore.app.cli.benches import _BENCHES_WITHOUT_SIM, BENCHES, _bench_registry, _cmd_bench
from explore.app.cli.checks import _check_at_least, _check_seconds, _check_seed, _writable_folder
from explore.app.cli.dataset import _cmd_dataset_collect, _cmd_dataset_info
from explore.app.cli.entry import _import_pybullet_quietly, log, main
from explore.app.cli.output import (
    _TABLE_ROWS,
    TEXT_WIDTH,
    _announce_compile,
    _clip,
    _evidence_line,
    _is_rows,
    _print_json,
    _print_run_summary,
    _scalar_text,
    _table,
    bench_text,
)
from explore.app.cli.parser import (
    _PATH,
    _ArgumentError,
    _Commands,
    _global_options,
    _needs_action,
    _nonempty,
    _Parser,
    build_parser,
    package_version,
)
from explore.app.cli.runs import _check_run_options, _cmd_replay, _cmd_run
from explore.app.cli.show import _cmd_plan_show, _cmd_skills_list, _cmd_skills_show
from explore.app.cli.validate import (
    Loader,
    _cmd_validate,
    _load_object,
    _load_plan,
    _load_robot,
    _load_scene,
    _load_sensor,
    _load_skill,
    _load_subtree,
    _load_sweep,
    file_kinds,
    shipped_files,
    validate_file,
)

__all__ = [
    "main",
    "file_kinds",
    "validate_file",
    "shipped_files",
    "build_parser",
    "bench_text",
    "package_version",
    # the rest of the names the package has always offered, re-exported from its modules
    "BENCHES",
    "log",
    "TEXT_WIDTH",
    "Loader",
    # private names, re-exported so that the old dotted path keeps working for the code and tests that import them
    "_cmd_batch",
    "_BENCHES_WITHOUT_SIM",
    "_bench_registry",
    "_cmd_bench",
    "_check_at_least",
    "_check_seconds",
    "_check_seed",
    "_writable_folder",
    "_cmd_dataset_collect",
    "_cmd_dataset_info",
    "_import_pybullet_quietly",
    "_TABLE_ROWS",
    "_announce_compile",
    "_clip",
    "_evidence_line",
    "_is_rows",
    "_print_json",
    "_print_run_summary",
    "_scalar_text",
    "_table",
    "_PATH",
    "_ArgumentError",
    "_Commands",
    "_global_options",
    "_needs_action",
    "_nonempty",
    "_Parser",
    "_check_run_options",
    "_cmd_replay",
    "_cmd_run",
    "_cmd_plan_show",
    "_cmd_skills_list",
    "_cmd_skills_show",
    "_cmd_validate",
    "_load_object",
    "_load_plan",
    "_load_robot",
    "_load_scene",
    "_load_sensor",
    "_load_skill",
    "_load_subtree",
    "_load_sweep",
]
