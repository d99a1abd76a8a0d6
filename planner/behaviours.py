"""py_trees behaviours of the exploration planner.

- :class:`SkillLeaf` runs one skill execution per activation, one non-blocking
  ``runner.tick`` per tree tick, and after the skill ends merges its outputs into the run's
  :class:`~skills.base.ShapeEstimate` and publishes the alignment scores and ``last_skill``:
  this is where "the planner evaluates the alignment after each skill" (sec. 2.1).
- :class:`SimTimeout` fails its child after a span of *simulation* time (py_trees'
  ``Timeout`` counts wall-clock time, useless faster than real time).
- :class:`Condition` and :class:`SetBlackboard` evaluate :mod:`planner.expressions`.

Blackboard keys live under one namespace (:data:`NAMESPACE`, ``/explore``): ``estimate``
(the ShapeEstimate), ``scores`` (dict of the four scores), ``last_skill`` (dict), and every
plan variable. :func:`reset_blackboard` removes them (tests call it between cases).
"""
from __future__ import annotations

import logging
from typing import Any, Callable, Iterable, Mapping, Sequence

import py_trees
from py_trees.common import Access, Status

from explore.errors import ConfigError, IKError, SensorError
from planner.expressions import (
    BUILTIN_NAMES,
    Expression,
    ExpressionError,
    Record,
    default_last_skill,
    default_scores,
    make_namespace,
    wrap_value,
)
from skills.base import SkillContext, SkillOutputs, SkillRunner, SkillStatus

__all__ = [
    "NAMESPACE",
    "SkillLeaf",
    "SimTimeout",
    "Condition",
    "SetBlackboard",
    "merge_outputs",
    "init_blackboard",
    "reset_blackboard",
    "read_blackboard",
]

log = logging.getLogger(__name__)

#: Where the planner's keys live on the py_trees blackboard.
NAMESPACE = "/explore"
_BUILTIN_KEYS = ("estimate", "scores", "last_skill")

_STATUS = {
    SkillStatus.RUNNING: Status.RUNNING,
    SkillStatus.SUCCESS: Status.SUCCESS,
    SkillStatus.FAILURE: Status.FAILURE,
}

#: Errors a skill may raise that mean "this skill failed here", not "the program is broken":
#: the leaf halts the skill and fails, so a selector can choose another skill.
SKILL_FAILURES: tuple[type[BaseException], ...] = (IKError, SensorError)


# ---------------------------------------------------------------------- blackboard
def _absolute(namespace: str, key: str) -> str:
    return py_trees.blackboard.Blackboard.absolute_name(namespace, key)


def init_blackboard(variables: Mapping[str, Any], namespace: str = NAMESPACE) -> None:
    """Write the built-in keys (nothing found yet) and the plan's initial variables."""
    bb = py_trees.blackboard.Blackboard
    bb.set(_absolute(namespace, "estimate"), None)
    bb.set(_absolute(namespace, "scores"), default_scores())
    bb.set(_absolute(namespace, "last_skill"), default_last_skill())
    for key, value in variables.items():
        bb.set(_absolute(namespace, key), value)


def reset_blackboard(namespace: str = NAMESPACE) -> None:
    """Remove every key under ``namespace`` (values and key metadata)."""
    bb = py_trees.blackboard.Blackboard
    prefix = namespace.rstrip("/") + "/"
    for key in [k for k in bb.storage if k.startswith(prefix)]:
        del bb.storage[key]
    for key in [k for k in bb.metadata if k.startswith(prefix)]:
        del bb.metadata[key]


def read_blackboard(namespace: str = NAMESPACE) -> dict[str, Any]:
    """Plain copy of every key under ``namespace`` (relative names), e.g. for a result file."""
    bb = py_trees.blackboard.Blackboard
    prefix = namespace.rstrip("/") + "/"
    return {k[len(prefix):]: v for k, v in bb.storage.items() if k.startswith(prefix)}


