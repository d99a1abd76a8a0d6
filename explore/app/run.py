"""``explore run``: one exploration run from a plan file, start to ``result.json``.

Wires the layers together — the only module (with the CLI) that knows them all:
plan (``planner``) + skill library (``skills``) + scene, robot and sensors (``sim``) + the
control loop (``skills.runtime``) + the recorder (``explore.app.recorder``) → ``result.json``
(``explore.app.results``). The loop ticks at the control rate in simulation time: haptic layer →
behaviour tree (which ticks the running skill) → Cartesian controller → robot step →
recorder. It stops when the tree's root is no longer RUNNING or the plan's sim-time limit
is reached. ``result.json`` is written atomically in every case — success, failure, the
time limit, an error mid-run or Ctrl-C (status ``interrupted``) — with the contacts gathered
so far. Then, with ``RunOptions.summary_png`` / ``png`` (``explore run``), the run's picture
(:mod:`explore.app.summary_png`, from an :class:`explore.app.trace.RunTrace` kept on the way);
a picture that fails is a warning in ``result.json``'s ``extra``, never a lost result.

Status rule. The tree's root decides first: SUCCESS → ``success``, FAILURE → ``failure``,
the sim-time limit (the plan's ``limits.max_sim_time_s`` or ``RunOptions.max_sim_time_s``)
→ ``timeout``, Ctrl-C → ``interrupted``, an exception → ``error``. Then the safety
monitor: a run whose tree succeeded but whose monitor tripped at least once is
``degraded``, not ``success`` — a ``force_success`` or ``retry`` around a tripped skill,
or a trip between skills, must not read as a clean run. Every trip is listed in
``result.json``'s ``safety_trips`` (``{skill, primitive, state, time_s, kind, reason}``,
whatever the status) and, for a degraded run, in ``degraded_reasons``; ``explore run``
exits 0 only for ``success``.

Files. The plan's robot, scene and sensor presets are shipped names or paths; a path is
relative to the plan file's folder first, then to the working directory
(:func:`resolve_plan_files`), so a plan finds its files wherever it is run from.
``RunOptions.robot`` swaps the plan's arm (a shipped name or a robot YAML, relative to the
working directory).

Progress. ``on_progress`` gets a :class:`explore.app.progress.RunProgress` every 0.1 s of sim
time: the sim time, the expected sim time (``RunOptions.run_times``: the last finished run of
the same plan, scene and robot; this run's is recorded there when it ends by its tree), the
running skill and its state, the TS/FTS contacts so far.
"""
from __future__ import annotations

import logging
import os
import signal
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable, Iterator

import py_trees

from explore.app.dataset import stale_dataset_reason
from explore.app.progress import RunProgress, RunTimes, run_key, run_progress
from explore.app.rawlog.run import finish_log, run_record, start_run_log
from explore.app.recorder import Recorder
from explore.app.results import RunResult, RunStatus, write_result_json
from explore.app.startup import seconds_since_process_start
from explore.app.summary_png import SUMMARY_PNG, write_run_summary
from explore.app.trace import RunTrace
from explore.app.tree_panel import TreePanel
from explore.config import Problems
from explore.errors import ConfigError, ExploreError, Location
from planner import build_tree, halt_tree, load_plan, plan_library, reset_blackboard
from planner.behaviours import read_blackboard
from planner.plan import BEHAVIOUR_REFS, BehaviourNode, PlanFile, bind_skills
from sim.arm import ROBOT_FILES, load_robot_file
from sim.bodies import body_shapes
from sim.faults import FaultyRobot, faults_from_sensor_refs, robot_sensor_refs
from sim.robot import SimRobot
from sim.scene import OBJECT_FILES, SCENE_FILES, build_scene, load_scene
from sim.sensor_files import SENSOR_FILES, load_sensor_file
from sim.world import World
from skills.library import SkillLibrary
from skills.runtime import Runtime

