"""Deterministic fakes for testing plans without a simulator (py_trees' StatusQueue, for skills).

- :class:`ScriptedSkill` (from :mod:`skills.scripted`, the one scripted-skill fake): a :class:`~skills.base.SkillRunner` that returns a scripted status
  per tick, appends one scripted contact per tick to its outputs, and adds scripted edges,
  corners, values and alignment scores when it finishes. It records what happened to it
  (``events``, ``ticks``, ``halts``) and refuses to be ticked after it ended or was halted.
- :class:`ScriptedLibrary`: a skill library (:class:`~planner.binding.SkillSource`) whose
  skills have typed parameters (:class:`ParamSpec`; default: :data:`EXAMPLE_SKILLS`, the
  catalogue the real library declares) and create ScriptedSkills from queued
  :class:`ScriptedRun` s.
- :class:`FakeClock`, :class:`FakeRobot`, :func:`make_context`, :func:`make_contact`.

Nothing here imports PyBullet or ``sim``.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any, Literal, Mapping, Sequence

import numpy as np

from explore.errors import ConfigError, Location, did_you_mean
from explore.haptic.fusion import Contact, ContactKind
from explore.types import Pose
from skills.base import ShapeEstimate, SkillContext
from skills.scripted import FixedScores, ScriptedRun, ScriptedSkill

__all__ = [
    "ParamSpec",
    "SkillSpec",
    "EXAMPLE_SKILLS",
    "ScriptedRun",
    "ScriptedSkill",
    "ScriptedLibrary",
    "FixedScores",
    "FakeClock",
    "FakeRobot",
    "make_context",
    "make_contact",
]

ParamType = Literal["float", "int", "bool", "choice", "vec3", "vec3_list", "points_or_grid", "pose"]


@dataclass(frozen=True)
class ParamSpec:
    """A typed skill parameter; ``default=None`` with ``required=True`` must be given."""

    type: ParamType
    default: Any = None
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] = ()
    description: str = ""
    required: bool = False

    def describe(self) -> dict[str, Any]:
        out = {"type": self.type, "unit": self.unit, "default": self.default, "min": self.min,
               "max": self.max, "description": self.description}
        if self.choices:
            out["choices"] = list(self.choices)
        return out


@dataclass(frozen=True)
class SkillSpec:
    kind: Literal["discrete", "continuous"]
    description: str
    params: Mapping[str, ParamSpec]


_FORCE_LIMIT = ParamSpec("float", 20.0, "N", 0.5, 50.0, description="abort above this contact force")
_V = ParamSpec  # brevity below

#: The skills (names, kinds, parameters) the real library declares, for tests of plans.
EXAMPLE_SKILLS: dict[str, SkillSpec] = {
    "approach": SkillSpec("discrete", "guarded move until first contact, then depart", {
        "direction": _V("vec3", [0.0, 0.0, -1.0], "", description="motion direction, world"),
        "start_pose": _V("pose", None, "", description="pad pose to start from {xyz, rpy_deg}; null: current"),
        "start_offset_m": _V("vec3", [0.0, 0.0, 0.0], "m", description="offset of the start pose"),
        "max_travel_m": _V("float", 0.15, "m", 0.001, 1.0),
        "speed_m_s": _V("float", 0.02, "m/s", 0.001, 0.2),
        "force_n": _V("float", 2.0, "N", 0.1, 40.0),
        "tilt_deg": _V("float", 0.0, "deg", -80.0, 80.0, description="initial pad tilt about its long axis"),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "find_edge": SkillSpec("discrete", "find an edge from a coarse region prior, put the pad across it", {
        "region_center": _V("vec3", None, "m", description="centre of the region (world); null: below the pad"),
        "region_size": _V("vec3", [0.5, 0.5, 0.5], "m"),
        "approach": _V("vec3", [0.0, 0.0, -1.0], "", description="touch direction, world"),
        "approach_auto": _V("bool", True),
        "edge_hint": _V("vec3", None, "", description="rough edge direction, world"),
        "step_m": _V("float", 0.02, "m", 0.005, 0.1),
        "force_n": _V("float", 3.0, "N", 0.5, 20.0),
        "tilt_deg": _V("float", 0.0, "deg", -45.0, 45.0),
        "across_deg": _V("float", 25.0, "deg", 0.0, 80.0),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "palpate": SkillSpec("discrete", "press at points or a grid and depart", {
        "points": _V("points_or_grid", None, "m", required=True,
                     description="list of [x, y, z] world, or {origin, size_m, n}"),
        "direction": _V("vec3", [0.0, 0.0, -1.0], "", description="approach direction in the world"),
        "offset_m": _V("float", 0.03, "m", 0.0, 0.3, description="stand-off before each point"),
        "max_travel_m": _V("float", 0.06, "m", 0.001, 0.5),
        "speed_m_s": _V("float", 0.02, "m/s", 0.001, 0.1),
        "force_n": _V("float", 4.0, "N", 0.1, 40.0),
        "depart_m": _V("float", 0.01, "m", 0.0, 0.1),
        "lift_m": _V("float", 0.02, "m", 0.0, 0.3, description="move between points this far above the higher one"),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "discrete_edge_track": SkillSpec("discrete", "pointwise edge tracking (sec. 4.2)", {
        "sensors": _V("choice", "combined", choices=("combined", "ts", "fts")),
        "step_m": _V("float", 0.01, "m", 0.001, 0.1),
        "force_n": _V("float", 8.0, "N", 0.1, 40.0),
        "depart_m": _V("float", 0.01, "m", 0.0, 0.1),
        "max_contacts": _V("int", 40, "", 1, 1000),
        "both_directions": _V("bool", True),
        "partial_ok": _V("bool", False),
        "max_face_contacts": _V("int", 2, "", 1, 100),
        "max_rms_m": _V("float", 0.005, "m", 0.0005, 0.05),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "zero_force_align": SkillSpec("continuous", "align the pad by zero-torque control", {
        "force_n": _V("float", 6.0, "N", 0.1, 40.0),
        "max_time_s": _V("float", 5.0, "s", 0.1, 120.0),
        "torque_tol_nm": _V("float", 0.01, "N m", 1e-4, 1.0),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "continuous_edge_follow": SkillSpec("continuous", "force + tactile control along an edge (sec. 4.3)", {
        "force_n": _V("float", 6.0, "N", 0.1, 40.0),
        "force_tol_n": _V("float", 1.5, "N", 0.01, 20.0),
        "speed_m_s": _V("float", 0.01, "m/s", 0.001, 0.2),
        "max_length_m": _V("float", 0.5, "m", 0.01, 5.0),
        "both_directions": _V("bool", True),
        "edge_model": _V("choice", "line", choices=("line", "curve")),
        "room_m": _V("float", 0.3, "m", 0.0, 1.0, description="follow this far each way from the configuration it starts in (0: as it is)"),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "contour_follow": SkillSpec("continuous", "follow a surface contour", {
        "force_n": _V("float", 6.0, "N", 0.1, 40.0),
        "speed_m_s": _V("float", 0.01, "m/s", 0.001, 0.2),
        "max_length_m": _V("float", 0.5, "m", 0.01, 5.0),
        "force_limit_n": _FORCE_LIMIT,
    }),
    "probe_region": SkillSpec("discrete", "probe points and classify the region", {
        "points": _V("vec3_list", None, "m", required=True, description="list of [x, y, z] world"),
        "approach": _V("vec3", [0.0, 0.0, -1.0], "", description="approach direction, world"),
        "max_travel_m": _V("float", 0.1, "m", 0.001, 1.0),
        "cavity_travel_m": _V("float", 0.02, "m", 0.0, 0.5),
        "force_limit_n": _FORCE_LIMIT,
    }),
}


# --------------------------------------------------------------------------- clock
class FakeClock:
    """Simulation time by hand: ``clock()`` reads it, ``advance(dt)`` moves it."""

    def __init__(self, start_s: float = 0.0, step_s: float = 0.0) -> None:
        self.now_s = float(start_s)
        self.step_s = float(step_s)

    def __call__(self) -> float:
        return self.now_s

    def advance(self, dt_s: float | None = None) -> float:
        self.now_s += self.step_s if dt_s is None else float(dt_s)
        return self.now_s


class FakeRobot:
    """Just enough of :class:`~explore.robot.Robot` for planner tests: time and tool pose."""

    def __init__(self, clock: FakeClock, tool_pose: Pose | None = None) -> None:
        self.clock = clock
        self.pose = tool_pose or Pose.identity()

    def time_s(self) -> float:
        return self.clock()

    def tool_pose(self) -> Pose:
        return self.pose


def make_context(clock: FakeClock | None = None, tool_pose: Pose | None = None,
                 seed: int = 0) -> SkillContext:
    """A :class:`SkillContext` over a :class:`FakeRobot`; no haptic layer, controller or model."""
    clock = clock or FakeClock()
    return SkillContext(robot=FakeRobot(clock, tool_pose), haptic=None, controller=None,  # type: ignore[arg-type]
                        model=None, rng=np.random.default_rng(seed), estimate=ShapeEstimate())  # type: ignore[arg-type]


def make_contact(kind: ContactKind | str = ContactKind.TS, position_w: Sequence[float] = (0.5, 0.0, 0.25),
                 time_s: float = 0.0, sigma_m: float = 0.001, safe: bool = True) -> Contact:
    """A contact at ``position_w`` with the normal pointing up."""
    return Contact(time_s=time_s, kind=ContactKind(kind), position_w=np.array(position_w, dtype=float),
                   normal_w=np.array([0.0, 0.0, 1.0]), force_n=8.0, position_pad_m=np.array([0.0, 0.0]),
                   sigma_m=sigma_m, safe=safe)


# ------------------------------------------------------------------------- library
def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(float(v))


def _is_vec3(v: Any) -> bool:
    return isinstance(v, (list, tuple)) and len(v) == 3 and all(_is_number(x) for x in v)


class ScriptedLibrary:
    """A :class:`~planner.binding.SkillSource` of scripted skills with typed parameters.

    ``script(name, run1, run2, ...)`` queues what the next executions of ``name`` do (the
    last run repeats; default: RUNNING then SUCCESS). ``created`` lists every ScriptedSkill
    made, in order; ``executed()`` their names.
    """

    def __init__(self, skills: Mapping[str, SkillSpec] | None = None) -> None:
        self.skills: dict[str, SkillSpec] = dict(EXAMPLE_SKILLS if skills is None else skills)
        self.created: list[ScriptedSkill] = []
        self._runs: dict[str, deque[ScriptedRun]] = {}

    # -- scripting
    def script(self, name: str, *runs: ScriptedRun) -> "ScriptedLibrary":
        if name not in self.skills:
            raise KeyError(f"unknown skill {name!r}" + did_you_mean(name, self.skills))
        self._runs[name] = deque(runs)
        return self

    def executed(self) -> list[str]:
        return [s.name for s in self.created]

    # -- SkillSource
    def names(self) -> list[str]:
        return sorted(self.skills)

    def describe(self, name: str) -> dict:
        spec = self._spec(name, None)
        return {"name": name, "kind": spec.kind, "description": spec.description,
                "params": {p: s.describe() for p, s in spec.params.items()}}

    def bind(self, name: str, params: dict, location: Location | None = None) -> dict:
        spec = self._spec(name, location)
        out: dict[str, Any] = {}
        for pname, value in params.items():
            where = _at(location, f"params.{pname}")
            if pname not in spec.params:
                raise ConfigError(f"'{pname}' is not a parameter of '{name}'"
                                  + did_you_mean(str(pname), spec.params), where)
            out[pname] = _check(name, pname, spec.params[pname], value, where)
        for pname, p in spec.params.items():
            if pname not in out:
                if p.required:
                    raise ConfigError(f"'{name}' needs parameter '{pname}' ({p.description})",
                                      _at(location, "params"))
                out[pname] = p.default
        return out

    def create(self, name: str, bound_params: dict) -> ScriptedSkill:
        self._spec(name, None)
        queue = self._runs.get(name)
        run = None
        if queue:
            run = queue.popleft() if len(queue) > 1 else queue[0]
        skill = ScriptedSkill(name, _fresh(run), bound_params)
        self.created.append(skill)
        return skill

    def _spec(self, name: str, location: Location | None) -> SkillSpec:
        if name not in self.skills:
            raise ConfigError(f"unknown skill '{name}'" + did_you_mean(name, self.skills),
                              _at(location, "skill"))
        return self.skills[name]


def _fresh(run: ScriptedRun | None) -> ScriptedRun | None:
    """A repeated run must not share its tracker's contacts between executions."""
    if run is None or run.tracker is None:
        return run
    tracker = run.tracker
    if hasattr(tracker, "reset"):
        tracker.reset()
    return run


