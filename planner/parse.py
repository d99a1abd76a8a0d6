"""Loading plan and subtree files: the tree parser (one :class:`~planner.nodes.Node` per
mapping, every problem a :class:`~explore.errors.ConfigError` at its line), includes, the
plan's file references, and the shipped plans and sweeps. The file format is described in
:mod:`planner.plan`.
"""
from __future__ import annotations

import copy
import keyword
from pathlib import Path
from typing import Any, Mapping, Sequence

from explore.config import (
    Problems,
    ShippedFiles,
    StrictModel,
    YamlDocument,
    apply_overrides,
    load_yaml,
    parse_model,
    set_path,
)
from explore.errors import ConfigError, Location, did_you_mean
from planner.binding import SkillSource, _bind_one, bind_skills, plan_library
from planner.expressions import BUILTIN_NAMES, CONSTANTS, FUNCTIONS, Expression, parse_expression
from planner.nodes import (
    _BODIES,
    _BODY_FORMS,
    _COMPOSITES,
    _DECORATORS,
    _NODE_CLASSES,
    _SIBLINGS,
    NODE_TYPES,
    BehaviourNode,
    ConditionNode,
    ForceFailureNode,
    ForceSuccessNode,
    IncludeNode,
    InverterNode,
    Node,
    ParallelNode,
    PlanFile,
    PlanLimits,
    RepeatNode,
    RetryNode,
    SelectorNode,
    SequenceNode,
    SetNode,
    SkillNode,
    SubtreeFile,
    TimeoutNode,
    _BadNode,
    _PlanHeader,
    _SubtreeHeader,
)
from planner.registry import behaviour_types

__all__ = [
    "PLANS_DIR",
    "PLANS",
    "SWEEPS_DIR",
    "SWEEPS",
    "load_plan",
    "check_plan",
    "PLAN_REFS",
    "BEHAVIOUR_REFS",
    "load_subtree",
    "plan_names",
]

PLANS_DIR = Path(__file__).resolve().parent / "plans"
#: Shipped plans and subtrees: ``PLANS.resolve("edge_discrete")``.
PLANS = ShippedFiles("plan", PLANS_DIR)
SWEEPS_DIR = Path(__file__).resolve().parent / "sweeps"
#: Shipped sweeps (``kind: sweep``, run by ``explore batch``): ``SWEEPS.resolve("default_seeds")``.
SWEEPS = ShippedFiles("sweep", SWEEPS_DIR)

KeyPath = tuple[Any, ...]


# ------------------------------------------------------------------------- parsing
def _key_of(path: KeyPath) -> str:
    """How a node's place is named in messages: ``children[2]``, ``child``, ``tree``."""
    if not path:
        return "tree"
    if isinstance(path[-1], int) and len(path) >= 2:
        return f"{path[-2]}[{path[-1]}]"
    return str(path[-1])


def _get(data: Any, path: KeyPath) -> Any:
    for p in path:
        data = data[p]
    return data


def _check_variable_name(name: Any, where: Location, what: str) -> str:
    if not isinstance(name, str) or not name.isidentifier() or keyword.iskeyword(name):
        raise ConfigError(f"{what} {name!r} must be a plain identifier (letters, digits, _)", where)
    if name.startswith("_"):
        raise ConfigError(f"{what} {name!r} must not start with '_'", where)
    if name in BUILTIN_NAMES or name in FUNCTIONS or name in CONSTANTS:
        raise ConfigError(f"{what} {name!r} is a built-in name of the expression namespace", where)
    return name