__all__ = ["RunOptions", "run_plan", "USER_INTERRUPT", "PlanPaths", "resolve_plan_files",
           "check_plan_refs", "robot_option"]

#: the ``reason`` of a run stopped by Ctrl-C (SIGINT)
USER_INTERRUPT = "interrupted by the user (Ctrl-C)"

log = logging.getLogger(__name__)


@dataclass
class RunOptions:
    """How to run a plan; ``None`` fields take the plan's values."""

    seed: int | None = None
    out_dir: Path = Path("results")
    rrd: Path | None = None          # default: out_dir / "run.rrd"; record=False for none
    record: bool = True
    spawn: bool = False
    connect: str | None = None        # a running Rerun viewer's gRPC address (explore.app.viewers)
    serve_web: bool = False           # serve Rerun's web viewer from this process
    gui: bool = False
    progress: bool = False
    max_sim_time_s: float | None = None
    # also stop this long (simulated s) after the first touch (the run's first contact,
    # ``explore -v run``'s "1 contacts"): ``bench safety``'s runs, so every plan is measured
    # while it touches, however long its approach; such an end is a ``timeout``, and
    # ``extra.first_touch_s`` says when the touch came
    max_sim_time_after_touch_s: float | None = None
    # with max_sim_time_after_touch_s: the touch that counts is the first contact this skill
    # took (``features.skill``), e.g. the plan's last skill, so a plan whose first skill only
    # finds where to track (find_edge) is measured while its tracking skill touches too
    touch_skill: str | None = None
    faults: Any = None                # explore.specs.FaultSpec laid over the sensor files' faults
    # changes to the plan's and scene's files, applied before they are checked (batch sweeps):
    # {"limits.force_limit_n": 15, "sensors.tactile": "array16x16"} (planner.load_plan)
    plan_overrides: dict[str, Any] | None = None
    # {skill: {param or dotted.path: value}} on every leaf of that skill (planner.load_plan)
    skill_params: dict[str, dict[str, Any]] | None = None
    # {"objects.0.pose.xyz": [...], "objects.box_edge.friction": 0.3} (sim.scene.load_scene)
    scene_overrides: dict[str, Any] | None = None
    # the arm instead of the plan's: a shipped robot name ("panda") or a robot YAML path
    # (relative to the working directory); ``explore run --robot``, a sweep's ``robot``
    robot: str | None = None
    # the run's picture (explore.app.summary_png, ~1 s): out_dir / "summary.png" with
    # summary_png (``explore run`` sets it, ``--no-png`` not; batch episodes, benchmarks and
    # tests leave it off), and at png (``explore run --png FILE``)
    summary_png: bool = False
    png: Path | None = None
    # the measured sim times the progress's expected time comes from, and where this run's is
    # recorded when it ends by its tree (``explore run``: the user's cache); None: neither
    run_times: RunTimes | None = None
    # the raw log (``explore run --log FILE.mcap``, explore.app.rawlog): every tick's readings
    # and commands as ROS 2 messages; its size per simulated minute in ``extra.log``
    log: Path | None = None


@dataclass(frozen=True)
class PlanPaths:
    """The files a plan names, resolved (absolute; a sensor preset the plan leaves to the
    robot file is ``None``)."""

    robot: Path
    scene: Path
    tactile: Path | None
    force_torque: Path | None


def _resolve_ref(files: Any, ref: str, folder: Path, location: Location | None) -> Path:
    return files.resolve(ref, relative_to=folder, location=location).resolve()


