"""The fakes the planner ships for tests: scripted skills and a typed scripted library."""
from __future__ import annotations

import pytest

from explore.errors import ConfigError, Location
from planner import SkillSource, build_tree, load_plan, render_status
from planner.testing import (
    EXAMPLE_SKILLS,
    FakeClock,
    ScriptedLibrary,
    ScriptedRun,
    ScriptedSkill,
    make_contact,
    make_context,
)
from skills.base import SkillRunner, SkillStatus
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)


def test_scripted_library_is_a_skill_library():
    lib = ScriptedLibrary()
    assert isinstance(lib, SkillSource)
    assert isinstance(lib.create("approach", lib.bind("approach", {})), SkillRunner)
    assert lib.names() == sorted(EXAMPLE_SKILLS)


def test_describe_lists_typed_params_with_units():
    d = ScriptedLibrary().describe("approach")
    assert d["name"] == "approach" and d["kind"] == "discrete"
    assert d["params"]["max_travel_m"] == {"type": "float", "unit": "m", "default": 0.15, "min": 0.001,
                                           "max": 1.0, "description": ""}
    for spec in EXAMPLE_SKILLS.values():
        assert spec.params["force_limit_n"].default == 20.0


def test_bind_fills_defaults_and_coerces():
    bound = ScriptedLibrary().bind("discrete_edge_track", {"max_contacts": 2, "force_n": 8})
    assert bound == {"sensors": "combined", "step_m": 0.01, "force_n": 8.0, "depart_m": 0.01,
                     "max_contacts": 2, "both_directions": True, "partial_ok": False, "max_face_contacts": 2,
                     "max_rms_m": 0.005, "force_limit_n": 20.0}


@pytest.mark.parametrize("skill, params, reason", [
    ("approach", {"direction": [0, 0]}, "expected [x, y, z]"),
    ("approach", {"speed_m_s": "fast"}, "expected a number in m/s, got 'fast'"),
    ("discrete_edge_track", {"max_contacts": 2.5}, "expected an integer"),
    ("discrete_edge_track", {"both_directions": "yes"}, "expected true or false"),
    ("palpate", {}, "'palpate' needs parameter 'points'"),
    ("palpate", {"points": {"origin": [0, 0, 0], "size_m": [0.1, 0.1], "size": 3}}, "'size' is not a key of a grid (did you mean 'size_m'?)"),
    ("probe_region", {"points": {"origin": [0, 0, 0]}}, "expected a list of [x, y, z]"),
])
def test_bind_rejects(skill, params, reason):
    with pytest.raises(ConfigError) as info:
        ScriptedLibrary().bind(skill, params, Location("p.yaml", 3, 5, "params"))
    assert reason in str(info.value)
    assert str(info.value).startswith("p.yaml:3: ")


def test_bind_accepts_points_or_a_grid():
    lib = ScriptedLibrary()
    assert lib.bind("palpate", {"points": [[0, 0, 0.3]]})["points"] == [[0.0, 0.0, 0.3]]
    grid = {"origin": [0.5, 0, 0.3], "size_m": [0.1, 0.05], "n": [3, 2]}
    assert lib.bind("palpate", {"points": grid})["points"] == grid


def test_scripted_skill_plays_its_script_and_guards_misuse():
    ctx = make_context(FakeClock())
    skill = ScriptedSkill("approach", ScriptedRun(("RUNNING", "FAILURE"),
                                                  contacts=[make_contact(), make_contact(), make_contact()],
                                                  failure="no contact"))
    with pytest.raises(RuntimeError, match="before start"):
        skill.tick(ctx)
    skill.start(ctx)
    assert skill.tick(ctx) == SkillStatus.RUNNING and len(skill.outputs.contacts) == 1
    assert skill.tick(ctx) == SkillStatus.FAILURE and len(skill.outputs.contacts) == 3
    assert skill.outputs.failure == "no contact"
    with pytest.raises(RuntimeError, match=r"after it ended \(FAILURE\)"):
        skill.tick(ctx)


def test_only_the_last_scripted_status_may_end_a_run():
    with pytest.raises(ValueError, match="only the last"):
        ScriptedRun(("SUCCESS", "RUNNING"))


def test_queued_runs_are_used_in_order_and_the_last_repeats():
    lib = ScriptedLibrary().script("approach", ScriptedRun(("FAILURE",)), ScriptedRun(("SUCCESS",)))
    ctx = make_context(FakeClock())
    statuses = []
    for _ in range(3):
        s = lib.create("approach", {})
        s.start(ctx)
        statuses.append(s.tick(ctx).value)
    assert statuses == ["FAILURE", "SUCCESS", "SUCCESS"]


def test_render_status_of_a_built_tree():
    lib = ScriptedLibrary()
    clock = FakeClock()
    ctx = make_context(clock)
    tree = build_tree(load_plan("default", lib), lib, lambda: ctx, clock)
    tree.tick()
    text = render_status(tree)
    assert "explore edge" in text and "find_edge" in text and "discrete_edge_track" in text
