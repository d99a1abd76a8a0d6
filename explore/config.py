"""YAML loading that remembers where every value came from.

Every declarative file (robot, sensor, scene, object, skill, plan) goes through
:func:`load_model`: the YAML is composed with PyYAML's node API so each key keeps its line,
then validated by a pydantic model with ``extra="forbid"``. Any problem becomes one
:class:`~explore.errors.ConfigError` reading ``file:line: 'key': what was wrong`` with a
"did you mean" for misspelt keys and names.
"""
from __future__ import annotations

import copy
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError
from pydantic_core import ErrorDetails

from explore.errors import ConfigError, Location, _relpath, did_you_mean

__all__ = [
    "StrictModel",
    "YamlDocument",
    "load_yaml",
    "load_yaml_text",
    "parse_model",
    "load_model",
    "ShippedFiles",
    "set_path",
    "apply_overrides",
    "ConfigErrors",
    "Problems",
]

M = TypeVar("M", bound=BaseModel)
KeyPath = tuple[Any, ...]


class StrictModel(BaseModel):
    """Base of every config model: unknown keys are errors, values are immutable."""

    model_config = ConfigDict(extra="forbid", frozen=True, arbitrary_types_allowed=True,
                              allow_inf_nan=False)  # NaN or ±inf in a config is always a mistake


@dataclass
class YamlDocument:
    """Plain data of a YAML file plus the (line, column) of every key path, 1-based."""

    data: Any
    file: str
    marks: dict[KeyPath, tuple[int, int]] = field(default_factory=dict)

    def location(self, path: Iterable[Any], key: str | None = None) -> Location:
        """Location of the deepest existing prefix of ``path``."""
        line = col = None
        walked: list[Any] = []
        best: KeyPath = ()
        for part in path:
            trial = tuple(walked) + (part,)
            if trial in self.marks:
                walked.append(part)
                best = trial
            # keys pydantic adds (union tags, 'function-after', ...) are skipped
        if best in self.marks:
            line, col = self.marks[best]
        elif () in self.marks:
            line, col = self.marks[()]
        dotted = key if key is not None else _dotted(path)
        return Location(self.file, line, col, dotted or None)

    def sub(self, path: KeyPath) -> "YamlDocument":
        """The sub-document at ``path`` with marks re-rooted there."""
        data = self.data
        for p in path:
            data = data[p]
        n = len(path)
        marks = {k[n:]: v for k, v in self.marks.items() if k[:n] == tuple(path)}
        return YamlDocument(data, self.file, marks)


def _dotted(path: Iterable[Any]) -> str:
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            out += ("." if out else "") + str(p)
    return out


class _Loader(yaml.SafeLoader):
    pass


#: more values than this in one file means an alias expanding out of hand ("billion laughs")
MAX_VALUES = 50_000
#: deeper nesting than this is not a config file (and would exhaust the Python stack)
MAX_DEPTH = 100


def _node_location(file: str, node: yaml.Node, path: KeyPath) -> Location:
    key = _dotted(path[:6]) + ("..." if len(path) > 6 else "")
    return Location(file, node.start_mark.line + 1, node.start_mark.column + 1, key or None)


