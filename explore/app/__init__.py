"""The application: the top floor, above the planner, wiring a run from every layer below.

:mod:`explore.app.cli` the ``explore`` command line; :mod:`explore.app.run` one run of a
plan (scene + robot + plan + recorder → ``result.json``); :mod:`explore.app.recorder` the
Rerun recorder that observes a run; :mod:`explore.app.results` ``result.json``;
:mod:`explore.app.batch` sweeps and many episodes on processes or Ray;
:mod:`explore.app.dataset` collecting the simulated tactile dataset; :mod:`explore.app.api`
``explore.run_plan``, a run from Python in one call. Nothing below this
package imports it (``tests/test_layering.py``) but that entry point, inside the function
``explore.run_plan``; this ``__init__`` imports nothing, so that ``explore --version`` stays
quick.
"""

__all__ = ["api", "batch", "cli", "dataset", "recorder", "results", "run"]
