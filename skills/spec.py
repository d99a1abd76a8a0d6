"""The skill file (``kind: skill``): its schema, and validation before any motion.

A skill file declares typed parameters and either a state machine of primitive calls
(``type: discrete``) or a cascaded controller (``type: continuous``)::

    kind: skill
    name: palpate
    description: touch a list of points, one guarded press each
    type: discrete
    params:
      points: {type: list, default: [], description: world points [[x, y, z], ...]}
      force_n: {type: float, unit: N, default: 4.0, min: 0.5, max: 40, description: press force}
    vars: {i: 0}
    outputs: [contacts]
    states:
      go:
        do:
          - move_above: {point: "$points[i]", offset_m: 0.03}
          - guarded_move: {max_travel_m: 0.06, stop_force_n: 1.0}
          - press_to_force: {force_n: "$force_n", if: found}
        transitions:
          - {when: "i + 1 >= len(points)", goto: success}
          - {goto: go, set: {i: "i + 1"}}

Parameters: ``type`` float | int | bool | str | vec3 | list | dict | pose, with ``unit``,
``default`` (absent: required), ``min``/``max`` (numbers), ``choices`` (str), ``nonzero``
(vec3: a direction, the zero vector is refused) and ``description``. Every skill also has ``force_limit_n`` (default 20 N: the F/T force above
which the skill fails and the arm retracts) and ``timeout_s`` (sim-time limit of one run).

Discrete skills: ``vars`` (variables with initial values; a string starting with ``$`` is
an expression over the parameters), ``states`` (the first one, or ``initial``, starts),
each with ``do`` (a list of primitive calls ``{name: {arg: value}}``, run in order; a call
may carry ``if: expr``: ``- {press_to_force: {force_n: $force_n}, if: found}``), ``set``
(variables assigned after the calls), ``timeout_s`` (sim-time limit of one visit: raises the
``timeout`` event) and ``transitions`` (``{when: expr, goto: state, set: {...}, reason:
text}``, the first whose ``when`` holds wins; no ``when`` = always). ``success`` and
``failure`` end the skill. Strings starting with ``$`` in arguments are expressions.

Names in discrete expressions (besides the parameters and ``vars``; a parameter or variable
may not take one of these names):

=============  ==========================================================================
event          the last event raised in this visit of the state ('' if none)
events         all events raised in it (``'corner' in events``)
contact        the last contact seen in it (attributes kind 'TS'|'FTS', side, safe,
               force_n, x, y, position, normal, type), or None
found          the last guarded move ended in contact
travel_m       how far the last guarded move went
corner         detect_corner found the edge ending on the pad in this visit
failed         a primitive of this visit failed (``failure`` says why)
n_contacts     contacts recorded so far (``n_ts``, ``n_fts`` by kind); n_corners
travel_sign    travel sign along the edge estimate (+1 / −1)
time_s         sim time since the skill started; ``state_time_s`` since this visit began
visits         how often this state has been entered
haptic_mode    the haptic mode now ('combined' | 'ts' | 'fts')
scores         the latest alignment scores {xy_2point, z_2point, xy_local, z_local}
pad_length_m   the pad's long side; ``pad_width_m`` its short side
=============  ==========================================================================

Continuous skills: ``controller`` with the cascade of seed 003, Fig. 2 (numbers may be
``$`` expressions over the parameters):

- ``force``: outer loop on the F/T normal force — ``setpoint_n``, ``tolerance_n``,
  ``gain_m_s_per_n``, ``max_speed_m_s`` (along the pad normal);
- ``tactile``: inner-loop terms, active while ``|force error| < tolerance_n`` —
  ``{feature, setpoint, gain, twist, max, tolerance, requires}``; ``feature`` one of
  :data:`FEATURES`, ``twist`` one of :data:`TWISTS` (pad axes, or world axes with ``_w``),
  ``requires`` ts | contact | no_ts (default: ts for tactile features, contact for ``ft_*``);
- ``feed``: ``speed_m_s`` along the pad x axis, paused while the edge angle exceeds
  ``max_edge_angle_deg``, ``|CoP y|`` exceeds ``max_offset_m`` or a ``gate`` feature
  (``{feature: max}``) is larger;
- ``stop``: ``contact_lost_s``, ``max_travel_m`` (path of one phase), ``max_total_m`` (path of
  the whole skill: ends the running phase with ``total``), ``timeout_s``,
  ``aligned_for_s``, ``corner_frames``, ``margin_taxels``, ``zmp_tol_m``, ``max_phases``;
- ``sample_every_m``: a contact is recorded every so much travel;
- ``phases``: in order; each ``{name, feed: -1|0|1, until: [...], fail_if: [...],
  timeout_s, if: expr, save_pose: name, sample: bool, next: {end: phase}}`` with ends
  aligned | corner | contact_lost | travel | timeout (servo phases), or ``{name, do: [calls],
  fail_on: [events], next: {done: phase}}`` (primitive calls, e.g. return to a saved pose).
  ``next`` sends an end to another phase (loops), else the next phase in the list follows.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, TypeAdapter, ValidationError

from explore.config import StrictModel, YamlDocument, load_yaml, parse_model
from explore.errors import ConfigError, Location, did_you_mean
from skills.expr import Expression, is_expression
from skills.params import RESERVED_PARAMS, ParamSpec, _coerce, bind_params
from skills.primitives import PrimitiveInfo, get_primitive

__all__ = [
    "ParamSpec",
    "TransitionSpec",
    "StateSpec",
    "ForceLoopSpec",
    "TactileTerm",
    "FeedSpec",
    "StopSpec",
    "PhaseSpec",
    "ControllerSpec",
    "SkillFile",
    "CallSpec",
    "CompiledSkill",
    "load_skill",
    "compile_skill",
    "DISCRETE_NAMES",
    "TERMINAL_STATES",
    "RESERVED_PARAMS",
    "FEATURES",
    "bind_params",
]

TERMINAL_STATES = ("success", "failure")

#: Names the discrete engine provides to expressions (see the module docstring).
DISCRETE_NAMES = (
    "event", "events", "contact", "found", "travel_m", "corner", "failed", "failure", "n_contacts",
    "n_ts", "n_fts", "n_corners", "travel_sign", "time_s", "state_time_s", "visits", "haptic_mode", "scores",
    "pad_length_m", "pad_width_m",
)

Num = float | str  # a number or a "$" expression over the parameters
# numbers that only make sense with a sign (a "$" expression is checked when it is bound)
PosNum = Annotated[float, Field(gt=0)] | str       # > 0: speeds, tolerances, durations, lengths
NonNegNum = Annotated[float, Field(ge=0)] | str    # >= 0: gains, set points, margins
PosInt = Annotated[int, Field(ge=1)]

#: Features the continuous controller's terms may drive (pad frame, m or rad).
FEATURES = {
    "cop_x": "tactile centre of pressure, x (m)",
    "cop_y": "tactile centre of pressure, y (m): the offset across the edge",
    "coc_x": "tactile centre of contact (binary image), x (m)",
    "coc_y": "tactile centre of contact, y (m)",
    "zmp_x": "ZMP feature CoP - CoC, x (m): uneven pressure along an edge (pad pitched)",
    "zmp_y": "ZMP feature CoP - CoC, y (m)",
    "edge_angle": "angle of the edge imprint to the pad x axis (rad), eq. 9 folded to (-90, 90] deg",
    "ft_cop_x": "F/T centre of pressure, x (m) (zero-torque alignment; needs no tactile contact)",
    "ft_cop_y": "F/T centre of pressure, y (m)",
}
#: Twist components a term may drive: pad (tool) axes, or world axes with ``_w`` (e.g.
#: ``wz_w``: about the world vertical through the pad centre).
TWISTS = ("vx", "vy", "vz", "wx", "wy", "wz", "vx_w", "vy_w", "vz_w", "wx_w", "wy_w", "wz_w")



class TransitionSpec(StrictModel):
    """``{when: expr, goto: state}``: taken after the state's calls, the first that holds."""

    model_config = {"title": "transition"}
    when: str | bool | None = None
    goto: str
    set: dict[str, Any] = {}
    reason: str | None = None


