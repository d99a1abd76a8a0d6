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

Test helpers (``testing.py``) may import the simulator to run a skill on a scene.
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


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path, root: Path = ROOT) -> list[tuple[int, str]]:
    """``(line, module)`` of every import in ``path``; ``from . import x`` resolved against
    the file's package (so ``from .. import planner`` is seen as well)."""
    package = _module_name(path, root).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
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
        for line, mod in imports(path, root):
            if _matches(mod, forbidden):
                bad.append(f"{path.relative_to(root)}:{line}: imports {mod}")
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
