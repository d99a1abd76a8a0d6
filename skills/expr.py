"""Safe expressions in skill files: conditions, ``set:`` values and ``$`` arguments.

A string argument that starts with ``$`` is an expression (``"$step_m * 2"``); ``when:`` and
``set:`` values are expressions without the ``$``. They are evaluated with ``simpleeval``
(no ``eval``) over a namespace of the skill's parameters, its variables and the names the
engine provides (:data:`ENGINE_NAMES`, documented in ``skills/spec.py``). Every name an
expression uses is checked when the file is loaded, so a typo is a located
:class:`~explore.errors.ConfigError` with "did you mean" before the first tick.
"""
from __future__ import annotations

import ast
import math
from typing import Any, Iterable, Mapping

from simpleeval import EvalWithCompoundTypes

from explore.errors import ConfigError, ExploreError, Location, did_you_mean

__all__ = ["Expression", "FUNCTIONS", "SkillRuntimeError", "is_expression", "resolve"]


class SkillRuntimeError(ExploreError):
    """An expression or a primitive argument could not be evaluated while a skill ran."""


def _clip(x: float, lo: float, hi: float) -> float:
    return max(lo, min(hi, x))


def _norm(v: Iterable[float]) -> float:
    return math.sqrt(sum(float(a) * float(a) for a in v))


def _grid_points(grid: Mapping[str, Any] | None) -> list[list[float]]:
    """Points of ``{origin: [x, y, z], spacing_m: [dx, dy], n: [nx, ny]}`` in the world x-y
    plane (``[]`` for an empty grid)."""
    if not grid:
        return []
    o = [float(v) for v in grid.get("origin", (0.0, 0.0, 0.0))]
    dx, dy = (float(v) for v in grid.get("spacing_m", (0.01, 0.01)))
    nx, ny = (int(v) for v in grid.get("n", (1, 1)))
    return [[o[0] + i * dx, o[1] + j * dy, o[2]] for j in range(ny) for i in range(nx)]


#: Functions every expression may call.
FUNCTIONS: dict[str, Any] = {
    "abs": abs, "min": min, "max": max, "len": len, "round": round, "int": int, "float": float,
    "bool": bool, "str": str, "list": list, "range": range, "sum": sum, "any": any, "all": all,
    "sqrt": math.sqrt, "radians": math.radians, "degrees": math.degrees, "sin": math.sin,
    "cos": math.cos, "tan": math.tan, "atan2": math.atan2, "clip": _clip, "norm": _norm,
    "grid_points": _grid_points,
}

_CONSTANTS = {"True": True, "False": False, "None": None, "pi": math.pi}


def is_expression(value: Any) -> bool:
    return isinstance(value, str) and value.startswith("$")


class Expression:
    """One parsed expression with the location it came from."""

    def __init__(self, text: str, location: Location | None = None) -> None:
        self.text = text.strip()
        self.location = location or Location()
        try:
            self._tree = ast.parse(self.text, mode="eval")
        except SyntaxError as exc:
            raise ConfigError(f"expression {self.text!r} is not valid: {exc.msg}", self.location) from None
        self.names = self._free_names(self._tree)
        self.calls = {n.func.id for n in ast.walk(self._tree)
                      if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}

    @staticmethod
    def _free_names(tree: ast.AST) -> set[str]:
        bound: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.comprehension):
                for t in ast.walk(node.target):
                    if isinstance(t, ast.Name):
                        bound.add(t.id)
        called = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        return {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - bound - called - set(_CONSTANTS)

    def check(self, known: Iterable[str], what: str = "name") -> None:
        """Every name is ``known`` and every call is a :data:`FUNCTIONS` entry."""
        known = set(known)
        for name in sorted(self.names):
            if name not in known:
                raise ConfigError(f"unknown {what} '{name}' in expression {self.text!r}"
                                  + did_you_mean(name, known), self.location)
        for name in sorted(self.calls):
            if name not in FUNCTIONS:
                raise ConfigError(f"unknown function '{name}' in expression {self.text!r}"
                                  + did_you_mean(name, FUNCTIONS), self.location)

    def evaluate(self, names: Mapping[str, Any]) -> Any:
        ev = EvalWithCompoundTypes(names={**_CONSTANTS, **names}, functions=FUNCTIONS)
        try:
            return ev.eval(self.text, previously_parsed=self._tree.body)
        except Exception as exc:  # simpleeval raises many kinds: report them all the same way
            where = f"{self.location}: " if str(self.location) else ""
            raise SkillRuntimeError(f"{where}cannot evaluate {self.text!r}: {exc}") from None

    def __repr__(self) -> str:
        return f"Expression({self.text!r})"


def resolve(value: Any, names: Mapping[str, Any], exprs: Mapping[int, Expression] | None = None) -> Any:
    """``value`` with every ``$`` expression (also inside lists and dicts) evaluated."""
    if is_expression(value):
        e = exprs.get(id(value)) if exprs else None
        return (e or Expression(value[1:])).evaluate(names)
    if isinstance(value, list):
        return [resolve(v, names, exprs) for v in value]
    if isinstance(value, dict):
        return {k: resolve(v, names, exprs) for k, v in value.items()}
    return value