class StateSpec(StrictModel):
    """A state of a discrete skill."""

    model_config = {"title": "state"}
    description: str = ""
    do: list[dict[str, Any]] = []
    set: dict[str, Any] = {}
    timeout_s: PosNum | None = None
    transitions: list[TransitionSpec] = []


class ForceLoopSpec(StrictModel):
    """Outer loop: hold the F/T normal force in a band by moving along the pad normal."""

    model_config = {"title": "force loop"}
    setpoint_n: NonNegNum
    tolerance_n: PosNum
    gain_m_s_per_n: NonNegNum = 0.004
    max_speed_m_s: PosNum = 0.01


class TactileTerm(StrictModel):
    """Inner-loop term: ``twist += clip(gain · (feature − setpoint), ±max)``."""

    model_config = {"title": "tactile term"}
    feature: str
    setpoint: Num = 0.0
    gain: Num
    twist: Literal["vx", "vy", "vz", "wx", "wy", "wz", "vx_w", "vy_w", "vz_w", "wx_w", "wy_w", "wz_w"]
    max: PosNum | None = None
    tolerance: PosNum | None = None
    requires: Literal["ts", "contact", "no_ts"] | None = None


class FeedSpec(StrictModel):
    """Feed motion along the pad's x axis while servoing, only while the edge angle, the
    CoP's y and every ``gate`` feature (``{feature: max |value|}``) are small enough."""

    model_config = {"title": "feed"}
    speed_m_s: PosNum
    max_edge_angle_deg: PosNum = 8.0
    max_offset_m: PosNum = 0.004
    gate: dict[str, float] = {}