class _Builder:
    """Plain data from a composed YAML node graph, recording the mark of every key path.

    Guards what a hostile or broken file can do with aliases and nesting: a recursive
    alias, more than :data:`MAX_VALUES` values or more than :data:`MAX_DEPTH` levels is a
    located :class:`ConfigError`, not a RecursionError or an endless expansion.
    """

    def __init__(self, file: str) -> None:
        self.file = file
        self.marks: dict[KeyPath, tuple[int, int]] = {}
        self.count = 0
        self.loader = _Loader("")

    def scalar(self, node: yaml.Node, path: KeyPath) -> Any:
        try:
            return self.loader.construct_object(node, deep=True)
        except ValueError as exc:  # e.g. an integer of more than 4300 digits
            raise ConfigError(f"unreadable value: {str(exc).split(':')[0]}",
                              _node_location(self.file, node, path)) from None
        except (TypeError, AttributeError, IndexError, KeyError, OverflowError):
            # PyYAML's constructors on a mis-tagged scalar, e.g. '!!timestamp 12'
            tag = str(node.tag).rsplit(":", 1)[-1]
            raise ConfigError(f"{getattr(node, 'value', '')!r} is not a valid {tag}",
                              _node_location(self.file, node, path)) from None

    def build(self, node: yaml.Node, path: KeyPath = (), active: frozenset[int] = frozenset()) -> Any:
        file = self.file
        self.count += 1
        if self.count > MAX_VALUES:
            raise ConfigError(f"the file expands to more than {MAX_VALUES} values (an alias "
                              "repeated too often?)", _node_location(file, node, path))
        if len(path) > MAX_DEPTH:
            raise ConfigError(f"nested deeper than {MAX_DEPTH} levels", _node_location(file, node, path))
        if id(node) in active:
            raise ConfigError("an alias refers to the node that contains it (recursive alias)",
                              _node_location(file, node, path))
        self.marks.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
        if isinstance(node, yaml.MappingNode):
            inner = active | {id(node)}
            out: dict[Any, Any] = {}
            self.loader.flatten_mapping(node)
            for key_node, value_node in node.value:
                key = self.scalar(key_node, path) if isinstance(key_node, yaml.ScalarNode) else key_node
                if not isinstance(key, (str, int, float, bool)) or key is None:
                    got = {yaml.SequenceNode: "a list", yaml.MappingNode: "a mapping"}.get(
                        type(key), type(key).__name__)
                    raise ConfigError(
                        f"a mapping key must be a plain name, got {got}",
                        Location(file, key_node.start_mark.line + 1, key_node.start_mark.column + 1),
                    )
                if key in out:
                    raise ConfigError(
                        "duplicate key",
                        Location(file, key_node.start_mark.line + 1, key_node.start_mark.column + 1, str(key)),
                    )
                self.marks[path + (key,)] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
                out[key] = self.build(value_node, path + (key,), inner)
            return out
        if isinstance(node, yaml.SequenceNode):
            inner = active | {id(node)}
            return [self.build(v, path + (i,), inner) for i, v in enumerate(node.value)]
        return self.scalar(node, path)


def load_yaml_text(text: str, file: str = "<string>") -> YamlDocument:
    """Parse YAML text; syntax errors become a located :class:`ConfigError`."""
    try:
        node = yaml.compose(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark else None
        col = mark.column + 1 if mark else None
        problem = exc.problem or "malformed YAML"
        if exc.context and exc.context_mark is not None and exc.context_mark is not mark:
            problem += f" ({exc.context} started at line {exc.context_mark.line + 1})"
        raise ConfigError(f"YAML syntax error: {problem}", Location(file, line, col)) from None
    except RecursionError:
        raise ConfigError(f"nested too deeply for the YAML parser (keep it under {MAX_DEPTH} levels)",
                          Location(file, 1)) from None
    except yaml.reader.ReaderError as exc:  # a control character such as NUL
        line, col = _line_col(text, exc.position)
        raise ConfigError(f"control character U+{exc.character:04X} is not allowed in YAML",
                          Location(file, line, col)) from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"YAML error: {str(exc).splitlines()[0]}", Location(file, 1)) from None
    if node is None:
        return YamlDocument(None, file, {(): (1, 1)})
    builder = _Builder(file)
    marks = builder.marks
    try:
        data = builder.build(node)
    except ConfigError:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        raise ConfigError(
            f"YAML error: {getattr(exc, 'problem', exc)}",
            Location(file, mark.line + 1 if mark else None),
        ) from None
    return YamlDocument(data, file, marks)


def load_yaml(path: str | Path) -> YamlDocument:
    """Read and parse a YAML file; a missing or unreadable file is a :class:`ConfigError`."""
    p = Path(path)
    shown = _relpath(p)
    if not p.exists():
        raise ConfigError("file not found", Location(shown))
    if not p.is_file():
        raise ConfigError("not a file", Location(shown))
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read: {exc.strerror}", Location(shown)) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError(f"not UTF-8 text (byte 0x{raw[exc.start]:02x})",
                          Location(shown, line, col)) from None
    return load_yaml_text(text, shown)


def _line_col(text: str, position: int) -> tuple[int, int]:
    """1-based line and column of character ``position`` in ``text``."""
    line = text.count("\n", 0, position) + 1
    return line, position - (text.rfind("\n", 0, position) + 1) + 1


# --- pydantic error → located message -------------------------------------------------


def _unwrap(tp: Any) -> list[Any]:
    """Concrete classes hidden in Optional/Union/list/dict/Annotated annotations."""
    origin = typing.get_origin(tp)
    if origin is None:
        return [tp]
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(tp)[0])
    out: list[Any] = []
    for a in typing.get_args(tp):
        out.extend(_unwrap(a))
    return out


