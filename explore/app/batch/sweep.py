"""Sweep files (``kind: sweep``): a plan, a skill or a function, the axes to vary, the metrics.

A sweep expands into one :class:`~explore.app.batch.executor.Episode` per point of its axes
(the Cartesian product, or the axes side by side with ``combine: zip``). Schema::

    kind: sweep
    name: default_seeds              # optional, default: the file's stem
    description: ...
    plan: default                    # what an episode runs: exactly one of
    # skill: {name: approach, scene: box_edge_tilted, params: {...},   plan / skill / function
    #         robot: iiwa, sensors: {...}, limits: {...}}
    # function: my.module:evaluate   # any importable fn(**kwargs) -> dict
    max_sim_time_s: 60               # optional cap on every episode (plan and skill sweeps)
    robot: panda                     # optional: every episode's arm (a shipped name or a
                                     # robot YAML, relative to this file); an axis may vary it
    fixed: {plan.limits.force_limit_n: 15}    # targets set in every episode
    axes:                            # target: [values]   or   name: {values: [...]}
      seed: [0, 1, 2]
      params.discrete_edge_track.step_m: [0.01, 0.02]
      start:                         # a named axis whose values set several targets at once
        values:
          - {label: nominal, set: {scene.objects.0.pose.xyz: [0.55, 0.10, 0.25]}}
          - {label: shifted, set: {scene.objects.0.pose.xyz: [0.55, 0.12, 0.25],
                                   params.approach.start_pose.xyz: [0.5176, 0.0652, 0.347]}}
    combine: grid                    # grid (default) | zip
    metrics: [success, n_contacts, max_force_n]
    plots: [{metric: n_contacts, axis: params.discrete_edge_track.step_m}]
    retries: 1

Targets of plan and skill sweeps:

========================  ===================================================================
``seed``                  the run's seed (``RunOptions.seed``)
``max_sim_time_s``        the run's sim-time cap
``robot``                 the arm (``RunOptions.robot``, ``explore run --robot``): a shipped
                          robot name or a robot YAML path relative to the sweep file
``plan.KEY.PATH``         a value of the plan's header (``plan.limits.force_limit_n``,
                          ``plan.blackboard.z_threshold``, ``plan.scene``)
``sensors.tactile``,      sensor presets (``sim/sensors/*.yaml`` names or paths); short for
``sensors.force_torque``  ``plan.sensors.*``
``params.SKILL.PATH``     a parameter of every leaf of that skill (``PATH`` may go inside a
                          parameter: ``params.approach.start_pose.xyz``)
``scene.PATH``            a value of the scene file (``scene.objects.0.pose.xyz``; an object
                          may be named by index, ``name`` or ``model``)
``faults.NAME``           a fault to inject: ``{NAME: value}`` goes to ``RunOptions.faults``
                          as an ``explore.specs.FaultSpec`` (``explore run --fault``)
========================  ===================================================================

Targets of function sweeps are the function's keyword arguments (dotted paths reach inside
mapping arguments). Metrics of plan and skill sweeps are :data:`BUILTIN_METRICS` or a dotted
path into ``result.json`` (``estimates.values.edge_length_m``, ``alignment.xy_2point``);
of function sweeps, dotted paths into the returned dict (none given: its top-level scalars).
An episode's seed comes from its own axis values, never from the order it runs in.
"""
from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Mapping

import yaml
from pydantic import Field, ValidationError, model_validator

from explore.app.batch.aggregate import episode_rows, plot_metric, summarize, write_summary, write_table
from explore.app.batch.executor import Episode, _resolve, run_episodes
from explore.app.results import upgraded_status
from explore.app.run import RunOptions, resolve_plan_files, run_plan
from explore.config import StrictModel, load_yaml, parse_model, set_path
from explore.errors import ConfigError, Location, did_you_mean
from explore.io import write_json
from explore.specs import FaultSpec
from planner import load_plan
from planner.plan import PLANS, SWEEPS
from sim.arm import ROBOT_FILES, load_robot_file
from sim.scene import SCENE_FILES, load_scene
from sim.sensor_files import SENSOR_FILES, load_sensor_file
from skills.library import SkillLibrary

__all__ = [
    "BUILTIN_METRICS",
    "SweepFile",
    "Sweep",
    "load_sweep",
    "check_outputs",
    "plan_episode",
    "metric_value",
    "run_sweep",
    "SweepOutcome",
]

