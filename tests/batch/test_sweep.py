"""Sweep files: expansion, checking, the table, the summary and the plots (no simulator)."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from explore.app.batch.aggregate import TIMING_COLUMNS, read_table, summarize
from explore.app.batch.sweep import load_sweep, run_sweep
from explore.app.batch.testing import noisy_square
from explore.app.cli import main
from explore.errors import ConfigError


def _write(tmp_path: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


GRID = """\
kind: sweep
function: explore.app.batch.testing:noisy_square
fixed: {seed: 7}
axes:
  x: [1.0, 2.0, 3.0]
  seed: [0, 1]
metrics: [y, draws.0]
plots: [{metric: y, axis: x}]
"""


def test_grid_expands_to_the_product_with_stable_ids(tmp_path):
    sweep = load_sweep(_write(tmp_path, GRID))
    eps = sweep.episodes(tmp_path / "out")
    assert [(e.kwargs["x"], e.kwargs["seed"]) for e in eps] == \
        [(1.0, 0), (1.0, 1), (2.0, 0), (2.0, 1), (3.0, 0), (3.0, 1)]  # the axis wins over fixed
    assert [e.tags for e in eps][1] == {"x": 1.0, "seed": 1}
    assert [e.id for e in eps] == [e.id for e in load_sweep(tmp_path / "sweep.yaml").episodes(tmp_path)]
    assert len({e.id for e in eps}) == 6 and eps[0].id.startswith("0000-")


def test_zip_pairs_axes_and_named_axes_set_several_targets(tmp_path):
    text = """\
kind: sweep
function: explore.app.batch.testing:noisy_square
combine: zip
axes:
  x: [1.0, 2.0]
  pair:
    values:
      - {label: a, set: {seed: 3}}
      - {set: {seed: 4}}
"""
    eps = load_sweep(_write(tmp_path, text)).episodes(tmp_path)
    assert [(e.kwargs, e.tags) for e in eps] == [({"x": 1.0, "seed": 3}, {"x": 1.0, "pair": "a"}),
                                                 ({"x": 2.0, "seed": 4}, {"x": 2.0, "pair": 1})]
    bad = _write(tmp_path, text.replace("x: [1.0, 2.0]", "x: [1.0, 2.0, 3.0]"), "bad.yaml")
    with pytest.raises(ConfigError, match="zip needs axes of one length"):
        load_sweep(bad).episodes(tmp_path)


@pytest.mark.parametrize("text, message", [
    ("kind: sweep\naxes: {x: [1]}\n", "exactly one of 'plan', 'skill' or 'function'"),
    ("kind: sweep\nfunction: explore.app.batch.testing:nope\n", "cannot be imported"),
    ("kind: sweep\nplan: default\naxes: {sead: [1]}\n", "'sead' is not a sweep target"),
    ("kind: sweep\nplan: default\naxes: {params.find_egde.force_n: [1.0]}\n", "did you mean 'find_edge'"),
    ("kind: sweep\nplan: default\naxes: {params.find_edge.force_n: [1.0, 99.0]}\n", "force_n"),
    ("kind: sweep\nplan: default\naxes: {sensors.tactile: [wts0614, wts9999]}\n", "wts9999"),
    ("kind: sweep\nplan: default\naxes: {scene.objects.0.pose.xyz: [[1, 2]]}\n", "at least 3"),
    ("kind: sweep\nplan: default\nmetrics: [n_contact]\n", "did you mean 'n_contacts'"),
    ("kind: sweep\nplan: default\naxes: {faults.ft_drift: [0.1]}\n", r"faults\.ft_drift: Extra inputs"),
    ("kind: sweep\nplan: default\naxes: {faults.ft_nan: [0.1, 2.0]}\n", r"faults\.ft_nan: .*less than or equal to 1"),
])
def test_bad_sweeps_are_refused_with_the_reason(tmp_path, text, message):
    path = _write(tmp_path, text)
    with pytest.raises(ConfigError, match=message) as err:
        load_sweep(path)
    assert str(err.value).splitlines()[0] == str(err.value)  # one line



def test_a_faults_axis_gives_each_episode_its_fault(tmp_path):
    """``faults.NAME`` values reach each episode, and the episode turns them into the run's
    checked ``FaultSpec`` (what ``explore run --fault NAME=VALUE`` sets)."""
    from explore.app.batch.sweep import fault_option
    from explore.specs import FaultSpec

    text = "kind: sweep\nplan: default\naxes: {faults.ft_nan: [0.1, 0.2]}\n"
    eps = load_sweep(_write(tmp_path, text)).episodes(tmp_path / "out")
    assert [e.kwargs["faults"] for e in eps] == [{"ft_nan": 0.1}, {"ft_nan": 0.2}]
    spec = fault_option(eps[1].kwargs["faults"])
    assert isinstance(spec, FaultSpec) and spec.active == ["ft_nan"] and spec.ft_nan == 0.2

def test_table_summary_and_plot(tmp_path):
    sweep = load_sweep(_write(tmp_path, GRID))
    out = run_sweep(sweep, tmp_path / "out", workers=2, progress=False)
    rows = read_table(out.table)
    assert [r["id"] for r in rows] == [e.id for e in sweep.episodes(tmp_path / "out")]
    assert list(rows[0]) == ["id", "x", "seed", "y", "draws.0", "episode_status", "attempts",
                             "error", "wall_time_s"]
    for r in rows:
        want = noisy_square(float(r["x"]), int(r["seed"]))
        assert float(r["y"]) == pytest.approx(want["y"], rel=1e-12)
        assert int(r["draws.0"]) == want["draws"][0]
    summary = json.loads(out.summary_path.read_text())
    ys = [noisy_square(x, s)["y"] for x in (1.0, 2.0, 3.0) for s in (0, 1)]
    mean = sum(ys) / 6
    assert summary["metrics"]["y"]["overall"]["mean"] == pytest.approx(mean)
    assert summary["metrics"]["y"]["overall"]["std"] == pytest.approx(
        math.sqrt(sum((y - mean) ** 2 for y in ys) / 5))
    per_x = summary["metrics"]["y"]["per_axis"]["x"]
    assert per_x["2.0"]["n"] == 2 and per_x["2.0"]["mean"] == pytest.approx(
        (noisy_square(2.0, 0)["y"] + noisy_square(2.0, 1)["y"]) / 2)
    (png,) = out.plots
    assert png.name == "y_vs_x.png" and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the same table as Parquet
    pq = run_sweep(sweep, tmp_path / "out", workers=1, progress=False, table_format="parquet")
    assert [r.skipped for r in pq.records] == [True] * 6  # the six episodes are done already
    prow = read_table(pq.table)
    assert [r["y"] for r in prow] == [float(r["y"]) for r in rows]


def test_summary_counts_text_metrics_and_leaves_failed_rows_out():
    rows = [{"episode_status": "ok", "a": 1, "m": "success"},
            {"episode_status": "ok", "a": 1, "m": "failure"},
            {"episode_status": "failed", "a": 2, "m": None}]
    s = summarize(rows, ["a"], ["m"])
    assert (s["ok"], s["failed"]) == (2, 1)
    assert s["metrics"]["m"]["overall"] == {"n": 2, "counts": {"failure": 1, "success": 1}}
    assert list(s["metrics"]["m"]["per_axis"]["a"]) == ["1"]


def test_crashing_episode_is_failed_in_the_table_and_the_sweep_finishes(tmp_path, capsys):
    path = _write(tmp_path, """\
