"""Safe condition expressions over the planner's blackboard (simpleeval, never ``eval``).

A plan writes conditions as one-line Python-like expressions, e.g.
``scores.z_local is not None and scores.z_local >= z_threshold``. They are parsed when the
plan is loaded by the one expression core, :mod:`explore.expr` (its scalar dialect), checked
against its whitelist of syntax and functions and against the names of the namespace below,
and evaluated at tick time over a namespace built from the blackboard. This module keeps
what is the planner's own: the namespace, :class:`Record`, and the closed records' fields.

Namespace (:data:`BUILTIN_NAMES`):

- ``n_contacts``, ``n_ts``, ``n_fts``: contacts in the run's shape estimate (all / TS / FTS).
- ``n_edges``, ``n_corners``: edges and corners in the shape estimate.
- ``scores``: the latest alignment scores on 0–10, fields ``xy_2point``, ``z_2point``,
  ``xy_local``, ``z_local`` (each ``None`` until a skill with an edge tracker finished).
- ``values``: named estimates published by skills (``values.radius_m``); a name no skill has
  published reads ``None``.
- ``time_s``: simulation time, s (the clock injected at build time).
- ``last_skill``: the skill that finished last, fields ``name``, ``label``, ``status``
  (``"SUCCESS"``, ``"FAILURE"`` or ``"HALTED"``), ``failure`` (reason or ``None``),
  ``n_contacts`` (contacts that execution added). All ``None`` before the first skill.
- every key of the plan's ``blackboard:`` mapping and every key written by a ``set`` node.

Allowed syntax: numbers, strings, ``True``/``False``/``None``; comparisons (``== != < <= >
>= is is not in not in``, chained too); ``and or not``; ``+ - * / // % **`` and unary ``-
+``; ``a if c else b``; attribute and subscript access (``scores.z_local``,
``scores["z_local"]``); calls, with positional arguments, of the functions every
expression may call (:data:`explore.expr.FUNCTIONS`: ``abs min max len round int float bool
str list range sum any all sqrt radians degrees sin cos tan atan2 clip norm``); the constant
``pi``. Anything else (lambda, comprehensions, list literals, other calls, ``_private``
attributes, bit operators, walrus) is a load-time :class:`~explore.expr.ExpressionError` (a
:class:`~explore.errors.ConfigError`). So is an unknown name or an unknown field of
``scores``/``last_skill``, with "did you mean".

At tick time an expression that raises (``None >= 8``, a missing field) makes its
condition fail and logs a warning (an :class:`~explore.expr.ExpressionError` located at
the condition): guard optional values with ``is not None``.
"""
from __future__ import annotations

import ast
from typing import Any, Iterator, Mapping

from explore.errors import Location, did_you_mean
from explore.expr import CONSTANTS, FUNCTIONS, Expression, ExpressionError
from explore.haptic.fusion import ContactKind

__all__ = [
    "BUILTIN_NAMES",
    "CONSTANTS",
    "FUNCTIONS",
    "SCORE_KEYS",
    "LAST_SKILL_KEYS",
    "Expression",
    "ExpressionError",
    "Record",
    "parse_expression",
    "default_scores",
    "default_last_skill",
    "make_namespace",
    "wrap_value",
]

#: The four alignment scores of sec. 4.2.2 (``AlignmentTracker.scores``).
SCORE_KEYS: tuple[str, ...] = ("xy_2point", "z_2point", "xy_local", "z_local")
#: Fields of ``last_skill``.
LAST_SKILL_KEYS: tuple[str, ...] = ("name", "label", "status", "failure", "n_contacts")

#: Built-in names of the expression namespace, with what they mean.
BUILTIN_NAMES: dict[str, str] = {
    "n_contacts": "number of contacts in the shape estimate",
    "n_ts": "number of TS-contacts (tactile sensor) in the shape estimate",
    "n_fts": "number of FTS-contacts (force-torque sensor) in the shape estimate",
    "n_edges": "number of edges in the shape estimate",
    "n_corners": "number of corners in the shape estimate",
    "scores": "latest alignment scores: " + ", ".join(SCORE_KEYS) + " (0-10 or None)",
    "values": "named estimates published by skills (missing names read None)",
    "time_s": "simulation time, s",
    "last_skill": "the skill that finished last: " + ", ".join(LAST_SKILL_KEYS),
}

#: Records whose fields are fixed: a field outside the set is a load-time error.
_CLOSED_RECORDS: dict[str, tuple[str, ...]] = {"scores": SCORE_KEYS, "last_skill": LAST_SKILL_KEYS}


