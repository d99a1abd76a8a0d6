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

Modules, one concept each (every name is re-exported here, so ``from bench.fuzz import X``
works as before): :mod:`~bench.fuzz.mutate` (the mutations, :func:`mutants`),
:mod:`~bench.fuzz.loaders` (:func:`load_any`, :func:`check`, :func:`run_fuzz`),
:mod:`~bench.fuzz.command_line` (:func:`cli_cases`, :func:`check_cli`, :func:`run_cli_fuzz`),
:mod:`~bench.fuzz.benchmark` (:func:`bench_fuzz`). A test that replaces a name the fuzzer uses
(``monkeypatch.setattr``) patches the module that uses it, not this package.
"""
from __future__ import annotations

from bench.fuzz.benchmark import bench_fuzz
from bench.fuzz.command_line import (
    _BAD_VALUES,
    _BASES,
    _OPTION_BASES,
    CliOutcome,
    CliReport,
    WouldRun,
    _commands,
    _good_value,
    _misspelt,
    _subcommands,
    _typed_bad_values,
    check_cli,
    cli_cases,
    no_work,
    run_cli_fuzz,
)
from bench.fuzz.loaders import _LIBRARY, _LOCATED, FuzzReport, Outcome, _kind_of, _library, check, load_any, run_fuzz
from bench.fuzz.mutate import (
    _KEY_LINE,
    _ODD_VALUES,
    REFERENCE_KEYS,
    Mutant,
    _adds_nonfinite,
    _deep,
    _get,
    _has_nonfinite,
    _include_cycle,
    _odd_value,
    _paths,
    _rename,
    _structural,
    _textual,
    mutants,
)

__all__ = [
    "Mutant",
    "Outcome",
    "mutants",
    "load_any",
    "check",
    "FuzzReport",
    "run_fuzz",
    "bench_fuzz",
    "WouldRun",
    "no_work",
    "cli_cases",
    "CliOutcome",
    "check_cli",
    "CliReport",
    "run_cli_fuzz",
    # the rest of the names the package has always offered, re-exported from its modules
    "REFERENCE_KEYS",
    # private names, re-exported so that the old dotted path keeps working for the code and tests that import them
    "_BAD_VALUES",
    "_BASES",
    "_OPTION_BASES",
    "_commands",
    "_good_value",
    "_misspelt",
    "_subcommands",
    "_typed_bad_values",
    "_LIBRARY",
    "_LOCATED",
    "_kind_of",
    "_library",
    "_KEY_LINE",
    "_ODD_VALUES",
    "_adds_nonfinite",
    "_deep",
    "_get",
    "_has_nonfinite",
    "_include_cycle",
    "_odd_value",
    "_paths",
    "_rename",
    "_structural",
    "_textual",
]