class _TreeParser:
    """Walks one file's tree (and, recursively, its includes) into :class:`Node` objects."""

    def __init__(self, stack: tuple[Path, ...], problems: "Problems | None" = None) -> None:
        self.stack = stack                      # resolved files being parsed, outermost first
        self.problems = problems                # collect per-node errors here (else raise)
        self.expressions: list[Expression] = []  # checked for names once everything is known
        self.set_keys: set[str] = set()
        self.defaults: dict[str, Any] = {}      # blackboard defaults from included subtrees
        self.includes: list[Path] = []
        self.skill_params: dict[str, dict[str, Any]] = {}  # load_plan(skill_params=...)
        self.skills_seen: set[str] = set()
        self.params_from: list[tuple[str, Location]] = []  # checked like expression names

    def sub(self, doc: YamlDocument, path: KeyPath) -> Node:
        """:meth:`node`; when collecting problems, a broken node is recorded and stands as a
        :class:`_BadNode` so its siblings are still checked."""
        if self.problems is None:
            return self.node(doc, path)
        try:
            return self.node(doc, path)
        except ConfigError as err:
            self.problems.add(err)
            return _BadNode(location=doc.location(path, _key_of(path)))

    def node(self, doc: YamlDocument, path: KeyPath) -> Node:
        data = _get(doc.data, path)
        here = doc.location(path, _key_of(path))
        if not isinstance(data, Mapping) or not data:
            got = "an empty mapping" if isinstance(data, Mapping) else type(data).__name__
            hint = f" (write '- skill: {data}')" if isinstance(data, str) and data.isidentifier() else ""
            raise ConfigError(
                f"a tree node must be a mapping with one of: {', '.join(NODE_TYPES)}; "
                f"got {got}{hint}",
                here,
            )
        types = [k for k in data if k in _NODE_CLASSES]
        if not types:
            bad = next(iter(data))
            raise ConfigError(
                f"'{bad}' is not a node type" + did_you_mean(str(bad), NODE_TYPES),
                doc.location(path + (bad,), str(bad)),
            )
        if len(types) > 1:
            raise ConfigError(
                f"a node has exactly one type, got '{types[0]}' and '{types[1]}' "
                "(put them in a sequence or selector)",
                doc.location(path + (types[1],), types[1]),
            )
        kind = types[0]
        for k in data:
            if k == kind or k in _SIBLINGS[kind]:
                continue
            body_model = _BODIES.get(kind)
            hint = ""
            if body_model is not None and k in body_model.model_fields:
                hint = f" (indent it under '{kind}:')"
            else:
                hint = did_you_mean(str(k), (kind,) + _SIBLINGS[kind])
            raise ConfigError(
                f"'{k}' is not a key of a '{kind}' node{hint}", doc.location(path + (k,), str(k))
            )
        label = data.get("name")
        if label is not None and not isinstance(label, str):
            raise ConfigError("a node's name must be a string", doc.location(path + ("name",), "name"))
        loc = doc.location(path + (kind,), kind)
        if kind in _COMPOSITES or kind in _DECORATORS:
            return self._inner(doc, path, kind, loc, label)
        if kind == "skill":
            return self._skill(doc, path, data, loc, label)
        if kind == "condition":
            expr = parse_expression(data[kind], loc, what="condition")
            self.expressions.append(expr)
            return ConditionNode(location=loc, label=label, expression=expr)
        if kind == "set":
            return self._set(doc, path, data[kind], loc, label)
        if kind == "behaviour":
            return self._behaviour(doc, path, data, loc, label)
        return self._include(doc, path, data[kind], loc, label)

    def _inner(self, doc: YamlDocument, path: KeyPath, kind: str, loc: Location,
               label: str | None) -> Node:
        body = _get(doc.data, path + (kind,))
        if not isinstance(body, Mapping):
            raise ConfigError(f"'{kind}' needs a mapping: {kind}: {_BODY_FORMS[kind]}", loc)
        if kind in ("sequence", "selector") and "memory" not in body:
            raise ConfigError(
                "required key is missing: write 'memory: true' (resume at the running child) "
                "or 'memory: false' (re-check earlier children every tick)",
                Location(loc.file, loc.line, loc.column, f"{kind}.memory"),
            )
        if kind in _DECORATORS and "child" not in body:
            nested = [k for k in body if k in _NODE_CLASSES]
            if nested:
                raise ConfigError(
                    f"'{kind}' takes its node under 'child:' "
                    f"({kind}: {{child: {{{nested[0]}: ...}}}})",
                    doc.location(path + (kind, nested[0]), f"{kind}.{nested[0]}"),
                )
        model = parse_model(_BODIES[kind], doc.sub(path), base=(kind,))
        if model.name is not None:  # type: ignore[attr-defined]
            if label is not None:
                raise ConfigError("the node is named twice: keep one 'name:'",
                                  doc.location(path + (kind, "name"), f"{kind}.name"))
            label = model.name  # type: ignore[attr-defined]
        if kind in _COMPOSITES:
            children = tuple(
                self.sub(doc, path + (kind, "children", i)) for i in range(len(body["children"]))
            )
            if kind == "parallel":
                return ParallelNode(location=loc, label=label, policy=model.policy,  # type: ignore[attr-defined]
                                    synchronise=model.synchronise, children=children)  # type: ignore[attr-defined]
            cls = SequenceNode if kind == "sequence" else SelectorNode
            return cls(location=loc, label=label, memory=model.memory, children=children)  # type: ignore[attr-defined]
        child = self.sub(doc, path + (kind, "child"))
        if kind == "retry":
            return RetryNode(location=loc, label=label, child=child, attempts=model.attempts)  # type: ignore[attr-defined]
        if kind == "repeat":
            return RepeatNode(location=loc, label=label, child=child, count=model.count)  # type: ignore[attr-defined]
        if kind == "timeout":
            return TimeoutNode(location=loc, label=label, child=child,
                               sim_time_s=float(model.sim_time_s))  # type: ignore[attr-defined]
        cls2 = {"inverter": InverterNode, "force_success": ForceSuccessNode,
                "force_failure": ForceFailureNode}[kind]
        return cls2(location=loc, label=label, child=child)

    def _skill(self, doc: YamlDocument, path: KeyPath, data: Mapping[str, Any], loc: Location,
               label: str | None) -> SkillNode:
        name = data["skill"]
        if not isinstance(name, str) or not name:
            raise ConfigError("a skill leaf needs a skill name: 'skill: approach'", loc)
        params = data.get("params")
        if params is None:
            params = {}
            params_loc = loc
        elif not isinstance(params, Mapping):
            raise ConfigError(
                f"params must be a mapping of parameter: value, got {type(params).__name__}",
                doc.location(path + ("params",), "params"),
            )
        else:
            params_loc = doc.location(path + ("params",), "params")
        param_locs = {
            str(k): doc.location(path + ("params", k), f"params.{k}") for k in params
        }
        self.skills_seen.add(name)
        if name in self.skill_params:
            params = copy.deepcopy(dict(params))
            for dotted, value in self.skill_params[name].items():
                try:
                    set_path(params, dotted, value, f"skill_params of {name!r}")
                except ConfigError as exc:
                    raise ConfigError(exc.reason, params_loc) from None
                param_locs.setdefault(str(dotted).split(".")[0], params_loc)
        source = data.get("params_from")
        if source is not None or "params_from" in data:
            where = doc.location(path + ("params_from",), "params_from")
            self.params_from.append((_check_variable_name(source, where, "params_from variable"), where))
        return SkillNode(location=loc, label=label, skill=name, params=dict(params),
                         params_location=params_loc, param_locations=param_locs,
                         params_from=source)

    def _behaviour(self, doc: YamlDocument, path: KeyPath, data: Mapping[str, Any],
                   loc: Location, label: str | None) -> BehaviourNode:
        name = data["behaviour"]
        types = behaviour_types()
        if not isinstance(name, str) or not name:
            raise ConfigError("a behaviour leaf needs a name: 'behaviour: recognize'", loc)
        if name not in types:
            known = sorted(types)
            hint = did_you_mean(name, known) if known else " (no behaviour is registered)"
            raise ConfigError(f"unknown behaviour '{name}'" + hint, loc)
        kind = types[name]
        params = data.get("params")
        if params is None:
            empty = YamlDocument({}, doc.file, {(): (loc.line or 1, loc.column or 1)})
            model = parse_model(kind.params, empty, base=())
        elif not isinstance(params, Mapping):
            raise ConfigError(
                f"params must be a mapping of parameter: value, got {type(params).__name__}",
                doc.location(path + ("params",), "params"),
            )
        else:
            model = parse_model(kind.params, doc.sub(path), base=("params",))
        model = _resolve_behaviour_refs(name, model, self.stack[-1].parent)  # the naming file's folder
        self.set_keys |= set(kind.writes)
        return BehaviourNode(location=loc, label=label, behaviour=name, params=model,
                             writes=kind.writes)

    def _set(self, doc: YamlDocument, path: KeyPath, body: Any, loc: Location,
             label: str | None) -> SetNode:
        if not isinstance(body, Mapping) or not body:
            raise ConfigError("'set' needs a mapping of key: expression", loc)
        out: list[tuple[str, Expression]] = []
        for key, value in body.items():
            where = doc.location(path + ("set", key), f"set.{key}")
            _check_variable_name(key, where, "blackboard key")
            if isinstance(value, (bool, int, float)) or value is None:
                text = repr(value)
            elif isinstance(value, str):
                text = value
            else:
                raise ConfigError(
                    f"a 'set' value is an expression or a number/true/false/null, got "
                    f"{type(value).__name__} (put structured values in the plan's 'blackboard:')",
                    where,
                )
            expr = parse_expression(text, where, what="expression")
            self.expressions.append(expr)
            self.set_keys.add(key)
            out.append((key, expr))
        return SetNode(location=loc, label=label, assignments=tuple(out))

    def _include(self, doc: YamlDocument, path: KeyPath, source: Any, loc: Location,
                 label: str | None) -> IncludeNode:
        if not isinstance(source, str) or not source:
            raise ConfigError("'include' names a subtree file: 'include: align_fts'", loc)
        here = self.stack[-1].parent
        target = _resolve_include(source, here, loc)
        resolved = target.resolve()
        if resolved in self.stack:
            chain = [p.name for p in self.stack[self.stack.index(resolved):]] + [resolved.name]
            raise ConfigError("include cycle: " + " -> ".join(chain), loc)
        sub_doc = load_yaml(target)
        header = _header(sub_doc, _SubtreeHeader, "subtree")
        inner = _TreeParser(self.stack + (resolved,), self.problems)
        inner.skill_params, inner.skills_seen = self.skill_params, self.skills_seen
        tree = inner.sub(sub_doc, ("tree",))
        _check_blackboard(sub_doc, header.blackboard)  # type: ignore[attr-defined]
        self.expressions.extend(inner.expressions)
        self.set_keys |= inner.set_keys
        for k, v in {**inner.defaults, **header.blackboard}.items():  # type: ignore[attr-defined]
            self.defaults.setdefault(k, v)
        self.includes.append(target)
        self.includes.extend(inner.includes)
        return IncludeNode(location=loc, label=label, source=source, path=target, child=tree)


