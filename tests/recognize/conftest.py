"""Fixtures for skill tests: ``run_skill_on_scene`` runs a skill headless on a scene."""
from __future__ import annotations

from typing import Callable

import pytest

from skills.testing import SkillTrace, run_skill_on_scene_fixture


@pytest.fixture
def run_skill_on_scene() -> Callable[..., SkillTrace]:
    """``run_skill_on_scene(skill, scene, params, seed=0, start_pose=None) -> SkillTrace``."""
    return run_skill_on_scene_fixture()