kind: sweep
function: explore.app.batch.testing:square_or_crash
fixed: {crash_x: 2.0}
axes: {x: [0.0, 1.0, 2.0, 3.0]}
metrics: [y]
""")
    code = main(["batch", str(path), "--workers", "2", "--out", str(tmp_path / "out"), "-q"])
    assert code == 1  # some episode failed
    rows = {float(r["x"]): r for r in read_table(tmp_path / "out" / "table.csv")}
    assert rows[2.0]["episode_status"] == "failed" and rows[2.0]["attempts"] == "2"
    assert rows[2.0]["error"].startswith("worker process died") and rows[2.0]["y"] == ""
    for x in (0.0, 1.0, 3.0):
        assert rows[x]["episode_status"] == "ok" and rows[x]["attempts"] == "1"
        assert float(rows[x]["y"]) == pytest.approx(noisy_square(x)["y"])
    assert "4 episodes: 3 ok, 1 failed" in capsys.readouterr().out.replace("episodes 4", "4 episodes")


def test_resume_after_killing_the_sweep_runs_only_the_missing_episodes(tmp_path):
    path = _write(tmp_path, """\
kind: sweep
function: explore.app.batch.testing:slow_square
fixed: {delay_s: 0.4}
axes: {x: [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]}
metrics: [y]
""")
    out = tmp_path / "out"
    episodes = out / "episodes"
    proc = subprocess.Popen([sys.executable, "-m", "explore.app.cli", "batch", str(path), "--workers", "1",
                             "--out", str(out), "-q"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(list(episodes.glob("*.json"))) < 3:
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its worker, mid-way
        proc.wait(10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    done = {p.name: p.read_text() for p in episodes.glob("*.json")}
    assert 3 <= len(done) < 10, len(done)
    sweep = load_sweep(path)
    outcome = run_sweep(sweep, out, workers=2, progress=False)
    skipped = {r.id + ".json" for r in outcome.records if r.skipped}
    assert skipped == set(done)  # exactly the finished ones were not run again
    for name, text in done.items():
        assert (episodes / name).read_text() == text
    assert len(outcome.rows) == 10 and all(r["episode_status"] == "ok" for r in outcome.rows)
    assert not list(episodes.glob(".*.tmp"))  # no torn files left by the kill
    assert TIMING_COLUMNS == ("wall_time_s",)


def test_cli_refuses_bad_options_in_one_line(tmp_path, capsys):
    path = _write(tmp_path, GRID)
    assert main(["batch", str(path), "--plot", "y", "--out", str(tmp_path / "o")]) == 2
    assert main(["batch", str(path), "--workers", "0", "--out", str(tmp_path / "o")]) == 2
    assert main(["batch", str(tmp_path / "missing.yaml")]) == 2
    assert main(["batch", str(path), "--plot", "y:sed", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and "expected METRIC:AXIS" in err[0] and "--workers" in err[1]
    assert "not found" in err[2]
    assert "plot axis 'sed' is not an axis of sweep" in err[3] and "did you mean 'seed'" in err[3]
    assert not (tmp_path / "o").exists()  # refused before any episode ran


def test_cli_plot_option_adds_a_png(tmp_path):
    path = _write(tmp_path, GRID)
    assert main(["batch", str(path), "--workers", "1", "--out", str(tmp_path / "o"), "-q",
                 "--plot", "draws.0:seed"]) == 0
    assert sorted(p.name for p in (tmp_path / "o" / "plots").glob("*.png")) == \
        ["draws.0_vs_seed.png", "y_vs_x.png"]


def test_adding_a_metric_to_a_finished_plan_sweep_only_rebuilds_the_table(tmp_path):
    text = """\