def _at(location: Location | None, key: str) -> Location:
    if location is None:
        return Location(key=key)
    return Location(location.file, location.line, location.column, key)


def _check(skill: str, pname: str, p: ParamSpec, value: Any, where: Location) -> Any:
    unit = f" {p.unit}" if p.unit else ""
    if p.type in ("float", "int"):
        if p.type == "int" and not (isinstance(value, int) and not isinstance(value, bool)):
            raise ConfigError(f"expected an integer, got {value!r}", where)
        if not _is_number(value):
            raise ConfigError(f"expected a number{(' in' + unit) if unit else ''}, got {value!r}", where)
        if p.min is not None and value < p.min:
            raise ConfigError(f"{value:g}{unit} is below the minimum {p.min:g}{unit} of '{skill}.{pname}'", where)
        if p.max is not None and value > p.max:
            raise ConfigError(f"{value:g}{unit} is above the maximum {p.max:g}{unit} of '{skill}.{pname}'", where)
        return int(value) if p.type == "int" else float(value)
    if p.type == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"expected true or false, got {value!r}", where)
        return value
    if p.type == "choice":
        if value not in p.choices:
            raise ConfigError(f"{value!r} is not a valid choice" + did_you_mean(str(value), p.choices), where)
        return value
    if p.type == "vec3":
        if not _is_vec3(value):
            raise ConfigError(f"expected [x, y, z]{unit}, got {value!r}", where)
        return [float(x) for x in value]
    if p.type in ("vec3_list", "points_or_grid"):
        if isinstance(value, list) and value and all(_is_vec3(v) for v in value):
            return [[float(x) for x in v] for v in value]
        if p.type == "points_or_grid" and isinstance(value, Mapping):
            keys = {"origin", "size_m", "n"}
            extra = set(value) - keys
            if extra:
                k = sorted(extra)[0]
                raise ConfigError(f"'{k}' is not a key of a grid" + did_you_mean(k, keys), where)
            if not _is_vec3(value.get("origin")):
                raise ConfigError("a grid needs 'origin: [x, y, z]'", where)
            size = value.get("size_m")
            if not (isinstance(size, list) and len(size) == 2 and all(_is_number(x) and x > 0 for x in size)):
                raise ConfigError("a grid needs 'size_m: [dx, dy]' (positive, m)", where)
            n = value.get("n")
            ok = (isinstance(n, int) and not isinstance(n, bool) and n >= 1) or (
                isinstance(n, list) and len(n) == 2 and all(isinstance(x, int) and x >= 1 for x in n))
            if not ok:
                raise ConfigError("a grid needs 'n: N' or 'n: [nx, ny]' (>= 1)", where)
            return dict(value)
        what = "a list of [x, y, z]" + (" or a grid {origin, size_m, n}" if p.type == "points_or_grid" else "")
        raise ConfigError(f"expected {what}, got {value!r}", where)
    if p.type == "pose":
        if value is None:
            return None
        if not isinstance(value, Mapping) or set(value) - {"xyz", "rpy_deg"} or not _is_vec3(value.get("xyz")):
            raise ConfigError(f"expected a pose {{xyz: [x, y, z], rpy_deg: [r, p, y]}}, got {value!r}", where)
        rpy = value.get("rpy_deg", [0.0, 0.0, 0.0])
        if not _is_vec3(rpy):
            raise ConfigError(f"expected rpy_deg: [r, p, y], got {rpy!r}", where)
        return {"xyz": [float(x) for x in value["xyz"]], "rpy_deg": [float(x) for x in rpy]}
    raise ConfigError(f"parameter type {p.type!r} is not known", where)
