"""``explore bench run``: the floor replays the run's own commands; the keys and their ratios;
the cold start read from ``result.json`` (short settings: a second or two of sim time)."""
from __future__ import annotations

import copy
import subprocess
import sys
import time
from array import array

import pytest

from bench.floor import SAMPLE_EVERY, Capture, instrumented, replay, world_setup
from bench.run import bench_run, cold_start_s
from explore.app.cli import main
from explore.app.run import RunOptions, run_plan
from tests.plans import TOUCH_PLAN

#: PyBullet is deterministic: the replayed arm follows the run's joints to the last bit; the
#: tolerance only allows for a float32 round trip somewhere (none seen: the deviation is 0)
REPLAY_TOL_RAD = 1e-9

KEYS = ("run_s", "floor_s", "run_over_floor", "recorded_over_unrecorded", "recording_overhead_ratio",
        "framework_us_per_tick_p50", "framework_us_per_tick_p99", "physics_us_per_tick_p50",
        "real_time_factor", "floor_real_time_factor", "floor_replay_max_joint_dev_rad")


@pytest.fixture(scope="module")
def touch_run(tmp_path_factory):
    """The touch plan (an approach onto the box top: position control, then a press) run once
    with its commands captured, and its world's setup."""
    tmp = tmp_path_factory.mktemp("touch")
    plan = tmp / "touch.yaml"
    plan.write_text(TOUCH_PLAN)
    with instrumented() as caps:
        result = run_plan(str(plan), RunOptions(out_dir=tmp / "out", record=False)).to_dict()
    assert len(caps) == 1
    return result, caps[0], world_setup(str(plan))


def test_the_floor_replays_the_runs_joint_trajectory(touch_run):
    result, cap, setup = touch_run
    assert result["status"] == "success"
    floor = replay(setup, cap)
    # the same simulated time, tick for tick, and the same joints within the tolerance
    assert floor.sim_time_s == pytest.approx(result["timings"]["sim_time_s"], abs=1e-9)
    assert len(cap.q_ticks) == len(cap.q_samples()) == (cap.n_ticks + SAMPLE_EVERY - 1) // SAMPLE_EVERY
    assert floor.max_joint_dev_rad <= REPLAY_TOL_RAD
    # the press happened in the replay too: some tactile frames found the pad's contact
    assert 0 < floor.tactile_frames - floor.tactile_frames_free < floor.tactile_frames


def test_the_replay_check_sees_commands_that_were_not_replayed(touch_run):
    _, cap, setup = touch_run
    # no command after the first tick's: the arm stays where that one holds it
    held = copy.deepcopy(cap)
    held.tick_commands = array("q", [cap.tick_commands[0]] + [0] * (cap.n_ticks - 1))
    assert replay(setup, held).max_joint_dev_rad > 1e-3


def test_ticks_are_timed_one_per_step(touch_run):
    result, cap, _ = touch_run
    n = cap.n_ticks
    assert n == round(result["timings"]["sim_time_s"] / 1e-3) == len(cap.tick_commands)
    # the first tick has no previous one to time from
    assert len(cap.framework_ns) == len(cap.physics_ns) == len(cap.tick_cpu_ns) == n - 1
    assert min(cap.physics_ns) > 0 and min(cap.framework_ns) > 0 and sum(cap.tick_cpu_ns) > 0
    assert min(cap.tick_commands[1:]) >= 1  # the controller commands every tick
    assert len(cap.commands()) == sum(cap.tick_commands)


def test_the_first_tick_is_timed_from_process_start(touch_run):
    result, _, _ = touch_run
    from explore.app.startup import seconds_since_process_start

    first = result["timings"]["first_tick_wall_s"]
    assert 0 < first < seconds_since_process_start()


def test_process_age_of_a_fresh_process_is_within_its_launch():
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", "from explore.app.startup import seconds_since_process_start as s; "
                          "print(s())"], capture_output=True, text=True, check=True).stdout
    wall = time.perf_counter() - t0
    assert 0.0 < float(out) <= wall + 0.02  # 10 ms resolution of the kernel's start time


def test_bench_run_keys_ratios_and_plans_not_run():
    r = bench_run(plan="default", repeats=1, by_plan=("edge_continuous", "no_such_plan"),
                  max_sim_time_s=0.5, cold_start=False, progress=False)
    for key in KEYS:
        assert isinstance(r[key], float), key
    assert r["run_over_floor"] == pytest.approx(r["run_s"] / r["floor_s"], rel=0.01)
    assert r["recording_overhead_ratio"] == r["recorded_over_unrecorded"]
    assert r["recorded_over_unrecorded"] == pytest.approx(r["recorded_s"] / r["run_s"], rel=0.01)
    assert r["real_time_factor"] == pytest.approx(r["sim_time_s"] / r["run_s"], rel=0.02)
    assert r["floor_real_time_factor"] == pytest.approx(r["sim_time_s"] / r["floor_s"], rel=0.02)
    assert r["sim_time_s"] == r["floor_sim_time_s"] == pytest.approx(0.5, abs=2e-3)
    assert r["framework_us_per_tick_p50"] <= r["framework_us_per_tick_p99"]
    assert r["tick_cpu_us_p50"] <= r["tick_cpu_us_p99"] and r["tick_wall_us_p50"] <= r["tick_wall_us_p99"]
    assert r["floor_replay_max_joint_dev_rad"] <= REPLAY_TOL_RAD
    edge = r["by_plan"]["edge_continuous"]
    assert edge["run"] is True and all(key in edge for key in KEYS)
    assert edge["run_over_floor"] == pytest.approx(edge["run_s"] / edge["floor_s"], rel=0.01)
    missing = r["by_plan"]["no_such_plan"]
    assert missing["run"] is False and "unknown plan 'no_such_plan'" in missing["reason"]
    assert "cold_start_s" not in r and r["instrumentation_us_per_tick"] >= 0


def test_cold_start_is_read_from_a_fresh_runs_result(tmp_path):
    t0 = time.perf_counter()
    cold = cold_start_s("default", out_dir=tmp_path)
    wall = time.perf_counter() - t0
    assert 0 < cold < wall  # the second of two processes, each from its start to its first tick
    assert not (tmp_path / "result.json").exists()


def test_bench_run_takes_max_sim_time_and_checks_it(capsys):
    assert main(["bench", "run", "--max-sim-time", "0"]) == 2
    assert "--max-sim-time must be a positive number of seconds, got 0" in capsys.readouterr().err
    assert main(["bench", "run", "--runs", "2"]) == 2
    assert "apply to 'explore bench edge_anywhere'" in capsys.readouterr().err


def test_capture_is_restored_after_the_block():
    from sim.robot import SimRobot
    from sim.world import World

    before = (SimRobot.__init__, SimRobot.step, SimRobot.command_joint_positions, World.step)
    with instrumented():
        assert SimRobot.step is not before[1]
    assert (SimRobot.__init__, SimRobot.step, SimRobot.command_joint_positions, World.step) == before
    assert Capture().n_ticks == 0


def test_first_tick_wall_s_round_trips_through_result_json():
    from explore.app.results import RunResult

    raw = RunResult("success", sim_time_s=2.0, wall_time_s=1.0, first_tick_wall_s=1.25).to_dict()
    assert raw["timings"]["first_tick_wall_s"] == 1.25
    assert RunResult.from_dict(raw).to_dict()["timings"] == raw["timings"]
    assert "first_tick_wall_s" not in RunResult("success").to_dict()["timings"]  # none measured: absent
