"""What a run leaves behind besides its ``.rrd``: ``result.json``, written atomically.

:func:`write_result_json` writes through :func:`explore.io.write_json` (a temporary file in
the target's folder, fsynced, then ``os.replace`` d over the target): a reader sees the old
file or the new one, never a half-written one. Run data becomes plain JSON through
:func:`explore.io.to_jsonable` (NaN and ±inf become ``null``).

:class:`RunResult` is a pydantic model: its fields are validated when it is made (a bad one
is a one-line ``ValueError``), :meth:`RunResult.to_dict` / :meth:`RunResult.from_dict` are
the file's content and its inverse, and :func:`result_json_schema` is the JSON schema of
``result.json`` (``RunResult.model_json_schema()`` is the model's own, the times flat).

``result.json`` schema (``schema_version`` 3; :class:`RunResult`)
----------------------------------------------------------------
=====================  ==========================================================================
key                    meaning
=====================  ==========================================================================
``schema_version``     3 (2: a time-limit stop was ``interrupted`` and a crash ``failed``; 1: no
                       ``safety_trips``/``degraded_reasons``, no ``degraded`` status)
``status``             ``"success"`` the plan's root returned SUCCESS and no safety trip
                       happened; ``"degraded"`` the root returned SUCCESS but the safety
                       monitor tripped at least once (a decorator such as ``force_success`` or
                       ``retry`` turned the tripped skill into a success: not a success, see
                       ``degraded_reasons``); ``"failure"`` it returned
                       FAILURE (the plan ran to its end and did not reach its goal);
                       ``"timeout"`` the sim-time limit (the plan's or ``--max-sim-time``)
                       came first; ``"interrupted"`` stopped by the user (Ctrl-C);
                       ``"error"`` the run itself broke (an exception, a simulator error)
``reason``             why it did not succeed (string) or ``null``
``safety_trips``       every trip of the safety monitor, ``[{"skill", "primitive", "state",
                       "time_s", "kind", "reason"}]`` (``skill``, ``primitive``, ``state`` are
                       ``null`` for a trip while no skill ran)
``degraded_reasons``   why a ``degraded`` run is not a success (one line per trip), else ``[]``
``seed``               the run's seed (int) or ``null``
``plan``               the plan's name (string) or ``null``
``file_versions``      ``{path: sha256 hex}`` of every plan / skill / scene file the run used
``contacts``           list of :meth:`explore.haptic.fusion.Contact.to_dict` (time order)
``estimates``          ``{"edges": [{"start": [x,y,z], "end": [x,y,z], "source": skill}],
                       "corners": [[x,y,z]], "values": {name: value}}`` (world frame, m)
``alignment``          latest alignment scores, ``{name: float 0..10 | null}``
                       (``xy_2point``, ``z_2point``, ``xy_local``, ``z_local``, ...)
``recognition``        recognition output (``{}`` when none ran)
``timings``            ``{"sim_time_s", "wall_time_s", "real_time_factor"}``
                       (``real_time_factor = sim / wall``; ``null`` when wall time is 0), and
                       ``first_tick_wall_s`` from a run: process start → its first control
                       tick (:mod:`explore.app.startup`; absent where it cannot be read)
``max_force_n``        largest contact force magnitude seen in the run, N
``counts``             ``{"ts": n, "fts": n}`` contacts per kind (derived from ``contacts``
                       unless given)
``extra``              free-form JSON-safe extras (``{}``)
=====================  ==========================================================================
"""
from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PlainSerializer,
    ValidationError,
    WithJsonSchema,
    field_validator,
    model_validator,
)

from explore.haptic.fusion import Contact, ContactKind
from explore.io import file_sha256, to_jsonable, write_json

__all__ = [
    "RunStatus",
    "RUN_STATUSES",
    "RunResult",
    "result_json_schema",
    "write_result_json",
    "read_result_json",
    "file_versions",
    "run_status",
    "trip_line",
    "upgraded_status",
    "SCHEMA_VERSION",
]

