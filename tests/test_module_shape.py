"""The shape of the code (issue 17): no file over :data:`MAX_LINES` lines outside the compiled
kernels (:data:`COMPILED_KERNELS`), no function over :data:`MAX_FUNCTION_LINES` lines without a
reason in its docstring ("Long because ..."), and in the split packages one module per concept
and no import circle among a package's modules (``planner/build.py`` and ``planner/plan.py``
used to import each other); every import inside a function says why it is not at the
module's top (``# deferred: ...``, :data:`DEFERRED`).

Read from the source (AST), every import statement, at module level, inside functions and
under ``if TYPE_CHECKING:`` alike.
"""
from __future__ import annotations

import ast
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: the packages split by concept, checked here
PACKAGES = ("planner", "explore/profile", "explore/app/recorder", "explore/haptic/motion", "skills/edge_search",
            "explore/app/cli", "bench/fuzz")
#: "No file over ~700 lines outside the compiled kernels" (issue 17)
MAX_LINES = 700
#: the compiled (numba) kernels, exempt from :data:`MAX_LINES`
COMPILED_KERNELS = ("explore/haptic/_kernels.py", "explore/haptic/_tactile_kernels.py",
                    "explore/recognize/bow_sift_kernel.py")
#: "no function over ~80 lines without a reason in its docstring" (issue 17)
MAX_FUNCTION_LINES = 80
#: what the docstring of a longer function says, followed by the reason
LONG_REASON = "Long because"


def tracked_python_files(root: Path = ROOT) -> list[str]:
    """Every tracked ``.py`` file (``git ls-files``), relative to ``root``; skips outside a
    git checkout."""
    try:
        proc = subprocess.run(["git", "ls-files", "-z", "*.py"], cwd=root, capture_output=True, text=True,
                              timeout=60, check=True)
    except (OSError, subprocess.SubprocessError) as exc:
        pytest.skip(f"not a git checkout: {exc}")
    return sorted(f for f in proc.stdout.split("\0") if f)


def long_functions(paths: list[Path], root: Path = ROOT) -> dict[str, int]:
    """``{"file:line name": lines}`` of the functions (methods and nested ones too) over
    :data:`MAX_FUNCTION_LINES` lines, ``def`` to last line, whose docstring gives no reason
    (:data:`LONG_REASON`)."""
    out: dict[str, int] = {}
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES and LONG_REASON not in (ast.get_docstring(node) or ""):
                    out[f"{path.relative_to(root).as_posix()}:{node.lineno} {node.name}"] = n
    return out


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


def test_no_file_outside_the_compiled_kernels_is_over_the_line_budget() -> None:
    """Every tracked ``.py`` file, the tests too."""
    files = [f for f in tracked_python_files() if f not in COMPILED_KERNELS]
    long = {f: n for f in files if (n := len((ROOT / f).read_text().splitlines())) > MAX_LINES}
    assert long == {}, f"split these by topic, at most {MAX_LINES} lines each: {long}"


def test_the_exempt_files_are_compiled_kernels() -> None:
    for f in COMPILED_KERNELS:
        assert "numba.njit(" in (ROOT / f).read_text(), f


def test_every_long_function_says_why_it_is_long() -> None:
    files = [ROOT / f for f in tracked_python_files() if not f.startswith("tests/")]
    offenders = long_functions(files)
    assert offenders == {}, (f"functions over {MAX_FUNCTION_LINES} lines: split them, or give the reason in "
                             f"the docstring ('{LONG_REASON} ...'): {offenders}")


def test_the_long_function_check_reports_a_long_function(tmp_path: Path) -> None:
    body = [f"    x{i} = {i}\n" for i in range(MAX_FUNCTION_LINES - 1)]  # with the def: 80 lines
    text = ("def short():\n" + "".join(body)
            + "\n\ndef long():\n    x = 0\n" + "".join(body)
            + '\n\ndef reasoned():\n    """Long because it is a test."""\n' + "".join(body)
            + "\n\nclass C:\n    def method(self):\n        '''No reason given.'''\n"
            + "".join("    " + b for b in body))
    (tmp_path / "m.py").write_text(text)
    assert long_functions([tmp_path / "m.py"], tmp_path) == {"m.py:83 long": 81, "m.py:250 method": 81}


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


#: what an import inside a function says, on its line or alone on the line above, followed by
#: the reason it is not at the module's top (issue 17: "imports at module top unless a heavy
#: optional dependency justifies a local import, with a comment")
DEFERRED = "# deferred:"


def local_imports(paths: list[Path], root: Path = ROOT) -> list[str]:
    """``"file:line import ..."`` of every import statement inside a function (at any depth)
    with no :data:`DEFERRED` comment at the end of its line nor alone on the line above."""
    out: list[str] = []
    for path in paths:
        text = path.read_text()
        lines = text.splitlines()
        seen: set[int] = set()
        for fn in ast.walk(ast.parse(text, filename=str(path))):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                continue
            for node in ast.walk(fn):
                if not isinstance(node, (ast.Import, ast.ImportFrom)) or node.lineno in seen:
                    continue
                seen.add(node.lineno)
                line = lines[node.lineno - 1]
                above = lines[node.lineno - 2].strip() if node.lineno > 1 else ""
                if DEFERRED not in line and not above.startswith(DEFERRED):
                    out.append(f"{path.relative_to(root).as_posix()}:{node.lineno} {line.strip()}")
    return sorted(out)


def test_every_import_inside_a_function_says_why_it_is_deferred() -> None:
    files = [ROOT / f for f in tracked_python_files() if not f.startswith("tests/")]
    offenders = local_imports(files)
    assert offenders == [], (f"move these imports to the module's top, or say why they wait ('{DEFERRED} "
                             f"heavy/optional dependency, import circle, ...') on the line or the line above: "
                             f"{offenders}")


def test_the_local_import_check_reports_an_unexplained_import(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text(
        "import os\n\n\ndef f():\n    import json\n    import ray  # deferred: heavy\n"
        "    import numpy  # an other comment\n    # deferred: an optional dependency\n    import yaml\n\n\n"
        "class C:\n    def g(self):\n        x = 1  # deferred: not an import\n        from a import b\n")
    assert local_imports([tmp_path / "m.py"], tmp_path) == ["m.py:15 from a import b", "m.py:5 import json",
                                                            "m.py:7 import numpy  # an other comment"]