def _resolve_include(source: str, here: Path, loc: Location) -> Path:
    looks_like_path = source.endswith((".yaml", ".yml")) or "/" in source or "\\" in source
    if looks_like_path:
        p = Path(source)
        p = p if p.is_absolute() else here / p
        if not p.is_file():
            siblings = sorted(x.name for x in here.glob("*.y*ml"))
            raise ConfigError(f"subtree file '{source}' not found next to the including file"
                              + did_you_mean(Path(source).name, siblings), loc)
        return p
    for folder in (here, PLANS_DIR):
        candidate = folder / f"{source}.yaml"
        if candidate.is_file():
            return candidate
    names = sorted({x.stem for folder in (here, PLANS_DIR) for x in folder.glob("*.yaml")})
    raise ConfigError(f"unknown subtree '{source}'" + did_you_mean(source, names), loc)


def _header(doc: YamlDocument, model: type[StrictModel], kind: str) -> Any:
    data = doc.data
    if isinstance(data, Mapping) and data.get("kind") not in (None, kind):
        other: Any = data.get("kind")
        why = {
            ("plan", "subtree"): "this file is a subtree: include it from a plan ('include: NAME')",
            ("subtree", "plan"): "a plan cannot be included: include a file with 'kind: subtree'",
        }.get((kind, other), f"expected '{kind}', got {other!r}")
        raise ConfigError(why, doc.location(("kind",), "kind"))
    return parse_model(model, doc)