#: Metrics every plan or skill episode can report (derived from its ``result.json``).
BUILTIN_METRICS: dict[str, str] = {
    "status": "the run's status (success, degraded, failure, timeout, interrupted, error)",
    "success": "1 when the run succeeded (status success), else 0 (a degraded run is 0)",
    "n_safety_trips": "safety-monitor trips of the run",
    "reason": "why the run did not succeed (or empty)",
    "n_contacts": "contacts collected",
    "n_ts": "tactile-sensor (TS) contacts",
    "n_fts": "force/torque-sensor (FTS) contacts",
    "n_edges": "edge segments estimated",
    "n_corners": "corners estimated",
    "max_force_n": "largest contact force of the run, N",
    "max_normal_force_n": "largest normal contact force of the run, N",
    "sim_time_s": "simulated time of the run, s",
}

_TARGET_ROOTS = ("seed", "max_sim_time_s", "robot", "plan", "sensors", "params", "scene", "faults")


# --------------------------------------------------------------------------- file model
class SkillTarget(StrictModel):
    """A sweep over one skill: a one-leaf plan is made of it."""

    name: str
    scene: str
    params: dict[str, Any] = Field(default_factory=dict)
    robot: str = "iiwa"
    sensors: dict[str, str] = Field(default_factory=dict)
    limits: dict[str, float] = Field(default_factory=dict)


class AxisValue(StrictModel):
    """One value of a named axis: a label and the targets it sets."""

    label: str | None = None
    set: dict[str, Any]


class NamedAxis(StrictModel):
    values: list[AxisValue] = Field(min_length=1)


class PlotSpec(StrictModel):
    metric: str
    axis: str