kind: sweep
plan: default
max_sim_time_s: 0.3
axes: {seed: [0, 1]}
metrics: [status]
"""
    first = run_sweep(load_sweep(_write(tmp_path, text)), tmp_path / "out", workers=2, progress=False)
    assert [r["status"] for r in first.rows] == ["timeout", "timeout"]
    more = text.replace("metrics: [status]", "metrics: [status, timings.sim_time_s, seed, n_contacts]")
    again = run_sweep(load_sweep(_write(tmp_path, more, "more.yaml")), tmp_path / "out", workers=2,
                      progress=False)
    assert [r.skipped for r in again.records] == [True, True]  # nothing ran again
    assert [(r["timings.sim_time_s"], r["seed"], r["n_contacts"]) for r in again.rows] == \
        [(0.3, 0, 0), (0.3, 1, 0)]


def test_a_sweep_varies_the_robot_by_name_and_by_file(tmp_path):
    import shutil

    root = Path(__file__).resolve().parents[2]
    (tmp_path / "arms").mkdir()
    shutil.copy(root / "sim/robots/panda.yaml", tmp_path / "arms" / "my_panda.yaml")
    text = """\
kind: sweep
plan: default
max_sim_time_s: 0.2
axes: {robot: [panda, arms/my_panda.yaml]}
metrics: [status]
"""
    sweep = load_sweep(_write(tmp_path, text))
    eps = sweep.episodes(tmp_path / "out")
    assert [e.kwargs["plan_overrides"]["robot"] for e in eps] == \
        ["panda", str((tmp_path / "arms" / "my_panda.yaml").resolve())]  # relative to the sweep file
    outcome = run_sweep(sweep, tmp_path / "out", workers=1, progress=False)
    used = [[Path(p).name for p in json.loads((Path(r.kwargs["run_dir"]) / "result.json").read_text())
             ["file_versions"]] for r in outcome.records]
    assert "panda.yaml" in used[0] and "my_panda.yaml" in used[1]
    assert all("iiwa.yaml" not in u for u in used)


def test_a_sweep_wide_robot_and_a_bad_robot(tmp_path):
    base = """\
kind: sweep
plan: default
robot: panda
axes: {seed: [0, 1]}
"""
    sweep = load_sweep(_write(tmp_path, base))
    assert {e.kwargs["plan_overrides"]["robot"] for e in sweep.episodes(tmp_path)} == {"panda"}
    with pytest.raises(ConfigError, match=r"did you mean 'panda'"):
        load_sweep(_write(tmp_path, base.replace("robot: panda", "robot: pnda"), "bad.yaml"))
    with pytest.raises(ConfigError, match=r"robot file 'nosuch/arm.yaml' not found"):
        load_sweep(_write(tmp_path, base.replace("axes: {seed: [0, 1]}", "axes: {robot: [nosuch/arm.yaml]}"),
                          "bad2.yaml"))


def test_cli_json_prints_the_summary_and_the_files(tmp_path, capsys):
    path = _write(tmp_path, GRID)
    out = tmp_path / "o"
    assert main(["batch", str(path), "--workers", "1", "--out", str(out), "-q", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["summary"] == json.loads((out / "summary.json").read_text())
    assert (doc["summary"]["episodes"], doc["summary"]["ok"], doc["summary"]["failed"]) == (6, 6, 0)
    assert doc["written"] == {"table": str(out / "table.csv"), "summary": str(out / "summary.json"),
                              "plots": [str(out / "plots" / "y_vs_x.png")]}


def test_an_episode_recorded_before_schema_3_reads_with_todays_status():
    from explore.app.batch.sweep import metric_value

    old = {"status": "interrupted", "reason": "sim-time limit of 0.3 s reached"}
    assert metric_value(old, "status") == "timeout" and metric_value(old, "success") == 0
    assert metric_value({"status": "failed", "reason": "RuntimeError: boom"}, "status") == "error"
    ctrl_c = {"status": "interrupted", "reason": "interrupted by the user (Ctrl-C)"}
    assert metric_value(ctrl_c, "status") == "interrupted"
    for now in ("success", "degraded", "failure", "timeout", "error"):
        assert metric_value({"status": now, "reason": "sim-time limit of 1 s reached"}, "status") == now