SCHEMA_VERSION = 3
RunStatus = Literal["success", "degraded", "failure", "timeout", "interrupted", "error"]
RUN_STATUSES: tuple[str, ...] = ("success", "degraded", "failure", "timeout", "interrupted", "error")


def write_result_json(path: str | Path, result: Any, *, indent: int | None = 2) -> Path:
    """Write ``result`` (a dict or :class:`RunResult`) as ``result.json`` to ``path``,
    atomically (:func:`explore.io.write_json`). Returns ``path``."""
    return write_json(path, result, indent=indent)


def read_result_json(path: str | Path) -> "RunResult":
    """Load a ``result.json`` written by :func:`write_result_json` as a :class:`RunResult`."""
    with open(path, encoding="utf-8") as f:
        return RunResult.from_dict(json.load(f))


def file_versions(paths: Iterable[str | Path], relative_to: str | Path | None = None) -> dict[str, str]:
    """``{path: sha256}`` for the files a run used (paths relative to ``relative_to`` when
    they lie below it), sorted by path."""
    out: dict[str, str] = {}
    base = Path(relative_to).resolve() if relative_to is not None else None
    for p in paths:
        p = Path(p)
        key = str(p)
        if base is not None:
            try:
                key = str(p.resolve().relative_to(base))
            except ValueError:
                pass
        out[key] = file_sha256(p)
    return dict(sorted(out.items()))


def trip_line(trip: Mapping[str, Any]) -> str:
    """One line for a safety trip: ``approach (state press, primitive press_to_force) at
    3.412 s: F/T force ...``."""
    where = ", ".join(f"{k} {trip[k]}" for k in ("state", "primitive") if trip.get(k))
    who = str(trip.get("skill") or "no skill running") + (f" ({where})" if where else "")
    t = trip.get("time_s")
    at = f" at {float(t):.3f} s" if isinstance(t, (int, float)) else ""
    return f"{who}{at}: {trip.get('reason') or trip.get('kind') or 'tripped'}"


def run_status(status: RunStatus, safety_trips: Iterable[Mapping[str, Any]]) -> tuple[RunStatus, list[str]]:
    """The status rule: a ``"success"`` run with any safety trip is ``"degraded"`` (its tree
    succeeded only because a decorator hid the tripped skill, or the trip came between
    skills); returns ``(status, degraded_reasons)``. Other statuses stay as they are."""
    trips = list(safety_trips)
    if status == "success" and trips:
        return "degraded", ["safety trip in " + trip_line(t) for t in trips]
    return status, []


#: the ``reason`` schema 2 gave a run stopped by its sim-time limit (``sim-time limit of 10 s reached``)
_TIME_LIMIT_REASON = "sim-time limit of "


def upgraded_status(status: str, reason: str | None) -> str:
    """A schema-2 status in today's words: ``failed`` is ``error``; ``interrupted`` by the
    sim-time limit (its reason says so) is ``timeout``, by Ctrl-C it stays ``interrupted``.
    A schema-3 status comes back as it is."""
    if status == "failed":
        return "error"
    if status == "interrupted" and str(reason or "").startswith(_TIME_LIMIT_REASON):
        return "timeout"
    return status


def _contact(c: Any, i: int) -> Contact:
    """A :class:`Contact` from a contact or its ``to_dict()`` (``result.json``'s form)."""
    if isinstance(c, Contact):
        return c
    if not isinstance(c, Mapping):
        raise ValueError(f"contacts[{i}]: expected a Contact or its dict, got {type(c).__name__}")
    try:
        return Contact.from_dict(c)
    except (KeyError, TypeError, ValueError) as exc:
        what = f"missing key {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ValueError(f"contacts[{i}]: not a contact ({what})") from None


def _vector(n: int) -> dict[str, Any]:
    """The JSON schema of ``n`` numbers (a vector ``tolist()`` wrote)."""
    return {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n}


