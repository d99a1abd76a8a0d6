"""``explore.run_plan``: one exploration run from Python, in one call.

::

    import explore

    result = explore.run_plan("edge_discrete", seed=1, max_sim_time_s=60.0)
    print(result.status, [c.kind.value for c in result.contacts], result.estimates["edges"])

The plan is a shipped plan name (``planner/plans``), a plan file path (``str`` or
``Path``), or a plan :func:`planner.load_plan` loaded. The run is
:func:`explore.app.run.run_plan`'s, with the options as keywords (``max_sim_time_s``,
``faults``, ``robot``, ``plan_overrides``, ``skill_params``, ``scene_overrides``, ``rrd``,
``spawn``, ``gui``, ``library``, ``on_progress``, ``log`` (the raw log, an MCAP file:
``explore run --log``); :class:`explore.app.run.RunOptions`
says what each does); an unknown keyword is a one-line :class:`~explore.errors.ConfigError`
with "did you mean".

Choices of the API (the CLI's defaults differ: ``explore run`` writes ``results/`` and a
recording):

- ``out=None``: the run writes into a temporary folder that is removed before the call
  returns: the :class:`~explore.app.results.RunResult` in memory is the result (its
  ``to_dict()`` is what ``result.json`` would hold). ``out=FOLDER`` keeps
  ``FOLDER/result.json`` (and ``FOLDER/run.rrd`` with ``record=True``).
- ``record=False``: no Rerun recording; ``record=True`` needs ``out`` (or ``rrd=FILE``):
  a recording in a folder about to be removed would be lost.
- ``faults``: a :class:`~explore.specs.FaultSpec`, or a mapping of its names
  (``{"dead_taxels": 12}``: the ``explore run --fault NAME=VALUE`` names).

``result.contacts`` are :class:`~explore.haptic.fusion.Contact` objects
(``c.kind``, ``c.position_w``, ``c.force_n``, ``c.to_dict()``).
"""
from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from explore.app.results import RunResult
from explore.app.run import RunOptions
from explore.app.run import run_plan as _run_plan
from explore.errors import ConfigError, did_you_mean
from explore.specs import FAULT_NAMES, FaultSpec

__all__ = ["run_plan", "OPTIONS"]

#: the keywords :func:`run_plan` takes besides ``seed``, ``out`` and ``record``: the fields of
#: :class:`~explore.app.run.RunOptions` it does not set itself, and run_plan's own arguments
OPTIONS: tuple[str, ...] = (
    "max_sim_time_s", "faults", "robot", "plan_overrides", "skill_params", "scene_overrides",
    "rrd", "spawn", "gui", "library", "on_progress", "log",
)


def run_plan(plan: Any, *, seed: int | None = None, out: str | os.PathLike[str] | None = None,
             record: bool = False, **options: Any) -> RunResult:
    """Run ``plan`` (a shipped name, a path, or a loaded plan) headless; returns its
    :class:`~explore.app.results.RunResult` (module doc: ``out``, ``record``, options)."""
    unknown = sorted(set(options) - set(OPTIONS))
    if unknown:
        raise ConfigError(f"run_plan: unknown option {unknown[0]!r}" + did_you_mean(unknown[0], OPTIONS)
                          + f" (options: {', '.join(OPTIONS)})")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ConfigError(f"run_plan: seed must be a non-negative int, got {seed!r}")
    limit = options.get("max_sim_time_s")
    if limit is not None and (isinstance(limit, bool) or not isinstance(limit, (int, float))
                              or not math.isfinite(limit) or limit <= 0):
        raise ConfigError(f"run_plan: max_sim_time_s must be a positive number of seconds, got {limit!r}")
    if out is not None and (not isinstance(out, (str, os.PathLike)) or not str(out)):
        raise ConfigError(f"run_plan: out must be a folder path, got {out!r}")
    rrd = options.pop("rrd", None)
    if record and out is None and rrd is None:
        raise ConfigError("run_plan: record=True writes run.rrd into out, and out=None is a temporary "
                          "folder removed at the end: give out=FOLDER (or rrd=FILE)")
    library = options.pop("library", None)
    on_progress = options.pop("on_progress", None)
    if "faults" in options:
        options["faults"] = _faults(options["faults"])

    def run(folder: Path) -> RunResult:
        opts = RunOptions(seed=seed, out_dir=folder, record=bool(record),
                          rrd=Path(rrd) if rrd is not None else None, **options)
        return _run_plan(plan, opts, library=library, on_progress=on_progress)

    if out is not None:
        return run(Path(out))
    with tempfile.TemporaryDirectory(prefix="explore-run-") as tmp:
        return run(Path(tmp))


def _faults(value: Any) -> FaultSpec | None:
    """``faults=``: a :class:`FaultSpec`, a mapping of its names, or ``None``."""
    if value is None or isinstance(value, FaultSpec):
        return value
    if not isinstance(value, Mapping):
        raise ConfigError(f"run_plan: faults must be a FaultSpec or a mapping of fault names, "
                          f"got {type(value).__name__}")
    for name in value:
        if name not in FAULT_NAMES:
            raise ConfigError(f"run_plan: faults: unknown fault {name!r}" + did_you_mean(str(name), FAULT_NAMES))
    try:
        return FaultSpec.model_validate(dict(value))
    except ValidationError as exc:
        err = exc.errors()[0]
        key = err["loc"][0] if err["loc"] else "?"
        raise ConfigError(f"run_plan: faults: {key}={value.get(key)!r}: {err['msg'].lower()}") from None
