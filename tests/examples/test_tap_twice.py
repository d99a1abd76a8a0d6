"""Testing a skill of your own: examples/skills/tap_twice.yaml (the README shows this file)."""
from pathlib import Path

import pytest

from skills.library import SkillLibrary
from skills.runtime import Runtime
from skills.testing import plane_robot

SKILLS = Path(__file__).resolve().parents[2] / "examples" / "skills"
LIBRARY = SkillLibrary.default([SKILLS])  # the built-in skills plus yours


def run_on_a_plane(gap_m: float, **params):
    """The skill's logic without physics: a scripted stiff plane gap_m ahead of the pad."""
    robot, plane = plane_robot(gap_m=gap_m)
    pad = robot.tool_pose()
    params = {"point": (pad.position + pad.R[:, 2] * 0.01).tolist(),
              "direction": pad.R[:, 2].tolist(), **params}
    runtime = Runtime(robot, force_limit_n=20.0)
    skill = LIBRARY.create("tap_twice", LIBRARY.bind("tap_twice", params))
    return runtime.run_skill(skill, timeout_s=30.0)


def test_taps_twice_on_a_scripted_plane() -> None:
    status, out = run_on_a_plane(gap_m=0.01)
    assert status.value == "SUCCESS"
    assert out.states == ["start", "approach", "press", "approach", "press", "success"]
    assert [c.kind.value for c in out.contacts] == ["TS", "TS"]
    assert [c.force_n for c in out.contacts] == pytest.approx([4.0, 4.0], abs=0.5)


def test_fails_with_its_reason_when_nothing_is_in_reach() -> None:
    status, out = run_on_a_plane(gap_m=0.10, reach_m=0.03)
    assert status.value == "FAILURE" and out.failure == "nothing within reach_m"
    assert out.contacts == []


def test_taps_the_box_top_of_the_default_scene(run_skill_on_scene) -> None:
    """Headless PyBullet: the box top of scene 'default' is at z = 0.25 m."""
    trace = run_skill_on_scene("tap_twice", "default", {"point": [0.55, 0.0, 0.25]},
                               library=LIBRARY, seed=0)
    assert trace.status.value == "SUCCESS", trace.failure
    assert trace.contact_kinds == ["TS", "TS"]
    for c in trace.contacts:
        assert abs(c.position_w[2] - 0.25) < 0.002 and abs(c.position_w[0] - 0.55) < 0.003
    assert trace.max_force_n < 6.0
