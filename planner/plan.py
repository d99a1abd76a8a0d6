"""Plan files (``kind: plan``) and included subtrees (``kind: subtree``): models and loading.

A plan names the robot, the scene and the sensors of a run, its limits, the initial
blackboard, and a behaviour tree. Everything is checked when the file is loaded, before the
first tick; every problem is one :class:`~explore.errors.ConfigError` reading
``file:line: 'key': reason (did you mean 'x'?)``.

Schema::

    kind: plan                    # required
    name: edge_discrete           # optional, default: the file's stem
    description: ...              # optional
    robot: iiwa                   # shipped robot name or path (resolved by the run wiring)
    scene: box_edge_tilted        # shipped scene name or path (required)
    sensors: {tactile: wts0614, force_torque: ftc50_40}   # optional overrides
    # a path (it has a '/' or ends in .yaml) is relative to THIS file's folder first, then
    # to the working directory; a bare name is a shipped file (sim/robots, sim/scenes,
    # sim/sensors). Behaviour file parameters (BEHAVIOUR_REFS: recognize's models,
    # bow_recognize's dataset) resolve against the folder of the file that names them.
    seed: 0                       # >= 0
    limits: {max_sim_time_s: 300, force_limit_n: 20}      # both > 0
    blackboard: {z_threshold: 8.0}   # initial values; names become expression names
    skills: [../skills/tap_twice.yaml]   # optional: your skill files or folders (relative to
                                  # the plan file), added to the built-in library
    tree: NODE

A NODE is a mapping with exactly one node-type key, plus an optional ``name:`` (a label
for displays and logs; composites and decorators may also carry it inside their body):

=================  ===========================================================================
composites         ``sequence: {memory: true|false, children: [NODE, ...]}``
                   ``selector: {memory: true|false, children: [NODE, ...]}``
                   ``parallel: {policy: success_on_all|success_on_one, synchronise: true,
                   children: [...]}`` (``memory`` is required on sequence and selector)
decorators         ``retry: {attempts: N, child: NODE}`` (fail only after N failures)
                   ``repeat: {count: N, child: NODE}`` (succeed after N successes)
                   ``timeout: {sim_time_s: T, child: NODE}`` (simulation time; halts the child)
                   ``inverter: {child: NODE}``, ``force_success: {child: NODE}``,
                   ``force_failure: {child: NODE}``
leaves             ``skill: NAME`` with sibling ``params: {...}`` (bound by the skill library)
                   and optional ``params_from: VARIABLE`` (a blackboard mapping merged over
                   ``params`` each time the leaf starts, e.g. written by ``next_touch``)
                   ``behaviour: NAME`` with sibling ``params: {...}`` (a registered Python
                   behaviour, :mod:`planner.registry`; its ``writes`` become variables)
                   ``condition: "EXPRESSION"`` (SUCCESS if true, else FAILURE)
                   ``set: {key: EXPRESSION-or-number/bool/null, ...}`` (writes the blackboard)
                   ``include: FILE`` (a ``kind: subtree`` file: a path relative to the
                   including file, else a sibling ``FILE.yaml``, else a shipped name)
=================  ===========================================================================

A subtree file::

    kind: subtree
    description: ...
    blackboard: {...}   # defaults for the keys it reads; the plan's own values win
    tree: NODE

Expressions are described in :mod:`planner.expressions`. Skill names and parameters are
checked against a skill library by :func:`bind_skills` (called by ``load_plan(...,
library=...)`` and by :func:`planner.build.build_tree`). A skill that declares
``force_limit_n`` gets the plan's ``limits.force_limit_n`` unless it sets its own, which
may not exceed the plan's.
"""
from __future__ import annotations

import copy
import keyword
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Iterator, Literal, Mapping, Sequence

from pydantic import ConfigDict, Field, StrictBool

from explore.config import (Problems, ShippedFiles, StrictModel, YamlDocument, apply_overrides,
                            load_yaml, parse_model, set_path)
from explore.errors import ConfigError, Location, did_you_mean
from planner.expressions import BUILTIN_NAMES, CONSTANTS, FUNCTIONS, Expression, parse_expression