class Record:
    """Read-only view of a dict for expressions: ``r.key`` and ``r["key"]``.

    It has no public methods, so ``values.items`` means the estimate named ``items``, never
    ``dict.items``. ``open_=True`` reads a missing key as ``None``.
    """

    __slots__ = ("_data", "_open")

    def __init__(self, data: Mapping[str, Any], open_: bool = False) -> None:
        object.__setattr__(self, "_data", {k: wrap_value(v) for k, v in dict(data).items()})
        object.__setattr__(self, "_open", open_)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):
            raise AttributeError(name)
        return self[name]

    def __getitem__(self, key: Any) -> Any:
        data = object.__getattribute__(self, "_data")
        if key in data:
            return data[key]
        if object.__getattribute__(self, "_open"):
            return None
        raise ExpressionError(f"no field {key!r}" + did_you_mean(str(key), data))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("expression records are read-only")

    def __contains__(self, key: Any) -> bool:
        return key in object.__getattribute__(self, "_data")

    def __len__(self) -> int:
        return len(object.__getattribute__(self, "_data"))

    def __iter__(self) -> Iterator[str]:
        return iter(object.__getattribute__(self, "_data"))

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Record):
            return object.__getattribute__(self, "_data") == object.__getattribute__(other, "_data")
        if isinstance(other, Mapping):
            return object.__getattribute__(self, "_data") == dict(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"Record({object.__getattribute__(self, '_data')!r})"


def wrap_value(value: Any) -> Any:
    """Dicts become :class:`Record` (recursively, also inside lists); anything else as is."""
    if isinstance(value, Mapping) and not isinstance(value, Record):
        return Record(value)
    if isinstance(value, list):
        return [wrap_value(v) for v in value]
    return value


def parse_expression(source: Any, location: Location | None = None, what: str = "expression") -> Expression:
    """Parse and whitelist ``source`` (the core's scalar dialect) and check the fields of the
    closed records; names are checked later with :meth:`Expression.check_names`."""
    expr = Expression(source, location, what=what)
    for node in ast.walk(expr.node):
        field = _closed_field(node)
        if field is not None:
            record, key = field
            if key not in _CLOSED_RECORDS[record]:
                raise ExpressionError(
                    f"'{record}' has no field '{key}' in {what} {expr.source!r}"
                    + did_you_mean(key, _CLOSED_RECORDS[record]),
                    location,
                )
    return expr


def _closed_field(node: ast.AST) -> tuple[str, str] | None:
    """``("scores", "z_local")`` for ``scores.z_local`` or ``scores["z_local"]``."""
    if isinstance(node, ast.Attribute):
        base, key = node.value, node.attr
    elif isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) \
            and isinstance(node.slice.value, str):
        base, key = node.value, node.slice.value
    else:
        return None
    if isinstance(base, ast.Name) and base.id in _CLOSED_RECORDS:
        return base.id, key
    return None


def default_scores() -> dict[str, float | None]:
    """All four scores unknown."""
    return {k: None for k in SCORE_KEYS}


def default_last_skill() -> dict[str, Any]:
    """No skill has finished yet."""
    return {k: None for k in LAST_SKILL_KEYS}


def make_namespace(
    estimate: Any,
    scores: Mapping[str, Any] | None,
    last_skill: Mapping[str, Any] | None,
    time_s: float,
    variables: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The namespace of :data:`BUILTIN_NAMES` plus the plan's variables.

    ``estimate`` is a :class:`skills.base.ShapeEstimate` (or ``None``: nothing found yet).
    """
    contacts = list(getattr(estimate, "contacts", None) or ())
    n_ts = sum(1 for c in contacts if c.kind == ContactKind.TS)
    n_fts = sum(1 for c in contacts if c.kind == ContactKind.FTS)
    ns: dict[str, Any] = {k: wrap_value(v) for k, v in (variables or {}).items()}
    ns.update(
        n_contacts=len(contacts),
        n_ts=n_ts,
        n_fts=n_fts,
        n_edges=len(getattr(estimate, "edges", None) or ()),
        n_corners=len(getattr(estimate, "corners", None) or ()),
        scores=Record({**default_scores(), **dict(scores or {})}),
        values=Record(dict(getattr(estimate, "values", None) or {}), open_=True),
        time_s=float(time_s),
        last_skill=Record({**default_last_skill(), **dict(last_skill or {})}),
    )
    return ns