_NUMBER_OR_NULL: dict[str, Any] = {"anyOf": [{"type": "number"}, {"type": "null"}]}
#: the JSON schema of :meth:`Contact.to_dict` (a contact in ``result.json``); the keys
#: :meth:`Contact.from_dict` needs are required
_CONTACT_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "Contact",
    "properties": {
        "time_s": {"type": "number"},
        "kind": {"enum": [k.value for k in ContactKind]},
        "position_w": _vector(3),
        "normal_w": _vector(3),
        "force_n": _NUMBER_OR_NULL,
        "position_pad_m": _vector(2),
        "sigma_m": _NUMBER_OR_NULL,
        "safe": {"type": "boolean"},
        "features": {"type": "object"},
        "tool_pose": {"type": "object", "properties": {"position": _vector(3), "quat_xyzw": _vector(4)}},
    },
    "required": ["time_s", "kind", "position_w", "normal_w", "position_pad_m", "safe"],
}
#: a contact field: a :class:`Contact` in Python, its ``to_dict()`` in JSON
_ContactItem = Annotated[Contact, PlainSerializer(Contact.to_dict, when_used="json"),
                         WithJsonSchema(_CONTACT_SCHEMA)]
#: the fields ``result.json`` keeps under ``timings`` (with ``real_time_factor``)
_TIMING_FIELDS = ("sim_time_s", "wall_time_s", "first_tick_wall_s")