if TYPE_CHECKING:
    from planner.build import SkillLibrary

__all__ = [
    "PLANS_DIR",
    "PLANS",
    "SWEEPS_DIR",
    "SWEEPS",
    "NODE_TYPES",
    "Node",
    "SequenceNode",
    "SelectorNode",
    "ParallelNode",
    "DecoratorNode",
    "RetryNode",
    "RepeatNode",
    "TimeoutNode",
    "InverterNode",
    "ForceSuccessNode",
    "ForceFailureNode",
    "SkillNode",
    "ConditionNode",
    "SetNode",
    "IncludeNode",
    "BehaviourNode",
    "SensorOverrides",
    "PlanLimits",
    "PlanFile",
    "plan_library",
    "SubtreeFile",
    "load_plan",
    "check_plan",
    "PLAN_REFS",
    "BEHAVIOUR_REFS",
    "load_subtree",
    "plan_names",
    "bind_skills",
]

PLANS_DIR = Path(__file__).resolve().parent / "plans"
#: Shipped plans and subtrees: ``PLANS.resolve("edge_discrete")``.
PLANS = ShippedFiles("plan", PLANS_DIR)
SWEEPS_DIR = Path(__file__).resolve().parent / "sweeps"
#: Shipped sweeps (``kind: sweep``, run by ``explore batch``): ``SWEEPS.resolve("default_seeds")``.
SWEEPS = ShippedFiles("sweep", SWEEPS_DIR)

KeyPath = tuple[Any, ...]


# ------------------------------------------------------------------------------ nodes
@dataclass(frozen=True, eq=False, kw_only=True)
class Node:
    """One node of a plan's tree; ``location`` is where its type key is written."""

    location: Location
    label: str | None = None
    type: ClassVar[str] = "node"

    def subnodes(self) -> tuple["Node", ...]:
        return ()

    @property
    def title(self) -> str:
        """The label, else a short default (the py_trees behaviour gets this name)."""
        return self.label or self.default_title()

    def default_title(self) -> str:
        return self.type

    def walk(self) -> Iterator["Node"]:
        """This node and every node below it, depth first."""
        yield self
        for n in self.subnodes():
            yield from n.walk()


@dataclass(frozen=True, eq=False, kw_only=True)
class SequenceNode(Node):
    memory: bool
    children: tuple[Node, ...]
    type: ClassVar[str] = "sequence"

    def subnodes(self) -> tuple[Node, ...]:
        return self.children


@dataclass(frozen=True, eq=False, kw_only=True)
class SelectorNode(Node):
    memory: bool
    children: tuple[Node, ...]
    type: ClassVar[str] = "selector"

    def subnodes(self) -> tuple[Node, ...]:
        return self.children


@dataclass(frozen=True, eq=False, kw_only=True)
class ParallelNode(Node):
    policy: Literal["success_on_all", "success_on_one"]
    synchronise: bool
    children: tuple[Node, ...]
    type: ClassVar[str] = "parallel"

    def subnodes(self) -> tuple[Node, ...]:
        return self.children


@dataclass(frozen=True, eq=False, kw_only=True)
class DecoratorNode(Node):
    child: Node

    def subnodes(self) -> tuple[Node, ...]:
        return (self.child,)


@dataclass(frozen=True, eq=False, kw_only=True)
class RetryNode(DecoratorNode):
    attempts: int
    type: ClassVar[str] = "retry"

    def default_title(self) -> str:
        return f"retry x{self.attempts}"


@dataclass(frozen=True, eq=False, kw_only=True)
class RepeatNode(DecoratorNode):
    count: int
    type: ClassVar[str] = "repeat"

    def default_title(self) -> str:
        return f"repeat x{self.count}"


@dataclass(frozen=True, eq=False, kw_only=True)
class TimeoutNode(DecoratorNode):
    sim_time_s: float
    type: ClassVar[str] = "timeout"

    def default_title(self) -> str:
        return f"timeout {self.sim_time_s:g} s"


@dataclass(frozen=True, eq=False, kw_only=True)
class InverterNode(DecoratorNode):
    type: ClassVar[str] = "inverter"


