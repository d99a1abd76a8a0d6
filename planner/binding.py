"""Skill binding: what the planner needs of a skill library (:class:`SkillSource`; the concrete
library is :class:`skills.library.SkillLibrary`), the plan's own library (its ``skills:``
files added), and the check of every skill leaf's name and parameters against it
(:func:`bind_skills`). A skill that declares ``force_limit_n`` gets the plan's
``limits.force_limit_n`` unless it sets its own, which may not exceed the plan's.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, TypeVar, runtime_checkable

from explore.config import Problems
from explore.errors import ConfigError, Location, did_you_mean
from planner.nodes import PlanFile, PlanLimits, SkillNode, SubtreeFile

if TYPE_CHECKING:
    from skills.base import SkillRunner

__all__ = ["SkillSource", "plan_library", "bind_skills"]


@runtime_checkable
class SkillSource(Protocol):
    """What the planner needs of a skill library (``skills`` implements it)."""

    def names(self) -> list[str]:
        """Every skill name."""

    def describe(self, name: str) -> dict:
        """``{"name", "kind", "description", "params": {pname: {"type", "unit", "default",
        "min", "max", "description"}}}``."""

    def bind(self, name: str, params: dict, location: Location | None = None) -> dict:
        """Validate ``params`` and fill defaults; a :class:`~explore.errors.ConfigError`
        (unknown skill or parameter with "did you mean", bad type or range) otherwise."""

    def create(self, name: str, bound_params: dict) -> SkillRunner:
        """A fresh runner of ``name`` with parameters from :meth:`bind`."""


_Source = TypeVar("_Source", bound=SkillSource)


def plan_library(plan: PlanFile, library: _Source) -> _Source:
    """``library`` with the plan's own skill files (``skills:``) added, or ``library`` itself."""
    if not plan.skill_files:
        return library
    with_files = getattr(library, "with_files", None)
    if with_files is None:
        raise ConfigError(f"plan '{plan.name}' names skill files, but {type(library).__name__} "
                          "cannot load skill files")
    return with_files(plan.skill_files)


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


def _bind_one(node: SkillNode, library: "SkillSource", limits: PlanLimits | None) -> dict[str, Any]:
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


def bind_skills(plan: PlanFile | SubtreeFile, library: "SkillSource", *,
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