def _get(client: py_trees.blackboard.Client, key: str, default: Any = None) -> Any:
    try:
        return client.get(key)
    except KeyError:
        return default


def _namespace(client: py_trees.blackboard.Client, clock: Callable[[], float],
               variables: Iterable[str]) -> dict[str, Any]:
    return make_namespace(
        _get(client, "estimate"),
        _get(client, "scores"),
        _get(client, "last_skill"),
        clock(),
        {k: _get(client, k) for k in variables},
    )


def _plain(value: Any) -> Any:
    if isinstance(value, Record):
        return {k: _plain(value[k]) for k in value}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


# -------------------------------------------------------------------------- outputs
def merge_outputs(estimate: Any, outputs: SkillOutputs, source: str) -> int:
    """Add a skill's contacts, edges, corners and values to ``estimate``; returns new contacts.

    A contact the estimate already holds (the same object) is not added twice, so a skill
    that also publishes into ``ctx.estimate`` itself does not double its contacts.
    """
    known = {id(c) for c in estimate.contacts}
    added = 0
    for c in outputs.contacts:
        if id(c) not in known:
            estimate.contacts.append(c)
            known.add(id(c))
            added += 1
    known_edges = {id(e) for e in estimate.edges}
    for e in outputs.edges:
        if id(e) not in known_edges:
            edge = dict(e)
            edge.setdefault("source", source)
            estimate.edges.append(edge)
    for corner in outputs.corners:
        point = [float(x) for x in corner]
        if point not in estimate.corners:
            estimate.corners.append(point)
    estimate.values.update(outputs.values)
    return added


