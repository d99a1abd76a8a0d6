"""The skill library: every skill file, validated at load, by name.

``SkillLibrary.default()`` loads the built-in skills (``skills/library/*.yaml``) plus any
extra folders or files; ``bind`` checks a parameter mapping against a skill (unknown
skill or parameter → :class:`~explore.errors.ConfigError` with "did you mean", at the
caller's location) and fills in the defaults; ``create`` makes a fresh
:class:`~skills.base.SkillRunner`. ``validate_skill_file`` is what ``explore validate`` runs
on a ``kind: skill`` file; ``list_skills`` and ``show_skill`` print for ``explore skills``.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

from explore.config import ShippedFiles, load_yaml
from explore.errors import ConfigError, Location, did_you_mean
from skills.base import SkillRunner
from skills.continuous import ContinuousRunner
from skills.discrete import DiscreteRunner
from skills.spec import CompiledSkill, bind_params, compile_skill

__all__ = ["SkillLibrary", "LIBRARY_DIR", "SKILL_FILES", "validate_skill_file", "list_skills", "show_skill"]

LIBRARY_DIR = Path(__file__).resolve().parent / "library"
#: The built-in skill files: ``SKILL_FILES.resolve("approach")``.
SKILL_FILES = ShippedFiles("skill", LIBRARY_DIR)


class SkillLibrary:
    """Named, validated skills."""

    def __init__(self, skills: Iterable[CompiledSkill] = ()) -> None:
        self._skills: dict[str, CompiledSkill] = {}
        for s in skills:
            self.add(s)

    @classmethod
    def default(cls, extra: Iterable[str | Path] = ()) -> "SkillLibrary":
        """The built-in skills plus the skill files in ``extra`` (files or folders)."""
        lib = cls()
        for path in sorted(LIBRARY_DIR.glob("*.yaml")):
            lib.load(path)
        return lib.with_files(extra) if extra else lib

    def with_files(self, paths: Iterable[str | Path]) -> "SkillLibrary":
        """A new library: these skills plus the skill files in ``paths`` (files or folders)."""
        lib = SkillLibrary(self._skills.values())
        for e in paths:
            p = Path(e)
            for f in (sorted(p.glob("*.yaml")) if p.is_dir() else [p]):
                lib.load(f)
        return lib

    def load(self, path: str | Path) -> CompiledSkill:
        skill = compile_skill(load_yaml(path))
        self.add(skill)
        return skill

    def add(self, skill: CompiledSkill) -> None:
        if skill.name in self._skills and self._skills[skill.name].file != skill.file:
            raise ConfigError(f"skill '{skill.name}' is already defined in {self._skills[skill.name].file}",
                              skill.doc.location(("name",), key="name"))
        self._skills[skill.name] = skill

    def names(self) -> list[str]:
        return sorted(self._skills)

    def __contains__(self, name: object) -> bool:
        return name in self._skills

    def get(self, name: str, location: Location | None = None) -> CompiledSkill:
        if name not in self._skills:
            raise ConfigError(f"unknown skill '{name}'" + did_you_mean(name, self._skills), location)
        return self._skills[name]

    def describe(self, name: str) -> dict[str, Any]:
        s = self.get(name)
        return {
            "name": s.name,
            "kind": s.kind,
            "description": s.spec.description.strip(),
            "params": {k: v.describe() for k, v in s.params.items()},
            "outputs": list(s.spec.outputs),
            "file": s.file,
        }

    def bind(self, name: str, params: dict[str, Any] | None = None, location: Location | None = None) -> dict[str, Any]:
        """Validate ``params`` for skill ``name`` and complete them with the defaults."""
        s = self.get(name, location)
        return bind_params(name, s.params, dict(params or {}), location)

    def create(self, name: str, bound_params: dict[str, Any]) -> SkillRunner:
        """A fresh runner of skill ``name`` (``bound_params`` from :meth:`bind`)."""
        s = self.get(name)
        missing = [k for k in s.params if k not in bound_params]
        if missing:
            bound_params = self.bind(name, bound_params)
        if s.kind == "discrete":
            return DiscreteRunner(s, bound_params)
        return ContinuousRunner(s, bound_params)


def validate_skill_file(path: str | Path) -> CompiledSkill:
    """Load and validate one skill file (``explore validate``); raises a located ConfigError."""
    return compile_skill(load_yaml(path))


def list_skills(library: SkillLibrary | None = None) -> str:
    """One line per skill: name, kind, first line of its description."""
    lib = library or SkillLibrary.default()
    rows = []
    for n in lib.names():
        d = lib.describe(n)
        first = d["description"].split(": ")[0].split(". ")[0].split(" (")[0] if d["description"] else ""
        if len(first) > 70:
            first = first[:67].rstrip() + "..."
        rows.append(f"{n:<24} {d['kind']:<10} {first}")
    return "\n".join(rows)


def show_skill(name: str, library: SkillLibrary | None = None, as_json: bool = False) -> str:
    """A skill's parameters (type, unit, default, range) and outputs, as text or JSON."""
    lib = library or SkillLibrary.default()
    d = lib.describe(name)
    if as_json:
        return json.dumps(d, indent=2)
    lines = [f"{d['name']} ({d['kind']}) — {d['file']}", "", d["description"], "", "parameters:"]
    for k, p in d["params"].items():
        rng = ""
        if p.get("min") is not None or p.get("max") is not None:
            rng = f" [{'' if p.get('min') is None else format(p['min'], 'g')}, " \
                  f"{'' if p.get('max') is None else format(p['max'], 'g')}]"
        unit = f" {p['unit']}" if p.get("unit") else ""
        choices = f" one of {p['choices']}" if p.get("choices") else ""
        default = "required" if p.get("required") else f"default {json.dumps(p['default'])}"
        lines.append(f"  {k:<18} {p['type']:<6} {default}{unit}{rng}{choices}  {p['description']}")
    lines.append("")
    lines.append("outputs: " + ", ".join(d["outputs"]))
    return "\n".join(lines)
