"""Registered behaviours: plan leaves written in Python, named in plan YAML.

A skill is the way to move the arm; a *registered behaviour* is the way to add planner
logic that is not a skill — feed contacts to a recognizer, choose the next touch, publish
hypotheses. It is a factory registered under a name, with a typed parameter model::

    from explore.config import StrictModel
    from planner.registry import BehaviourContext, register_behaviour

    class CountParams(StrictModel):
        key: str = "n_seen"

    @register_behaviour("count_contacts", params=CountParams, writes=("n_seen",),
                        description="write the number of contacts so far")
    def make_count(name: str, params: CountParams, ctx: BehaviourContext):
        return CountContacts(name, params, ctx)        # a py_trees Behaviour

and used in a plan as a leaf::

    - behaviour: count_contacts
      name: how many?
      params: {key: n_seen}

The plan loader checks the name ("did you mean") and validates ``params`` against the
model with file and line, before the first tick. ``writes`` names the blackboard variables
the behaviour writes: they become plan variables, so conditions may read them (their
initial value is ``None``). The factory runs when the tree is built; it must not touch the
robot then — :attr:`BehaviourContext.skill_ctx` is for ``initialise``/``update``.

Modules that register behaviours are listed in :data:`BEHAVIOUR_MODULES` and imported the
first time the registry is read; a project of your own can also call
:func:`register_behaviour` before loading its plans.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Mapping

import py_trees

from explore.config import StrictModel
from explore.errors import ConfigError, did_you_mean

if TYPE_CHECKING:
    from skills.base import SkillContext

__all__ = [
    "BEHAVIOUR_MODULES",
    "BehaviourContext",
    "BehaviourType",
    "register_behaviour",
    "behaviour_types",
    "get_behaviour",
]

#: Modules imported on first use of the registry; each registers its behaviours.
BEHAVIOUR_MODULES: list[str] = ["planner.bow_behaviours", "planner.recognition"]

Factory = Callable[[str, Any, "BehaviourContext"], py_trees.behaviour.Behaviour]


@dataclass
class BehaviourContext:
    """What a registered behaviour may use at run time.

    ``skill_ctx`` is the run's :class:`~skills.base.SkillContext` (robot, haptic layer,
    shape estimate with every contact so far, RNG); it exists only once the run has
    started, so read it in ``initialise``/``update``, not in the factory. ``namespace``
    is the planner's blackboard namespace (``py_trees`` clients attach to it);
    ``clock()`` is the simulation time in seconds. ``report`` is written into
    ``result.json`` at the end of the run: its ``"recognition"`` entry goes to the
    result's ``recognition`` field, every other key into ``extra``.
    """

    ctx_getter: Callable[[], "SkillContext"]
    clock: Callable[[], float]
    namespace: str
    report: dict[str, Any] = field(default_factory=dict)

    @property
    def skill_ctx(self) -> "SkillContext":
        return self.ctx_getter()


@dataclass(frozen=True)
class BehaviourType:
    """One registered behaviour: its name, parameter model, factory and written keys."""

    name: str
    params: type[StrictModel]
    factory: Factory
    writes: tuple[str, ...] = ()
    description: str = ""

    def describe(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "description": self.description,
            "writes": list(self.writes),
            "params": self.params.model_json_schema().get("properties", {}),
        }


_REGISTRY: dict[str, BehaviourType] = {}
_IMPORTED: set[str] = set()


def register_behaviour(
    name: str,
    *,
    params: type[StrictModel],
    writes: tuple[str, ...] | list[str] = (),
    description: str | None = None,
) -> Callable[[Factory], Factory]:
    """Decorator registering ``factory(name, params, ctx) -> Behaviour`` under ``name``.

    Registering a name twice with a different factory is an error (two modules fighting
    over one plan keyword); re-importing the same module is harmless.
    """
    if not name.isidentifier():
        raise ValueError(f"behaviour name {name!r} must be an identifier")
    if not (isinstance(params, type) and issubclass(params, StrictModel)):
        raise TypeError(f"params of behaviour {name!r} must be a StrictModel subclass")
    for key in writes:
        if not key.isidentifier() or key.startswith("_"):
            raise ValueError(f"behaviour {name!r} writes {key!r}: not a plain identifier")

    def deco(factory: Factory) -> Factory:
        old = _REGISTRY.get(name)
        same = old is not None and (old.factory.__module__, old.factory.__qualname__) == (
            factory.__module__, factory.__qualname__)
        if old is not None and not same:
            raise ValueError(
                f"behaviour {name!r} is already registered by {old.factory.__module__}")
        doc = description if description is not None else (factory.__doc__ or "").strip()
        _REGISTRY[name] = BehaviourType(name, params, factory, tuple(writes),
                                        " ".join(doc.split()))
        return factory

    return deco


def _import_modules() -> None:
    for module in BEHAVIOUR_MODULES:
        if module not in _IMPORTED:
            importlib.import_module(module)
            _IMPORTED.add(module)


def behaviour_types() -> Mapping[str, BehaviourType]:
    """Every registered behaviour, by name (imports :data:`BEHAVIOUR_MODULES` first)."""
    _import_modules()
    return dict(_REGISTRY)


def get_behaviour(name: str) -> BehaviourType:
    """The registered behaviour ``name``; a :class:`ConfigError` with "did you mean" else."""
    types = behaviour_types()
    if name not in types:
        known = sorted(types)
        listing = f" (registered: {', '.join(known)})" if known else " (none is registered)"
        raise ConfigError(f"unknown behaviour {name!r}" + (did_you_mean(name, known) or listing))
    return types[name]