class StopSpec(StrictModel):
    """When a servo phase ends (each phase lists the ones it uses in ``until``/``fail_if``)."""

    model_config = {"title": "stop conditions"}
    corner_frames: PosInt = 3
    contact_lost_s: PosNum = 0.3
    max_travel_m: PosNum | None = None
    timeout_s: PosNum | None = None
    aligned_for_s: NonNegNum = 0.3
    margin_taxels: NonNegNum = 1.0
    zmp_tol_m: PosNum = 0.0025
    max_total_m: PosNum | None = None
    max_phases: PosInt = 200


StopName = Literal["aligned", "corner", "contact_lost", "travel", "timeout"]
EndName = Literal["aligned", "corner", "contact_lost", "travel", "timeout", "done", "total"]


class PhaseSpec(StrictModel):
    """One phase: a list of primitive calls (``do``), or servoing with a ``feed`` sign."""

    model_config = {"title": "phase", "populate_by_name": True}
    name: str
    do: list[dict[str, Any]] | None = None
    feed: Literal[-1, 0, 1] = 0
    until: list[StopName] = []
    fail_if: list[StopName] = []
    timeout_s: PosNum | None = None
    only_if: str | None = Field(None, alias="if")
    save_pose: str | None = None
    fail_on: list[str] = []
    next: dict[EndName, str] = {}
    sample: bool = True


class ControllerSpec(StrictModel):
    """The cascade of a continuous skill (seed 003, Fig. 2)."""

    model_config = {"title": "controller"}
    force: ForceLoopSpec
    tactile: list[TactileTerm] = []
    feed: FeedSpec | None = None
    stop: StopSpec = StopSpec()
    sample_every_m: PosNum = 0.005
    phases: list[PhaseSpec]