class SweepFile(StrictModel):
    """A sweep YAML file (module doc)."""

    model_config = {"title": "sweep"}
    kind: Literal["sweep"]
    name: str | None = None
    description: str = ""
    plan: str | None = None
    skill: SkillTarget | None = None
    function: str | None = None
    max_sim_time_s: float | None = Field(None, gt=0)
    robot: str | None = None
    fixed: dict[str, Any] = Field(default_factory=dict)
    axes: dict[str, list[Any] | NamedAxis] = Field(default_factory=dict)
    combine: Literal["grid", "zip"] = "grid"
    metrics: list[str] = Field(default_factory=list)
    plots: list[PlotSpec] = Field(default_factory=list)
    retries: int = Field(1, ge=0)

    @model_validator(mode="after")
    def _one_target(self) -> "SweepFile":
        given = [k for k in ("plan", "skill", "function") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("a sweep runs exactly one of 'plan', 'skill' or 'function'"
                             + (f" (got {', '.join(given)})" if given else ""))
        for name, axis in self.axes.items():
            if isinstance(axis, list) and not axis:
                raise ValueError(f"axis {name!r} has no values")
        return self


# ------------------------------------------------------------------------------ sweeps
@dataclass
class Sweep:
    """A loaded, checked sweep: the file's model plus where it lives."""

    file: SweepFile
    path: Path
    doc_file: str
    name: str
    plan_ref: str | None = None          # absolute plan path (or shipped name) for plan sweeps
    locations: dict[str, Location] = field(default_factory=dict)

    @property
    def mode(self) -> str:
        return "function" if self.file.function else "plan"

    @property
    def axis_names(self) -> list[str]:
        return list(self.file.axes)

    @property
    def metrics(self) -> list[str]:
        return list(self.file.metrics or (["status", "success", "n_contacts", "max_force_n",
                                           "sim_time_s"] if self.mode == "plan" else []))

    def points(self) -> list[tuple[dict[str, Any], dict[str, Any]]]:
        """``[(tags, targets)]`` per episode: the axis values as table cells, and every
        target they (and ``fixed``) set, in expansion order."""
        per_axis: list[list[tuple[Any, dict[str, Any]]]] = []
        for name, axis in self.file.axes.items():
            if isinstance(axis, NamedAxis):
                per_axis.append([(v.label if v.label is not None else i, dict(v.set))
                                 for i, v in enumerate(axis.values)])
            else:
                per_axis.append([(_cell(v), {name: v}) for v in axis])
        if self.file.combine == "zip":
            lengths = {len(a) for a in per_axis}
            if len(lengths) > 1:
                raise ConfigError("combine: zip needs axes of one length, got "
                                  + ", ".join(f"{n}: {len(a)}" for n, a in zip(self.file.axes, per_axis, strict=True)),
                                  self.locations.get("combine"))
            combos = list(zip(*per_axis, strict=True)) if per_axis else [()]
        else:
            combos = list(itertools.product(*per_axis))
        out = []
        for combo in combos:
            tags: dict[str, Any] = {}
            targets: dict[str, Any] = dict(self.file.fixed)
            for name, (cell, sets) in zip(self.file.axes, combo, strict=True):
                tags[name] = cell
                targets.update(sets)
            out.append((tags, targets))
        return out

    def episodes(self, out_dir: str | Path) -> list[Episode]:
        """One episode per point; ids ``NNNN-HASH`` are stable for the same sweep."""
        out = Path(out_dir).resolve()
        eps = []
        for i, (tags, targets) in enumerate(self.points()):
            if self.mode == "function":
                kwargs: dict[str, Any] = {}
                for k, v in targets.items():
                    set_path(kwargs, k, v, "function argument")
                fn = str(self.file.function)
                digest = _digest({"fn": fn, "kwargs": kwargs})
            else:
                fn = "explore.app.batch.sweep:plan_episode"
                kwargs = _plan_kwargs(self, targets)
                digest = _digest(kwargs)
            eid = f"{i:04d}-{digest}"
            if self.mode == "plan":
                kwargs = {**kwargs, "run_dir": str(out / "runs" / eid)}
            eps.append(Episode(eid, fn, kwargs, tags=tags))
        return eps

    def check(self) -> None:
        """Load the plan with every axis value once (other axes at their first value), so a
        bad target or value is reported before anything runs."""
        if self.mode == "function":
            try:
                _resolve(str(self.file.function))
            except (ImportError, AttributeError, TypeError, ValueError) as exc:
                raise ConfigError(f"function {self.file.function!r} cannot be imported ({exc})",
                                  self.locations.get("function")) from None
            return
        for name in self.metrics:
            root = name.split(".")[0]
            if name not in BUILTIN_METRICS and root not in _RESULT_KEYS:
                raise ConfigError(f"unknown metric {name!r} (a built-in metric or a path into "
                                  "result.json)" + did_you_mean(name, [*BUILTIN_METRICS, *_RESULT_KEYS]),
                                  self.locations.get("metrics"))
        for spec in self.file.plots:
            if spec.metric not in self.metrics:
                raise ConfigError(f"plot metric {spec.metric!r} is not one of the sweep's metrics"
                                  + did_you_mean(spec.metric, self.metrics), self.locations.get("plots"))
            if spec.axis not in self.file.axes:
                raise ConfigError(f"plot axis {spec.axis!r} is not an axis"
                                  + did_you_mean(spec.axis, self.file.axes), self.locations.get("plots"))
        firsts = {n: (a.values[0].set if isinstance(a, NamedAxis) else {n: a[0]})
                  for n, a in self.file.axes.items()}
        seen: set[str] = set()
        for name, axis in self.file.axes.items():
            options = [v.set for v in axis.values] if isinstance(axis, NamedAxis) else [{name: v} for v in axis]
            for sets in options:
                targets = dict(self.file.fixed)
                for other, first in firsts.items():
                    if other != name:
                        targets.update(first)
                targets.update(sets)
                key = json.dumps(targets, sort_keys=True, default=str)
                if key in seen:
                    continue
                seen.add(key)
                _check_targets(self, targets, self.locations.get(f"axes.{name}"))
        if not self.file.axes:
            _check_targets(self, dict(self.file.fixed), self.locations.get("fixed"))


_RESULT_KEYS = ("status", "reason", "safety_trips", "degraded_reasons", "seed", "plan", "contacts", "estimates", "alignment",
                "recognition", "timings", "max_force_n", "counts", "extra")


def _cell(v: Any) -> Any:
    """A table cell for an axis value: scalars as they are, structures as compact JSON."""
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return json.dumps(v, separators=(",", ":"), sort_keys=True)


def _digest(obj: Any) -> str:
    return hashlib.sha1(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:8]


def _plan_kwargs(sweep: Sweep, targets: Mapping[str, Any], where: Location | None = None) -> dict[str, Any]:
    """``plan_episode`` keyword arguments for one point's targets."""
    plan_over: dict[str, Any] = {}
    skill_params: dict[str, dict[str, Any]] = {}
    scene_over: dict[str, Any] = {}
    faults: dict[str, Any] = {}
    seed = None
    max_t = sweep.file.max_sim_time_s
    robot = _sweep_robot(sweep, sweep.file.robot, sweep.locations.get("robot")) \
        if sweep.file.robot is not None else None
    for target, value in targets.items():
        parts = str(target).split(".")
        root = parts[0]
        if root == "seed" and len(parts) == 1:
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ConfigError(f"seed must be an integer >= 0, got {value!r}", where)
            seed = value
        elif root == "max_sim_time_s" and len(parts) == 1:
            if not isinstance(value, (int, float)) or isinstance(value, bool) or value <= 0:
                raise ConfigError(f"max_sim_time_s must be a number > 0, got {value!r}", where)
            max_t = float(value)
        elif root == "robot" and len(parts) == 1:
            robot = _sweep_robot(sweep, value, where)
        elif root == "plan" and len(parts) > 1:
            plan_over[".".join(parts[1:])] = value
        elif root == "sensors" and len(parts) == 2 and parts[1] in ("tactile", "force_torque"):
            plan_over[target] = value
        elif root == "params" and len(parts) > 2:
            skill_params.setdefault(parts[1], {})[".".join(parts[2:])] = value
        elif root == "scene" and len(parts) > 1:
            scene_over[".".join(parts[1:])] = value
        elif root == "faults" and len(parts) == 2:
            faults[parts[1]] = value
        else:
            raise ConfigError(f"{target!r} is not a sweep target (seed, max_sim_time_s, robot, plan.KEY, "
                              "sensors.tactile|force_torque, params.SKILL.PARAM, scene.PATH, "
                              "faults.NAME)" + did_you_mean(root, _TARGET_ROOTS), where)
    if robot is not None:  # as a plan override: episodes without it keep their ids
        plan_over["robot"] = robot
    return {"plan": sweep.plan_ref, "seed": seed, "max_sim_time_s": max_t,
            "plan_overrides": plan_over, "skill_params": skill_params,
            "scene_overrides": scene_over, "faults": faults}


def _sweep_robot(sweep: Sweep, value: Any, where: Location | None) -> str:
    """A sweep's ``robot`` value: a shipped name as it is, a path relative to the sweep
    file made absolute (the episode's plan lives elsewhere)."""
    if not isinstance(value, str) or not value:
        raise ConfigError(f"robot must be a shipped robot name or a robot file, got {value!r}", where)
    path = ROBOT_FILES.resolve(value, relative_to=sweep.path.resolve().parent, location=where)
    looks_like_path = value.endswith((".yaml", ".yml")) or "/" in value or "\\" in value
    return str(path.resolve()) if looks_like_path else value


def _check_targets(sweep: Sweep, targets: Mapping[str, Any], where: Location | None) -> None:
    kw = _plan_kwargs(sweep, targets, where)
    if kw["faults"]:
        fault_option(kw["faults"], where)
    plan = load_plan(kw["plan"], SkillLibrary.default(), overrides=kw["plan_overrides"],
                     skill_params=kw["skill_params"])
    paths = resolve_plan_files(plan)  # next to the plan file first, like the run
    assert paths is not None
    load_scene(paths.scene, overrides=kw["scene_overrides"])
    load_robot_file(paths.robot)
    for preset in (paths.tactile, paths.force_torque):
        if preset:
            load_sensor_file(preset)


def fault_option(faults: Mapping[str, Any], where: Location | None = None) -> Any:
    """``RunOptions.faults`` for ``{NAME: value}``: an ``explore.specs.FaultSpec`` (checked,
    one-line errors)."""
    try:
        return FaultSpec.model_validate(dict(faults))
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        key = ".".join(str(p) for p in err.get("loc", ()))
        raise ConfigError(f"faults.{key}: {err['msg']}" + did_you_mean(key.split(".")[0], FaultSpec.model_fields),
                          where) from None


def load_sweep(path_or_name: str | Path, out_dir: str | Path | None = None) -> Sweep:
    """Load and check a sweep file (a path or a shipped name). A skill sweep writes its
    one-leaf plan to ``OUT/plan.yaml`` (a temporary folder when ``out_dir`` is ``None``)."""
    path = SWEEPS.resolve(path_or_name)
    doc = load_yaml(path)
    model = parse_model(SweepFile, doc)
    locs = {k: doc.location((k,), k) for k in ("plan", "skill", "function", "fixed", "combine",
                                                "metrics", "plots", "robot")}
    for name in model.axes:
        locs[f"axes.{name}"] = doc.location(("axes", name), f"axes.{name}")
    sweep = Sweep(file=model, path=path, doc_file=doc.file, name=model.name or path.stem,
                  locations=locs)
    if model.plan is not None:
        sweep.plan_ref = str(PLANS.resolve(model.plan, relative_to=path.resolve().parent,
                                           location=locs["plan"]).resolve())
    elif model.skill is not None:
        folder = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="sweep-"))
        folder.mkdir(parents=True, exist_ok=True)
        sweep.plan_ref = str(_write_skill_plan(sweep, folder / "plan.yaml").resolve())
    sweep.check()
    return sweep


