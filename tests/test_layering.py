"""Import contracts of the floors (docs/architecture.md), checked on the source: every import
statement, at module level or inside functions, relative ones resolved. An arrow only
points down:

    explore.app   (CLI, run wiring, recorder, results, batch, dataset collection)   top
        ↓
    planner
        ↓
    skills
        ↓
    explore       the ground floor: everything in explore/ but explore/app/      sim/ beside it:
                                                                                  the ground floor only

Test helpers (``testing.py``) may import the simulator to run a skill on a scene. One
entry point is exempt (:data:`ENTRY_POINTS`): ``explore/__init__.py``'s ``run_plan`` hands the
call on to the top floor's ``explore.app.api`` — that one module, imported inside a function
(never at module level, so ``import explore`` loads no floor above the ground).
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Rule:
    """The files below ``folder`` (minus ``exclude``) never import ``forbidden`` (module
    prefixes: ``"sim"`` also forbids ``sim.arm``)."""

    folder: str
    forbidden: tuple[str, ...]
    exclude: tuple[str, ...] = ()


#: rule name -> rule
RULES: dict[str, Rule] = {
    # the ground floor imports nothing above it, nor the simulator beside it
    "ground floor": Rule("explore", ("explore.app", "skills", "planner", "sim", "bench"),
                         exclude=("explore/app",)),
    "haptic": Rule("explore/haptic", ("pybullet",)),
    "recognize": Rule("explore/recognize", ("pybullet",)),
    "skills": Rule("skills", ("planner", "sim", "explore.app", "bench", "pybullet")),
    "planner": Rule("planner", ("sim", "explore.app", "bench", "pybullet")),
    # the simulator implements the Robot protocol on the ground floor alone: no application,
    # planner, skill or recognizer
    "sim": Rule("sim", ("explore.app", "explore.recognize", "skills", "planner", "bench")),
}
#: test helpers may import the simulator to run a skill on a scene (DESIGN.md) — not in sim/
HELPERS = {"testing.py"}
HELPER_MAY_IMPORT = ("sim",)
#: file -> the modules it may import from above its floor, inside a function body only: the
#: package's Python entry point ``explore.run_plan`` (docs/architecture.md)
ENTRY_POINTS: dict[str, tuple[str, ...]] = {"explore/__init__.py": ("explore.app.api",)}


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _in_functions(tree: ast.AST) -> set[int]:
    """Line numbers of the import statements inside a function body (at any depth)."""
    lines: set[int] = set()
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            lines |= {n.lineno for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))}
    return lines


def imports(path: Path, root: Path = ROOT, *, in_functions: set[int] | None = None) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``path``; ``from . import x`` resolved against
    the file's package (so ``from .. import planner`` is seen as well). With
    ``in_functions``, the lines of those inside a function body are added to that set."""
    package = _module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out: list[tuple[int, str]] = []
    tree = ast.parse(path.read_text(), str(path))
    if in_functions is not None:
        in_functions |= _in_functions(tree)
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                mod = ".".join([*base, *([node.module] if node.module else [])])
                names = [mod] if node.module else [f"{mod}.{a.name}" if mod else a.name for a in node.names]
                out += [(node.lineno, n) for n in names]
            elif node.module:
                out.append((node.lineno, node.module))
    return out


def _matches(mod: str, prefixes: tuple[str, ...]) -> bool:
    return any(mod == f or mod.startswith(f + ".") for f in prefixes)


def violations(rule: Rule, root: Path = ROOT) -> list[str]:
    """``file:line: imports module`` for every import in ``rule.folder`` (below ``root``)
    that the rule forbids."""
    bad = []
    excluded = [root / e for e in rule.exclude]
    for path in sorted((root / rule.folder).rglob("*.py")):
        if any(path.is_relative_to(e) for e in excluded):
            continue
        forbidden = rule.forbidden
        if path.name in HELPERS and rule.folder != "sim":
            forbidden = tuple(f for f in forbidden if not _matches(f, HELPER_MAY_IMPORT))
        rel = path.relative_to(root).as_posix()
        inside: set[int] = set()
        for line, mod in imports(path, root, in_functions=inside):
            if mod in ENTRY_POINTS.get(rel, ()) and line in inside:
                continue  # the entry point, imported when called (ENTRY_POINTS)
            if _matches(mod, forbidden):
                bad.append(f"{rel}:{line}: imports {mod}")
    return bad