def resolve_plan_files(plan: PlanFile, problems: Problems | None = None) -> PlanPaths | None:
    """The plan's robot, scene and sensor files: a path relative to the plan file's folder
    first, then to the working directory; a bare name a shipped file. The first unresolvable
    one raises (with ``problems``: each is recorded there, and ``None`` is returned when any
    was)."""
    report = problems if problems is not None else Problems()
    n0 = len(report)
    folder = plan.folder
    loc = plan.ref_locations

    def one(files: Any, ref: str | None, key: str) -> Path | None:
        if ref is None:
            return None
        path = report.attempt(_resolve_ref, files, ref, folder, loc.get(key))
        if problems is None:
            report.raise_any()
        return path

    robot = one(ROBOT_FILES, plan.robot, "robot")
    scene = one(SCENE_FILES, plan.scene, "scene")
    tactile = one(SENSOR_FILES, plan.sensors.tactile, "sensors.tactile")
    ft = one(SENSOR_FILES, plan.sensors.force_torque, "sensors.force_torque")
    if len(report) > n0 or robot is None or scene is None:
        return None
    return PlanPaths(robot, scene, tactile, ft)


def check_plan_refs(plan: PlanFile, problems: Problems) -> list[str]:
    """Record every unresolvable file the plan names in ``problems``: its robot, scene and
    sensors (:func:`resolve_plan_files`, then each file is loaded, so a broken one is
    reported too) and the file parameters of its behaviours
    (:data:`planner.plan.BEHAVIOUR_REFS`). Returns warnings: a dataset folder that does not
    exist yet (``explore dataset collect`` makes it; the run fails at that leaf)."""
    paths = resolve_plan_files(plan, problems)
    if paths is not None:
        problems.attempt(load_robot_file, paths.robot)
        problems.attempt(load_scene, paths.scene)
        for p in (paths.tactile, paths.force_torque):
            if p is not None:
                problems.attempt(load_sensor_file, p)
    warnings: list[str] = []
    for node, key, kind, value in _behaviour_refs(plan):
        base = Path(node.location.file or ".").resolve().parent if node.location.file else plan.folder
        where = Location(node.location.file, node.location.line, node.location.column, f"params.{key}")
        if kind == "dataset" and isinstance(value, str):
            if not (Path(value) / "manifest.json").is_file() and not Path(value).is_dir():
                warnings.append(f"{where}: 'params.{key}': dataset folder '{value}' not found "
                                "(not next to the plan, not in the working directory); collect "
                                "it with 'explore dataset collect' or the run fails at this leaf")
            elif (stale := stale_dataset_reason(value)) is not None:
                warnings.append(f"{where}: 'params.{key}': {stale}")
        elif kind == "object" and isinstance(value, (list, tuple)):
            for i, ref in enumerate(value):
                at = Location(where.file, where.line, where.column, f"params.{key}[{i}]")
                problems.attempt(OBJECT_FILES.resolve, str(ref), base, at)
    return warnings


def _behaviour_refs(plan: PlanFile) -> Iterator[tuple[BehaviourNode, str, str, Any]]:
    """(node, key, kind, value) of every file parameter of the plan's behaviours
    (:data:`planner.plan.BEHAVIOUR_REFS`)."""
    for node in plan.walk():
        if isinstance(node, BehaviourNode) and node.behaviour in BEHAVIOUR_REFS:
            for key, kind in BEHAVIOUR_REFS[node.behaviour].items():
                yield node, key, kind, getattr(node.params, key, None)


def _stale_datasets(plan: PlanFile) -> list[str]:
    """Why each dataset the plan reads was pressed with another sensor model (logged as a
    warning at the run's start: its recognizer learned another pad's frames)."""
    return [f"{node.location}: 'params.{key}': {why}" for node, key, kind, value in _behaviour_refs(plan)
            if kind == "dataset" and isinstance(value, str) and (why := stale_dataset_reason(value))]


def robot_option(value: str) -> str:
    """``--robot NAME|FILE`` as a plan override: a shipped name as it is, a path made
    absolute (relative to the working directory); an unknown one is a :class:`ConfigError`."""
    path = ROBOT_FILES.resolve(value, location=Location(key="--robot"))
    looks_like_path = value.endswith((".yaml", ".yml")) or "/" in value or "\\" in value
    return str(path.resolve()) if looks_like_path else value