def _write_skill_plan(sweep: Sweep, target: Path) -> Path:
    sk = sweep.file.skill
    assert sk is not None
    scene = str(SCENE_FILES.resolve(sk.scene, relative_to=sweep.path.resolve().parent,
                                    location=sweep.locations["skill"]).resolve())
    robot = _sweep_robot(sweep, sk.robot, sweep.locations["skill"])  # a path: relative to the sweep
    plan: dict[str, Any] = {"kind": "plan", "name": f"{sweep.name}_{sk.name}",
                            "description": f"one-leaf plan of sweep {sweep.name}",
                            "robot": robot, "scene": scene, "seed": 0, "tree":
                            {"skill": sk.name, "params": dict(sk.params)}}
    if sk.sensors:
        folder = sweep.path.resolve().parent
        plan["sensors"] = {k: (str(SENSOR_FILES.resolve(v, relative_to=folder, location=sweep.locations["skill"]).resolve())
                               if v.endswith((".yaml", ".yml")) or "/" in v else v)
                           for k, v in sk.sensors.items()}
    if sk.limits:
        plan["limits"] = dict(sk.limits)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=".plan.", suffix=".tmp")
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        yaml.safe_dump(plan, f, sort_keys=False)
    os.replace(tmp, target)
    return target


# ----------------------------------------------------------------------- episode function
def metric_value(data: Mapping[str, Any], name: str) -> Any:
    """A built-in metric or the value at a dotted path of a run's ``result.json`` (``None``
    when absent). ``status`` is in today's words also for an episode recorded before
    result.json schema 3 (:func:`explore.app.results.upgraded_status`), so a resumed sweep's
    table does not mix ``interrupted`` and ``timeout`` for one thing."""
    counts = data.get("counts") or {}
    est = data.get("estimates") or {}
    status = data.get("status")
    if isinstance(status, str):
        status = upgraded_status(status, data.get("reason"))
    builtin = {
        "status": lambda: status,
        "success": lambda: 1 if status == "success" else 0,
        "reason": lambda: data.get("reason") or "; ".join(data.get("degraded_reasons") or []),
        "n_safety_trips": lambda: len(data.get("safety_trips") or []),
        "n_contacts": lambda: len(data.get("contacts") or []),
        "n_ts": lambda: counts.get("ts", 0),
        "n_fts": lambda: counts.get("fts", 0),
        "n_edges": lambda: len(est.get("edges") or []),
        "n_corners": lambda: len(est.get("corners") or []),
        "max_force_n": lambda: data.get("max_force_n"),
        "max_normal_force_n": lambda: (data.get("extra") or {}).get("max_normal_force_n"),
        "sim_time_s": lambda: (data.get("timings") or {}).get("sim_time_s"),
    }
    if name in builtin:
        return builtin[name]()
    node: Any = data
    for part in name.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            return None
    return node


