"""The one expression core of every declarative file: skill expressions and plan conditions.

An expression is a one-line Python-like text (``scores.z_local >= 8``, ``step_m * 2``). It is
parsed when its file is loaded (``ast.parse(mode="eval")``), checked against one whitelist of
syntax, functions (:data:`FUNCTIONS`) and operators (:data:`OPERATORS`), later checked
against the names its file may use (:meth:`Expression.check_names`, with "did you mean"),
and evaluated with ``simpleeval`` (never ``eval``). Every failure, at load or at tick time,
is an :class:`ExpressionError` located at the expression in its file.

Two dialects share that whitelist: a *scalar* one (plan conditions: no list, tuple or dict
literals, no comprehensions, no slices) and a *compound* one (skill files, which build lists
of contacts and points). The layers above keep their namespaces and domain helpers
(``skills.expr``: ``grid_points``; ``planner.expressions``: ``Record``, ``scores``) and
reach the core only through :class:`Expression`.
"""
from __future__ import annotations

import ast
import math
from typing import Any, Callable, Iterable, Mapping

import simpleeval

from explore.errors import ConfigError, Location, did_you_mean

__all__ = ["CONSTANTS", "FUNCTIONS", "OPERATORS", "Expression", "ExpressionError", "clip", "norm"]


class ExpressionError(ConfigError, ValueError):
    """An expression is malformed, uses a name or function that is not known, or failed to
    evaluate.

    It reads ``file:line: 'key': what was wrong`` like every :class:`ConfigError` (so a load
    problem is collected with the file's other problems); it is a ``ValueError`` too, for the
    callers that catch that.
    """


def clip(x: float, lo: float, hi: float) -> float:
    """``x`` limited to ``[lo, hi]``."""
    return max(lo, min(hi, x))


def norm(v: Iterable[float]) -> float:
    """Euclidean length of a vector."""
    return math.sqrt(sum(float(a) * float(a) for a in v))


#: The functions every expression may call (skills and plans alike).
FUNCTIONS: dict[str, Callable[..., Any]] = {
    "abs": abs, "min": min, "max": max, "len": len, "round": round, "int": int, "float": float,
    "bool": bool, "str": str, "list": list, "range": range, "sum": sum, "any": any, "all": all,
    "sqrt": math.sqrt, "radians": math.radians, "degrees": math.degrees, "sin": math.sin,
    "cos": math.cos, "tan": math.tan, "atan2": math.atan2, "clip": clip, "norm": norm,
}

#: Names the evaluator always knows; a namespace may not rebind them.
CONSTANTS: dict[str, Any] = {"True": True, "False": False, "None": None, "pi": math.pi}

#: simpleeval's operators without the bit operators (``& | ^ ~ << >>``).
OPERATORS: dict[type, Any] = {
    k: v
    for k, v in simpleeval.DEFAULT_OPERATORS.items()
    if k not in (ast.BitXor, ast.BitOr, ast.BitAnd, ast.Invert, ast.LShift, ast.RShift)
}

_SCALAR_NODES: tuple[type, ...] = (
    ast.Expression, ast.BoolOp, ast.And, ast.Or, ast.UnaryOp, ast.Not, ast.USub, ast.UAdd,
    ast.BinOp, ast.Add, ast.Sub, ast.Mult, ast.Div, ast.FloorDiv, ast.Mod, ast.Pow,
    ast.Compare, ast.Eq, ast.NotEq, ast.Lt, ast.LtE, ast.Gt, ast.GtE, ast.Is, ast.IsNot,
    ast.In, ast.NotIn, ast.IfExp, ast.Call, ast.Name, ast.Load, ast.Constant, ast.Attribute,
    ast.Subscript,
)

