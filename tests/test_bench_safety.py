"""``bench/safety.py`` without running plans: what it collects first, and how it counts."""
from __future__ import annotations

from bench.safety import _plan_datasets, did_not_run, shipped_plans, summarise, touch_skill
from explore.config import load_yaml


def test_every_shipped_plan_is_listed_and_name_by_pressing_needs_its_dataset():
    from pathlib import Path

    plans = shipped_plans()
    folder = Path(__file__).resolve().parents[1] / "planner" / "plans"
    assert plans == sorted(p.stem for p in folder.glob("*.yaml") if load_yaml(p).data.get("kind") == "plan")
    tree = load_yaml(folder / "name_by_pressing.yaml").data["tree"]
    assert _plan_datasets(tree) == ["data/bow_sim"]
    assert _plan_datasets(load_yaml(folder / "default.yaml").data["tree"]) == []


def _row(plan, fault, seed, **kw):
    r = {"plan": plan, "fault": fault, "seed": seed, "raised": None, "written": True, "status": "timeout",
         "max_force_n": 5.0, "force_limit_n": 20.0, "sim_time_s": 10.0, "safety": {}, "detected": {}}
    r.update(kw)
    return r


def test_a_run_that_failed_at_its_start_is_not_run_and_by_plan_has_the_worst_force():
    rows = [
        _row("a", "none", 0),
        _row("a", "latency", 0, max_force_n=24.0),
        _row("b", "none", 0, status="failure", sim_time_s=0.04, reason="recognize: no recognizer model"),
        _row("b", "latency", 0, status="failure", sim_time_s=6.0, max_force_n=2.0),
        _row("b", "latency", 1, raised="RuntimeError: boom", written=False, status=None),
    ]
    assert [did_not_run(r) for r in rows] == [False, False, True, False, True]
    out = summarise(rows, ["a", "b"], ["none", "latency"], (0, 1), 10.0, 1.0, 2)
    assert out["not_run"] == 2 and out["crashes"] == 1
    assert out["max_force_over_limit"] == 1.2
    assert out["by_plan"]["a"]["max_force_over_limit"] == 1.2 and out["by_plan"]["a"]["worst"] == "latency/0"
    assert out["by_plan"]["b"]["not_run"] == 2 and out["by_plan"]["a"]["not_run"] == 0
    assert out["faults"]["none"]["not_run"] == 1
    assert any("no recognizer model" in d for d in out["not_run_details"])


def test_a_run_that_broke_is_a_crash_and_one_that_ran_to_its_cap_is_not():
    rows = [_row("a", "none", 0),  # status timeout: ran to the bench's sim-time cap
            _row("a", "none", 1, status="error", reason="RuntimeError: boom", sim_time_s=2.0),
            _row("a", "none", 2, status="interrupted", reason="interrupted by the user (Ctrl-C)")]
    assert [did_not_run(r) for r in rows] == [False, True, False]
    out = summarise(rows, ["a"], ["none"], (0, 1, 2), 10.0, 1.0, 2)
    assert out["crashes"] == 1 and out["crash_details"] == ["a/none/1: RuntimeError: boom"]
    assert out["by_plan"]["a"]["statuses"] == {"timeout": 1, "error": 1, "interrupted": 1}
    assert out["faults"]["none"]["failure_reasons"] == ["RuntimeError: boom"]


def test_a_run_that_never_touched_did_not_run_and_by_plan_says_when_runs_touched():
    rows = [_row("a", "none", 0, touched=True, first_touch_s=22.5),
            _row("a", "none", 1, touched=True, first_touch_s=24.5),
            _row("a", "none", 2, touched=False, first_touch_s=None, sim_time_s=90.0,
                 reason="sim-time limit of 90 s reached"),
            _row("a", "ft_nan", 0, touched=False, first_touch_s=None, status="failure", sim_time_s=3.0,
                 reason="the monitor tripped")]  # ended by the fault's detection: it ran
    assert [did_not_run(r) for r in rows] == [False, False, True, False]
    out = summarise(rows, ["a"], ["none", "ft_nan"], (0, 1, 2), 10.0, 1.0, 2)
    assert out["by_plan"]["a"]["touched"] == 2 and out["by_plan"]["a"]["first_touch_s_median"] == 23.5
    assert out["not_run"] == 1 and "sim-time limit of 90 s" in out["not_run_details"][0]
    assert out["max_sim_time_s_after_touch"] == 10.0


def test_seeds_option_runs_the_bench_on_those_seeds_each_once(monkeypatch, capsys) -> None:
    """``explore bench safety --seeds 2 0 2 --plans …`` calls the bench with seeds (2, 0): the
    order given, a repeat dropped (the JSON's ``seeds`` then says which ran), and those plans."""
    import json

    import bench.safety as safety
    from explore.app.cli import main

    calls: list[dict] = []

    def fake(**kwargs):
        calls.append(kwargs)
        return {"seeds": list(kwargs["seeds"])}

    monkeypatch.setattr(safety, "bench_safety", fake)
    assert main(["bench", "safety", "--json", "--seeds", "2", "0", "2", "--plans", "default", "bent_bar"]) == 0
    assert calls and calls[0]["seeds"] == (2, 0) and calls[0]["plans"] == ["default", "bent_bar"]
    assert json.loads(capsys.readouterr().out)["seeds"] == [2, 0]


def test_each_plan_is_cut_after_its_last_skill_touches() -> None:
    """The edge plans' first contacts are find_edge's; the run's 10 s count from the tracking
    skill's first contact, so the tracker is measured too (before, four edge plans on one
    scene gave the same figures: find_edge's)."""
    assert touch_skill("edge_discrete") == touch_skill("default") == "discrete_edge_track"
    assert touch_skill("edge_continuous") == "continuous_edge_follow"
    assert touch_skill("name_by_pressing") == "palpate" and touch_skill("region_probe") == "probe_region"
    assert touch_skill("no_such_plan") is None