@dataclass(frozen=True, eq=False, kw_only=True)
class ForceSuccessNode(DecoratorNode):
    type: ClassVar[str] = "force_success"


@dataclass(frozen=True, eq=False, kw_only=True)
class ForceFailureNode(DecoratorNode):
    type: ClassVar[str] = "force_failure"


@dataclass(frozen=True, eq=False, kw_only=True)
class SkillNode(Node):
    """A skill leaf: the parameters as written (bound later by the skill library)."""

    skill: str
    params: Mapping[str, Any]
    params_location: Location
    param_locations: Mapping[str, Location] = field(default_factory=dict)
    params_from: str | None = None
    type: ClassVar[str] = "skill"

    def default_title(self) -> str:
        return self.skill


@dataclass(frozen=True, eq=False, kw_only=True)
class ConditionNode(Node):
    expression: Expression
    type: ClassVar[str] = "condition"

    def default_title(self) -> str:
        return self.expression.source


@dataclass(frozen=True, eq=False, kw_only=True)
class SetNode(Node):
    assignments: tuple[tuple[str, Expression], ...]
    type: ClassVar[str] = "set"

    def default_title(self) -> str:
        return "set " + ", ".join(f"{k} = {e.source}" for k, e in self.assignments)


@dataclass(frozen=True, eq=False, kw_only=True)
class BehaviourNode(Node):
    """A registered behaviour (:mod:`planner.registry`) with its validated parameters."""

    behaviour: str
    params: Any                      # an instance of the behaviour's parameter model
    writes: tuple[str, ...] = ()
    type: ClassVar[str] = "behaviour"

    def default_title(self) -> str:
        return self.behaviour


@dataclass(frozen=True, eq=False, kw_only=True)
class IncludeNode(Node):
    """An included subtree, kept in the tree for displays; it builds as its ``child``."""

    source: str
    path: Path
    child: Node
    type: ClassVar[str] = "include"

    def subnodes(self) -> tuple[Node, ...]:
        return (self.child,)

    def default_title(self) -> str:
        return f"include {self.source}"


@dataclass(frozen=True, eq=False, kw_only=True)
class _BadNode(Node):
    """Stands for a node that failed its checks while :func:`check_plan` collects problems
    (never in a plan :func:`load_plan` returns)."""

    type: ClassVar[str] = "invalid"


_NODE_CLASSES: dict[str, type[Node]] = {
    c.type: c
    for c in (
        SequenceNode, SelectorNode, ParallelNode, RetryNode, RepeatNode, TimeoutNode,
        InverterNode, ForceSuccessNode, ForceFailureNode, SkillNode, ConditionNode, SetNode,
        IncludeNode, BehaviourNode,
    )
}
#: Every node type a plan may use.
NODE_TYPES: tuple[str, ...] = tuple(_NODE_CLASSES)
_COMPOSITES = ("sequence", "selector", "parallel")
_DECORATORS = ("retry", "repeat", "timeout", "inverter", "force_success", "force_failure")
_SIBLINGS: dict[str, tuple[str, ...]] = {t: ("name",) for t in NODE_TYPES}
_SIBLINGS["skill"] = ("params", "params_from", "name")
_SIBLINGS["behaviour"] = ("params", "name")


# ----------------------------------------------------------------------- body models
class _SequenceBody(StrictModel):
    model_config = ConfigDict(title="sequence")
    name: str | None = None
    memory: StrictBool
    children: list[Any] = Field(min_length=1)


class _SelectorBody(StrictModel):
    model_config = ConfigDict(title="selector")
    name: str | None = None
    memory: StrictBool
    children: list[Any] = Field(min_length=1)


class _ParallelBody(StrictModel):
    model_config = ConfigDict(title="parallel")
    name: str | None = None
    policy: Literal["success_on_all", "success_on_one"]
    synchronise: StrictBool = True
    children: list[Any] = Field(min_length=1)


class _RetryBody(StrictModel):
    model_config = ConfigDict(title="retry")
    name: str | None = None
    attempts: int = Field(ge=1)
    child: Any


class _RepeatBody(StrictModel):
    model_config = ConfigDict(title="repeat")
    name: str | None = None
    count: int = Field(ge=1)
    child: Any


