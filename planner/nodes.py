"""The models of a plan file: node types (:class:`Node` and its subclasses), the body schema
of each composite and decorator, and the loaded files (:class:`PlanFile`,
:class:`SubtreeFile`). The file format is described in :mod:`planner.plan`; loading is in
:mod:`planner.parse`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Iterator, Literal, Mapping

from pydantic import ConfigDict, Field, StrictBool

from explore.config import StrictModel
from explore.errors import Location
from planner.expressions import Expression

__all__ = [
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
    "SubtreeFile",
]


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