def _check_blackboard(doc: YamlDocument, blackboard: Mapping[str, Any]) -> None:
    for key in blackboard:
        _check_variable_name(key, doc.location(("blackboard", key), f"blackboard.{key}"),
                             "blackboard key")


def _finish(parser: _TreeParser, own: Mapping[str, Any],
            problems: "Problems | None" = None) -> tuple[dict[str, Any], frozenset[str]]:
    initial = {**parser.defaults, **own}
    variables = frozenset(initial) | frozenset(parser.set_keys)
    allowed = set(BUILTIN_NAMES) | variables
    report = problems if problems is not None else Problems()
    for expr in parser.expressions:
        report.attempt(expr.check_names, allowed)
        if problems is None:
            report.raise_any()
    for source, where in parser.params_from:
        if source not in variables:
            report.add(ConfigError(f"params_from names an unknown variable '{source}' (declare it "
                                   "in 'blackboard:' or let a behaviour write it)"
                                   + did_you_mean(source, variables), where))
            if problems is None:
                report.raise_any()
    return initial, variables


def _resolve_file(path_or_name: str | Path) -> Path:
    return PLANS.resolve(path_or_name)


#: The plan's own file references (keys of :attr:`PlanFile.ref_locations`): resolved by the
#: run wiring (``explore.app.run.resolve_plan_files``) next to the plan file first, then as
#: shipped names.
PLAN_REFS: tuple[str, ...] = ("robot", "scene", "sensors.tactile", "sensors.force_torque")

