"""Trips are never hidden: a safety trip inside ``force_success`` makes a ``degraded`` run."""
from __future__ import annotations

import json

import pytest

from explore.app.cli import main
from explore.app.results import RunResult, run_status

# the approach presses to 2.4 N under the plan's force limit of 2.5 N: the monitor trips at 90 %
# of it (2.25 N) inside the skill, and force_success turns the failed skill into a SUCCESS
TRIPPING_PLAN = """\
kind: plan
name: trip_inside_force_success
robot: iiwa
scene: default
seed: 3
limits: {max_sim_time_s: 20, force_limit_n: 2.5}
tree:
  force_success:
    child:
      skill: approach
      params: {start_pose: {xyz: [0.55, 0.0, 0.29], rpy_deg: [180, 0, 90]}, direction: [0, 0, -1],
               max_travel_m: 0.15, force_n: 2.4}
"""


@pytest.fixture(scope="module")
def tripped(tmp_path_factory: pytest.TempPathFactory) -> tuple[int, dict, str]:
    out = tmp_path_factory.mktemp("trip")
    plan = out / "trip.yaml"
    plan.write_text(TRIPPING_PLAN)
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["run", str(plan), "--out", str(out / "run"), "--no-record", "-q"])
    return code, json.loads((out / "run" / "result.json").read_text()), buf.getvalue()


def test_a_trip_inside_force_success_is_a_degraded_run(tripped: tuple[int, dict, str]) -> None:
    code, result, _ = tripped
    assert result["status"] == "degraded"
    trips = result["safety_trips"]
    assert len(trips) >= 1
    t = trips[0]
    assert set(t) == {"skill", "primitive", "state", "time_s", "kind", "reason"}
    assert t["skill"] == "approach" and t["kind"] == "force"
    assert t["state"] in ("approach", "press") and t["primitive"] in ("guarded_move", "press_to_force")
    assert "2.5 N" in t["reason"] and t["time_s"] > 0
    assert result["degraded_reasons"] and "approach" in result["degraded_reasons"][0]
    assert result["extra"]["safety"]["trips"] == len(trips)
    assert code == 1  # a degraded run is not a success


def test_the_summary_shows_the_trips_and_the_status(tripped: tuple[int, dict, str]) -> None:
    _, result, text = tripped
    assert "status      degraded" in text
    assert f"safety      {len(result['safety_trips'])} trip(s)" in text and "approach (state" in text


def test_the_run_reports_its_largest_joint_torque_ratio(tripped: tuple[int, dict, str]) -> None:
    ratio = tripped[1]["extra"]["max_joint_torque_over_limit"]
    assert ratio is not None and 0.0 < ratio < 1.0  # the arm holds itself: some torque, below the limit


def test_the_status_rule() -> None:
    trip = {"skill": "press", "primitive": "press_to_force", "state": "press", "time_s": 1.5,
            "kind": "force", "reason": "F/T force 18.1 N reached 90% of the limit 20 N"}
    assert run_status("success", []) == ("success", [])
    status, reasons = run_status("success", [trip])
    assert status == "degraded" and "press (state press, primitive press_to_force) at 1.500 s" in reasons[0]
    assert run_status("failure", [trip]) == ("failure", [])  # not a success either way
    r = RunResult.from_run("success", safety_trips=[trip])
    again = RunResult.from_dict(r.to_dict())
    assert again.status == "degraded" and again.safety_trips == [trip] and again.degraded_reasons == reasons


def test_a_trip_while_no_skill_ran_is_listed_too() -> None:
    """The monitor's trips that ended no skill (between skills, during a behaviour) join the
    skills' own trips in time order, with no skill named."""
    from types import SimpleNamespace

    from explore.app.run import _safety_trips
    from explore.haptic.safety import Violation

    in_skill = Violation(2.0, "force", "F/T force 19 N reached 90% of the limit 20 N", 19.0, 20.0)
    between = Violation(1.0, "workspace", "pad outside the workspace", 0.1, 0.0)
    runtime = SimpleNamespace(
        trips=[{"skill": "approach", "primitive": "press_to_force", "state": "press", "time_s": 2.0,
                "kind": "force", "reason": in_skill.reason}],
        safety=SimpleNamespace(trips=[between, in_skill]))
    trips = _safety_trips(runtime)  # type: ignore[arg-type]
    assert [(t["skill"], t["kind"]) for t in trips] == [(None, "workspace"), ("approach", "force")]
    status, reasons = run_status("success", trips)
    assert status == "degraded" and reasons[0].startswith("safety trip in no skill running at 1.000 s")
