"""explore: autonomous haptic exploration of objects with a robot arm.

Floors (top to bottom; an import only points down, ``tests/test_layering.py`` checks it):
``explore.app`` (CLI, run wiring, recorder, results, batch, dataset collection) → ``planner``
→ ``skills`` → the ground floor: this package without ``explore.app`` (``explore.haptic``,
``explore.recognize``, ``explore.robot``, ``explore.types``, ``explore.config``,
``explore.io``, ...). Beside them the PyBullet simulator ``sim`` implements
:class:`explore.robot.Robot` on the ground floor alone. See ``docs/architecture.md``.

:func:`run_plan` runs a plan from Python in one call. It belongs to the top floor
(:mod:`explore.app.api`); this ground-floor package only hands the call on, importing the
application inside the function, so ``import explore`` stays light (the one import of
``explore.app`` below it that ``tests/test_layering.py`` allows: function level, that module).
"""
from __future__ import annotations

import os
from typing import Any

from explore.errors import ConfigError, ExploreError
from explore.robot import Robot
from explore.types import JointState, PadGeometry, Pose, TactileFrame, Wrench

__all__ = [
    "ConfigError",
    "ExploreError",
    "JointState",
    "PadGeometry",
    "Pose",
    "Robot",
    "TactileFrame",
    "Wrench",
    "run_plan",
]
__version__ = "0.1.0"


def run_plan(plan: Any, *, seed: int | None = None, out: str | os.PathLike[str] | None = None,
             record: bool = False, **options: Any) -> Any:
    """Run an exploration plan headless and return its ``explore.app.results.RunResult``
    (typed ``Any`` here: naming it would import the top floor).

    ``plan``: a shipped plan name (``"default"``, ``planner/plans``), a plan file path, or a
    plan ``planner.load_plan`` loaded. ``seed``: the plan's unless given. ``out=None``: the
    files go to a temporary folder removed afterwards (the returned result holds everything);
    ``out=FOLDER`` keeps ``FOLDER/result.json``. ``record=True`` also writes ``run.rrd`` (needs
    ``out``). ``options``: ``max_sim_time_s``, ``faults`` (``{"dead_taxels": 12}``), ``robot``,
    ``plan_overrides``, ``skill_params``, ``scene_overrides``, ``rrd``, ``spawn``, ``gui``,
    ``library``, ``on_progress`` (:mod:`explore.app.api`). ``result.status``,
    ``result.contacts`` (``explore.haptic.fusion.Contact`` objects), ``result.estimates``,
    ``result.to_dict()`` (``result.json``'s content). Bad input: one-line ``ConfigError``.
    """
    # deferred: the top floor, imported only when called (the entry-point exemption of tests/test_layering.py)
    from explore.app.api import run_plan as run

    return run(plan, seed=seed, out=out, record=record, **options)