def _model_at(model: type[BaseModel], loc: KeyPath, data: Any) -> type[BaseModel] | None:
    """The pydantic model class that owns the value at ``loc`` (best effort)."""
    current: list[type[BaseModel]] = [model]
    value = data
    for part in loc:
        nxt: list[type[BaseModel]] = []
        for m in current:
            if isinstance(part, str) and part in m.model_fields:
                for c in _unwrap(m.model_fields[part].annotation):
                    if isinstance(c, type) and issubclass(c, BaseModel):
                        nxt.append(c)
        if isinstance(part, int) or not nxt:
            # list index or union tag: stay on the same candidates
            if isinstance(part, str) and any(
                isinstance(c, type) and c.__name__ == part for c in current
            ):
                nxt = [c for c in current if c.__name__ == part]
            elif not nxt:
                nxt = current
        # choose the candidate whose fields best match the data here
        if isinstance(value, Mapping) and isinstance(part, (str, int)) and part in value:
            value = value[part]
        elif isinstance(value, list) and isinstance(part, int) and part < len(value):
            value = value[part]
        current = nxt
    if isinstance(value, Mapping) and len(current) > 1:
        tag = value.get("type") or value.get("kind")
        for m in current:
            f = m.model_fields.get("type") or m.model_fields.get("kind")
            if f is not None and tag in (typing.get_args(f.annotation) or ()):
                return m
    return current[0] if current else None


def _tidy(msg: str) -> str:
    msg = msg.replace("Value error, ", "").replace("Assertion failed, ", "")
    if len(msg) > 1 and msg[1].isupper():  # an acronym: "URDF ...", "IK ..."
        return msg
    return msg[0].lower() + msg[1:] if msg else msg


def _data_loc(err: Mapping[str, Any], doc: YamlDocument, base: KeyPath) -> tuple[Any, ...]:
    """The key path in the data of one pydantic error (union tags and validator segments
    that are not keys of the data dropped)."""
    loc = tuple(err.get("loc", ()))
    data_loc: list[Any] = []
    value: Any = doc.sub(base).data if base else doc.data
    for part in loc:
        if isinstance(value, Mapping) and part in value:
            data_loc.append(part)
            value = value[part]
        elif isinstance(value, list) and isinstance(part, int) and 0 <= part < len(value):
            data_loc.append(part)
            value = value[part]
        elif isinstance(part, str) and part not in ("function-after", "function-before"):
            if err["type"] in ("missing", "extra_forbidden") and part == loc[-1]:
                data_loc.append(part)
    return tuple(data_loc)


def _error_groups(exc: ValidationError, doc: YamlDocument, base: KeyPath) -> list[list[ErrorDetails]]:
    """pydantic's errors grouped by place: a union reports one error per branch at the same
    place (one problem); errors at unrelated places are separate problems. A misspelt key
    shows up as "unknown" + "missing": the unknown one comes first, it says more."""
    errors = exc.errors(include_url=False)
    errors.sort(key=lambda e: 0 if e["type"] == "extra_forbidden" else 1)
    groups: list[tuple[tuple[Any, ...], list[ErrorDetails]]] = []
    for e in errors:
        here = _data_loc(e, doc, base)
        for where, members in groups:
            n = min(len(here), len(where))
            if (here == where) or (n > 0 and here[:n] == where[:n]):
                members.append(e)
                break
        else:
            groups.append((here, [e]))
    return [members for _, members in groups]


def format_validation_errors(
    exc: ValidationError, model: type[BaseModel], doc: YamlDocument, base: KeyPath = ()
) -> list[ConfigError]:
    """Every problem of a pydantic error as a located :class:`ConfigError`, one per place."""
    return [_format_group(g, model, doc, base) for g in _error_groups(exc, doc, base)]


def format_validation_error(
    exc: ValidationError, model: type[BaseModel], doc: YamlDocument, base: KeyPath = ()
) -> ConfigError:
    """The first problem of a pydantic error as a located :class:`ConfigError` (``[and N
    more problems]`` when there are others)."""
    groups = _error_groups(exc, doc, base)
    first = _format_group(groups[0], model, doc, base)
    if len(groups) > 1:
        n = len(groups) - 1
        return ConfigError(first.reason + f" [and {n} more problem{'s' if n > 1 else ''}]", first.location)
    return first