#: Behaviour parameters that name files: ``{behaviour: {param: kind}}`` with kind
#: ``"object"`` (object YAML files: shipped names or paths) or ``"dataset"`` (a dataset
#: folder). A path among them resolves against the plan file's folder when it exists there.
BEHAVIOUR_REFS: dict[str, dict[str, str]] = {
    "recognize": {"models": "object"},
    "bow_recognize": {"dataset": "dataset"},
}


def _looks_like_path(value: str) -> bool:
    return value.endswith((".yaml", ".yml")) or "/" in value or "\\" in value


def _next_to(value: str, folder: Path, *, always: bool = False) -> str:
    """``value`` as an absolute path when it is a relative path that exists under ``folder``
    (for datasets, ``always``: any relative folder name); else unchanged."""
    p = Path(value).expanduser()
    if p.is_absolute() or not (always or _looks_like_path(value)):
        return value
    return str((folder / p).resolve()) if (folder / p).exists() else value


def _resolve_behaviour_refs(name: str, model: Any, folder: Path) -> Any:
    """The behaviour's parameter model with its file parameters (:data:`BEHAVIOUR_REFS`)
    resolved against the plan file's folder."""
    refs = BEHAVIOUR_REFS.get(name)
    if not refs:
        return model
    update: dict[str, Any] = {}
    for key, kind in refs.items():
        value = getattr(model, key, None)
        if isinstance(value, str):
            update[key] = _next_to(value, folder, always=kind == "dataset")
        elif isinstance(value, (list, tuple)):
            update[key] = [(_next_to(v, folder) if isinstance(v, str) else v) for v in value]
    return model.model_copy(update=update) if update else model


def load_plan(path_or_name: str | Path, library: "SkillSource | None" = None, *,
              overrides: Mapping[str, Any] | None = None,
              skill_params: Mapping[str, Mapping[str, Any]] | None = None) -> PlanFile:
    """Load a plan file (a path, or the name of a shipped plan) and check all of it.

    With ``library``, skill names and parameters are bound too (:func:`bind_skills`).
    ``overrides`` (``{"limits.max_sim_time_s": 60, "sensors.tactile": "array16x16",
    "blackboard.z_threshold": 7}``) replace values of the plan's header before it is
    checked (not its ``tree``); ``skill_params`` (``{"approach": {"force_n": 3,
    "start_pose.xyz": [...]}}``, dotted keys reach inside a parameter) set parameters on
    every leaf of that skill, included subtrees too. Both are checked like written values;
    a skill in ``skill_params`` that the plan does not use is an error.

    Every problem is collected (the header, each node, each expression, each skill file
    and leaf binding); the first one is raised — a :class:`~explore.config.ConfigErrors`
    holding all of them when there are several (:func:`check_plan` returns them instead).
    """
    problems = Problems()
    plan = _load_plan(path_or_name, library, overrides, skill_params, problems)
    problems.raise_any()
    assert plan is not None
    return plan


def check_plan(path_or_name: str | Path, library: "SkillSource | None" = None) -> tuple[PlanFile | None, list[ConfigError]]:
    """Every problem of a plan file, in file order, without stopping at the first; and the
    plan as far as it could be read (``None`` when its header is unusable; with problems,
    broken nodes stand as placeholders: never run such a plan)."""
    problems = Problems()
    try:
        plan = _load_plan(path_or_name, library, None, None, problems)
    except ConfigError as err:  # the file itself: missing, not YAML, a bad override
        problems.add(err)
        plan = None
    return plan, list(problems.errors)


