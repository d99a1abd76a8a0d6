"""The shape of the split packages (issue 17): one module per concept, no module over
:data:`MAX_LINES` lines, and no import circle among a package's modules (``planner/build.py``
and ``planner/plan.py`` used to import each other).

Read from the source (AST), every import statement, at module level, inside functions and
under ``if TYPE_CHECKING:`` alike.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the packages split by concept, checked here
PACKAGES = ("planner", "explore/profile", "explore/app/recorder", "explore/haptic/motion", "skills/edge_search",
            "explore/app/cli", "bench/fuzz")
#: "No file over ~700 lines outside the compiled kernels" (issue 17)
MAX_LINES = 700


def _modules(package: str, root: Path = ROOT) -> dict[str, Path]:
    """``{dotted name: file}`` of the package's modules (not its ``__init__``)."""
    folder = root / package
    return {f"{package.replace('/', '.')}.{p.stem}": p for p in sorted(folder.glob("*.py"))
            if p.name != "__init__.py"}


def _imported(path: Path) -> set[str]:
    """Every module named by an import in ``path`` (``from a.b import c`` names ``a.b`` and
    ``a.b.c``: the latter counts when ``c`` is a module)."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def import_cycles(package: str, root: Path = ROOT) -> list[list[str]]:
    """The import circles among the package's modules, each as ``[a, b, ..., a]``."""
    mods = _modules(package, root)
    graph = {m: sorted(_imported(p) & set(mods) - {m}) for m, p in mods.items()}
    cycles: list[list[str]] = []
    state: dict[str, int] = {}  # 1 on the stack, 2 done

    def visit(m: str, stack: list[str]) -> None:
        state[m] = 1
        for n in graph[m]:
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n):] + [m, n])  # n is on the path to m
            elif n not in state:
                visit(n, stack + [m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])
    return cycles


@pytest.mark.parametrize("package", PACKAGES)
def test_no_module_of_a_split_package_is_over_the_line_budget(package: str) -> None:
    long = {p.relative_to(ROOT).as_posix(): n for p in sorted((ROOT / package).glob("*.py"))
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


@pytest.mark.parametrize("package", PACKAGES)
def test_the_modules_of_a_split_package_import_no_circle(package: str) -> None:
    assert import_cycles(package) == []


def test_the_circle_check_reports_a_circle(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import f\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import c\n")
    (pkg / "c.py").write_text("def g():\n    import pkg.a\n")
    (pkg / "d.py").write_text("from pkg.a import f\n")  # imports into the circle, not part of it
    assert import_cycles("pkg", tmp_path) == [["pkg.a", "pkg.b", "pkg.c", "pkg.a"]]