class _TimeoutBody(StrictModel):
    model_config = ConfigDict(title="timeout")
    name: str | None = None
    sim_time_s: float = Field(gt=0)
    child: Any


class _ChildBody(StrictModel):
    name: str | None = None
    child: Any


class _InverterBody(_ChildBody):
    model_config = ConfigDict(title="inverter")


class _ForceSuccessBody(_ChildBody):
    model_config = ConfigDict(title="force_success")


class _ForceFailureBody(_ChildBody):
    model_config = ConfigDict(title="force_failure")


_BODY_FORMS: dict[str, str] = {
    "sequence": "{memory: true|false, children: [...]}",
    "selector": "{memory: true|false, children: [...]}",
    "parallel": "{policy: success_on_all|success_on_one, children: [...]}",
    "retry": "{attempts: N, child: NODE}",
    "repeat": "{count: N, child: NODE}",
    "timeout": "{sim_time_s: T, child: NODE}",
    "inverter": "{child: NODE}",
    "force_success": "{child: NODE}",
    "force_failure": "{child: NODE}",
}

_BODIES: dict[str, type[StrictModel]] = {
    "sequence": _SequenceBody,
    "selector": _SelectorBody,
    "parallel": _ParallelBody,
    "retry": _RetryBody,
    "repeat": _RepeatBody,
    "timeout": _TimeoutBody,
    "inverter": _InverterBody,
    "force_success": _ForceSuccessBody,
    "force_failure": _ForceFailureBody,
}


# --------------------------------------------------------------------- file models
class SensorOverrides(StrictModel):
    """Sensor presets replacing the robot file's (shipped names or paths)."""

    model_config = ConfigDict(title="sensors")
    tactile: str | None = None
    force_torque: str | None = None


class PlanLimits(StrictModel):
    """Run-wide limits: the run stops after ``max_sim_time_s`` (status ``timeout``); skills keep
    below the force."""

    model_config = ConfigDict(title="limits")
    max_sim_time_s: float = Field(300.0, gt=0)
    force_limit_n: float = Field(20.0, gt=0)


class _PlanHeader(StrictModel):
    model_config = ConfigDict(title="plan")
    kind: Literal["plan"]
    name: str | None = None
    description: str = ""
    robot: str = "iiwa"
    scene: str
    sensors: SensorOverrides = SensorOverrides()
    seed: int = Field(0, ge=0)
    limits: PlanLimits = PlanLimits()
    blackboard: dict[str, Any] = Field(default_factory=dict)
    skills: list[str] = Field(default_factory=list)
    tree: Any


class _SubtreeHeader(StrictModel):
    model_config = ConfigDict(title="subtree")
    kind: Literal["subtree"]
    name: str | None = None
    description: str = ""
    blackboard: dict[str, Any] = Field(default_factory=dict)
    tree: Any


@dataclass(frozen=True, eq=False)
class SubtreeFile:
    """A loaded ``kind: subtree`` file."""

    path: Path
    file: str
    name: str
    description: str
    blackboard: Mapping[str, Any]
    tree: Node
    variables: frozenset[str]
    includes: tuple[Path, ...]

    def walk(self) -> Iterator[Node]:
        return self.tree.walk()


@dataclass(frozen=True, eq=False)
class PlanFile:
    """A loaded, validated ``kind: plan`` file.

    ``blackboard`` holds the initial values (the plan's, then the defaults of included
    subtrees); ``variables`` every non-built-in name expressions may use (those keys plus
    every ``set`` key); ``includes`` the subtree files read, in order.
    """

    path: Path
    file: str
    name: str
    description: str
    robot: str
    scene: str
    sensors: SensorOverrides
    seed: int
    limits: PlanLimits
    blackboard: Mapping[str, Any]
    tree: Node
    variables: frozenset[str]
    includes: tuple[Path, ...]
    skill_files: tuple[Path, ...] = ()
    #: where each of :data:`PLAN_REFS` is written (the file's top when it is not)
    ref_locations: Mapping[str, Location] = field(default_factory=dict)

    @property
    def folder(self) -> Path:
        """The plan file's folder: the plan's relative paths start here."""
        return self.path.resolve().parent

    def walk(self) -> Iterator[Node]:
        return self.tree.walk()

    def skill_nodes(self) -> list[SkillNode]:
        return [n for n in self.walk() if isinstance(n, SkillNode)]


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
            _check_variable_name(source, where, "params_from variable")
            self.params_from.append((source, where))
        return SkillNode(location=loc, label=label, skill=name, params=dict(params),
                         params_location=params_loc, param_locations=param_locs,
                         params_from=source)

    def _behaviour(self, doc: YamlDocument, path: KeyPath, data: Mapping[str, Any],
                   loc: Location, label: str | None) -> BehaviourNode:
        from planner.registry import behaviour_types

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
        other = data.get("kind")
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