# ----------------------------------------------------------------------- behaviours
class SkillLeaf(py_trees.behaviour.Behaviour):
    """Runs a skill from the library: a fresh runner per activation, one tick per tree tick.

    ``initialise`` creates the runner (``library.create``) and starts it; ``update`` ticks
    it once; ``terminate`` halts it when the leaf is pre-empted while running, and after
    every end (success, failure, halt) publishes the outputs exactly once: contacts,
    edges, corners and values into ``ctx.estimate``; ``scores`` from the outputs'
    alignment tracker (left as they were without one); ``last_skill``. An
    :data:`SKILL_FAILURES` error raised by the skill halts it and fails the leaf.

    With ``params_from``, the blackboard variable of that name (a mapping, or ``None`` for
    "nothing to add") is merged over the leaf's own parameters each time the leaf starts
    and bound again by the library; a value the skill rejects fails the leaf with the
    library's reason (the skill never starts), as does a ``force_limit_n`` above the
    leaf's own bound limit (the plan's).
    """

    def __init__(
        self,
        name: str,
        skill: str,
        params: Mapping[str, Any],
        library: Any,
        ctx_getter: Callable[[], SkillContext],
        namespace: str = NAMESPACE,
        params_from: str | None = None,
    ) -> None:
        super().__init__(name=name)
        self.skill = skill
        self.params_from = params_from
        self.params = dict(params)
        self.library = library
        self.ctx_getter = ctx_getter
        self.namespace = namespace
        self.runner: SkillRunner | None = None   # the latest execution, kept for inspection
        self.executions = 0
        #: how each ended execution ended, in order: the ``last_skill`` record it published
        self.outcomes: list[dict[str, Any]] = []
        self._ctx: SkillContext | None = None
        self._active = False
        self._error: str | None = None
        self.blackboard = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in _BUILTIN_KEYS:
            self.blackboard.register_key(key=key, access=Access.WRITE)
        if params_from is not None:
            self.blackboard.register_key(key=params_from, access=Access.READ)

    def _activation_params(self) -> dict[str, Any]:
        """The parameters of this activation: the leaf's, with ``params_from`` merged over."""
        if self.params_from is None:
            return dict(self.params)
        extra = _get(self.blackboard, self.params_from)
        if extra is None:
            return dict(self.params)
        if isinstance(extra, Record):
            extra = _plain(extra)
        if not isinstance(extra, Mapping):
            raise ConfigError(f"params_from '{self.params_from}' holds a "
                              f"{type(extra).__name__}, expected a mapping of parameters")
        merged = {**self.params, **dict(extra)}
        limit = self.params.get("force_limit_n")
        given = merged.get("force_limit_n")
        if limit is not None and isinstance(given, (int, float)) and given > limit:
            raise ConfigError(f"force_limit_n {given:g} N from '{self.params_from}' exceeds "
                              f"the leaf's limit {limit:g} N")
        return dict(self.library.bind(self.skill, merged))

    def initialise(self) -> None:
        self._ctx = self.ctx_getter()
        self._error = None
        try:
            params = self._activation_params()
        except ConfigError as exc:
            # the leaf fails with the reason; a runner on the static parameters keeps the
            # publish path uniform (it is never started)
            self._error = f"bad parameters: {exc}"
            params = dict(self.params)
        self.runner = self.library.create(self.skill, params)
        self.executions += 1
        self._active = True
        self.feedback_message = "started"
        if self._error is not None:
            return
        try:
            self.runner.start(self._ctx)
        except SKILL_FAILURES as exc:
            self._error = f"{type(exc).__name__}: {exc}"

    def update(self) -> Status:
        assert self.runner is not None and self._ctx is not None  # initialise() ran
        if self._error is None:
            try:
                status = SkillStatus(self.runner.tick(self._ctx))
            except SKILL_FAILURES as exc:
                self._error = f"{type(exc).__name__}: {exc}"
            else:
                self.feedback_message = status.value.lower()
                return _STATUS[status]
        self.feedback_message = self._error
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        # py_trees may call terminate(INVALID) after terminate(SUCCESS|FAILURE) when a parent
        # resets this leaf: only the first call after an activation does anything.
        if not self._active:
            return
        self._active = False
        assert self.runner is not None and self._ctx is not None
        if new_status == Status.INVALID:
            self.runner.halt(self._ctx)
            self._publish("HALTED")
        else:
            if self._error is not None:
                self.runner.halt(self._ctx)
                outputs = self.runner.outputs
                if isinstance(outputs, SkillOutputs):  # the halt's transition says why
                    outputs.set_failure(self._error)
            self._publish(new_status.value)

    def shutdown(self) -> None:
        """``tree.shutdown()``: halt a skill that is still running."""
        if self._active:
            self.stop(Status.INVALID)

    def _publish(self, status: str) -> None:
        assert self.runner is not None and self._ctx is not None
        outputs = self.runner.outputs
        estimate = self._ctx.estimate
        added = merge_outputs(estimate, outputs, self.skill)
        if outputs.tracker is not None:
            scores = {**default_scores(), **dict(outputs.tracker.scores(self._ctx.robot.tool_pose()))}
            estimate.scores = dict(scores)
            self.blackboard.scores = scores
        failure = None
        if status == "FAILURE":
            failure = self._error or outputs.failure or "failed"
        elif status == "HALTED":
            failure = outputs.failure or "halted by the planner"
        record = {
            "name": self.skill,
            "label": self.name,
            "status": status,
            "failure": failure,
            "n_contacts": added,
        }
        self.outcomes.append(dict(record))
        self.blackboard.last_skill = record
        self.blackboard.estimate = estimate
        log.info("skill %s (%s) %s: +%d contacts%s", self.skill, self.name, status, added,
                 f", {failure}" if failure else "")


