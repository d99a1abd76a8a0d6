"""Behaviour-tree exploration planner: plan YAML → py_trees tree over the skill library.

The planner runs a sequence of skills, evaluates the alignment towards the object after
each one and chooses another skill when needed (sec. 2.1 of the paper). Plans are YAML
files (:mod:`planner.plan`); conditions are safe expressions (:mod:`planner.expressions`);
skills come from a skill library (:class:`~planner.binding.SkillSource`). Nothing here
imports PyBullet or ``sim``.

    plan = load_plan("combined_25deg", library)
    tree = build_tree(plan, library, ctx_getter=lambda: ctx, clock=ctx.robot.time_s)
    while tree.root.status in (Status.INVALID, Status.RUNNING):   # one tick per control tick
        haptic.update(); tree.tick(); controller.update(); robot.step()
"""
from __future__ import annotations

from planner.behaviours import (
    NAMESPACE,
    Condition,
    SetBlackboard,
    SimTimeout,
    SkillLeaf,
    read_blackboard,
    reset_blackboard,
)
from planner.binding import SkillSource
from planner.build import build_tree, halt_tree, skill_leaves
from planner.display import render_dot, render_status, render_unicode
from planner.expressions import BUILTIN_NAMES, Expression, parse_expression
from planner.plan import (
    NODE_TYPES,
    PLANS,
    PLANS_DIR,
    PlanFile,
    SubtreeFile,
    bind_skills,
    load_plan,
    load_subtree,
    plan_library,
    plan_names,
)

__all__ = [
    "NAMESPACE",
    "BUILTIN_NAMES",
    "NODE_TYPES",
    "PLANS",
    "PLANS_DIR",
    "PlanFile",
    "SubtreeFile",
    "SkillSource",
    "Expression",
    "SkillLeaf",
    "SimTimeout",
    "Condition",
    "SetBlackboard",
    "load_plan",
    "load_subtree",
    "plan_names",
    "bind_skills",
    "plan_library",
    "build_tree",
    "skill_leaves",
    "halt_tree",
    "parse_expression",
    "render_unicode",
    "render_dot",
    "render_status",
    "reset_blackboard",
    "read_blackboard",
]
