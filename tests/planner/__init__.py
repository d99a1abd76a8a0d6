"""Tests of the behaviour-tree planner; modules import :func:`clean_blackboard` to use it."""
from __future__ import annotations

import py_trees
import pytest

from planner import reset_blackboard


@pytest.fixture(autouse=True)
def clean_blackboard():
    """py_trees' blackboard is global: every test starts and ends with an empty one."""
    reset_blackboard()
    py_trees.blackboard.Blackboard.clear()
    yield
    reset_blackboard()
    py_trees.blackboard.Blackboard.clear()
