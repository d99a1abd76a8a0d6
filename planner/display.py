"""Text pictures of a plan: a unicode tree for the terminal, Graphviz dot source, and the
same as plain JSON data (:func:`plan_dict`, ``explore plan show --json``).

They draw the plan as written (node types, labels, skill names and the parameters given
in the file, included subtrees with their file), not a built tree, so they need no skill
library and no simulator. Symbols follow py_trees: ``{-}``/``[-]`` sequence with/without
memory, ``{o}``/``[o]`` selector, ``/_/`` parallel, ``-^-`` decorator, ``-->`` skill,
``-?-`` condition, ``-=-`` set, ``-+-`` include. :func:`render_status` shows a *built*
tree with the status of every behaviour (for the run's text log).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

import py_trees

from planner.plan import (
    BehaviourNode,
    ConditionNode,
    DecoratorNode,
    IncludeNode,
    Node,
    ParallelNode,
    PlanFile,
    RepeatNode,
    RetryNode,
    SelectorNode,
    SequenceNode,
    SetNode,
    SkillNode,
    SubtreeFile,
    TimeoutNode,
    load_plan,
)

__all__ = ["render_unicode", "render_dot", "render_status", "describe_node", "plan_dict", "node_dict"]


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_fmt(v)}" for k, v in value.items()) + "}"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def _symbol(node: Node) -> str:
    if isinstance(node, SequenceNode):
        return "{-}" if node.memory else "[-]"
    if isinstance(node, SelectorNode):
        return "{o}" if node.memory else "[o]"
    if isinstance(node, ParallelNode):
        return "/_/"
    if isinstance(node, DecoratorNode):
        return "-^-"
    if isinstance(node, SkillNode):
        return "-->"
    if isinstance(node, ConditionNode):
        return "-?-"
    if isinstance(node, SetNode):
        return "-=-"
    if isinstance(node, IncludeNode):
        return "-+-"
    if isinstance(node, BehaviourNode):
        return "-*-"
    return "???"


def describe_node(node: Node) -> str:
    """One line: type, label and the key settings (a skill's given parameters)."""
    label = f" \"{node.label}\"" if node.label else ""
    if isinstance(node, (SequenceNode, SelectorNode)):
        return f"{node.type}{label} (memory: {_fmt(node.memory)})"
    if isinstance(node, ParallelNode):
        sync = ", synchronise" if node.policy == "success_on_all" and node.synchronise else ""
        return f"parallel{label} ({node.policy}{sync})"
    if isinstance(node, DecoratorNode):
        return node.default_title() + label
    if isinstance(node, SkillNode):
        params = " ".join(f"{k}={_fmt(v)}" for k, v in node.params.items())
        source = f"  (params from {node.params_from})" if node.params_from else ""
        return f"skill {node.skill}{label}" + (f"  {params}" if params else "") + source
    if isinstance(node, BehaviourNode):
        given = node.params.model_dump(exclude_unset=True)
        params = " ".join(f"{k}={_fmt(v)}" for k, v in given.items())
        return f"behaviour {node.behaviour}{label}" + (f"  {params}" if params else "")
    if isinstance(node, ConditionNode):
        return f"condition{label}: {node.expression.source}"
    if isinstance(node, SetNode):
        return "set" + label + ": " + ", ".join(f"{k} = {e.source}" for k, e in node.assignments)
    if isinstance(node, IncludeNode):
        return f"include {node.source}{label} ({node.path.name})"
    return node.title


def _header(plan: PlanFile | SubtreeFile) -> list[str]:
    if isinstance(plan, PlanFile):
        sensors = ", ".join(f"{k}: {v}" for k, v in plan.sensors.model_dump().items() if v)
        lines = [
            f"plan {plan.name} ({plan.file})",
            f"  robot {plan.robot}, scene {plan.scene}, seed {plan.seed}"
            + (f", sensors {{{sensors}}}" if sensors else ""),
            f"  limits: {plan.limits.max_sim_time_s:g} s simulation time, "
            f"{plan.limits.force_limit_n:g} N",
        ]
    else:
        lines = [f"subtree {plan.name} ({plan.file})"]
    if plan.blackboard:
        lines.append("  blackboard: " + ", ".join(f"{k} = {_fmt(v)}" for k, v in plan.blackboard.items()))
    return lines


def _as_plan(plan: PlanFile | SubtreeFile | str | Path) -> PlanFile | SubtreeFile:
    return plan if isinstance(plan, (PlanFile, SubtreeFile)) else load_plan(plan)


def render_unicode(plan: PlanFile | SubtreeFile | str | Path) -> str:
    """The plan as an indented unicode tree (header lines, then one line per node)."""
    plan = _as_plan(plan)
    lines = _header(plan)

    def rec(node: Node, prefix: str, last: bool, root: bool) -> None:
        joint = "" if root else ("└── " if last else "├── ")
        lines.append(f"{prefix}{joint}{_symbol(node)} {describe_node(node)}")
        kids = node.subnodes()
        deeper = prefix if root else prefix + ("    " if last else "│   ")
        for i, kid in enumerate(kids):
            rec(kid, deeper, i == len(kids) - 1, False)

    rec(plan.tree, "", True, True)
    return "\n".join(lines) + "\n"


_DOT_STYLE = {
    "sequence": ("box", "orange"),
    "selector": ("octagon", "cyan"),
    "parallel": ("parallelogram", "gold"),
    "decorator": ("ellipse", "ghostwhite"),
    "skill": ("ellipse", "gray"),
    "condition": ("diamond", "lightblue"),
    "set": ("note", "lightyellow"),
    "include": ("folder", "palegreen"),
}


def _dot_quote(text: str) -> str:
    return json.dumps(text)  # a JSON string is a valid dot double-quoted string


def render_dot(plan: PlanFile | SubtreeFile | str | Path) -> str:
    """Graphviz dot source of the plan (``dot -Tsvg`` renders it)."""
    plan = _as_plan(plan)
    out = [
        f"digraph {_dot_quote(plan.name)} {{",
        "  graph [fontname=\"helvetica\", rankdir=TB, labelloc=t, label="
        + _dot_quote(_header(plan)[0]) + "];",
        "  node [fontname=\"helvetica\", fontsize=11, style=filled];",
        "  edge [arrowhead=none];",
    ]
    counter = iter(range(10**9))

    def rec(node: Node) -> str:
        ident = f"n{next(counter)}"
        style = "decorator" if isinstance(node, DecoratorNode) else node.type
        shape, colour = _DOT_STYLE.get(style, ("ellipse", "white"))
        label = _dot_label(node)
        out.append(f"  {ident} [label={_dot_quote(label)}, shape={shape}, fillcolor={colour}];")
        for kid in node.subnodes():
            out.append(f"  {ident} -> {rec(kid)};")
        return ident

    rec(plan.tree)
    out.append("}")
    return "\n".join(out) + "\n"


def _dot_label(node: Node) -> str:
    if isinstance(node, SkillNode):
        lines: Iterable[str] = [node.label or node.skill] + ([f"({node.skill})"] if node.label else [])
        lines = list(lines) + [f"{k}={_fmt(v)}" for k, v in node.params.items()]
        return "\n".join(lines)
    return describe_node(node)


def node_dict(node: Node) -> dict[str, Any]:
    """A node as plain data: ``type``, ``label``, ``at`` (``file:line`` of its type key),
    its settings as written (a skill's given parameters, a condition's expression, ...) and
    ``children`` (its sub-nodes, in order)."""
    d: dict[str, Any] = {"type": node.type, "label": node.label, "at": str(node.location) or None}
    if isinstance(node, (SequenceNode, SelectorNode)):
        d["memory"] = node.memory
    elif isinstance(node, ParallelNode):
        d.update(policy=node.policy, synchronise=node.synchronise)
    elif isinstance(node, RetryNode):
        d["attempts"] = node.attempts
    elif isinstance(node, RepeatNode):
        d["count"] = node.count
    elif isinstance(node, TimeoutNode):
        d["sim_time_s"] = node.sim_time_s
    elif isinstance(node, SkillNode):
        d.update(skill=node.skill, params=dict(node.params), params_from=node.params_from)
    elif isinstance(node, BehaviourNode):
        d.update(behaviour=node.behaviour, params=node.params.model_dump(mode="json", exclude_unset=True))
    elif isinstance(node, ConditionNode):
        d["expression"] = node.expression.source
    elif isinstance(node, SetNode):
        d["set"] = {k: e.source for k, e in node.assignments}
    elif isinstance(node, IncludeNode):
        d.update(source=node.source, file=str(node.path))
    kids = node.subnodes()
    if kids:
        d["children"] = [node_dict(k) for k in kids]
    return d


def plan_dict(plan: PlanFile | SubtreeFile | str | Path) -> dict[str, Any]:
    """The plan as plain data: its header (name, file, robot, scene, seed, sensors, limits,
    blackboard; a subtree: name, file, blackboard) and ``tree`` (:func:`node_dict`)."""
    plan = _as_plan(plan)
    d: dict[str, Any] = {"kind": "plan" if isinstance(plan, PlanFile) else "subtree", "name": plan.name,
                         "file": plan.file, "description": plan.description}
    if isinstance(plan, PlanFile):
        d.update(robot=plan.robot, scene=plan.scene, seed=plan.seed,
                 sensors=plan.sensors.model_dump(mode="json"), limits=plan.limits.model_dump(mode="json"))
    d["blackboard"] = dict(plan.blackboard)
    d["tree"] = node_dict(plan.tree)
    return d


def render_status(tree: py_trees.trees.BehaviourTree | py_trees.behaviour.Behaviour) -> str:
    """A built tree with every behaviour's status (py_trees' unicode tree)."""
    root = tree.root if isinstance(tree, py_trees.trees.BehaviourTree) else tree
    return py_trees.display.unicode_tree(root, show_status=True)
