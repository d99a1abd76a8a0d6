"""Safe condition expressions over the planner's blackboard (simpleeval, never ``eval``).

A plan writes conditions as one-line Python-like expressions, e.g.
``scores.z_local is not None and scores.z_local >= z_threshold``. They are parsed when the
plan is loaded (``ast.parse(mode="eval")``), checked against a whitelist of syntax and
against the names of the namespace below, and evaluated at tick time by
:class:`simpleeval.SimpleEval` over a namespace built from the blackboard.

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
``scores["z_local"]``); calls of ``abs``, ``min``, ``max``, ``len`` with positional
arguments. Anything else (lambda, comprehensions, other calls, ``_private`` attributes,
bit operators, walrus) is a load-time :class:`~explore.errors.ConfigError`. So is an unknown
name or an unknown field of ``scores``/``last_skill``, with "did you mean".

At tick time an expression that raises (``None >= 8``, a missing field) makes its
condition fail and logs a warning: guard optional values with ``is not None``.
"""
from __future__ import annotations

import ast
from dataclasses import dataclass
from typing import Any, Iterable, Iterator, Mapping

import simpleeval

from explore.errors import ConfigError, Location, did_you_mean
from explore.haptic.fusion import ContactKind

__all__ = [
    "BUILTIN_NAMES",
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

#: Functions an expression may call.
FUNCTIONS: dict[str, Any] = {"abs": abs, "min": min, "max": max, "len": len}

#: Literals the parser resolves as names.
_CONSTANT_NAMES = {"True": True, "False": False, "None": None}

#: Records whose fields are fixed: a field outside the set is a load-time error.
_CLOSED_RECORDS: dict[str, tuple[str, ...]] = {"scores": SCORE_KEYS, "last_skill": LAST_SKILL_KEYS}

_OPERATORS: dict[type, Any] = {
    k: v
    for k, v in simpleeval.DEFAULT_OPERATORS.items()
    if k not in (ast.BitXor, ast.BitOr, ast.BitAnd, ast.Invert, ast.LShift, ast.RShift)
}

_ALLOWED_NODES: tuple[type, ...] = (
    ast.Expression, ast.BoolOp, ast.And, ast.Or, ast.UnaryOp, ast.Not, ast.USub, ast.UAdd,
    ast.BinOp, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.Pow,
    ast.Compare, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Is, ast.IsNot,
    ast.In, ast.NotIn, ast.IfExp, ast.Call, ast.Name, ast.Load, ast.Constant, ast.Attribute,
    ast.Subscript,
)

_NODE_WORDS: dict[type, str] = {
    ast.Lambda: "lambda", ast.ListComp: "a comprehension", ast.SetComp: "a comprehension",
    ast.DictComp: "a comprehension", ast.GeneratorExp: "a generator", ast.NamedExpr: "':='",
    ast.List: "a list literal", ast.Tuple: "a tuple literal", ast.Dict: "a dict literal",
    ast.Set: "a set literal", ast.BitAnd: "'&'", ast.BitOr: "'|'", ast.BitXor: "'^'",
    ast.Invert: "'~'", ast.LShift: "'<<'", ast.RShift: "'>>'", ast.Starred: "'*'",
    ast.JoinedStr: "an f-string", ast.Slice: "a slice", ast.Await: "await",
    ast.MatMult: "'@'",
}


class ExpressionError(ValueError):
    """An expression failed while being evaluated (tick time, not load time)."""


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


@dataclass(frozen=True, eq=False)
class Expression:
    """A parsed, whitelisted expression; :meth:`evaluate` runs it over a namespace."""

    source: str
    node: ast.expr
    names: frozenset[str]
    location: Location | None = None

    def check_names(self, allowed: Iterable[str]) -> None:
        """Raise a located :class:`ConfigError` for the first name not in ``allowed``."""
        allowed_set = set(allowed) | set(FUNCTIONS)
        for name in _names_in_order(self.node):
            if name not in allowed_set:
                hint = ""
                if isinstance(self.node, ast.Name):
                    hint = f"; for the string write \"'{name}'\""
                raise ConfigError(
                    f"unknown name '{name}' in expression {self.source!r}"
                    + did_you_mean(name, allowed_set) + hint,
                    self.location,
                )

    def evaluate(self, namespace: Mapping[str, Any]) -> Any:
        """The value of the expression; any failure is an :class:`ExpressionError`."""
        evaluator = simpleeval.SimpleEval(
            operators=_OPERATORS, functions=dict(FUNCTIONS), names={**_CONSTANT_NAMES, **namespace}
        )
        try:
            return evaluator.eval(self.source, previously_parsed=self.node)
        except ExpressionError:
            raise
        except Exception as exc:  # simpleeval's errors, TypeError for None >= 8, ...
            raise ExpressionError(f"{self.source!r}: {type(exc).__name__}: {exc}") from None

    def __str__(self) -> str:
        return self.source


def _names_in_order(node: ast.AST) -> list[str]:
    names = [n for n in ast.walk(node) if isinstance(n, ast.Name)]
    names.sort(key=lambda n: (getattr(n, "lineno", 0), getattr(n, "col_offset", 0)))
    out: list[str] = []
    for n in names:
        if n.id not in _CONSTANT_NAMES and n.id not in out:
            out.append(n.id)
    return out


def parse_expression(source: Any, location: Location | None = None, what: str = "expression") -> Expression:
    """Parse and whitelist ``source``; names are checked later with :meth:`Expression.check_names`."""
    if not isinstance(source, str):
        hint = f' (quote it: "{source}")' if isinstance(source, (bool, int, float)) else ""
        raise ConfigError(f"{what} must be a string, got {type(source).__name__}{hint}", location)
    text = source.strip()
    if not text:
        raise ConfigError(f"{what} is empty", location)
    if "\n" in text:
        text = " ".join(text.split())
    try:
        tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        col = f" at column {exc.offset}" if exc.offset else ""
        raise ConfigError(f"invalid {what} {text!r}: {exc.msg}{col}", location) from None
    called_ids = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    for node in ast.walk(tree):
        if not isinstance(node, _ALLOWED_NODES):
            word = _NODE_WORDS.get(type(node), type(node).__name__)
            raise ConfigError(f"{word} is not allowed in {what} {text!r}", location)
        if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float, str, bool, type(None))):
            raise ConfigError(f"constant {node.value!r} is not allowed in {what} {text!r}", location)
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                called = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                raise ConfigError(
                    f"cannot call '{called}' in {what} {text!r}"
                    + did_you_mean(called, FUNCTIONS),
                    location,
                )
            if node.keywords:
                raise ConfigError(f"keyword arguments are not allowed in {what} {text!r}", location)
        if isinstance(node, ast.Name) and node.id in FUNCTIONS:
            if id(node) not in called_ids:
                raise ConfigError(f"'{node.id}' must be called in {what} {text!r}", location)
        if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
            raise ConfigError(f"private attribute '{node.attr}' is not allowed in {what} {text!r}", location)
        field = _closed_field(node)
        if field is not None:
            record, key = field
            if key not in _CLOSED_RECORDS[record]:
                raise ConfigError(
                    f"'{record}' has no field '{key}' in {what} {text!r}"
                    + did_you_mean(key, _CLOSED_RECORDS[record]),
                    location,
                )
    names = frozenset(_names_in_order(tree)) - set(FUNCTIONS)
    return Expression(text, tree.body, names, location)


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