def _used_files(plan: PlanFile, library: SkillLibrary, scene_path: Path, robot_path: Path) -> list[Path]:
    files = [plan.path, *plan.includes, scene_path, robot_path]
    for node in plan.skill_nodes():
        try:
            files.append(Path(library.get(node.skill).file))
        except (AttributeError, ExploreError):
            pass
    seen: list[Path] = []
    for f in files:
        f = Path(f).resolve()
        if f not in seen and f.exists():
            seen.append(f)
    return seen


def _the_plan(plan_ref: str | Path | PlanFile, library: SkillLibrary, opts: RunOptions) -> PlanFile:
    """The plan to run, checked before anything moves: a name or path is loaded with the
    options' overrides; a loaded plan (:func:`planner.load_plan`'s) is taken as it is, its
    skill leaves bound here — it was read already, so ``plan_overrides``/``skill_params``
    cannot reach it (an error), ``robot`` replaces its arm."""
    overrides = dict(opts.plan_overrides or {})
    if isinstance(plan_ref, PlanFile):
        if overrides or opts.skill_params:
            raise ConfigError(f"plan '{plan_ref.name}' is loaded already: plan_overrides and skill_params "
                              "apply while a plan file is read; pass its path, or load it with "
                              "planner.load_plan(path, overrides=..., skill_params=...)")
        plan = plan_ref if opts.robot is None else replace(plan_ref, robot=robot_option(str(opts.robot)))
        bind_skills(plan, plan_library(plan, library))
        return plan
    if not isinstance(plan_ref, (str, os.PathLike)):
        raise ConfigError(f"plan: expected a shipped plan name, a plan file path or a loaded plan "
                          f"(planner.load_plan), got {type(plan_ref).__name__}")
    if opts.robot is not None:
        overrides["robot"] = robot_option(str(opts.robot))
    return load_plan(plan_ref, library, overrides=overrides or None, skill_params=opts.skill_params)


