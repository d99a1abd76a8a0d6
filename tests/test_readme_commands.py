"""Every command line of README.md's ```bash blocks is a test.

:func:`readme_commands` reads every line of a ```bash block (indented ones too) that starts
with ``.venv/bin/explore``, ``explore``, ``make`` or ``python``; :data:`COMMANDS` says, for each
command text, how a test runs it and what it checks — what the README's comment says the
command does (a file written, a key in the JSON, a line printed, an exit status). The table
and the README must name the same commands: a new README command without a row, or a row
whose command left the README, fails :func:`test_the_table_has_every_readme_command_and_no_other`.

How a row runs (``how``):

- ``cli``: ``explore.app.cli.main(argv)`` in this process, in a fresh working folder (the
  repository's ``examples/`` linked into it), with short settings added to the argv
  (``--max-sim-time``, ``--workers 1``, an ``--out`` inside the folder) or, for a benchmark
  without such options, given to its function (``bench_kwargs``: fewer repetitions, one
  configuration, a small plan); a sweep the README names is cut to a few episodes
  (``sweep_points``). Runs that the README says find something (the fault example, the
  tapping example) run in full.
- ``parse``: a command that needs a display or a viewer (``--spawn``): only its argument
  parsing is checked — the parser accepts it and sets the option.
- ``make``: the Makefile target is read, not run (``make test`` inside the tests would run
  them again): it must run the command this row names, and ``make run``'s explore command is
  then run with short settings; ``make test`` must be what ``.ci/run`` runs.

Commands are run with one simulator process at a time (``--workers 1``): the README's "2
processes" and "one per core" are the defaults, not what is checked here.
"""
from __future__ import annotations

import json
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import pytest

from tests.explore.rawlog_bags import TOPIC_MAP_YAML
from tests.plans import TOUCH_PLAN

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PREFIXES = (".venv/bin/explore", "explore", "make", "python")


def readme_commands(text: str) -> list[tuple[int, str]]:
    """``(line, command)`` of every command line in the ```bash blocks of ``text``: a line
    starting with one of :data:`PREFIXES` (after indentation), its ``  # comment`` cut off
    and its whitespace normalised."""
    out: list[tuple[int, str]] = []
    block: str | None = None
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if s.startswith("```"):
            block = (s[3:].strip() or "text") if block is None else None
            continue
        if block != "bash" or not s or s.startswith("#"):
            continue
        cmd = " ".join(re.split(r"\s#\s|\s#$", s, maxsplit=1)[0].split())
        if any(cmd == p or cmd.startswith(p + " ") for p in PREFIXES):
            out.append((n, cmd))
    return out


# --------------------------------------------------------------------------- the table
@dataclass
class Outcome:
    """What a command did: exit status, output, the working folder it ran in."""

    code: int
    out: str
    err: str
    cwd: Path

    @property
    def json(self) -> Any:
        return json.loads(self.out)

    def result(self, folder: str) -> dict[str, Any]:
        return json.loads((self.cwd / folder / "result.json").read_text())


@dataclass(frozen=True)
class Case:
    """How to run one README command in a test, and what the README says it does."""

    says: str                                  # the README's claim this row checks
    argv: tuple[str, ...] = ()                 # explore's argv as run (short settings added)
    exit: int = 0
    check: Callable[[Outcome], None] | None = None
    how: str = "cli"                           # cli | parse | make
    bench_kwargs: dict[str, Any] = field(default_factory=dict)
    sweep_points: int | None = None            # a sweep the command loads, cut to this many
    files: dict[str, str] = field(default_factory=dict)  # written into the working folder
    make: tuple[str, ...] = ()                 # make: the recipe lines the target must have
    replaces: dict[str, str] = field(default_factory=dict)  # README word → the argv's (a path outside)
    partials: dict[str, dict[str, Any]] = field(default_factory=dict)  # "module:function" → kwargs added
    setup: Callable[[Path], None] | None = None  # makes what the command reads in the working folder



MY_SWEEP = """\
kind: sweep
description: a quick plan, one seed (one episode, each in a process of its own)
plan: touch.yaml
axes:
  seed: [0]
metrics: [status, n_contacts, n_ts, n_fts, max_force_n, sim_time_s]
"""