class SkillFile(StrictModel):
    """A skill YAML file."""

    model_config = {"title": "skill"}
    kind: Literal["skill"]
    name: str
    description: str = ""
    type: Literal["discrete", "continuous"]
    params: dict[str, ParamSpec] = {}
    vars: dict[str, Any] = {}
    outputs: list[str] = []
    initial: str | None = None
    states: dict[str, StateSpec] | None = None
    controller: ControllerSpec | None = None


# ------------------------------------------------------------------------- compiled form
@dataclass
class CallSpec:
    """One validated primitive call: its primitive, raw arguments, expressions, location."""

    primitive: PrimitiveInfo
    args: dict[str, Any]
    location: Location
    guard: Expression | None = None
    exprs: dict[int, Expression] = field(default_factory=dict)
    static: Any = None  # the validated parameters when no argument is an expression

    def has_expressions(self) -> bool:
        return bool(self.exprs)


@dataclass
class CompiledSkill:
    """A validated skill file, ready to create runners."""

    spec: SkillFile
    file: str
    params: dict[str, ParamSpec]
    calls: dict[tuple[Any, ...], list[CallSpec]]   # ("states", name) or ("phases", i) → calls
    exprs: dict[tuple[Any, ...], Expression]      # key path → expression (when, set, if, Num)
    doc: YamlDocument

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def kind(self) -> str:
        return self.spec.type

    def location(self, path: tuple[Any, ...]) -> Location:
        return self.doc.location(path)


_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _check_identifier(name: Any, loc: Location, what: str) -> None:
    if not isinstance(name, str) or not _NAME_RE.match(name):
        raise ConfigError(f"{what} {name!r} is not a valid name (letters, digits, _)", loc)



# ------------------------------------------------------------------------- validation
def _field_adapter(info: PrimitiveInfo, arg: str) -> TypeAdapter:
    f = info.params.model_fields[arg]
    # the field's type with its constraints, built at run time (Annotated[(t, *m)] is Annotated[t, *m])
    args = (f.annotation, *f.metadata)
    ann: Any = Annotated[args] if f.metadata else f.annotation
    return TypeAdapter(ann)


def _collect_exprs(value: Any, path: tuple[Any, ...], doc: YamlDocument, out: dict[int, Expression],
                   known: set[str]) -> None:
    if is_expression(value):
        e = Expression(value[1:], doc.location(path))
        e.check(known)
        out[id(value)] = e
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _collect_exprs(v, path + (i,), doc, out, known)
    elif isinstance(value, dict):
        for k, v in value.items():
            _collect_exprs(v, path + (k,), doc, out, known)


def _compile_call(raw: Any, path: tuple[Any, ...], doc: YamlDocument, known: set[str]) -> CallSpec:
    loc = doc.location(path)
    if not isinstance(raw, dict):
        raise ConfigError(f"a call is a mapping {{primitive: {{args}}}}, got {raw!r}", loc)
    names = [k for k in raw if k != "if"]
    if len(names) != 1:
        raise ConfigError("a call names exactly one primitive" + (f", got {names}" if names else ""), loc)
    name = names[0]
    info = get_primitive(str(name), doc.location(path + (name,), key=str(name)))
    args = raw[name] if raw[name] is not None else {}
    if not isinstance(args, dict):
        raise ConfigError(f"arguments of '{name}' must be a mapping, got {args!r}", doc.location(path + (name,)))
    fields = info.params.model_fields
    for arg, value in args.items():
        aloc = doc.location(path + (name, arg), key=str(arg))
        if arg not in fields:
            raise ConfigError(f"'{arg}' is not a parameter of '{name}'" + did_you_mean(str(arg), fields), aloc)
        if not is_expression(value) and not _contains_expression(value):
            try:
                _field_adapter(info, arg).validate_python(value)
            except ValidationError as exc:
                err = exc.errors(include_url=False)[0]
                raise ConfigError(f"'{name}': {err['msg'][0].lower() + err['msg'][1:]} (got {value!r})", aloc) from None
    for fname, f in fields.items():
        if f.is_required() and fname not in args:
            raise ConfigError(f"'{name}' needs argument '{fname}'", doc.location(path + (name,)))
    exprs: dict[int, Expression] = {}
    _collect_exprs(args, path + (name,), doc, exprs, known)
    guard = None
    if "if" in raw:
        guard = _expr(raw["if"], path + ("if",), doc, known)
    static = None
    if not exprs:
        try:
            static = info.validate(args)
        except ValidationError as exc:
            raise ConfigError(f"'{name}': {exc.errors(include_url=False)[0]['msg']}", loc) from None
    return CallSpec(info, dict(args), loc, guard, exprs, static)