def plan_episode(plan: str, run_dir: str, seed: int | None = None,
                 max_sim_time_s: float | None = None,
                 plan_overrides: dict[str, Any] | None = None,
                 skill_params: dict[str, dict[str, Any]] | None = None,
                 scene_overrides: dict[str, Any] | None = None,
                 faults: dict[str, Any] | None = None) -> dict[str, Any]:
    """One episode of a plan sweep: :func:`explore.app.run.run_plan` headless, no recording,
    its ``result.json`` in ``run_dir``; returns every :data:`BUILTIN_METRICS` value (other
    metrics are read from ``result.json`` when the table is made, so adding a metric to a
    sweep does not run it again)."""
    extra: dict[str, Any] = {}
    if faults:
        extra["faults"] = fault_option(faults)
    opts = RunOptions(seed=seed, out_dir=Path(run_dir), record=False, progress=False,
                      max_sim_time_s=max_sim_time_s, plan_overrides=plan_overrides or None,
                      skill_params=skill_params or None, scene_overrides=scene_overrides or None,
                      **extra)
    data = run_plan(plan, opts).to_dict()
    return {name: metric_value(data, name) for name in BUILTIN_METRICS}


# ------------------------------------------------------------------------ whole sweep
@dataclass
class SweepOutcome:
    """What :func:`run_sweep` produced: the records, the table rows, the summary and the
    files it wrote."""

    records: list[Any]
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    table: Path
    summary_path: Path
    plots: list[Path]

    @property
    def failed(self) -> int:
        return sum(1 for r in self.records if not r.ok)