@pytest.mark.parametrize("name", sorted(RULES))
def test_a_floor_imports_nothing_above_it(name: str) -> None:
    rule = RULES[name]
    assert (ROOT / rule.folder).is_dir()
    bad = violations(rule)
    assert not bad, f"{name}: " + "\n".join(bad)


def test_every_package_is_under_a_rule() -> None:
    """A new top-level package or ground-floor subpackage gets a floor (or a rule) here."""
    covered = {r.folder.split("/")[0] for r in RULES.values()} | {"explore", "bench", "tests"}
    packages = {p.parent.name for p in ROOT.glob("*/__init__.py")}
    assert packages <= covered, f"packages without a layering rule: {sorted(packages - covered)}"


def _tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    return tmp_path


def test_the_check_reports_a_ground_floor_module_that_imports_the_planner(tmp_path: Path) -> None:
    root = _tree(tmp_path, {
        "explore/__init__.py": "",
        "explore/haptic/__init__.py": "",
        "explore/haptic/oops.py": "import numpy\n\ndef f():\n    import planner.plan\n",
        "explore/recognize/__init__.py": "",
        "explore/recognize/rel.py": "from ... import planner\n",
        "explore/app/__init__.py": "",
        "explore/app/cli.py": "import planner\nimport sim\n",  # the top floor may
    })
    bad = violations(RULES["ground floor"], root)
    assert bad == ["explore/haptic/oops.py:4: imports planner.plan",
                   "explore/recognize/rel.py:1: imports planner"]


def test_the_check_reports_the_simulator_importing_the_application(tmp_path: Path) -> None:
    root = _tree(tmp_path, {
        "sim/__init__.py": "",
        "sim/collect.py": "from explore.types import Pose\nfrom explore.app.dataset import collect\n",
        "sim/testing.py": "from skills.library import SkillLibrary\n",  # no helper exemption in sim
    })
    assert violations(RULES["sim"], root) == ["sim/collect.py:2: imports explore.app.dataset",
                                              "sim/testing.py:1: imports skills.library"]


def test_a_test_helper_may_import_the_simulator_but_not_the_application(tmp_path: Path) -> None:
    root = _tree(tmp_path, {
        "skills/__init__.py": "",
        "skills/testing.py": "def f():\n    from sim.world import World\n    from explore.app.run import run_plan\n",
    })
    assert violations(RULES["skills"], root) == ["skills/testing.py:3: imports explore.app.run"]


def test_the_entry_point_may_import_only_its_module_and_only_inside_a_function(tmp_path: Path) -> None:
    """explore/__init__.py's run_plan imports explore.app.api when called: allowed; the same
    import at module level, another application module, or the same import in another
    ground-floor file are reported."""
    root = _tree(tmp_path, {
        "explore/__init__.py": ("from explore.app.api import OPTIONS\n\n"
                                "def run_plan(plan):\n    from explore.app.api import run_plan as run\n"
                                "    return run(plan)\n\n"
                                "def other():\n    from explore.app.run import RunOptions\n"),
        "explore/types.py": "def f():\n    from explore.app.api import run_plan\n",
        "explore/app/__init__.py": "",
        "explore/app/api.py": "import planner\n",
    })
    assert violations(RULES["ground floor"], root) == [
        "explore/__init__.py:1: imports explore.app.api",
        "explore/__init__.py:8: imports explore.app.run",
        "explore/types.py:2: imports explore.app.api",
    ]


def test_the_real_entry_point_is_the_function_level_import_it_claims() -> None:
    """The exemption is in use: explore/__init__.py imports explore.app.api in a function."""
    inside: set[int] = set()
    found = [(line, mod) for line, mod in imports(ROOT / "explore" / "__init__.py", in_functions=inside)
             if mod.startswith("explore.app")]
    assert found and all(mod == "explore.app.api" and line in inside for line, mod in found)