class SimTimeout(py_trees.decorators.Decorator):
    """Fail (and halt the child) once ``duration_s`` of simulation time has passed.

    The span starts at the first tick of an activation (``initialise``); the check runs
    after the child's tick: elapsed ``clock() - start >= duration_s`` with the child still
    RUNNING stops the child (INVALID) and returns FAILURE. A finished child's status
    passes through.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration_s: float,
                 clock: Callable[[], float]) -> None:
        super().__init__(name=name, child=child)
        if not duration_s > 0:
            raise ValueError(f"duration_s must be positive, got {duration_s}")
        self.duration_s = float(duration_s)
        self.clock = clock
        self.start_s = 0.0

    def initialise(self) -> None:
        self.start_s = float(self.clock())
        self.feedback_message = ""

    def update(self) -> Status:
        elapsed = float(self.clock()) - self.start_s
        if self.decorated.status == Status.RUNNING and elapsed >= self.duration_s:
            self.feedback_message = (
                f"timed out: {elapsed:.3f} s of simulation time >= {self.duration_s:g} s"
            )
            log.info("%s %s", self.name, self.feedback_message)
            self.decorated.stop(Status.INVALID)
            return Status.FAILURE
        if self.decorated.status == Status.RUNNING:
            self.feedback_message = f"{self.duration_s - elapsed:.3f} s left"
        else:
            self.feedback_message = "child finished in time"
        return self.decorated.status


class Condition(py_trees.behaviour.Behaviour):
    """SUCCESS when the expression is true over the namespace, else FAILURE (never RUNNING).

    An expression that raises at tick time (``None >= 8``) fails the condition and logs a
    warning with the reason in ``feedback_message``.
    """

    def __init__(self, name: str, expression: Expression, clock: Callable[[], float],
                 namespace: str = NAMESPACE) -> None:
        super().__init__(name=name)
        self.expression = expression
        self.clock = clock
        self.variables = sorted(expression.names - set(BUILTIN_NAMES))
        self.blackboard = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in (*_BUILTIN_KEYS, *self.variables):
            self.blackboard.register_key(key=key, access=Access.READ)
        self.value: Any = None

    def update(self) -> Status:
        ns = _namespace(self.blackboard, self.clock, self.variables)
        try:
            self.value = self.expression.evaluate(ns)
        except ExpressionError as exc:
            self.feedback_message = f"error: {exc}"
            log.warning("condition %s failed to evaluate: %s", self.expression.source, exc)
            return Status.FAILURE
        self.feedback_message = f"{_plain(self.value)!r}"
        return Status.SUCCESS if self.value else Status.FAILURE


class SetBlackboard(py_trees.behaviour.Behaviour):
    """Evaluate ``key: expression`` pairs in order and write them; SUCCESS, or FAILURE if one raises.

    Later expressions see the values written by earlier ones.
    """

    def __init__(self, name: str, assignments: Sequence[tuple[str, Expression]],
                 clock: Callable[[], float], namespace: str = NAMESPACE) -> None:
        super().__init__(name=name)
        self.assignments = tuple(assignments)
        self.clock = clock
        reads = {n for _, e in self.assignments for n in e.names} - set(BUILTIN_NAMES)
        self.keys = [k for k, _ in self.assignments]
        self.variables = sorted(reads | set(self.keys))
        self.blackboard = self.attach_blackboard_client(name=name, namespace=namespace)
        for key in self.keys:
            self.blackboard.register_key(key=key, access=Access.WRITE)
        for key in (*_BUILTIN_KEYS, *self.variables):
            if not self.blackboard.is_registered(key):
                self.blackboard.register_key(key=key, access=Access.READ)

    def update(self) -> Status:
        ns = _namespace(self.blackboard, self.clock, self.variables)
        for key, expr in self.assignments:
            try:
                value = _plain(expr.evaluate(ns))
            except ExpressionError as exc:
                self.feedback_message = f"error in {key}: {exc}"
                log.warning("set %s failed to evaluate: %s", key, exc)
                return Status.FAILURE
            self.blackboard.set(key, value, overwrite=True)
            ns[key] = wrap_value(value)
        self.feedback_message = ", ".join(f"{k}={_plain(ns[k])!r}" for k in self.keys)
        return Status.SUCCESS