def run_plan(plan_ref: str | Path | PlanFile, options: RunOptions | None = None,
             library: SkillLibrary | None = None,
             on_progress: Callable[[RunProgress], None] | None = None) -> RunResult:
    """Run ``plan_ref`` (a shipped plan name, a path, or a plan :func:`planner.load_plan`
    loaded); returns the written :class:`RunResult`. Anything else is a one-line
    :class:`~explore.errors.ConfigError` naming its type.

    Long because it is one ``try``/``finally`` around the run's live objects (world, robot,
    recorder, tree, raw log): they are built in order inside it and torn down in order on
    every way out (success, failure, timeout, Ctrl-C, a run that breaks), so what was
    measured is always written; the result itself is built by :func:`_run_result`."""
    opts = options or RunOptions()
    library = library or SkillLibrary.default()
    plan = _the_plan(plan_ref, library, opts)  # validated before anything moves
    library = plan_library(plan, library)  # with the plan's own skill files (``skills:``)
    for why in _stale_datasets(plan):
        log.warning("%s", why)
    seed = plan.seed if opts.seed is None else int(opts.seed)
    out_dir = Path(opts.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    rrd = (opts.rrd or out_dir / "run.rrd") if opts.record else None
    result_path = out_dir / "result.json"
    pngs = ([out_dir / SUMMARY_PNG] if opts.summary_png else []) + ([Path(opts.png)] if opts.png else [])
    limit_s = opts.max_sim_time_s or plan.limits.max_sim_time_s

    paths = resolve_plan_files(plan)
    assert paths is not None
    scene_path, robot_path = paths.scene, paths.robot
    times_key = run_key(plan.path, scene_path, robot_path)
    expected_s = opts.run_times.expected_s(times_key) if opts.run_times is not None else None
    scene = load_scene(scene_path, overrides=opts.scene_overrides)
    robot_file, robot_folder = load_robot_file(robot_path)
    tactile = load_sensor_file(paths.tactile).tactile if paths.tactile else None
    ft = load_sensor_file(paths.force_torque).force_torque if paths.force_torque else None
    robot_refs = robot_sensor_refs(robot_path)  # the robot file's own: relative to it
    faults = faults_from_sensor_refs(
        [paths.tactile or robot_refs[0], paths.force_torque or robot_refs[1]],
        relative_to=robot_path.parent)
    if opts.faults is not None:
        faults = faults.merged(opts.faults)

    wall0 = time.perf_counter()
    status: RunStatus = "error"
    reason: str | None = None
    runtime: Runtime | None = None
    recorder: Recorder | None = None
    tree = None
    panel: TreePanel | None = None
    robot: SimRobot | FaultyRobot | None = None
    rawlog = None                 # the LoggingRobot around robot (RunOptions.log)
    first_tick_s: float | None = None  # process start → first control tick (explore.app.startup)
    report: dict[str, Any] = {}   # what registered behaviours report (planner.registry)
    trace = RunTrace()            # force, scores, leaves and states over time: summary.png
    world = World(seed=seed, gui=opts.gui)
    sigint = _SigintFlag.install()  # after the world: one that fails to start restores nothing
    try:
        objects = build_scene(world.client, scene)
        robot = SimRobot(world, robot_file, folder=robot_folder, tactile_spec=tactile, ft_spec=ft)
        if faults.active:  # the fault generator comes after the sensors': their streams stay
            robot = FaultyRobot(robot, faults, world.spawn_rng(), objects)
        if opts.log is not None:
            rawlog = start_run_log(opts.log, robot, run_record(plan, seed, paths, _used_files(
                plan, library, scene_path, robot_path)))
        runtime = Runtime(rawlog or robot, rng=world.spawn_rng(), force_limit_n=plan.limits.force_limit_n,
                          workspace_m=(robot_file.workspace.min_m, robot_file.workspace.max_m),
                          base=robot_file.base.to_pose())
        runtime.ctx.estimate.values["scene"] = plan.scene
        reset_blackboard()
        tree = build_tree(plan, runtime.guard(library), lambda: runtime.ctx, robot.time_s, report=report)
        live = bool(opts.spawn or opts.connect or opts.serve_web)
        recorder = (Recorder(rrd, spawn=opts.spawn, connect=opts.connect, serve_web=opts.serve_web)
                    if (rrd or live) else None)
        if recorder is not None:
            recorder.start(robot, body_shapes(world.client, objects))
            recorder.log_event(robot.time_s(), f"plan '{plan.name}' seed {seed}")
        panel = tree_panel = TreePanel(tree, recorder, robot.time_s)  # /tree/*: statuses, transitions
        last_tip: str | None = None

        def on_tick() -> None:
            nonlocal last_tip
            tree.tick()
            tree_panel.observe()
            tip = tree.root.tip()
            trace.note_leaf(robot.time_s(), tip)
            label = f"{tip.name} [{tip.status.value}]" if tip is not None else None
            if label != last_tip and recorder is not None:
                recorder.log_event(robot.time_s(), f"{label}")
            last_tip = label

        t_end = robot.time_s() + limit_s
        after_touch_s = opts.max_sim_time_after_touch_s
        first_touch_s: float | None = None
        report_every = max(1, int(round(0.1 / robot.dt_s)))
        state = None
        n_contacts = 0
        first_tick_s = seconds_since_process_start()
        touched = False  # the touch max_sim_time_after_touch_s counts from (opts.touch_skill's)
        while True:
            runtime.tick(on_tick)
            trace.observe(runtime.haptic.state, runtime.ctx.estimate.scores)
            if len(runtime.ctx.estimate.contacts) != n_contacts:  # `explore -v run` shows them coming
                fresh = runtime.ctx.estimate.contacts[n_contacts:]
                n_contacts = len(runtime.ctx.estimate.contacts)
                log.info("%.3f s: %d contacts", robot.time_s(), n_contacts)
                touched = touched or opts.touch_skill is None or any(
                    c.features.get("skill") == opts.touch_skill for c in fresh)
            if recorder is not None:
                state = runtime.haptic.state
                recorder.observe(robot, state, runtime.ctx.estimate)
            if on_progress is not None and runtime.ticks % report_every == 0:
                on_progress(run_progress(tree, runtime.ctx.estimate, robot.time_s(), expected_s))
            root = tree.root.status
            if root == py_trees.common.Status.SUCCESS:
                status = "success"
                break
            if root == py_trees.common.Status.FAILURE:
                status, reason = "failure", _failure_reason(runtime, tree)
                break
            if robot.time_s() >= t_end:
                status, reason = "timeout", f"sim-time limit of {limit_s:g} s reached"
                break
            if after_touch_s is not None:
                if first_touch_s is None and touched:
                    first_touch_s = report["first_touch_s"] = robot.time_s()
                if first_touch_s is not None and robot.time_s() >= first_touch_s + after_touch_s:
                    whose = f" of {opts.touch_skill}" if opts.touch_skill else ""
                    status, reason = "timeout", (f"{after_touch_s:g} s after the first touch{whose} "
                                                 f"(at {first_touch_s:.3f} s) reached")
                    break
            if sigint.requested:
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        status, reason = "interrupted", USER_INTERRUPT
    except ExploreError as exc:
        status, reason = "error", str(exc)
    except Exception as exc:  # a run that breaks still writes what it measured
        log.exception("run failed")
        status, reason = "error", f"{type(exc).__name__}: {exc}"
    finally:
        try:  # a Ctrl-C now only sets the flag: what was measured gets written
            if tree is not None:
                try:
                    halt_tree(tree)
                except Exception:  # pragma: no cover - best effort on the way out
                    log.exception("halting the tree failed")
            if panel is not None:
                try:
                    panel.finish()  # the halt's transitions
                except Exception:  # pragma: no cover - best effort on the way out
                    log.exception("recording the tree's end failed")
            sim_time = world.time_s
            trace.finish(sim_time)
            wall = time.perf_counter() - wall0
            result = _run_result(status, reason, plan=plan, library=library, opts=opts, seed=seed,
                                 scene_path=scene_path, robot_path=robot_path, runtime=runtime, robot=robot,
                                 rawlog=rawlog, panel=panel, report=report, rrd=rrd, pngs=pngs,
                                 sim_time=sim_time, wall=wall, first_tick_s=first_tick_s)
            write_result_json(result_path, result.to_dict())
            if recorder is not None:
                try:
                    if result.status != "error":
                        recorder.log_event(sim_time, f"run {result.status}" + (f": {reason}" if reason else "")
                                           + "".join(f"; {r}" for r in result.degraded_reasons[:3]))
                    recorder.close()
                except Exception:  # pragma: no cover
                    log.exception("closing the recorder failed")
            world.close()
            if pngs:  # after result.json: a picture that fails is a warning, never a lost run
                result = write_run_summary(result, result_path, pngs, trace, scene)
            if opts.run_times is not None:  # the expected time of the next run (explore.app.progress)
                opts.run_times.record(times_key, sim_time, result.status, plan=Path(plan.path).resolve(),
                                      scene=scene_path, robot=robot_path)
        finally:
            sigint.restore()
    return result


def _run_result(status: RunStatus, reason: str | None, *, plan: PlanFile, library: SkillLibrary,
                opts: RunOptions, seed: int, scene_path: Path, robot_path: Path, runtime: Runtime | None,
                robot: Any, rawlog: Any, panel: TreePanel | None, report: dict[str, Any], rrd: str | Path | None,
                pngs: list[Path], sim_time: float, wall: float, first_tick_s: float | None) -> RunResult:
    """The :class:`RunResult` of a finished :func:`run_plan` (before it is written): its
    estimate, files, safety trips and raw log closed (:func:`finish_log`), and every extra
    field of ``result.json``."""
    estimate = runtime.ctx.estimate if runtime is not None else None
    files = _used_files(plan, library, scene_path, robot_path)
    trips = _safety_trips(runtime)
    log_info = finish_log(rawlog, status, sim_time) if rawlog is not None else None
    return RunResult.from_run(
        status, estimate=estimate, seed=seed, plan=plan.name, files=files,
        files_relative_to=Path.cwd(), sim_time_s=sim_time, wall_time_s=wall,
        first_tick_wall_s=first_tick_s,
        max_force_n=runtime.max_force_n if runtime is not None else 0.0, reason=reason,
        recognition=report.get("recognition"), safety_trips=trips,
        extra={**{k: v for k, v in report.items() if k != "recognition"},
               "max_normal_force_n": runtime.max_normal_force_n if runtime is not None else 0.0,
               "force_limit_n": plan.limits.force_limit_n,
               "max_joint_torque_over_limit": getattr(runtime, "max_joint_torque_ratio", None),
               "robot": plan.robot,
               "transitions": panel.transitions if panel is not None else [],
               "rrd": str(rrd) if rrd else None,
               **({"log": log_info} if log_info is not None else {}),
               "summary_png": [str(p) for p in pngs],
               "safety": runtime.safety.summary() if runtime is not None else None,
               "sensor_health": runtime.haptic.health.summary() if runtime is not None else None,
               "faults": robot.summary() if isinstance(robot, FaultyRobot) else None,
               **({"overrides": {"plan": opts.plan_overrides or {},
                                 "skill_params": opts.skill_params or {},
                                 "scene": opts.scene_overrides or {}}}
                  if (opts.plan_overrides or opts.skill_params or opts.scene_overrides) else {})},
    )


class _SigintFlag:
    """Ctrl-C during the control loop sets a flag the loop checks every tick.

    Python turns SIGINT into a KeyboardInterrupt wherever the main thread happens to be,
    and one raised inside a finaliser (``__del__``, a weakref callback run by the garbage
    collector) is printed as "Exception ignored" and lost: the run would go on. The flag
    cannot be lost; a second Ctrl-C raises at once (for a loop that no longer ticks).
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    @classmethod
    def install(cls) -> "_SigintFlag":
        flag = cls()
        if threading.current_thread() is threading.main_thread():
            flag._previous = signal.signal(signal.SIGINT, flag._handle)
            flag._installed = True
        return flag

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def restore(self) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False


def _safety_trips(runtime: Runtime | None) -> list[dict[str, Any]]:
    """Every trip of the run: those that ended a skill (``runtime.trips``, with the skill,
    its state and primitive), and the monitor's other trips (while no skill ran: between
    skills, during a behaviour or a settle), in time order."""
    if runtime is None:
        return []
    trips = [dict(t) for t in getattr(runtime, "trips", [])]
    seen = {(t.get("time_s"), t.get("reason")) for t in trips}
    for v in runtime.safety.trips:
        if (v.time_s, v.reason) not in seen:
            trips.append({"skill": None, "primitive": None, "state": None, "time_s": v.time_s,
                          "kind": v.kind, "reason": v.reason})
    return sorted(trips, key=lambda t: float(t.get("time_s") or 0.0))


def _failure_reason(runtime: Runtime, tree: Any = None) -> str:
    """The last skill's failure; when the tree halted that skill (a sibling failed first), the
    failed leaf's own message (e.g. a behaviour without its model)."""
    last = read_blackboard().get("last_skill") or {}
    skill = f"{last.get('name')}: {last['failure']}" if isinstance(last, dict) and last.get("failure") else None
    if tree is not None and (skill is None or "halted" in str(last.get("failure"))):
        for node in tree.root.iterate():
            if (not node.children and node.status == py_trees.common.Status.FAILURE
                    and node.feedback_message and node.feedback_message != "failure"):
                return f"{node.name}: {node.feedback_message}"
    return skill or "the plan's tree returned FAILURE"
