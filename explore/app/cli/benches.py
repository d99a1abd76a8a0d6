"""``explore bench NAME``: the benchmarks (:data:`BENCHES`, each ``bench.NAME.bench_NAME()``)
and the checks of their options."""
from __future__ import annotations

import argparse
import importlib
import math
from typing import Callable

from explore.app.cli.checks import _check_at_least, _check_seconds, _check_seed
from explore.app.cli.output import _announce_compile, _print_json, bench_text
from explore.errors import ConfigError, did_you_mean
from sim.sensor_files import load_sensor_file

#: ``explore bench NAME`` runs ``bench.NAME.bench_NAME()`` (in this order in the help text).
BENCHES: tuple[str, ...] = (
    "sim", "sensor", "features", "contacts", "edge", "combined", "run", "batch", "bow",
    "interpret", "safety", "fuzz", "soak", "edge_anywhere", "calibration", "replay",
)


#: benches that run no simulation (no kernel compile to announce; ``features`` compiles the
#: tactile kernels alone and measures that itself; ``bow`` simulates only to collect a
#: missing dataset)
_BENCHES_WITHOUT_SIM = frozenset({"fuzz", "interpret", "features", "bow"})


def _bench_registry() -> dict[str, Callable[..., dict]]:
    def runner(name: str) -> Callable[..., dict]:
        def call(**kwargs: object) -> dict:
            return getattr(importlib.import_module(f"bench.{name}"), f"bench_{name}")(**kwargs)

        return call

    return {name: runner(name) for name in BENCHES}


def _cmd_bench(args: argparse.Namespace) -> int:
    benches = _bench_registry()
    if args.name not in benches:
        raise ConfigError(f"unknown benchmark {args.name!r}" + did_you_mean(args.name, benches))
    kwargs = {}
    if args.sim_minutes is not None:
        if args.name != "soak":
            raise ConfigError(f"--sim-minutes applies to 'explore bench soak', not {args.name!r}")
        if not (math.isfinite(args.sim_minutes) and args.sim_minutes > 0):
            raise ConfigError(f"--sim-minutes must be a positive number, got {args.sim_minutes:g}")
        kwargs["sim_minutes"] = args.sim_minutes
    if args.ft_sensor is not None:
        if args.name not in ("contacts", "edge"):
            raise ConfigError(f"--ft-sensor applies to 'explore bench contacts' and 'edge', not {args.name!r}")
        if load_sensor_file(args.ft_sensor).force_torque is None:
            raise ConfigError(f"--ft-sensor {args.ft_sensor!r}: the sensor file has no force_torque section")
        kwargs["ft_sensor"] = args.ft_sensor
    if args.seeds is not None:
        if args.name != "safety":
            raise ConfigError(f"--seeds applies to 'explore bench safety', not {args.name!r}")
        for s in args.seeds:
            _check_seed(s, "--seeds")
        kwargs["seeds"] = tuple(dict.fromkeys(args.seeds))  # in the order given, each once
    if args.plans is not None:
        if args.name != "safety":
            raise ConfigError(f"--plans applies to 'explore bench safety', not {args.name!r}")
        # deferred: a bench module loads only when its bench runs (as _bench_registry's)
        from bench.safety import shipped_plans

        shipped = shipped_plans()
        for name in args.plans:
            if name not in shipped:
                raise ConfigError(f"--plans: {name!r} is not a shipped plan" + did_you_mean(name, shipped))
        kwargs["plans"] = list(dict.fromkeys(args.plans))
    runs = {"seed": args.seed, "runs": args.runs, "workers": args.workers, "max_sim_time_s": args.max_sim_time}
    if args.name == "replay" and args.max_sim_time is not None:  # replay: the logged run's cap only
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs["max_sim_time_s"] = args.max_sim_time
        runs["max_sim_time_s"] = None
    if args.name == "run" and args.max_sim_time is not None:  # bench run: every run cut short
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs["max_sim_time_s"] = runs.pop("max_sim_time_s")
    if any(v is not None for v in runs.values()):  # the options of the run-many benches
        if args.name != "edge_anywhere":
            raise ConfigError(f"--seed, --runs, --workers, --max-sim-time apply to 'explore bench edge_anywhere' "
                              f"(--max-sim-time to 'run' and 'replay' too), not {args.name!r}")
        _check_seed(args.seed)
        _check_at_least(args.runs, 1, "--runs")
        _check_at_least(args.workers, 1, "--workers")
        _check_seconds(args.max_sim_time, "--max-sim-time")
        kwargs.update({k: v for k, v in runs.items() if v is not None})
    kwargs["progress"] = not args.json  # a bar on stderr when it is a terminal (explore.app.progress)
    if args.name not in _BENCHES_WITHOUT_SIM:
        _announce_compile()
    result = benches[args.name](**kwargs)
    if args.json:
        _print_json(result)
    else:
        print("\n".join(bench_text(result)))
    return 0
