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

# The implementation lives in planner.nodes (node types, body schemas, file models),
# planner.parse (the parser and loader) and planner.binding (skill binding); this module keeps
# the public names in one place.
from planner.binding import bind_skills, plan_library
from planner.nodes import (
    NODE_TYPES,
    BehaviourNode,
    ConditionNode,
    DecoratorNode,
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
    SensorOverrides,
    SequenceNode,
    SetNode,
    SkillNode,
    SubtreeFile,
    TimeoutNode,
)
from planner.parse import (
    BEHAVIOUR_REFS,
    PLAN_REFS,
    PLANS,
    PLANS_DIR,
    SWEEPS,
    SWEEPS_DIR,
    check_plan,
    load_plan,
    load_subtree,
    plan_names,
)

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
