"""A tiny sweep run on local processes and through a local Ray instance gives one table."""
from __future__ import annotations

from pathlib import Path

from explore.app.batch.aggregate import TIMING_COLUMNS, read_table
from explore.app.batch.sweep import load_sweep, run_sweep


def _table(path: Path) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS} for row in read_table(path)]


def test_function_and_plan_sweeps_give_identical_tables_locally_and_on_ray(tmp_path, ray_local):
    fn_sweep = tmp_path / "fn.yaml"
    fn_sweep.write_text("""\
kind: sweep
function: explore.app.batch.testing:noisy_square
axes: {x: [0.5, 1.5, 2.5], seed: [11, 12]}
metrics: [y, noise, draws.2]
""")
    # the default plan cut to 0.4 s of simulated time: seeds, a skill parameter, a scene
    # override and a sensor preset reach the run, and the metrics come from its result.json
    plan_sweep = tmp_path / "plan.yaml"
    plan_sweep.write_text("""\
kind: sweep
plan: default
max_sim_time_s: 0.4
fixed: {params.find_edge.force_n: 2.5, scene.objects.0.friction: 0.4}
axes:
  seed: [0, 1]
  sensors.tactile: [wts0614, array16x16]
metrics: [status, reason, n_contacts, max_force_n, sim_time_s, seed, extra.overrides.skill_params.find_edge.force_n]
""")
    for sweep_path in (fn_sweep, plan_sweep):
        sweep = load_sweep(sweep_path)
        local = run_sweep(sweep, tmp_path / sweep_path.stem / "local", workers=2, progress=False)
        ray = run_sweep(sweep, tmp_path / sweep_path.stem / "ray", workers=2, ray_address="local",
                        progress=False)
        assert {r.worker["backend"] for r in ray.records} == {"ray"}
        assert {r.worker["backend"] for r in local.records} == {"process"}
        a, b = _table(local.table), _table(ray.table)
        assert len(a) == len(sweep.episodes(tmp_path)) and all(r["episode_status"] == "ok" for r in a)
        assert a == b
    rows = _table(tmp_path / "plan" / "ray" / "table.csv")
    assert {r["status"] for r in rows} == {"timeout"}
    assert {float(r["sim_time_s"]) for r in rows} == {0.4}
    assert [r["seed"] for r in rows] == ["0", "0", "1", "1"]
    assert {r["extra.overrides.skill_params.find_edge.force_n"] for r in rows} == {"2.5"}
