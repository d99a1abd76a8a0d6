"""Plan → py_trees tree over a skill library (:class:`~planner.binding.SkillSource`).

:func:`build_tree` binds every skill leaf through the library first (so a bad skill name or
parameter raises before the first tick), writes the plan's initial blackboard, and returns
a :class:`py_trees.trees.BehaviourTree`. Tick it with ``tree.tick()`` (not
``tree.root.tick_once()``): a pre-tick handler publishes ``ctx.estimate`` on the blackboard
so conditions see it before any skill has finished.

Node mapping: sequence/selector → ``py_trees.composites.Sequence/Selector(memory=...)``;
parallel → ``Parallel(policy=SuccessOnAll(synchronise)|SuccessOnOne())``; retry →
``Retry(num_failures=attempts)``; repeat → ``Repeat(num_success=count)``; inverter →
``Inverter``; force_success → ``FailureIsSuccess``; force_failure → ``SuccessIsFailure``;
timeout → :class:`~planner.behaviours.SimTimeout`; skill → :class:`SkillLeaf`; condition →
:class:`Condition`; set → :class:`SetBlackboard`; behaviour → its registered factory
(:mod:`planner.registry`); include → its subtree. With
``time_limit`` the root is wrapped in a SimTimeout of ``limits.max_sim_time_s``.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

import py_trees

from planner.behaviours import (
    NAMESPACE,
    Condition,
    SetBlackboard,
    SimTimeout,
    SkillLeaf,
    init_blackboard,
)
from planner.binding import SkillSource, bind_skills
from planner.nodes import (
    BehaviourNode,
    ConditionNode,
    ForceFailureNode,
    ForceSuccessNode,
    IncludeNode,
    InverterNode,
    Node,
    ParallelNode,
    PlanFile,
    RepeatNode,
    RetryNode,
    SelectorNode,
    SequenceNode,
    SetNode,
    SkillNode,
    TimeoutNode,
)
from planner.registry import BehaviourContext, get_behaviour
from skills.base import SkillContext

__all__ = ["build_tree", "build_node", "skill_leaves", "halt_tree"]


def build_node(
    node: Node,
    bound: Mapping[SkillNode, dict[str, Any]],
    library: SkillSource,
    ctx_getter: Callable[[], SkillContext],
    clock: Callable[[], float],
    namespace: str = NAMESPACE,
    behaviour_ctx: BehaviourContext | None = None,
) -> py_trees.behaviour.Behaviour:
    """The behaviour (sub)tree of one plan node; ``bound`` from :func:`~planner.plan.bind_skills`.

    ``behaviour_ctx`` is handed to registered behaviours (a fresh one when not given).
    """
    if behaviour_ctx is None:
        behaviour_ctx = BehaviourContext(ctx_getter, clock, namespace)

    def rec(n: Node) -> py_trees.behaviour.Behaviour:
        return build_node(n, bound, library, ctx_getter, clock, namespace, behaviour_ctx)

    name = node.title
    if isinstance(node, SequenceNode):
        return py_trees.composites.Sequence(name, memory=node.memory,
                                            children=[rec(c) for c in node.children])
    if isinstance(node, SelectorNode):
        return py_trees.composites.Selector(name, memory=node.memory,
                                            children=[rec(c) for c in node.children])
    if isinstance(node, ParallelNode):
        policy: py_trees.common.ParallelPolicy.Base = (
            py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=node.synchronise)
            if node.policy == "success_on_all"
            else py_trees.common.ParallelPolicy.SuccessOnOne()
        )
        return py_trees.composites.Parallel(name, policy=policy,
                                            children=[rec(c) for c in node.children])
    if isinstance(node, RetryNode):
        return py_trees.decorators.Retry(name, rec(node.child), num_failures=node.attempts)
    if isinstance(node, RepeatNode):
        return py_trees.decorators.Repeat(name, rec(node.child), num_success=node.count)
    if isinstance(node, TimeoutNode):
        return SimTimeout(name, rec(node.child), node.sim_time_s, clock)
    if isinstance(node, InverterNode):
        return py_trees.decorators.Inverter(name, rec(node.child))
    if isinstance(node, ForceSuccessNode):
        return py_trees.decorators.FailureIsSuccess(name, rec(node.child))
    if isinstance(node, ForceFailureNode):
        return py_trees.decorators.SuccessIsFailure(name, rec(node.child))
    if isinstance(node, IncludeNode):
        return rec(node.child)
    if isinstance(node, SkillNode):
        return SkillLeaf(name, node.skill, bound[node], library, ctx_getter, namespace,
                         params_from=node.params_from)
    if isinstance(node, BehaviourNode):
        behaviour = get_behaviour(node.behaviour).factory(name, node.params, behaviour_ctx)
        if not isinstance(behaviour, py_trees.behaviour.Behaviour):
            raise TypeError(f"behaviour {node.behaviour!r}: the factory returned "
                            f"{type(behaviour).__name__}, not a py_trees Behaviour")
        return behaviour
    if isinstance(node, ConditionNode):
        return Condition(name, node.expression, clock, namespace)
    if isinstance(node, SetNode):
        return SetBlackboard(name, node.assignments, clock, namespace)
    raise TypeError(f"no behaviour for plan node {type(node).__name__}")


def build_tree(
    plan: PlanFile,
    library: SkillSource,
    ctx_getter: Callable[[], SkillContext],
    clock: Callable[[], float],
    *,
    namespace: str = NAMESPACE,
    time_limit: bool = True,
    report: dict[str, Any] | None = None,
) -> py_trees.trees.BehaviourTree:
    """The behaviour tree of ``plan``; every skill is bound (validated) before this returns.

    ``ctx_getter`` is called when a skill starts and before each tick (never at build
    time); ``clock()`` is the simulation time in seconds, e.g. ``ctx.robot.time_s``.
    Building resets the plan's keys on the blackboard to their initial values.
    Registered behaviours write what the run should report into ``report`` (a dict the
    caller keeps; ``explore run`` puts it into ``result.json``).
    """
    bound = bind_skills(plan, library)
    bctx = BehaviourContext(ctx_getter, clock, namespace, report if report is not None else {})
    root = build_node(plan.tree, bound, library, ctx_getter, clock, namespace, bctx)
    if time_limit:
        root = SimTimeout(f"plan {plan.name}: {plan.limits.max_sim_time_s:g} s limit", root,
                          plan.limits.max_sim_time_s, clock)
    init_blackboard({**{k: None for k in plan.variables}, **plan.blackboard}, namespace)
    tree = py_trees.trees.BehaviourTree(root)
    publisher = py_trees.blackboard.Client(name=f"plan {plan.name}", namespace=namespace)
    publisher.register_key(key="estimate", access=py_trees.common.Access.WRITE)

    def publish_estimate(_: py_trees.trees.BehaviourTree) -> None:
        publisher.estimate = ctx_getter().estimate

    tree.add_pre_tick_handler(publish_estimate)
    return tree


def skill_leaves(tree: py_trees.trees.BehaviourTree | py_trees.behaviour.Behaviour) -> list[SkillLeaf]:
    """Every :class:`SkillLeaf` of a built tree, depth first."""
    root = tree.root if isinstance(tree, py_trees.trees.BehaviourTree) else tree
    return [b for b in root.iterate() if isinstance(b, SkillLeaf)]


def halt_tree(tree: py_trees.trees.BehaviourTree) -> None:
    """Abort a run: stop the root (INVALID), which halts every running skill (arm holds).

    ``BehaviourTree.interrupt()`` only ends ``tick_tock``; ``tree.shutdown()`` also halts
    running skills (:meth:`SkillLeaf.shutdown`).
    """
    if tree.root.status != py_trees.common.Status.INVALID:
        tree.root.stop(py_trees.common.Status.INVALID)