class RunResult(BaseModel):
    """The outcome of one run; :meth:`to_dict` is the ``result.json`` content (see module doc).

    A pydantic model: keyword arguments (``status`` may also come first, positionally) are
    validated, and an invalid one is a one-line ``ValueError`` (an unknown or missing one a
    ``TypeError``, as for a dataclass). ``contacts`` are
    :class:`~explore.haptic.fusion.Contact` objects (``c.kind``, ``c.position_w``,
    ``c.to_dict()``); they may be given as their dicts (``result.json``'s form), which are
    turned into contacts (a malformed one is a ``ValueError`` naming its index). ``counts``
    is derived from them when left empty. :meth:`from_dict` inverts :meth:`to_dict`;
    :func:`result_json_schema` is the JSON schema of ``result.json``. The fields come in
    ``result.json``'s order.
    """

    model_config = ConfigDict(arbitrary_types_allowed=True, extra="forbid")

    schema_version: int = Field(SCHEMA_VERSION, description="result.json schema version")
    status: RunStatus = Field(description="how the run ended (module doc of explore.app.results)")
    reason: str | None = Field(None, description="why it did not succeed")
    safety_trips: list[dict[str, Any]] = Field(
        default_factory=list,
        description="every trip of the safety monitor: skill, primitive, state, time_s, kind, reason")
    degraded_reasons: list[str] = Field(default_factory=list,
                                        description="why a degraded run is not a success, one line per trip")
    seed: int | None = Field(None, description="the run's seed")
    plan: str | None = Field(None, description="the plan's name")
    file_versions: dict[str, str] = Field(default_factory=dict,
                                          description="sha256 hex of every plan / skill / scene file used")
    contacts: list[_ContactItem] = Field(default_factory=list, description="the contacts, in time order")
    estimates: dict[str, Any] = Field(default_factory=dict,
                                      description="edges, corners and values (world frame, m)")
    alignment: dict[str, float | None] = Field(default_factory=dict,
                                               description="latest alignment scores, 0..10")
    recognition: dict[str, Any] = Field(default_factory=dict, description="recognition output")
    sim_time_s: float = Field(0.0, description="simulated time, s")
    wall_time_s: float = Field(0.0, description="wall time, s")
    first_tick_wall_s: float | None = Field(
        None, description="process start to the first control tick, s (explore.app.startup)")
    max_force_n: float = Field(0.0, description="largest contact force magnitude seen, N")
    counts: dict[str, int] = Field(default_factory=dict,
                                   description="contacts per kind (ts, fts); derived from contacts unless given")
    extra: dict[str, Any] = Field(default_factory=dict, description="free-form JSON-safe extras")

    def __init__(self, status: RunStatus | None = None, /, **data: Any) -> None:
        if status is not None:
            if "status" in data:
                raise TypeError("RunResult() got multiple values for 'status'")
            data["status"] = status
        try:
            super().__init__(**data)
        except ValidationError as exc:
            err = exc.errors(include_url=False)[0]
            where = ".".join(str(p) for p in err["loc"])
            if err["type"] == "value_error":  # ours: the message names its field
                raise ValueError(str(err["msg"]).removeprefix("Value error, ")) from None
            kind = TypeError if err["type"] in ("missing", "extra_forbidden") else ValueError
            raise kind(f"RunResult {where}: {err['msg'].lower()}") from None

    @field_validator("status", mode="before")
    @classmethod
    def _known_status(cls, status: Any) -> Any:
        if status not in RUN_STATUSES:
            raise ValueError(f"status must be one of {RUN_STATUSES}, got {status!r}")
        return status

    @field_validator("contacts", mode="before")
    @classmethod
    def _typed_contacts(cls, contacts: Iterable[Any]) -> list[Contact]:
        return [_contact(c, i) for i, c in enumerate(contacts)]

    @model_validator(mode="after")
    def _derived_counts(self) -> "RunResult":
        if not self.counts:
            kinds = [c.kind for c in self.contacts]
            self.counts = {"ts": kinds.count(ContactKind.TS), "fts": kinds.count(ContactKind.FTS)}
        return self

    # -- convenience ----------------------------------------------------------------------
    @classmethod
    def from_run(
        cls,
        status: RunStatus,
        *,
        estimate: Any = None,
        seed: int | None = None,
        plan: str | None = None,
        files: Iterable[str | Path] = (),
        files_relative_to: str | Path | None = None,
        sim_time_s: float = 0.0,
        wall_time_s: float = 0.0,
        first_tick_wall_s: float | None = None,
        max_force_n: float | None = None,
        recognition: Mapping[str, Any] | None = None,
        reason: str | None = None,
        extra: Mapping[str, Any] | None = None,
        safety_trips: Iterable[Mapping[str, Any]] = (),
    ) -> "RunResult":
        """A result from the planner's ``ShapeEstimate`` and the run's bookkeeping.

        ``max_force_n`` defaults to the largest ``force_n`` among the estimate's contacts.
        A ``"success"`` with any ``safety_trips`` becomes ``"degraded"`` (:func:`run_status`).
        """
        trips = [to_jsonable(dict(t)) for t in safety_trips]
        status, degraded = run_status(status, trips)
        contacts = list(getattr(estimate, "contacts", []) or [])
        if max_force_n is None:
            forces = [float(c.force_n) for c in contacts if math.isfinite(float(c.force_n))]
            max_force_n = max(forces, default=0.0)
        estimates = {
            "edges": list(getattr(estimate, "edges", []) or []),
            "corners": list(getattr(estimate, "corners", []) or []),
            "values": dict(getattr(estimate, "values", {}) or {}),
        }
        return cls(
            status=status,
            seed=seed,
            plan=plan,
            file_versions=file_versions(files, files_relative_to),
            contacts=contacts,
            estimates=to_jsonable(estimates),
            alignment=to_jsonable(dict(getattr(estimate, "scores", {}) or {})),
            recognition=to_jsonable(dict(recognition or {})),
            sim_time_s=float(sim_time_s),
            wall_time_s=float(wall_time_s),
            first_tick_wall_s=None if first_tick_wall_s is None else float(first_tick_wall_s),
            max_force_n=float(max_force_n),
            reason=reason,
            extra=to_jsonable(dict(extra or {})),
            safety_trips=trips,
            degraded_reasons=degraded,
        )

    @property
    def real_time_factor(self) -> float | None:
        """Simulated seconds per wall second (``None`` without a wall time)."""
        if not self.wall_time_s > 0:
            return None
        return self.sim_time_s / self.wall_time_s

    @property
    def timings(self) -> dict[str, float | None]:
        out = {
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "real_time_factor": self.real_time_factor,
        }
        if self.first_tick_wall_s is not None:
            out["first_tick_wall_s"] = self.first_tick_wall_s
        return out

    # -- (de)serialisation ----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The ``result.json`` content: the fields in their order, the times under
        ``timings`` (:attr:`timings`), plain JSON through :func:`explore.io.to_jsonable`
        (NaN → ``null``, numpy → lists and numbers, contacts → their ``to_dict()``)."""
        out: dict[str, Any] = {}
        for name in type(self).model_fields:
            if name == _TIMING_FIELDS[0]:
                out["timings"] = self.timings
            elif name not in _TIMING_FIELDS:
                out[name] = getattr(self, name)
        return to_jsonable(out)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "RunResult":
        """The result of a ``result.json``; one of schema 1 or 2 gets today's status names
        (:func:`upgraded_status`) and schema version. A ``null`` where a mapping or list
        belongs reads as an empty one, a ``null`` ``max_force_n`` as NaN."""
        timings = data.get("timings") or {}
        version = int(data.get("schema_version", SCHEMA_VERSION))
        if version > SCHEMA_VERSION:
            raise ValueError(f"result schema version {version} is newer than this code's "
                             f"({SCHEMA_VERSION})")
        status = data["status"]
        if version < 3:
            status = upgraded_status(status, data.get("reason"))
            version = SCHEMA_VERSION if status != data["status"] else version
        mf = data.get("max_force_n")
        return cls(
            status=status,
            seed=data.get("seed"),
            plan=data.get("plan"),
            file_versions=dict(data.get("file_versions") or {}),
            contacts=list(data.get("contacts") or []),
            estimates=dict(data.get("estimates") or {}),
            alignment=dict(data.get("alignment") or {}),
            recognition=dict(data.get("recognition") or {}),
            sim_time_s=float(timings.get("sim_time_s") or 0.0),
            wall_time_s=float(timings.get("wall_time_s") or 0.0),
            first_tick_wall_s=timings.get("first_tick_wall_s"),
            max_force_n=math.nan if mf is None else float(mf),
            counts=dict(data.get("counts") or {}),
            reason=data.get("reason"),
            extra=dict(data.get("extra") or {}),
            safety_trips=list(data.get("safety_trips") or []),
            degraded_reasons=list(data.get("degraded_reasons") or []),
            schema_version=version,
        )

    def write(self, path: str | Path) -> Path:
        """:func:`write_result_json` of this result."""
        return write_result_json(path, self)


def result_json_schema() -> dict[str, Any]:
    """The JSON schema of a ``result.json`` (:meth:`RunResult.to_dict`'s layout):
    :meth:`RunResult.model_json_schema` (the model's fields) with the times under
    ``timings`` (and ``real_time_factor``) and ``null`` allowed for a float (NaN, ±inf)."""
    schema = RunResult.model_json_schema()
    props = schema["properties"]
    timings = {k: _or_null(props[k]) for k in _TIMING_FIELDS}
    timings["real_time_factor"] = {**_NUMBER_OR_NULL, "description": "sim_time_s / wall_time_s"}
    out: dict[str, Any] = {}
    for name, prop in props.items():
        if name == _TIMING_FIELDS[0]:
            out["timings"] = {"type": "object", "properties": timings,
                              "required": ["sim_time_s", "wall_time_s", "real_time_factor"]}
        elif name not in _TIMING_FIELDS:
            out[name] = _or_null(prop)
    return {**schema, "title": "result.json", "properties": out,
            "description": "What one run of explore leaves beside its .rrd (explore.app.results)."}


def _or_null(prop: dict[str, Any]) -> dict[str, Any]:
    """A float's schema that also takes ``null`` (:func:`explore.io.to_jsonable` writes NaN so)."""
    if prop.get("type") != "number":
        return prop
    rest = {k: v for k, v in prop.items() if k != "type"}
    return {**_NUMBER_OR_NULL, **rest}
