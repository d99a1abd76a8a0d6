"""Import contracts of DESIGN.md's layers, checked on the source (every import statement,
at module level or inside functions): an arrow only points down."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: package folder -> module prefixes it must never import
FORBIDDEN: dict[str, tuple[str, ...]] = {
    # the simulator implements the Robot protocol: no application, planner, skill or recognizer
    "sim": ("explore.recognize", "explore.batch", "explore.run", "explore.cli", "explore.viz",
            "explore.results", "skills", "planner", "bench"),
    "skills": ("planner", "pybullet", "sim", "bench", "explore.run", "explore.cli", "explore.batch"),
    "explore/haptic": ("pybullet", "sim", "skills", "planner"),
    "explore/recognize": ("pybullet", "skills", "planner", "explore.batch", "explore.run", "explore.cli"),
}
#: test helpers may import the simulator to run a skill on a scene (DESIGN.md)
HELPERS = {"testing.py"}


def _imports(path: Path) -> list[tuple[int, str]]:
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.append((node.lineno, node.module))
    return out


@pytest.mark.parametrize("folder", sorted(FORBIDDEN))
def test_a_layer_imports_nothing_above_it(folder: str) -> None:
    bad = []
    for path in sorted((ROOT / folder).rglob("*.py")):
        if path.name in HELPERS and folder != "sim":
            continue
        for line, mod in _imports(path):
            if any(mod == f or mod.startswith(f + ".") for f in FORBIDDEN[folder]):
                bad.append(f"{path.relative_to(ROOT)}:{line}: imports {mod}")
    assert not bad, "\n".join(bad)
