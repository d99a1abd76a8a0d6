"""pytest plugin of ``explore`` (registered as the ``pytest11`` entry point ``explore``).

Installing the package makes the fixture ``run_skill_on_scene`` available to every test
suite, yours included::

    def test_my_skill(run_skill_on_scene):
        trace = run_skill_on_scene("tap_twice", "default", {"point": [0.55, 0.0, 0.25]},
                                   library=SkillLibrary.default(["my_skills/"]), seed=0)
        assert trace.status.value == "SUCCESS"
"""
from __future__ import annotations

from typing import Callable

import pytest

from skills.testing import SkillTrace, run_skill_on_scene_fixture


@pytest.fixture
def run_skill_on_scene() -> Callable[..., SkillTrace]:
    """``run_skill_on_scene(skill, scene, params, *, seed=0, start_pose=None, robot="iiwa",
    timeout_s=600, library=None) -> SkillTrace``: one skill headless on a scene."""
    return run_skill_on_scene_fixture()