def _format_group(
    errors: list[ErrorDetails], model: type[BaseModel], doc: YamlDocument, base: KeyPath = ()
) -> ConfigError:
    """One located :class:`ConfigError` for the errors pydantic reports at one place."""
    err = errors[0]
    loc = tuple(err.get("loc", ()))
    data_loc = list(_data_loc(err, doc, base))
    full = base + tuple(data_loc)
    etype = err["type"]
    key = _dotted(full) or None
    if etype == "extra_forbidden":
        owner = _model_at(model, tuple(data_loc[:-1]), doc.sub(base).data if base else doc.data)
        name = str(data_loc[-1]) if data_loc else "?"
        choices = list(owner.model_fields) if owner else []
        where = owner.__doc__.strip().splitlines()[0].rstrip(".") if owner and owner.__doc__ else ""
        what = f"'{name}' is not a known key" + (f" of {_owner_name(owner)}" if owner else "")
        _ = where
        return ConfigError(what + did_you_mean(name, choices), doc.location(full, key))
    if etype == "missing" and loc and isinstance(loc[-1], int):
        # a fixed-length list (tuple) that is too short
        seq_path = full[:-1] if full and full[-1] == loc[-1] else full
        value = doc.sub(seq_path).data if seq_path in doc.marks else None
        got = len(value) if isinstance(value, list) else "fewer"
        return ConfigError(f"expected at least {loc[-1] + 1} values, got {got}",
                           doc.location(seq_path, _dotted(seq_path) or None))
    if etype == "missing":
        parent = full[:-1]
        return ConfigError("required key is missing", doc.location(parent, key))
    msg = _tidy(err.get("msg", "invalid value"))
    if etype in ("literal_error", "enum"):
        ctx = err.get("ctx") or {}
        expected = ctx.get("expected", "")
        given = err.get("input")
        choices = [c.strip().strip("'\"") for c in str(expected).replace(" or ", ",").split(",") if c.strip()]
        suggestion = did_you_mean(str(given), choices) if choices else ""
        msg = f"{given!r} is not a valid choice{suggestion}"
    elif etype == "union_tag_invalid":
        ctx = err.get("ctx") or {}
        tags = [t.strip().strip("'\"") for t in str(ctx.get("expected_tags", "")).split(",")]
        given = ctx.get("tag")
        msg = f"{given!r} is not a known type{did_you_mean(str(given), tags)}"
    elif "input" in err and etype not in ("missing", "value_error", "assertion_error") \
            and not isinstance(err["input"], (dict, list)):
        msg = f"{msg} (got {err['input']!r})"
    return ConfigError(msg, doc.location(full, key))


def _owner_name(owner: type[BaseModel]) -> str:
    title = owner.model_config.get("title") if hasattr(owner, "model_config") else None
    return f"'{title}'" if title else f"{owner.__name__}"


def parse_model(model: type[M], doc: YamlDocument, base: KeyPath = (), context: dict | None = None) -> M:
    """Validate ``doc`` (or its sub-tree at ``base``) against ``model``."""
    data = doc.sub(base).data if base else doc.data
    if data is None:
        raise ConfigError("the file is empty", doc.location(base))
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"expected a mapping of keys, got {type(data).__name__}", doc.location(base)
        )
    try:
        return model.model_validate(data, context=context)
    except ValidationError as exc:
        headline = format_validation_error(exc, model, doc, base)
        problems = format_validation_errors(exc, model, doc, base)
        raise (ConfigErrors(problems, headline) if len(problems) > 1 else headline) from None


def load_model(path: str | Path, model: type[M], context: dict | None = None) -> M:
    """Load a YAML file into ``model``; every problem is one located :class:`ConfigError`."""
    doc = load_yaml(path)
    ctx = {"file": doc.file, "dir": str(Path(path).resolve().parent)}
    if context:
        ctx.update(context)
    return parse_model(model, doc, context=ctx)


class ConfigErrors(ConfigError):
    """Several problems of one file (``explore validate`` prints them all). It reads as the
    first one, so a caller that shows one line shows the first problem."""

    def __init__(self, problems: Iterable[ConfigError], headline: ConfigError | None = None) -> None:
        self.problems: list[ConfigError] = list(problems)
        if not self.problems:
            raise ValueError("ConfigErrors needs at least one problem")
        first = headline if headline is not None else self.problems[0]
        super().__init__(first.reason, first.location)


