"""Safe expressions in skill files: conditions, ``set:`` values and ``$`` arguments.

A string argument that starts with ``$`` is an expression (``"$step_m * 2"``); ``when:`` and
``set:`` values are expressions without the ``$``. They are parsed, whitelisted and evaluated
by the one expression core, :mod:`explore.expr` (its compound dialect: lists and
comprehensions), over a namespace of the skill's parameters, its variables and the names the
engine provides (:data:`ENGINE_NAMES`, documented in ``skills/spec.py``). Every name an
expression uses is checked when the file is loaded, so a typo is a located
:class:`~explore.expr.ExpressionError` (a :class:`~explore.errors.ConfigError`) with "did
you mean" before the first tick; a failure while the skill runs is one too.
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping

from explore.errors import ExploreError, Location
from explore.expr import FUNCTIONS as CORE_FUNCTIONS
from explore.expr import Expression as CoreExpression
from explore.expr import ExpressionError

__all__ = ["Expression", "ExpressionError", "FUNCTIONS", "HELPERS", "SkillRuntimeError", "is_expression",
           "resolve"]


class SkillRuntimeError(ExploreError):
    """A primitive could not run with what the skill has so far (no saved pose, no contact)."""


def _grid_points(grid: Mapping[str, Any] | None) -> list[list[float]]:
    """Points of ``{origin: [x, y, z], spacing_m: [dx, dy], n: [nx, ny]}`` in the world x-y
    plane (``[]`` for an empty grid)."""
    if not grid:
        return []
    o = [float(v) for v in grid.get("origin", (0.0, 0.0, 0.0))]
    dx, dy = (float(v) for v in grid.get("spacing_m", (0.01, 0.01)))
    nx, ny = (int(v) for v in grid.get("n", (1, 1)))
    return [[o[0] + i * dx, o[1] + j * dy, o[2]] for j in range(ny) for i in range(nx)]


#: The skills' domain helpers, callable besides the core's functions.
HELPERS: dict[str, Any] = {"grid_points": _grid_points}

#: Functions a skill expression may call: the core's whitelist plus :data:`HELPERS`.
FUNCTIONS: dict[str, Any] = {**CORE_FUNCTIONS, **HELPERS}


def is_expression(value: Any) -> bool:
    return isinstance(value, str) and value.startswith("$")


class Expression(CoreExpression):
    """One parsed skill expression (the core's compound dialect with :data:`HELPERS`)."""

    def __init__(self, text: str, location: Location | None = None) -> None:
        super().__init__(text, location, compound=True, helpers=HELPERS)

    def check(self, known: Iterable[str], what: str = "name") -> None:
        """Every name is ``known`` (the calls were checked against the whitelist when parsed)."""
        self.check_names(known, what)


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
