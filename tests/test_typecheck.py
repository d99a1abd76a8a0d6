"""``mypy`` finds nothing on the packages (issue 17: explore, skills, planner, sim, bench; the
settings are pyproject.toml's ``[tool.mypy]``: default strictness, the pydantic plugin, the
untyped libraries ignored one by one).

``make test`` runs mypy after ruff; this test runs it inside pytest too, so that
``python -m pytest`` alone (the README's test command without make) checks it as well. It
uses mypy's incremental cache (``.mypy_cache``): a run after ``make test``'s own takes
seconds, a cold one about a minute on two cores.
"""
from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_mypy_finds_nothing() -> None:
    if importlib.util.find_spec("mypy") is None:
        pytest.skip("mypy is not installed (pip install -e '.[test]' -c constraints.txt)")
    proc = subprocess.run([sys.executable, "-m", "mypy", "--no-color-output", "--no-pretty"], cwd=ROOT,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, (f"mypy (exit {proc.returncode}) found:\n{proc.stdout}{proc.stderr}"
                                  "fix the types (typing-only: annotations, narrowing, casts); a "
                                  "`# type: ignore[code]` only with the reason the checker cannot see")
