"""explore.run_plan: the Python API (explore/app/api.py, entered from explore/__init__.py)."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

import explore
from explore.app.results import RunResult
from explore.app.run import RunOptions
from explore.app.run import run_plan as app_run_plan
from explore.errors import ConfigError
from explore.haptic.fusion import Contact, ContactKind
from tests.plans import TOUCH_PLAN as PLAN

ROOT = Path(__file__).resolve().parents[2]



@pytest.fixture(scope="module")
def plan_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("plan") / "touch.yaml"
    path.write_text(PLAN)
    return path


def test_import_explore_loads_no_floor_above_the_ground() -> None:
    """``import explore`` (for explore.run_plan) loads neither the application nor the
    planner, skills or simulator: they come with the first call."""
    code = ("import sys, explore; assert callable(explore.run_plan); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('planner', 'skills', 'sim', 'bench')"
            " or m.startswith('explore.app')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("plan", [3, {"tree": list(range(500))}, object(), [Path("default")] * 200, None])
def test_a_plan_of_a_wrong_type_is_one_short_line_naming_the_type(plan: object) -> None:
    for call in (lambda: explore.run_plan(plan), lambda: app_run_plan(plan, RunOptions(record=False))):  # type: ignore[arg-type]
        with pytest.raises(ConfigError) as err:
            call()
        msg = str(err.value)
        assert "\n" not in msg and len(msg) < 160, msg
        assert f"got {type(plan).__name__}" in msg


@pytest.mark.parametrize("kwargs, says", [
    ({"max_sim_time": 3}, "unknown option 'max_sim_time' (did you mean 'max_sim_time_s'?)"),
    ({"seed": -1}, "seed must be a non-negative int, got -1"),
    ({"seed": True}, "seed must be a non-negative int, got True"),
    ({"max_sim_time_s": math.nan}, "max_sim_time_s must be a positive number"),
    ({"max_sim_time_s": 0}, "max_sim_time_s must be a positive number"),
    ({"out": ""}, "out must be a folder path"),
    ({"faults": {"dead_taxel": 3}}, "unknown fault 'dead_taxel' (did you mean 'dead_taxels'?)"),
    ({"faults": {"dead_taxels": -3}}, "faults: dead_taxels=-3"),
    ({"faults": ["dead_taxels=3"]}, "faults must be a FaultSpec or a mapping of fault names, got list"),
    ({"record": True}, "record=True writes run.rrd into out"),
])
def test_bad_options_are_one_line_errors_before_anything_runs(kwargs: dict, says: str) -> None:
    with pytest.raises(ConfigError) as err:
        explore.run_plan("default", **kwargs)
    assert says in str(err.value) and "\n" not in str(err.value)


def test_a_loaded_plan_with_plan_overrides_is_an_error_naming_the_way_out() -> None:
    from planner import load_plan

    with pytest.raises(ConfigError, match=r"plan 'default' is loaded already: .*planner.load_plan\(path, overrides"):
        explore.run_plan(load_plan("default"), plan_overrides={"seed": 4})


def test_a_loaded_plan_runs_as_its_file_does_and_out_none_keeps_no_files(
        plan_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from explore.app import api
    from planner import load_plan

    folders: list[Path] = []

    def spy(plan, opts, **kwargs):  # the folder out=None runs in: there during the run
        folders.append(Path(opts.out_dir))
        result = app_run_plan(plan, opts, **kwargs)
        assert (Path(opts.out_dir) / "result.json").is_file()
        return result

    monkeypatch.setattr(api, "_run_plan", spy)
    by_path = explore.run_plan(plan_file)
    by_object = explore.run_plan(load_plan(plan_file))
    assert by_path.status == by_object.status == "success", (by_path.reason, by_object.reason)
    assert by_path.contacts and by_object.contacts == by_path.contacts  # same seed: bit for bit
    assert len(folders) == 2 and not any(f.exists() for f in folders)  # removed afterwards
    # typed contacts; result.json's form unchanged
    c = by_path.contacts[0]
    assert isinstance(c, Contact) and c.kind is ContactKind.TS and c.position_w.shape == (3,)
    d = by_path.to_dict()
    assert d["contacts"][0] == c.to_dict() and d["counts"] == {"ts": len(by_path.contacts), "fts": 0}
    assert d["extra"]["rrd"] is None


def test_out_keeps_result_json_and_record_writes_the_rrd(plan_file: Path, tmp_path: Path) -> None:
    result = explore.run_plan(plan_file, seed=3, out=tmp_path / "run", record=True)
    on_disk = json.loads((tmp_path / "run" / "result.json").read_text())
    assert on_disk == result.to_dict()
    assert (tmp_path / "run" / "run.rrd").stat().st_size > 0
    # RunResult round trip, bit for bit: from_dict(to_dict()) gives the same dict and contacts
    back = RunResult.from_dict(on_disk)
    assert back.to_dict() == on_disk
    assert back.contacts == RunResult.from_dict(back.to_dict()).contacts
    assert [x.kind for x in back.contacts] == [x.kind for x in result.contacts]
    assert all(isinstance(x, Contact) for x in back.contacts)


def test_a_malformed_contact_is_a_value_error_naming_its_index() -> None:
    good = {"time_s": 0.0, "kind": "TS", "position_w": [0, 0, 0], "normal_w": [0, 0, 1], "force_n": 1.0,
            "position_pad_m": [0, 0], "sigma_m": 0.002, "safe": True}
    assert RunResult(status="success", contacts=[good]).counts == {"ts": 1, "fts": 0}
    with pytest.raises(ValueError, match=r"contacts\[1\]: not a contact \(missing key 'safe'\)"):
        RunResult(status="success", contacts=[good, {k: v for k, v in good.items() if k != "safe"}])
    with pytest.raises(ValueError, match=r"contacts\[0\]: expected a Contact or its dict, got str"):
        RunResult(status="success", contacts=["TS"])  # type: ignore[list-item]


def test_the_round_trip_keeps_unit_vectors_bit_for_bit() -> None:
    """A normal and a tool quaternion written as unit vectors read back as written:
    normalising these two again would move their last bits (found in real runs)."""
    normal = [0.18881711923692265, -0.19839032737660414, 0.9617636786063786]
    quat = [2.7303911589595355e-06, 0.9999556563425358, 0.008430466503208469, -0.004196733926705387]
    d = {"time_s": 1.5, "kind": "TS", "position_w": [0.5, 0.1, 0.3], "normal_w": normal, "force_n": 3.0,
         "position_pad_m": [0.001, -0.002], "sigma_m": 0.002, "safe": True, "features": {"type": "edge"},
         "tool_pose": {"position": [0.5, 0.1, 0.31], "quat_xyzw": quat}}
    r = RunResult.from_dict({"schema_version": 3, "status": "success", "contacts": [d]})
    assert r.contacts[0].normal_w.tolist() == normal and r.contacts[0].tool_pose.quat_xyzw.tolist() == quat
    assert r.to_dict()["contacts"] == [d]
    assert RunResult.from_dict(r.to_dict()).to_dict() == r.to_dict()
