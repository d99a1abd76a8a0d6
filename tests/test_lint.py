"""``ruff check .`` passes on the tree (issue 17: pyflakes, import order, bugbear, module and
package docstrings; the rules are pyproject.toml's ``[tool.ruff]``).

``make test`` runs ruff before pytest; this test runs it inside pytest too, so that
``python -m pytest`` alone (the README's test command without make) checks it as well.
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _ruff() -> list[str]:
    """The ruff command: the one installed next to this interpreter, else the one on PATH."""
    try:
        from ruff.__main__ import find_ruff_bin
    except ImportError:
        found = shutil.which("ruff")
        if found is None:
            pytest.skip("ruff is not installed (pip install -e '.[test]' -c constraints.txt)")
        return [found]
    return [str(find_ruff_bin())]


def test_ruff_finds_nothing() -> None:
    proc = subprocess.run([*_ruff(), "check", "--no-cache", "--output-format", "concise", "."], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, (f"ruff check . (exit {proc.returncode}) found:\n{proc.stdout}{proc.stderr}"
                                  "fix them: `ruff check --fix .` does the safe ones")