def _with_metrics(sweep: Sweep, rec: Any, metrics: list[str]) -> Any:
    """``rec`` with its result reduced to ``metrics``: dotted paths into the returned dict
    (function sweeps); built-in metrics from the record, others from the episode's
    ``result.json`` (plan and skill sweeps)."""
    if rec.result is None:
        return rec
    if sweep.mode == "function":
        values = {m: metric_value(rec.result, m) for m in metrics}
    else:
        data: Mapping[str, Any] | None = None
        values = {}
        for m in metrics:
            if m in BUILTIN_METRICS and m in rec.result:
                values[m] = rec.result[m]
                continue
            if data is None:
                try:
                    data = json.loads((Path(rec.kwargs["run_dir"]) / "result.json").read_text())
                except (OSError, ValueError, KeyError):
                    data = {}
            values[m] = metric_value(data, m)
    return dataclasses.replace(rec, result=values)


def check_outputs(sweep: Sweep, plots: list[tuple[str, str]] | None = None,
                  table_format: str = "csv") -> list[tuple[str, str]]:
    """The plots :func:`run_sweep` makes (the sweep's, then ``plots``) as ``(metric, axis)``;
    a plot against an unknown axis or an unknown table format is a :class:`ConfigError`."""
    wanted = [(p.metric, p.axis) for p in sweep.file.plots] + list(plots or [])
    for _metric, axis in wanted:
        if axis not in sweep.axis_names:
            raise ConfigError(f"plot axis {axis!r} is not an axis of sweep {sweep.name}"
                              + did_you_mean(axis, sweep.axis_names))
    if table_format not in ("csv", "parquet"):
        raise ConfigError(f"table format {table_format!r}: expected csv or parquet")
    return wanted


def run_sweep(sweep: Sweep, out_dir: str | Path, workers: int | None = None,
              ray_address: str | None = None, progress: bool = True,
              table_format: str = "csv", plots: list[tuple[str, str]] | None = None) -> SweepOutcome:
    """Run every episode of ``sweep`` (resuming what ``out_dir`` already holds), then write
    ``OUT/table.csv|parquet``, ``OUT/summary.json`` and ``OUT/plots/METRIC_vs_AXIS.png``
    (the sweep's ``plots`` plus ``plots``). A plot against an unknown axis or an unknown table
    format is a :class:`ConfigError` before any episode runs (:func:`check_outputs`)."""
    wanted = check_outputs(sweep, plots, table_format)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    episodes = sweep.episodes(out)
    write_json(out / "sweep.json", {
        "name": sweep.name, "file": str(sweep.path), "axes": sweep.axis_names,
        "metrics": sweep.metrics, "episodes": [{"id": e.id, "fn": e.fn, "kwargs": e.kwargs,
                                                "tags": e.tags} for e in episodes]})
    records = run_episodes(episodes, out, workers=workers, ray_address=ray_address,
                           progress=progress, retries=sweep.file.retries)
    metrics = sweep.metrics if sweep.mode == "plan" or sweep.file.metrics else None
    if metrics is None:  # function sweep without metrics: the top-level scalars returned
        metrics = []
        for r in records:
            for k, v in (r.result or {}).items():
                if k not in metrics and (v is None or isinstance(v, (bool, int, float, str))):
                    metrics.append(k)
    else:
        records = [_with_metrics(sweep, r, metrics) for r in records]
    rows = episode_rows(records, sweep.axis_names, metrics)
    table = write_table(rows, out / f"table.{table_format}")
    summary = summarize(rows, sweep.axis_names, metrics)
    summary["sweep"] = sweep.name
    summary_path = write_summary(summary, out / "summary.json")
    pngs = []
    for metric, axis in dict.fromkeys(wanted):
        safe = "".join(c if c.isalnum() or c in "_-." else "_" for c in f"{metric}_vs_{axis}")
        if any(r["episode_status"] == "ok" for r in rows):
            pngs.append(plot_metric(rows, metric, axis, out / "plots" / f"{safe}.png",
                                    title=f"{sweep.name}: {metric} vs {axis}"))
    return SweepOutcome(records, rows, summary, table, summary_path, pngs)