#: What the compound dialect adds (what ``simpleeval.EvalWithCompoundTypes`` evaluates).
_COMPOUND_NODES: tuple[type, ...] = (
    ast.List, ast.Tuple, ast.Dict, ast.Set, ast.ListComp, ast.DictComp, ast.GeneratorExp,
    ast.comprehension, ast.Store, ast.Slice,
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


class Expression:
    """One parsed, whitelisted expression and the place in its file it came from.

    ``helpers`` are a layer's domain functions (``grid_points``), callable besides
    :data:`FUNCTIONS`; they may not replace one. ``compound`` admits list, tuple and dict
    literals, comprehensions and slices. ``names`` are the free names (no constants,
    functions or comprehension variables), to be checked with :meth:`check_names`.
    """

    def __init__(self, source: Any, location: Location | None = None, *, what: str = "expression",
                 compound: bool = False, helpers: Mapping[str, Callable[..., Any]] | None = None) -> None:
        self.location = location or Location()
        self.what = what
        self.compound = compound
        clash = set(helpers or ()) & set(FUNCTIONS)
        if clash:
            raise ValueError(f"helpers {sorted(clash)} would replace functions of the core")
        self.functions: dict[str, Callable[..., Any]] = {**FUNCTIONS, **(helpers or {})}
        if not isinstance(source, str):
            hint = f' (quote it: "{source}")' if isinstance(source, (bool, int, float)) else ""
            raise ExpressionError(f"{what} must be a string, got {type(source).__name__}{hint}", location)
        text = source.strip()
        if not text:
            raise ExpressionError(f"{what} is empty", location)
        if "\n" in text:
            text = " ".join(text.split())
        self.source = text
        try:
            tree = ast.parse(text, mode="eval")
        except SyntaxError as exc:
            col = f" at column {exc.offset}" if exc.offset else ""
            raise ExpressionError(f"invalid {what} {text!r}: {exc.msg}{col}", location) from None
        self._check_syntax(tree)
        self.node: ast.expr = tree.body
        self.calls = frozenset(n.func.id for n in ast.walk(tree)
                               if isinstance(n, ast.Call) and isinstance(n.func, ast.Name))
        bound = {t.id for c in ast.walk(tree) if isinstance(c, ast.comprehension)
                 for t in ast.walk(c.target) if isinstance(t, ast.Name)}
        self._ordered = [n for n in _names_in_order(tree) if n not in bound and n not in self.functions]
        self.names = frozenset(self._ordered)

    @property
    def text(self) -> str:
        """The source text (the name ``skills`` has used)."""
        return self.source

    def _check_syntax(self, tree: ast.AST) -> None:
        allowed = _SCALAR_NODES + (_COMPOUND_NODES if self.compound else ())
        what, text = self.what, self.source
        called_ids = {id(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
        for node in ast.walk(tree):
            if not isinstance(node, allowed):
                word = _NODE_WORDS.get(type(node), type(node).__name__)
                raise ExpressionError(f"{word} is not allowed in {what} {text!r}", self.location)
            if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float, str, bool, type(None))):
                raise ExpressionError(f"constant {node.value!r} is not allowed in {what} {text!r}", self.location)
            if isinstance(node, ast.Call):
                if not isinstance(node.func, ast.Name) or node.func.id not in self.functions:
                    called = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                    raise ExpressionError(f"cannot call '{called}' in {what} {text!r}"
                                          + did_you_mean(called, self.functions), self.location)
                if node.keywords:
                    raise ExpressionError(f"keyword arguments are not allowed in {what} {text!r}", self.location)
            if isinstance(node, ast.Name) and node.id in self.functions and id(node) not in called_ids:
                raise ExpressionError(f"'{node.id}' must be called in {what} {text!r}", self.location)
            if isinstance(node, ast.Attribute) and node.attr.startswith("_"):
                raise ExpressionError(f"private attribute '{node.attr}' is not allowed in {what} {text!r}",
                                      self.location)

    def check_names(self, allowed: Iterable[str], what: str = "name") -> None:
        """Raise a located :class:`ExpressionError` for the first name not in ``allowed``."""
        allowed_set = set(allowed)
        for name in self._ordered:
            if name not in allowed_set:
                hint = f"; for the string write \"'{name}'\"" if isinstance(self.node, ast.Name) else ""
                raise ExpressionError(f"unknown {what} '{name}' in expression {self.source!r}"
                                      + did_you_mean(name, allowed_set) + hint, self.location)

    def evaluate(self, namespace: Mapping[str, Any]) -> Any:
        """The value over ``namespace``; any failure is a located :class:`ExpressionError`."""
        cls = simpleeval.EvalWithCompoundTypes if self.compound else simpleeval.SimpleEval
        evaluator = cls(operators=OPERATORS, functions=self.functions, names={**CONSTANTS, **namespace})
        try:
            return evaluator.eval(self.source, previously_parsed=self.node)
        except ExpressionError as exc:  # raised by a namespace value (a closed record's field)
            raise ExpressionError(f"cannot evaluate {self.source!r}: {exc.reason}", self.location) from None
        except Exception as exc:  # simpleeval's errors, TypeError for None >= 8, ...
            raise ExpressionError(f"cannot evaluate {self.source!r}: {type(exc).__name__}: {exc}",
                                  self.location) from None

    def __str__(self) -> str:
        return self.source

    def __repr__(self) -> str:
        return f"Expression({self.source!r})"


def _names_in_order(tree: ast.AST) -> list[str]:
    """Names in source order, each once, without the constants."""
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.Name)]
    nodes.sort(key=lambda n: (getattr(n, "lineno", 0), getattr(n, "col_offset", 0)))
    out: list[str] = []
    for n in nodes:
        if n.id not in CONSTANTS and n.id not in out:
            out.append(n.id)
    return out