def _contains_expression(value: Any) -> bool:
    if is_expression(value):
        return True
    if isinstance(value, list):
        return any(_contains_expression(v) for v in value)
    if isinstance(value, dict):
        return any(_contains_expression(v) for v in value.values())
    return False


def _expr(value: Any, path: tuple[Any, ...], doc: YamlDocument, known: set[str]) -> Expression:
    if isinstance(value, bool):
        value = "True" if value else "False"
    elif isinstance(value, (int, float)):
        value = repr(value)
    if not isinstance(value, str):
        raise ConfigError(f"expected an expression, got {value!r}", doc.location(path))
    text = value[1:] if value.startswith("$") else value
    e = Expression(text, doc.location(path))
    e.check(known)
    return e


def compile_skill(doc: YamlDocument) -> CompiledSkill:
    """Validate a parsed skill document; every problem is one located ConfigError."""
    spec = parse_model(SkillFile, doc)
    for pname in spec.params:
        _check_identifier(pname, doc.location(("params", pname), key=f"params.{pname}"), "parameter")
    params = dict(spec.params)
    for k, v in RESERVED_PARAMS.items():
        params.setdefault(k, v)
    for pname, ps in spec.params.items():
        loc = doc.location(("params", pname, "default"), key=f"params.{pname}.default")
        if ps.choices is not None and ps.type != "str":
            raise ConfigError("'choices' is only for str parameters", doc.location(("params", pname, "choices")))
        if (ps.min is not None or ps.max is not None) and ps.type not in ("float", "int"):
            raise ConfigError("'min'/'max' are only for float and int parameters", doc.location(("params", pname)))
        if not ps.required and not (ps.type == "pose" and ps.default is None):
            _coerce(ps, ps.default, pname, loc)
    engine = set(DISCRETE_NAMES) if spec.type == "discrete" else set()
    for pname in spec.params:
        if pname in engine:
            raise ConfigError(f"parameter '{pname}' has the name of an engine value",
                              doc.location(("params", pname), key=f"params.{pname}"))
    for vname in spec.vars:
        vloc = doc.location(("vars", vname), key=f"vars.{vname}")
        _check_identifier(vname, vloc, "variable")
        if vname in params:
            raise ConfigError(f"variable '{vname}' has the name of a parameter", vloc)
        if vname in engine:
            raise ConfigError(f"variable '{vname}' has the name of an engine value", vloc)
    known_params = set(params)
    known = known_params | set(spec.vars) | engine
    exprs: dict[tuple[Any, ...], Expression] = {}
    for vname, v in spec.vars.items():
        if is_expression(v):
            exprs[("vars", vname)] = _expr(v, ("vars", vname), doc, known_params)
    calls: dict[tuple[Any, ...], list[CallSpec]] = {}

    if spec.type == "discrete":
        _compile_states(spec, doc, known, calls, exprs)
    else:
        _compile_controller(spec, doc, known_params, calls, exprs)
    for oname in spec.outputs:
        _check_identifier(oname, doc.location(("outputs",)), "output")
    return CompiledSkill(spec, doc.file, params, calls, exprs, doc)


