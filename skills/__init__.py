"""The skill library: YAML skills over registered primitives, the discrete and continuous
engines, and the control loop (see ``skills/base.py`` for the contract with the planner)."""
from skills.base import ShapeEstimate, SkillContext, SkillOutputs, SkillRunner, SkillStatus

__all__ = ["ShapeEstimate", "SkillContext", "SkillOutputs", "SkillRunner", "SkillStatus"]