class Problems:
    """Collects the :class:`ConfigError` s of one file instead of stopping at the first.

    ``attempt(fn, ...)`` calls ``fn`` and records its ConfigError (returning ``None``);
    :meth:`raise_any` raises the one problem, or a :class:`ConfigErrors` of several, in the
    order they were found. The same message twice is kept once.
    """

    def __init__(self) -> None:
        self.errors: list[ConfigError] = []

    def __bool__(self) -> bool:
        return bool(self.errors)

    def __len__(self) -> int:
        return len(self.errors)

    def add(self, err: ConfigError) -> None:
        for e in (err.problems if isinstance(err, ConfigErrors) else [err]):
            if all(str(e) != str(old) for old in self.errors):
                self.errors.append(e)

    def attempt(self, fn: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except ConfigError as err:
            self.add(err)
            return None

    def raise_any(self) -> None:
        if len(self.errors) == 1:
            raise self.errors[0]
        if self.errors:
            raise ConfigErrors(self.errors)


class ShippedFiles:
    """Named YAML files shipped in a package folder, e.g. ``sim/sensors/*.yaml``.

    ``resolve("wts0614")`` gives the shipped file; a value that looks like a path is taken
    as a path; an unknown name is a :class:`ConfigError` with "did you mean".
    """

    def __init__(self, kind: str, folder: Path) -> None:
        self.kind = kind
        self.folder = folder

    def names(self) -> list[str]:
        return sorted(p.stem for p in self.folder.glob("*.yaml"))

    def paths(self) -> list[Path]:
        return sorted(self.folder.glob("*.yaml"))

    def resolve(self, name_or_path: str | Path, relative_to: Path | None = None,
                location: Location | None = None) -> Path:
        s = str(name_or_path)
        looks_like_path = s.endswith((".yaml", ".yml")) or "/" in s or "\\" in s
        if looks_like_path:
            p = Path(s)
            if not p.is_absolute() and relative_to is not None and (relative_to / p).exists():
                p = relative_to / p
            if not p.exists():
                where = f" (looked next to the file, in {relative_to}, and in the working directory)" \
                    if relative_to is not None and not Path(s).is_absolute() else ""
                near = relative_to if relative_to is not None else Path.cwd()
                siblings = [x.name for x in (near / Path(s)).parent.glob("*.y*ml")] \
                    if (near / Path(s)).parent.is_dir() else []
                hint = did_you_mean(Path(s).name, siblings) if siblings else ""
                raise ConfigError(f"{self.kind} file '{s}' not found{where}"
                                  + (hint if hint.startswith(" (did you mean") else ""), location)
            return p
        candidate = self.folder / f"{s}.yaml"
        if candidate.exists():
            return candidate
        raise ConfigError(f"unknown {self.kind} '{s}'" + did_you_mean(s, self.names()), location)


# --- overrides: set values in a parsed document before it is validated -----------------
def set_path(data: Any, dotted: str, value: Any, what: str = "override") -> Any:
    """Set ``dotted`` (``"limits.max_sim_time_s"``, ``"objects.0.pose.xyz"``; an integer
    part indexes a list) in nested dicts/lists ``data`` to a deep copy of ``value``, creating
    missing mapping keys; returns ``data``. A path that runs into a scalar or past the end
    of a list is a :class:`ConfigError` naming ``what`` and the path."""
    parts = [p for p in str(dotted).split(".")]
    if not parts or any(p == "" for p in parts):
        raise ConfigError(f"{what} {dotted!r} is not a dotted key path (like 'limits.force_limit_n')")
    node = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        here = ".".join(parts[:i + 1])
        if isinstance(node, list):
            if not part.lstrip("-").isdigit() or not -len(node) <= int(part) < len(node):
                raise ConfigError(f"{what} {dotted!r}: '{here}' needs a list index 0..{len(node) - 1}")
            key: Any = int(part)
        elif isinstance(node, dict):
            key = part
            if not last and key not in node:
                node[key] = {}
        else:
            raise ConfigError(f"{what} {dotted!r}: '{'.'.join(parts[:i]) or '(top)'}' holds "
                              f"{type(node).__name__}, not a mapping or list")
        if last:
            node[key] = copy.deepcopy(value)
        else:
            node = node[key]
    return data


def apply_overrides(doc: YamlDocument, overrides: Mapping[str, Any] | None,
                    what: str = "override") -> YamlDocument:
    """:func:`set_path` every ``{dotted: value}`` of ``overrides`` into ``doc.data`` (in
    place); the document keeps its line marks, so errors in overridden values still point
    at the key they replace."""
    for dotted, value in (overrides or {}).items():
        if not isinstance(doc.data, dict):
            raise ConfigError(f"cannot apply {what} {dotted!r}: the file is not a mapping",
                              doc.location(()))
        try:
            set_path(doc.data, dotted, value, what)
        except ConfigError as exc:
            raise ConfigError(exc.reason, doc.location(())) from None
    return doc
