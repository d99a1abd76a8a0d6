"""End to end: a small plan from YAML to result.json and a .rrd, through every layer."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from explore.app.cli import main
from explore.app.run import RunOptions, run_plan
from sim.scene import load_scene
from tests.plans import TOUCH_PLAN as PLAN


def _box_top_z() -> float:
    scene = load_scene("default")
    table_top = scene.table.height
    box = [o for o in scene.objects][0]
    from sim.scene import load_object

    model = load_object(box.model)
    return table_top + model.shape.size[2]


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("run")
    plan = out / "touch.yaml"
    plan.write_text(PLAN)
    result = run_plan(plan, RunOptions(out_dir=out))
    return result.to_dict(), out


def test_result_json_holds_the_touch(run: tuple[dict, Path]) -> None:
    result, out = run
    on_disk = json.loads((out / "result.json").read_text())
    assert on_disk["status"] == "success" == result["status"]
    assert on_disk["seed"] == 3 and on_disk["plan"] == "touch_box_top"
    assert len(on_disk["contacts"]) >= 1
    c = on_disk["contacts"][0]
    assert c["kind"] == "TS"  # a flat face fully under the pad: the tactile matrix sees it
    assert c["position_w"][2] == pytest.approx(_box_top_z(), abs=2e-3)
    assert on_disk["max_force_n"] <= 20.0
    assert on_disk["timings"]["sim_time_s"] > 0
    assert any(p.endswith("touch.yaml") for p in on_disk["file_versions"])
    assert any(p.endswith("approach.yaml") for p in on_disk["file_versions"])


def test_rrd_holds_the_expected_entities(run: tuple[dict, Path]) -> None:
    from rerun.chunk import RrdReader

    _, out = run
    paths = {str(ch.entity_path) for ch in RrdReader(out / "run.rrd").stream().to_chunks()}
    for expected in ("/world/pad", "/world/pad/tactile", "/plots/force/z", "/world/contacts/ts", "/log"):
        assert any(p == expected or p.startswith(expected + "/") for p in paths), expected
    assert any(p.startswith("/world/robot") for p in paths)


def test_same_seed_same_contacts(tmp_path: Path, run: tuple[dict, Path]) -> None:
    first, out = run
    again = run_plan(out / "touch.yaml", RunOptions(out_dir=tmp_path, record=False)).to_dict()
    assert again["contacts"] == first["contacts"]


def test_cli_run_prints_a_summary(tmp_path: Path, run: tuple[dict, Path], capsys: pytest.CaptureFixture[str]) -> None:
    _, out = run
    assert main(["run", str(out / "touch.yaml"), "--out", str(tmp_path), "--no-record", "-q"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert (tmp_path / "result.json").exists() and not (tmp_path / "run.rrd").exists()
    written = json.loads((tmp_path / "result.json").read_text())
    ts, fts = written["counts"]["ts"], written["counts"]["fts"]
    assert ts >= 1  # the box top is a flat face under the pad: a TS-contact
    # the summary says what result.json holds: its status and its contacts by kind
    assert "status      success" in lines
    assert f"contacts    {len(written['contacts'])} (TS {ts}, FTS {fts})" in lines
    assert f"max force   {written['max_force_n']:.2f} N" in lines


def test_bad_plan_is_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(PLAN.replace("skill: approach", "skill: aproach"))
    assert main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.yaml:" in err and "did you mean 'approach'" in err
    assert not (tmp_path / "out" / "result.json").exists()




def test_a_run_can_stop_a_set_time_after_its_first_touch(tmp_path: Path) -> None:
    """``max_sim_time_after_touch_s`` (bench safety's cap): the run ends that long after its
    first contact (with ``touch_skill``: that skill's first), a ``timeout`` saying so, with
    the touch's time."""
    plan = tmp_path / "touch.yaml"
    plan.write_text(PLAN)
    free = run_plan(plan, RunOptions(out_dir=tmp_path / "free", record=False, max_sim_time_after_touch_s=60.0))
    assert free.status == "success"  # a cap it never reaches changes nothing
    touch = free.extra["first_touch_s"]
    assert 0.5 < touch < free.sim_time_s
    cut = run_plan(plan, RunOptions(out_dir=tmp_path / "cut", record=False, max_sim_time_after_touch_s=0.02))
    assert cut.status == "timeout" and cut.extra["first_touch_s"] == touch
    assert cut.reason == f"0.02 s after the first touch (at {touch:.3f} s) reached"
    assert cut.sim_time_s == pytest.approx(touch + 0.02, abs=0.0015)
    assert json.loads((tmp_path / "cut" / "result.json").read_text())["extra"]["first_touch_s"] == touch
    plain = run_plan(plan, RunOptions(out_dir=tmp_path / "plain", record=False))
    assert "first_touch_s" not in plain.extra and plain.sim_time_s == free.sim_time_s
    # the touch that counts can be one skill's (bench safety: the plan's last skill): approach
    # took this one; a skill the plan never runs never touches, and nothing is cut
    own = run_plan(plan, RunOptions(out_dir=tmp_path / "own", record=False, max_sim_time_after_touch_s=0.02,
                                    touch_skill="approach"))
    assert own.extra["first_touch_s"] == touch
    assert own.reason == f"0.02 s after the first touch of approach (at {touch:.3f} s) reached"
    other = run_plan(plan, RunOptions(out_dir=tmp_path / "other", record=False, max_sim_time_after_touch_s=0.02,
                                      touch_skill="discrete_edge_track"))
    assert other.status == "success" and "first_touch_s" not in other.extra