def _load_plan(path_or_name: str | Path, library: "SkillSource | None",
               overrides: Mapping[str, Any] | None,
               skill_params: Mapping[str, Mapping[str, Any]] | None,
               problems: Problems) -> PlanFile | None:
    path = _resolve_file(path_or_name)
    doc = load_yaml(path)
    for key in overrides or {}:
        if str(key).split(".")[0] in ("tree", "kind"):
            raise ConfigError(f"override {key!r}: only the plan's header can be overridden "
                              "(set skill parameters with skill_params)", doc.location(()))
    apply_overrides(doc, overrides, "plan override")
    header = problems.attempt(_header, doc, _PlanHeader, "plan")
    if header is None and not (isinstance(doc.data, Mapping) and "tree" in doc.data
                               and doc.data.get("kind") == "plan"):
        return None
    if header is not None:
        problems.attempt(_check_blackboard, doc, header.blackboard)
    parser = _TreeParser((path.resolve(),), problems)
    parser.skill_params = {str(k): dict(v) for k, v in (skill_params or {}).items()}
    tree = parser.sub(doc, ("tree",))
    unused = sorted(set(parser.skill_params) - parser.skills_seen)
    if unused:
        problems.add(ConfigError(f"skill_params for {', '.join(map(repr, unused))}: the plan has no such "
                                 "skill leaf" + did_you_mean(unused[0], sorted(parser.skills_seen)),
                                 doc.location(())))
    if header is None:  # the tree's own checks are done; names need the blackboard
        if library is not None and not (isinstance(doc.data, Mapping) and doc.data.get("skills")):
            for n in tree.walk():  # the leaves' skills and parameters, under the default limits
                if isinstance(n, SkillNode):
                    problems.attempt(_bind_one, n, library, PlanLimits())
        return None
    initial, variables = _finish(parser, header.blackboard, problems)
    plan = PlanFile(
        path=path,
        file=doc.file,
        name=header.name or path.stem,
        description=" ".join(header.description.split()),
        robot=header.robot,
        scene=header.scene,
        sensors=header.sensors,
        seed=header.seed,
        limits=header.limits,
        blackboard=initial,
        tree=tree,
        variables=variables,
        includes=tuple(parser.includes),
        skill_files=_skill_files(doc, path, header.skills, problems),
        ref_locations={k: doc.location(tuple(k.split(".")), k) for k in PLAN_REFS},
    )
    if library is not None:
        lib = problems.attempt(plan_library, plan, library)
        if lib is not None:
            bind_skills(plan, lib, problems=problems)
    return plan


def _skill_files(doc: YamlDocument, plan_path: Path, refs: Sequence[str],
                 problems: Problems | None = None) -> tuple[Path, ...]:
    """The plan's ``skills:`` entries, relative to the plan file; each must exist."""
    out: list[Path] = []
    for i, ref in enumerate(refs):
        p = Path(ref).expanduser()
        p = p if p.is_absolute() else plan_path.parent / p
        err = None
        if not p.exists():
            err = ConfigError(f"skill file or folder {ref!r} not found (looked for {p})",
                              doc.location(("skills", i), key=f"skills[{i}]"))
        elif p.is_dir() and not any(p.glob("*.yaml")):
            err = ConfigError(f"skill folder {ref!r} holds no .yaml files", doc.location(("skills", i), key=f"skills[{i}]"))
        if err is not None:
            if problems is None:
                raise err
            problems.add(err)
            continue
        out.append(p.resolve())
    return tuple(out)


def load_subtree(path_or_name: str | Path) -> SubtreeFile:
    """Load a ``kind: subtree`` file on its own (for ``explore validate``)."""
    path = _resolve_file(path_or_name)
    doc = load_yaml(path)
    header = _header(doc, _SubtreeHeader, "subtree")
    _check_blackboard(doc, header.blackboard)
    problems = Problems()
    parser = _TreeParser((path.resolve(),), problems)
    tree = parser.sub(doc, ("tree",))
    initial, variables = _finish(parser, header.blackboard, problems)
    problems.raise_any()
    return SubtreeFile(path=path, file=doc.file, name=header.name or path.stem,
                       description=" ".join(header.description.split()), blackboard=initial,
                       tree=tree, variables=variables, includes=tuple(parser.includes))


def plan_names() -> list[str]:
    """Names of the shipped ``kind: plan`` files (subtrees left out)."""
    out = []
    for p in PLANS.paths():
        try:
            data = load_yaml(p).data
        except ConfigError:
            continue
        if isinstance(data, Mapping) and data.get("kind") == "plan":
            out.append(p.stem)
    return out