#: a sweep of a function without a simulation (bench batch times the machinery: processes, Ray)
SQUARES_SWEEP = """\
kind: sweep
description: two cheap episodes
function: explore.app.batch.testing:noisy_square
axes:
  x: [1.0, 2.0]
metrics: [status, y]
"""

#: README's "validate my_robot.yaml": the Panda's file with one key misspelt
MY_ROBOT = (ROOT / "sim" / "robots" / "panda.yaml").read_text().replace("home_q_deg:", "home_q_dg:")

#: README's "validate my_plan.yaml": two problems, one in the plan and one in a file it names
MY_PLAN = """\
kind: plan
name: mine
description: a plan with a misspelt skill parameter and a scene that does not exist
robot: iiwa
scene: no_such_scene
tree:
  skill: approach
  params: {forse_n: 3.0}
"""

#: bench combined's plan with a short limit (the bench runs its plan once per seed)
COMBINED_SHORT = (ROOT / "planner" / "plans" / "combined_25deg.yaml").read_text().replace(
    "max_sim_time_s: 500", "max_sim_time_s: 4")


def _has(keys: tuple[str, ...], **equal: Any) -> Callable[[Outcome], None]:
    """The JSON output has ``keys``; the ``equal`` ones have those values."""
    def check(o: Outcome) -> None:
        doc = o.json
        missing = [k for k in keys if k not in doc]
        assert not missing, f"missing keys {missing} in {sorted(doc)}"
        for k, v in equal.items():
            assert doc[k] == v, (k, doc[k])
    return check


def _run_wrote(folder: str, *, rrd: bool = True, status: str | None = "timeout",
               **fields: Any) -> Callable[[Outcome], None]:
    """``explore run``: ``folder/result.json`` (and ``run.rrd``) written, with ``fields``."""
    def check(o: Outcome) -> None:
        r = o.result(folder)
        if status is not None:
            assert r["status"] == status, (r["status"], r["reason"])
        assert (o.cwd / folder / "run.rrd").is_file() == rrd
        for k, v in fields.items():
            got = r["extra"][k[6:]] if k.startswith("extra_") else r[k]
            assert got == v, (k, got)
        assert "status      " in o.out and f"written     {folder}/result.json" in o.out
    return check


def _validate_all(o: Outcome) -> None:
    last = o.out.strip().splitlines()[-1]
    assert re.fullmatch(r"\d+ valid, 0 invalid", last), last
    assert int(last.split()[0]) >= 40  # every shipped robot, sensor, scene, object, skill, plan, sweep


def _validate_robot(o: Outcome) -> None:
    lines = o.out.strip().splitlines()
    assert any(re.match(r".*my_robot\.yaml:\d+: 'home_q_dg': .*\(did you mean 'home_q_deg'\?\)", x) for x in lines), lines
    assert "1 of 1 file invalid" in o.err and o.err.count("\n") == 1


def _validate_plan(o: Outcome) -> None:
    problems = [x for x in o.out.splitlines() if "my_plan.yaml:" in x]
    assert any("forse_n" in x and "did you mean 'force_n'" in x for x in problems), problems
    assert any("no_such_scene" in x for x in problems), problems


def _fault_example(o: Outcome) -> None:
    assert o.out.startswith("status      success"), o.out
    assert re.search(r"^edges       1$", o.out, re.M) and "sensor faults detected: dead_taxels, ft_bias_drift" in o.out
    health = o.result("results")["extra"]["sensor_health"]
    assert {"dead_taxels", "ft_bias_drift"} <= set(health["detected"])