def _compile_states(spec: SkillFile, doc: YamlDocument, known: set[str],
                    calls: dict[tuple[Any, ...], list[CallSpec]], exprs: dict[tuple[Any, ...], Expression]) -> None:
    """A discrete skill's states (:func:`compile_skill`): checked, their calls into ``calls`` and
    their expressions into ``exprs``, keyed by their path in the document."""
    if spec.controller is not None:
        raise ConfigError("a discrete skill has 'states', not 'controller'", doc.location(("controller",)))
    if not spec.states:
        raise ConfigError("a discrete skill needs 'states'", doc.location(("type",)))
    states = spec.states
    for s in TERMINAL_STATES:
        if s in states:
            raise ConfigError(f"'{s}' is a terminal state and cannot be defined", doc.location(("states", s)))
    if spec.initial is not None and spec.initial not in states:
        raise ConfigError(f"initial state '{spec.initial}' is not defined" + did_you_mean(spec.initial, states),
                          doc.location(("initial",), key="initial"))
    targets = list(states) + list(TERMINAL_STATES)
    for sname, st in states.items():
        _check_identifier(sname, doc.location(("states", sname)), "state")
        base = ("states", sname)
        calls[base] = [_compile_call(c, base + ("do", i), doc, known) for i, c in enumerate(st.do)]
        for var, val in st.set.items():
            _check_var(var, spec.vars, doc, base + ("set", var))
            exprs[base + ("set", var)] = _expr(val, base + ("set", var), doc, known)
        if st.timeout_s is not None:
            exprs[base + ("timeout_s",)] = _num(st.timeout_s, base + ("timeout_s",), doc, known)
        if not st.transitions:
            raise ConfigError(f"state '{sname}' has no transitions (end with goto: success or failure)",
                              doc.location(base, key=f"states.{sname}"))
        for i, tr in enumerate(st.transitions):
            tpath = base + ("transitions", i)
            if tr.goto not in targets:
                raise ConfigError(f"'{tr.goto}' is not a state" + did_you_mean(tr.goto, targets),
                                  doc.location(tpath + ("goto",), key=f"states.{sname}.transitions[{i}].goto"))
            if tr.when is not None:
                exprs[tpath + ("when",)] = _expr(tr.when, tpath + ("when",), doc, known)
            for var, val in tr.set.items():
                _check_var(var, spec.vars, doc, tpath + ("set", var))
                exprs[tpath + ("set", var)] = _expr(val, tpath + ("set", var), doc, known)
            if tr.reason is not None and tr.goto != "failure":
                raise ConfigError("'reason' is only for goto: failure", doc.location(tpath + ("reason",)))