def load_plan(path_or_name: str | Path, library: "SkillLibrary | None" = None, *,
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


def check_plan(path_or_name: str | Path, library: "SkillLibrary | None" = None) -> tuple[PlanFile | None, list[ConfigError]]:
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


def _load_plan(path_or_name: str | Path, library: "SkillLibrary | None",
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


def plan_library(plan: PlanFile, library: "SkillLibrary") -> "SkillLibrary":
    """``library`` with the plan's own skill files (``skills:``) added, or ``library`` itself."""
    if not plan.skill_files:
        return library
    with_files = getattr(library, "with_files", None)
    if with_files is None:
        raise ConfigError(f"plan '{plan.name}' names skill files, but {type(library).__name__} "
                          "cannot load skill files")
    return with_files(plan.skill_files)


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


# -------------------------------------------------------------------------- binding
def _relocate(err: ConfigError, node: SkillNode) -> ConfigError:
    """Point a library's error at the offending parameter's own line when we know it."""
    key = err.location.key or ""
    last = key.replace("]", "").split(".")[-1].split("[")[0] if key else ""
    if last in node.param_locations:
        return ConfigError(err.reason, node.param_locations[last])
    if err.location.file is None or err.location.line is None:
        return ConfigError(err.reason, Location(node.params_location.file, node.params_location.line,
                                                node.params_location.column, key or "params"))
    return err


def _bind_one(node: SkillNode, library: "SkillLibrary", limits: PlanLimits | None) -> dict[str, Any]:
    names = list(library.names())
    if node.skill not in names:
        raise ConfigError(f"unknown skill '{node.skill}'" + did_you_mean(node.skill, names),
                          node.location)
    params = dict(node.params)
    declared = library.describe(node.skill).get("params", {})
    if limits is not None and "force_limit_n" in declared:
        given = params.get("force_limit_n")
        if given is None:
            params["force_limit_n"] = limits.force_limit_n
        elif isinstance(given, (int, float)) and not isinstance(given, bool) \
                and given > limits.force_limit_n:
            raise ConfigError(
                f"force_limit_n {given:g} N exceeds the plan's limits.force_limit_n "
                f"{limits.force_limit_n:g} N",
                node.param_locations.get("force_limit_n", node.params_location),
            )
    if node.params_from is not None:
        # the rest arrives at run time: check the names now, the values when the leaf starts
        for key in node.params:
            if key not in declared:
                raise ConfigError(f"'{key}' is not a parameter of '{node.skill}'"
                                  + did_you_mean(str(key), declared),
                                  node.param_locations.get(str(key), node.params_location))
        return params
    try:
        return dict(library.bind(node.skill, params, node.params_location))
    except ConfigError as err:
        raise _relocate(err, node) from None


def bind_skills(plan: PlanFile | SubtreeFile, library: "SkillLibrary", *,
                problems: Problems | None = None) -> dict[SkillNode, dict[str, Any]]:
    """Bound parameters of every skill leaf; the first bad name or parameter raises (with
    ``problems``, every bad leaf is recorded there and left out)."""
    limits = plan.limits if isinstance(plan, PlanFile) else None
    out: dict[SkillNode, dict[str, Any]] = {}
    for n in plan.walk():
        if isinstance(n, SkillNode):
            if problems is None:
                out[n] = _bind_one(n, library, limits)
            else:
                bound = problems.attempt(_bind_one, n, library, limits)
                if bound is not None:
                    out[n] = bound
    return out