def _pictures(o: Outcome, *files: str, status: str | None = None) -> None:
    """``explore run`` wrote its picture(s): PNG files, listed in ``extra.summary_png``."""
    r = o.result("results")
    if status is not None:
        assert r["status"] == status, r["reason"]
    for f in files:
        assert (o.cwd / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f
    assert sorted(Path(p).name for p in r["extra"]["summary_png"]) == sorted(Path(f).name for f in files)


def _tap(o: Outcome) -> None:
    r = o.result("runs/tap")
    assert r["status"] == "success" and [c["kind"] for c in r["contacts"]] == ["TS", "TS"], r["reason"]
    assert any(p.endswith("tap_twice.yaml") for p in r["file_versions"])  # the skill of its own


def _identify(o: Outcome) -> None:
    r = o.result("results")
    assert "recognition" in r and r["plan"] == "identify_object"


def _batch(folder: str, rows: int, table: str = "table.csv", plot: str | None = None) -> Callable[[Outcome], None]:
    def check(o: Outcome) -> None:
        out = o.cwd / folder
        assert (out / table).is_file() and (out / "summary.json").is_file()
        assert len(list((out / "episodes").glob("*.json"))) == rows
        assert len(list((out / "runs").glob("*/result.json"))) == rows
        if plot is not None:
            assert (out / "plots" / plot).is_file(), sorted(p.name for p in (out / "plots").glob("*"))
        assert "written     " in o.out
    return check


def _parses(**options: Any) -> Callable[[Outcome], None]:
    def check(o: Outcome) -> None:
        from explore.app.cli import build_parser

        args = build_parser().parse_args(list(o.out.split("\0")))
        for k, v in options.items():
            assert getattr(args, k) == v, (k, getattr(args, k))
    return check


SHORT = ("--max-sim-time", "3")

#: bench/calibration.py's recording, short: 2 flat presses, 4 ball places at one force
CALIBRATION_SHORT = {"flat_forces_n": (5.0, 20.0), "point_forces_n": (1.0,), "hold_s": 0.04, "free_s": 0.1}


def _press_recording(folder: Path) -> None:
    """README's "presses": a bag simulated with known parameters (3 dead taxels, 10 % gain error)."""
    from bench.calibration import POINT_PLACES, simulate_presses, truth_spec, write_bag

    rec = simulate_presses(truth_spec(faulty=True), point_places=POINT_PLACES[:4], **CALIBRATION_SHORT)
    write_bag(folder / "presses", rec)


def _calibrated(o: Outcome) -> None:
    from bench.calibration import DEAD_TAXELS
    from explore.config import load_model
    from explore.specs import SensorFile

    tactile = load_model(o.cwd / "my_sensor.yaml", SensorFile).tactile
    assert tactile is not None and sorted(tactile.dead_taxels) == sorted(DEAD_TAXELS)
    assert tactile.curve_pressure_pa == pytest.approx(80_000.0, rel=0.01)
    assert "curve_pressure_pa" in o.out and "written     my_sensor.yaml" in o.out

COMMANDS: dict[str, Case] = {
    "make run": Case("sets up .venv and runs the default plan headless → results/result.json + results/run.rrd",
                     how="make", make=("$(BIN)/explore run default --out results",),
                     argv=("run", "default", "--out", "results", *SHORT), exit=1, check=_run_wrote("results")),
    "make test": Case("runs the test suite, the same command CI runs (.ci/run)", how="make",
                      make=("$(BIN)/ruff check .", "$(BIN)/explore validate --all",
                            "$(BIN)/python -m pytest")),
    ".venv/bin/explore validate --all": Case("every shipped file checked, none invalid",
                                             argv=("validate", "--all"), check=_validate_all),
    ".venv/bin/explore validate my_robot.yaml": Case(
        "one line per problem: file:line: 'key': reason (did you mean …?)", argv=("validate", "my_robot.yaml"),
        exit=2, files={"my_robot.yaml": MY_ROBOT}, check=_validate_robot),
    ".venv/bin/explore validate my_plan.yaml": Case(
        "every problem of a plan and of each file it names; exit 2 if any", argv=("validate", "my_plan.yaml"),
        exit=2, files={"my_plan.yaml": MY_PLAN}, check=_validate_plan),
    ".venv/bin/explore bench sim --json": Case(
        "framework loop vs bare PyBullet loop", argv=("bench", "sim", "--json"),
        bench_kwargs={"sim_seconds": 0.5, "repeats": 1},
        check=_has(("raw_us_per_ms", "framework_us_per_ms", "overhead_ratio"))),
    ".venv/bin/explore bench sensor --json": Case(
        "critical angle at 8 N, taxel force vs F/T force", argv=("bench", "sensor", "--json"),
        check=_has(("critical_angle_deg", "taxel_force_over_ft_force"), critical_angle_force_n=8.0)),
    ".venv/bin/explore bench contacts --json": Case(
        "TS vs FTS contact accuracy", argv=("bench", "contacts", "--json"),
        check=_has(("ts_rmse_mm", "fts_rmse_mm"), ft_sensor="ftc50_40")),
    ".venv/bin/explore bench features --json": Case(
        "tactile feature extraction speed", argv=("bench", "features", "--json"),
        bench_kwargs={"frames": 50, "repeats": 1}, check=_has(("us_per_frame_6x14", "us_per_frame_16x16"))),
    ".venv/bin/explore bench run --json": Case(
        "a whole run against its physics floor, recording cost, per-tick µs (a quick plan, once, with and "
        "without the recorder, and its floor; no other plan, no cold start)",
        argv=("bench", "run", "--json"), files={"touch.yaml": TOUCH_PLAN},
        bench_kwargs={"plan": "touch.yaml", "repeats": 1, "by_plan": (), "cold_start": False},
        check=_has(("real_time_factor", "recording_overhead_ratio", "run_over_floor", "floor_s", "run_s",
                    "recorded_over_unrecorded", "framework_us_per_tick_p99", "physics_us_per_tick_p50"),
                   statuses=["success"], by_plan={})),
    ".venv/bin/explore bench edge --json": Case(
        "seed 003 4.2-4.4 with F/T preset ftc50_40_drift (one configuration, once, from the edge)",
        argv=("bench", "edge", "--json"),
        bench_kwargs={"reps": 1, "configs": ["discrete_ts"], "bent_bar": False, "start": "edge", "step_m": 0.04},
        check=_has(("discrete_ts", "max_force_n"), ft_sensor="ftc50_40_drift")),
    ".venv/bin/explore bench combined --json": Case(
        'the combined-sensor plan per seed: kinds "FBBFTTT…", meets_target, contact_error_mm '
        "(one seed, the plan cut to 4 s)", argv=("bench", "combined", "--json"),
        files={"combined_short.yaml": COMBINED_SHORT},
        bench_kwargs={"seeds": (0,), "plan": "combined_short.yaml"},
        check=lambda o: _has(("kinds", "meets_target", "contact_error_mm"), seed=0)(
            Outcome(0, json.dumps(o.json["per_run"][0]), "", o.cwd))),
    ".venv/bin/explore bench edge_anywhere --json [--seed S] [--runs N] [--workers W]": Case(
        "random box edges from the home pose, judged against the scene's truth (false successes); "
        "one pose, one plan and arm, 2 s", argv=("bench", "edge_anywhere", "--json", "--seed", "1", "--runs", "1",
                                                 "--workers", "1", "--max-sim-time", "2"),
        bench_kwargs={"plans": ("default",), "robots": ("iiwa",)}, check=_has(("false_success", "by_case"))),
    ".venv/bin/explore --version": Case("the installed package's version", argv=("--version",),
                                        check=lambda o: _version(o)),
    ".venv/bin/explore run default": Case(
        "headless → results/result.json, results/run.rrd", argv=("run", "default", *SHORT), exit=1,
        check=_run_wrote("results", plan="default")),
    ".venv/bin/explore run combined_25deg --seed 3 --out runs/c3": Case(
        "any shipped plan, with a seed and an output folder", argv=("run", "combined_25deg", "--seed", "3",
                                                                    "--out", "runs/c3", *SHORT),
        exit=1, check=_run_wrote("runs/c3", seed=3, plan="combined_25deg")),
    ".venv/bin/explore run edge_continuous --spawn": Case(
        "stream to a Rerun viewer (needs a viewer: argument parsing only)", how="parse",
        argv=("run", "edge_continuous", "--spawn"), check=_parses(plan="edge_continuous", spawn=True)),
    ".venv/bin/explore run default --connect rerun+http://127.0.0.1:9876/proxy": Case(
        "also stream to a viewer already running there (needs a viewer: argument parsing only; "
        "tests/explore/test_viewers.py runs it with nothing listening)", how="parse",
        argv=("run", "default", "--connect", "rerun+http://127.0.0.1:9876/proxy"),
        check=_parses(plan="default", connect="rerun+http://127.0.0.1:9876/proxy")),
    ".venv/bin/explore run default --serve-web": Case(
        "also serve Rerun's web viewer (serves on until Ctrl-C: argument parsing only; "
        "tests/explore/test_viewers.py runs it)", how="parse",
        argv=("run", "default", "--serve-web"), check=_parses(plan="default", serve_web=True)),
    ".venv/bin/explore run default --png fig/run.png": Case(
        "the run's picture also at fig/run.png, and results/summary.png",
        argv=("run", "default", "--png", "fig/run.png", *SHORT), exit=1,
        check=lambda o: _pictures(o, "results/summary.png", "fig/run.png")),
    ".venv/bin/explore run examples/plans/tap_the_box.yaml --png tap.png": Case(
        "a 4 s run; its picture: results/summary.png and tap.png (run in full)",
        argv=("run", "examples/plans/tap_the_box.yaml", "--png", "tap.png"),
        check=lambda o: _pictures(o, "results/summary.png", "tap.png", status="success")),
    ".venv/bin/explore run default --gui": Case(
        "watch PyBullet (needs a display): without one it is a one-line error, exit 2",
        argv=("run", "default", "--gui"), exit=2,
        check=lambda o: _one_line_error(o, "--gui needs a display")),
    ".venv/bin/explore run default --robot panda": Case(
        "another arm: a shipped robot", argv=("run", "default", "--robot", "panda", *SHORT), exit=1,
        check=_run_wrote("results", extra_robot="panda")),
    ".venv/bin/explore plan show combined_25deg": Case(
        "the tree as text", argv=("plan", "show", "combined_25deg"),
        check=lambda o: _lines_with(o, "find_edge", "discrete_edge_track")),
    ".venv/bin/explore skills list": Case(
        "the skill library", argv=("skills", "list"),
        check=lambda o: _lines_with(o, "find_edge", "discrete_edge_track", "continuous_edge_follow")),
    ".venv/bin/explore run examples/plans/tap_the_box.yaml --out runs/tap": Case(
        "a plan with a skill of its own taps the box twice (run in full)",
        argv=("run", "examples/plans/tap_the_box.yaml", "--out", "runs/tap"), check=_tap),
    ".venv/bin/explore batch approach_force": Case(
        "planner/sweeps/approach_force.yaml → results/batch/approach_force (1 of its episodes, 1 process)",
        argv=("batch", "approach_force", "--workers", "1", "--quiet"), sweep_points=1,
        check=_batch("results/batch/approach_force", 1, plot="max_force_n_vs_params.approach.force_n.png")),
    ".venv/bin/explore batch approach_force --ray": Case(
        "the same episodes as Ray tasks (1 episode)", argv=("batch", "approach_force", "--ray", "--quiet"),
        sweep_points=1, check=_batch("results/batch/approach_force", 1)),
    ".venv/bin/explore batch my_sweep.yaml --out results/sw --format parquet --plot n_contacts:seed": Case(
        "a sweep file of one's own → results/sw/table.parquet and the plot asked for",
        argv=("batch", "my_sweep.yaml", "--out", "results/sw", "--format", "parquet", "--plot", "n_contacts:seed",
              "--workers", "1", "--quiet"),
        files={"my_sweep.yaml": MY_SWEEP, "touch.yaml": TOUCH_PLAN},
        check=_batch("results/sw", 1, table="table.parquet", plot="n_contacts_vs_seed.png")),
    ".venv/bin/explore bench batch --json": Case(
        "serial vs process pool vs Ray, same sweep (two episodes of a function without a simulation, "
        "1 worker)", argv=("bench", "batch", "--json"), files={"squares.yaml": SQUARES_SWEEP},
        bench_kwargs={"sweep_name": "squares.yaml", "workers": 1}, check=lambda o: _bench_batch(o)),
    ".venv/bin/explore run default --fault dead_taxels=12 --fault ft_bias_drift_n_per_s=0.2": Case(
        'status success, 1 edge, "sensor faults detected: dead_taxels, ft_bias_drift" (run in full)',
        argv=("run", "default", "--fault", "dead_taxels=12", "--fault", "ft_bias_drift_n_per_s=0.2", "--no-record"),
        check=_fault_example),
    ".venv/bin/explore bench safety --json": Case(
        "every plan x every fault x 3 seeds (here: the default plan, one fault, one seed, to 3 s after its last skill's first contact)",
        argv=("bench", "safety", "--json"),
        bench_kwargs={"plans": ["default"], "faults": ["dead_taxels"], "seeds": (0,), "workers": 1,
                      "max_sim_time_s": 3.0, "progress": False},
        check=_has(("max_force_over_limit", "by_plan", "faults", "crashes"), crashes=0, runs=1)),
    ".venv/bin/explore run identify_object": Case(
        'touch until one interpretation remains → result.json "recognition" (5 s)',
        argv=("run", "identify_object", "--max-sim-time", "5"), exit=1, check=_identify),
    ".venv/bin/explore bench interpret --json": Case(
        "random placements: Table VI counts, accuracy, touches uniform vs active (5 trials)",
        argv=("bench", "interpret", "--json"), bench_kwargs={"trials": 5},
        check=_has(("table_vi", "accuracy_at_3", "mean_touches_uniform", "mean_touches_active"), trials=5)),
    ".venv/bin/explore bench fuzz --json": Case(
        "mutated shipped files and bad command lines: 0 uncaught, 0 without location, 0 CLI tracebacks "
        "(1 mutation per file, 60 command lines)", argv=("bench", "fuzz", "--json"),
        bench_kwargs={"examples_per_file": 1}, partials={"bench.fuzz.benchmark:run_cli_fuzz": {"max_cases": 60}},
        check=_has(("inputs_tried", "cli_cases"), uncaught_exceptions=0, errors_without_location=0,
                   cli_tracebacks=0, cli_multiline_errors=0, cli_wrong_exit=0, cli_cases=60)),
    ".venv/bin/explore calibrate presses --sensor wts0614 --out my_sensor.yaml": Case(
        "my_sensor.yaml with the fitted fields, a table of fitted values and residuals (a short simulated "
        "recording with 3 dead taxels)", argv=("calibrate", "presses", "--sensor", "wts0614", "--out", "my_sensor.yaml"),
        setup=_press_recording, check=_calibrated),
    ".venv/bin/explore bench calibration --json": Case(
        "fitted vs truth on simulated recordings (short recordings: 2 flat presses, 4 ball places)",
        argv=("bench", "calibration", "--json"),
        bench_kwargs={**CALIBRATION_SHORT, "point_places": ((2, 3, 0.0, 0.0), (3, 6, 0.25, 0.1), (2, 9, 0.5, 0.0),
                                                            (4, 8, 0.4, -0.4))},
        check=_has(("worst", "clean", "dead3_gain10"), seed=0)),
    ".venv/bin/explore run combined_25deg --seed 3 --out /tmp/c3": Case(
        "result.json with the contacts (their features; border bounds need the whole run, as "
        "'bench combined' shows them): --out inside the test's folder",
        argv=("run", "combined_25deg", "--seed", "3", "--out", "c3", *SHORT), exit=1,
        replaces={"/tmp/c3": "c3"}, check=_run_wrote("c3", seed=3)),
    ".venv/bin/explore run default --log results/run.mcap": Case(
        "also the raw log; extra.log: its MB per simulated minute",
        argv=("run", "default", "--log", "results/run.mcap", *SHORT), exit=1, check=lambda o: _raw_log(o)),
    ".venv/bin/explore replay results/run.mcap --out results/replay": Case(
        "haptic layer over the log → result.json, replay.rrd (the log: the touch plan's, logged first)",
        argv=("replay", "results/run.mcap", "--out", "results/replay"), setup=lambda cwd: _log_touch(cwd),
        check=lambda o: _replayed(o, "results/replay", kinds=["TS"])),
    ".venv/bin/explore replay my_bag --topics my_topics.yaml --sensor wts0614 --out results/mine": Case(
        "a rosbag2 bag of a robot (written by rosbags' writer: one press, the robot's own topic names)",
        argv=("replay", "my_bag", "--topics", "my_topics.yaml", "--sensor", "wts0614", "--out", "results/mine"),
        files={"my_topics.yaml": TOPIC_MAP_YAML}, setup=lambda cwd: _press_bag(cwd / "my_bag"),
        check=lambda o: _replayed(o, "results/mine", kinds=["TS"])),
    ".venv/bin/explore bench replay --json": Case(
        "log MB per sim minute, replay real-time factor, contacts identical (the touch plan)",
        argv=("bench", "replay", "--json"), files={"touch.yaml": TOUCH_PLAN}, bench_kwargs={"plan": "touch.yaml"},
        check=lambda o: _has(("log_mb_per_sim_minute", "replay_real_time_factor", "calibration_errors"),
                             contacts_identical=True, logging_changes_nothing=True)(o)),
}


def _press_bag(path: Path) -> None:
    from tests.explore.rawlog_bags import write_press_bag

    write_press_bag(path)


def _log_touch(cwd: Path) -> None:
    from explore.app.run import RunOptions, run_plan

    (cwd / "touch.yaml").write_text(TOUCH_PLAN)
    assert run_plan(cwd / "touch.yaml", RunOptions(out_dir=cwd / "live", record=False,
                                                   log=cwd / "results" / "run.mcap")).status == "success"


def _raw_log(o: Outcome) -> None:
    _run_wrote("results")(o)
    info = o.result("results")["extra"]["log"]
    assert (o.cwd / "results" / "run.mcap").stat().st_size == info["bytes"] > 0
    assert info["mb_per_sim_minute"] > 0 and info["messages"]["joint_state"] > 0
    assert "written     results/result.json, results/run.rrd, results/run.mcap" in o.out


def _replayed(o: Outcome, folder: str, kinds: list[str]) -> None:
    r = o.result(folder)
    assert r["status"] == "success" and [c["kind"] for c in r["contacts"]] == kinds, r["counts"]
    assert (o.cwd / folder / "replay.rrd").is_file()
    assert f"written     {folder}/result.json, {folder}/replay.rrd" in o.out


def _version(o: Outcome) -> None:
    from explore.app.cli import package_version

    assert o.out.strip() == f"explore {package_version()}"


def _one_line_error(o: Outcome, text: str) -> None:
    assert o.err.count("\n") == 1 and o.err.startswith("explore: error: ") and text in o.err, o.err


def _lines_with(o: Outcome, *words: str) -> None:
    for w in words:
        assert w in o.out, w


def _bench_batch(o: Outcome) -> None:
    doc = o.json
    assert doc["episodes"] == 2 and sum(doc["failed_episodes"].values()) == 0
    assert all(doc[k] > 0 for k in ("serial_s", "parallel_s", "ray_s"))
    assert doc["tables_identical"] is True  # the same episodes, whichever way they ran


# --------------------------------------------------------------------------- the tests
def test_the_command_parser_reads_bash_blocks_only() -> None:
    text = ("```bash\nmake run   # a comment\n  .venv/bin/explore  run x --seed 3  # two spaces\n# a comment\n"
            "echo explore\n```\n.venv/bin/explore not in a block\n```python\nexplore.run_plan('x')\n```\n"
            "  ```bash\n  explore bench fuzz --json   # indented\n                # more comment\n  ```\n")
    assert readme_commands(text) == [(2, "make run"), (3, ".venv/bin/explore run x --seed 3"),
                                     (12, "explore bench fuzz --json")]


def test_the_table_has_every_readme_command_and_no_other() -> None:
    found = {cmd for _, cmd in readme_commands(README.read_text())}
    missing = sorted(found - set(COMMANDS))
    stale = sorted(set(COMMANDS) - found)
    assert not missing, f"README commands without a row in COMMANDS (give each a test): {missing}"
    assert not stale, f"rows of COMMANDS no longer in README.md: {stale}"


def _make_targets() -> dict[str, list[str]]:
    """Makefile target → its recipe lines."""
    targets: dict[str, list[str]] = {}
    current: str | None = None
    for line in (ROOT / "Makefile").read_text().splitlines():
        if line.startswith("\t") and current is not None:
            targets[current].append(line.strip())
        elif re.match(r"^[A-Za-z_][\w.-]*\s*:(?!=)", line):
            current = line.split(":", 1)[0].strip()
            targets[current] = []
        elif not line.strip().startswith("#"):
            current = None
    return targets


def test_make_test_is_what_ci_runs() -> None:
    ci = [x.strip() for x in (ROOT / ".ci" / "run").read_text().splitlines()
          if x.strip() and not x.strip().startswith("#")]
    assert ci[-1] == "make test"


def _readme_argv(command: str, case: Case) -> list[str]:
    """The README command's arguments after the program name: optional ``[--opt X]`` groups
    left out, paths outside the test's folder replaced as the row says."""
    words = shlex.split(re.sub(r"\[[^\]]*\]", " ", command))[1:]
    return [case.replaces.get(w, w) for w in words]


def _is_subsequence(words: list[str], argv: tuple[str, ...]) -> bool:
    it = iter(argv)
    return all(any(w == a for a in it) for w in words)


def test_a_row_must_run_the_readme_command_with_settings_only_added() -> None:
    case = Case("x", argv=("run", "default", "--seed", "3", "--max-sim-time", "3"))
    assert _is_subsequence(_readme_argv(".venv/bin/explore run default --seed 3", case), case.argv)
    assert not _is_subsequence(_readme_argv(".venv/bin/explore run default --seed 4", case), case.argv)
    assert not _is_subsequence(_readme_argv(".venv/bin/explore run combined_25deg", case), case.argv)
    assert _readme_argv("explore bench e --json [--seed S] [--runs N]", case) == ["bench", "e", "--json"]


def _run_cli(case: Case, cwd: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> Outcome:
    from explore.app import cli
    from explore.app.cli import benches  # where `explore bench` looks its benchmarks up

    if case.bench_kwargs:
        name = case.argv[1]
        real = benches._bench_registry

        def short_registry() -> dict[str, Callable[..., dict]]:
            reg = real()
            call = reg[name]
            reg[name] = lambda **kw: call(**{**kw, **case.bench_kwargs})
            return reg

        monkeypatch.setattr(benches, "_bench_registry", short_registry)
    for target, extra in case.partials.items():
        import functools
        import importlib

        module, attr = target.split(":")
        mod = importlib.import_module(module)
        monkeypatch.setattr(mod, attr, functools.partial(getattr(mod, attr), **extra))
    if case.sweep_points is not None:
        from explore.app.batch import sweep as sweep_module

        real_load = sweep_module.load_sweep

        def cut(*args: Any, **kwargs: Any) -> Any:
            import dataclasses

            s = real_load(*args, **kwargs)
            axes, first = {}, True
            for name, values in s.file.axes.items():
                assert isinstance(values, list), "cut only list axes"
                axes[name] = values[:case.sweep_points] if first else values[:1]
                first = False
            return dataclasses.replace(s, file=s.file.model_copy(update={"axes": axes}))

        monkeypatch.setattr(sweep_module, "load_sweep", cut)
    capsys.readouterr()
    code = cli.main(list(case.argv))
    out, err = capsys.readouterr()
    return Outcome(code, out, err, cwd)


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_readme_command_does_what_the_readme_says(command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    case = COMMANDS[command]
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    for name, text in case.files.items():
        (tmp_path / name).write_text(text)
    if case.setup is not None:
        case.setup(tmp_path)
    if case.how == "make":
        target = command.split()[1]
        recipe = _make_targets()[target]
        for line in case.make:
            assert line in recipe, f"make {target} runs {recipe}, not {line!r}"
        if not case.argv:
            return
        assert "$(BIN)/explore " + " ".join(case.argv[:len(case.make[0].split()) - 1]) == case.make[0]
    elif case.how == "parse":
        words = _readme_argv(command, case)
        assert tuple(words) == case.argv
        assert case.check is not None
        case.check(Outcome(0, "\0".join(words), "", tmp_path))
        return
    else:
        assert _is_subsequence(_readme_argv(command, case), case.argv), \
            f"the row's argv {case.argv} is not the README's command {command!r} with settings added"
    outcome = _run_cli(case, tmp_path, capsys, monkeypatch)
    assert outcome.code == case.exit, f"exit {outcome.code}, expected {case.exit}: {outcome.err[-2000:]}"
    if case.check is not None:
        case.check(outcome)