def _compile_controller(spec: SkillFile, doc: YamlDocument, known_params: set[str],
                        calls: dict[tuple[Any, ...], list[CallSpec]],
                        exprs: dict[tuple[Any, ...], Expression]) -> None:
    """A continuous skill's controller (:func:`compile_skill`): checked, its phases' calls into
    ``calls`` and its expressions into ``exprs``, keyed by their path in the document."""
    if spec.states is not None:
        raise ConfigError("a continuous skill has 'controller', not 'states'", doc.location(("states",)))
    if spec.controller is None:
        raise ConfigError("a continuous skill needs 'controller'", doc.location(("type",)))
    ctl = spec.controller
    cpath = ("controller",)
    known_c = known_params | set(spec.vars)
    _nums(ctl.force, cpath + ("force",), doc, known_c, exprs)
    for i, term in enumerate(ctl.tactile):
        tpath = cpath + ("tactile", i)
        if term.feature not in FEATURES:
            raise ConfigError(f"unknown feature '{term.feature}'" + did_you_mean(term.feature, FEATURES),
                              doc.location(tpath + ("feature",), key="feature"))
        _nums(term, tpath, doc, known_c, exprs)
    if ctl.feed is not None:
        _nums(ctl.feed, cpath + ("feed",), doc, known_c, exprs)
        for fname in ctl.feed.gate:
            if fname not in FEATURES:
                raise ConfigError(f"unknown feature '{fname}'" + did_you_mean(fname, FEATURES),
                                  doc.location(cpath + ("feed", "gate", fname), key=fname))
    _nums(ctl.stop, cpath + ("stop",), doc, known_c, exprs)
    if isinstance(ctl.sample_every_m, str):
        exprs[cpath + ("sample_every_m",)] = _num(ctl.sample_every_m, cpath + ("sample_every_m",), doc, known_c)
    if not ctl.phases:
        raise ConfigError("a controller needs at least one phase", doc.location(cpath + ("phases",)))
    seen: set[str] = set()
    for i, ph in enumerate(ctl.phases):
        ppath = cpath + ("phases", i)
        if ph.name in seen:
            raise ConfigError(f"phase name '{ph.name}' is used twice", doc.location(ppath + ("name",)))
        seen.add(ph.name)
        if ph.only_if is not None:
            exprs[ppath + ("if",)] = _expr(ph.only_if, ppath + ("if",), doc, known_c)
        if ph.timeout_s is not None:
            exprs[ppath + ("timeout_s",)] = _num(ph.timeout_s, ppath + ("timeout_s",), doc, known_c)
        for reason, target in ph.next.items():
            names = [p.name for p in ctl.phases] + ["success", "failure"]
            if target not in names:
                raise ConfigError(f"'{target}' is not a phase" + did_you_mean(target, names),
                                  doc.location(ppath + ("next", reason), key=f"phases[{i}].next.{reason}"))
        if ph.fail_on and ph.do is None:
            raise ConfigError("'fail_on' (events) is for phases with 'do'", doc.location(ppath + ("fail_on",)))
        if ph.do is not None:
            if ph.until or ph.fail_if or ph.feed:
                raise ConfigError("a phase with 'do' runs its calls: no feed/until/fail_if",
                                  doc.location(ppath + ("do",)))
            calls[("phases", i)] = [_compile_call(c, ppath + ("do", j), doc, known_c | set(DISCRETE_NAMES))
                                    for j, c in enumerate(ph.do)]
        else:
            if not ph.until and ph.timeout_s is None:
                raise ConfigError(f"servo phase '{ph.name}' never ends: give 'until' or 'timeout_s'",
                                  doc.location(ppath, key=f"phases[{i}]"))
            if ph.feed and ctl.feed is None:
                raise ConfigError(f"phase '{ph.name}' feeds but the controller has no 'feed'",
                                  doc.location(ppath + ("feed",)))
            for cond in set(ph.until) | set(ph.fail_if):
                if cond == "travel" and ctl.stop.max_travel_m is None:
                    raise ConfigError("'travel' needs stop.max_travel_m", doc.location(ppath))


def _check_var(var: str, declared: dict[str, Any], doc: YamlDocument, path: tuple[Any, ...]) -> None:
    if var not in declared:
        raise ConfigError(f"'{var}' is not a variable (declare it under 'vars')" + did_you_mean(var, declared),
                          doc.location(path, key=str(var)))


def _num(value: Any, path: tuple[Any, ...], doc: YamlDocument, known: set[str]) -> Expression:
    if isinstance(value, str) and not value.startswith("$"):
        raise ConfigError(f"expected a number or a '$' expression, got {value!r}", doc.location(path))
    return _expr(value, path, doc, known)


def _nums(model: StrictModel, path: tuple[Any, ...], doc: YamlDocument, known: set[str],
          out: dict[tuple[Any, ...], Expression]) -> None:
    for fname in type(model).model_fields:
        v = getattr(model, fname)
        if isinstance(v, str) and fname not in ("feature", "twist", "requires", "gate"):
            out[path + (fname,)] = _num(v, path + (fname,), doc, known)


def load_skill(path: str | Path) -> CompiledSkill:
    """Load and validate a skill file."""
    return compile_skill(load_yaml(path))
