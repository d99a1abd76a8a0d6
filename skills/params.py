"""The parameters of a skill file: their schema (:class:`ParamSpec`: ``type``, ``unit``,
``default``, ``min``/``max``, ``choices``, ``nonzero``), the parameters every skill has
(:data:`RESERVED_PARAMS`), and given values checked against them (:func:`bind_params`).
The file format around them is :mod:`skills.spec` (which re-exports these names).
"""
from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import model_validator

from explore.config import StrictModel
from explore.errors import ConfigError, Location, did_you_mean

__all__ = ["ParamType", "ParamSpec", "RESERVED_PARAMS", "bind_params"]

ParamType = Literal["float", "int", "bool", "str", "vec3", "list", "dict", "pose"]


class ParamSpec(StrictModel):
    """One parameter of a skill."""

    model_config = {"title": "parameter"}
    type: ParamType
    unit: str | None = None
    default: Any = None
    min: float | None = None
    max: float | None = None
    choices: list[Any] | None = None
    nonzero: bool = False
    description: str = ""

    @model_validator(mode="after")
    def _nonzero_only_for_vec3(self) -> "ParamSpec":
        if self.nonzero and self.type != "vec3":
            raise ValueError(f"nonzero applies to type vec3 (a direction), not {self.type}")
        return self

    @property
    def required(self) -> bool:
        return "default" not in self.model_fields_set

    def describe(self) -> dict[str, Any]:
        d = {"type": self.type, "unit": self.unit, "default": self.default, "min": self.min,
             "max": self.max, "description": self.description}
        if self.choices is not None:
            d["choices"] = list(self.choices)
        if self.nonzero:
            d["nonzero"] = True
        if self.required:
            d["required"] = True
        return d


#: Parameters every skill has (added when the file does not declare them).
RESERVED_PARAMS: dict[str, ParamSpec] = {
    "force_limit_n": ParamSpec(type="float", unit="N", default=20.0, min=0.5, max=150.0,
                               description="F/T force above which the skill fails and the arm retracts"),
    "timeout_s": ParamSpec(type="float", unit="s", default=600.0, min=0.1, max=36000.0,
                           description="sim-time limit of one run"),
}



def _coerce(spec: ParamSpec, value: Any, name: str, loc: Location | None) -> Any:
    """``value`` as a value of the parameter's type, or a located ConfigError."""
    t = spec.type

    def bad(msg: str) -> ConfigError:
        return ConfigError(f"parameter '{name}': {msg}", loc)

    def numbers(v: Any, n: int) -> list[float] | None:
        """``v`` as ``n`` finite floats, or None."""
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            return None
        try:
            out = [float(x) for x in v]
        except OverflowError:  # an integer beyond float range
            return None
        return out if all(math.isfinite(x) for x in out) else None

    if t == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise bad(f"expected a number, got {value!r}")
        floats = numbers([value], 1)
        if floats is None:
            raise bad(f"expected a finite number, got {value!r}")
        value = floats[0]
    elif t == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise bad(f"expected an integer, got {value!r}")
    elif t == "bool":
        if not isinstance(value, bool):
            raise bad(f"expected true or false, got {value!r}")
    elif t == "str":
        if not isinstance(value, str):
            raise bad(f"expected a string, got {value!r}")
        if spec.choices is not None and value not in spec.choices:
            raise bad(f"{value!r} is not a valid choice" + did_you_mean(value, [str(c) for c in spec.choices]))
    elif t == "vec3":
        floats = numbers(value, 3)
        if floats is None:
            raise bad(f"expected three finite numbers [x, y, z], got {value!r}")
        if spec.nonzero and not math.fsum(x * x for x in floats) > 1e-18:
            raise bad(f"a direction must not be the zero vector, got {value!r}")
        value = floats
    elif t == "list":
        if not isinstance(value, (list, tuple)):
            raise bad(f"expected a list, got {value!r}")
        value = list(value)
    elif t == "dict":
        if not isinstance(value, dict):
            raise bad(f"expected a mapping, got {value!r}")
    elif t == "pose":
        if value is not None:
            shape = f"expected {{xyz: [x, y, z], rpy_deg: [r, p, y]}} or null, got {value!r}"
            if not isinstance(value, dict) or "xyz" not in value or set(value) - {"xyz", "rpy_deg", "quat_xyzw"}:
                raise bad(shape)
            if "rpy_deg" in value and "quat_xyzw" in value:
                raise bad("give rpy_deg or quat_xyzw, not both")
            for key, n in (("xyz", 3), ("rpy_deg", 3), ("quat_xyzw", 4)):
                if key in value and numbers(value[key], n) is None:
                    raise bad(f"{key}: expected {n} finite numbers, got {value[key]!r}")
            if "quat_xyzw" in value and not math.fsum(x * x for x in numbers(value["quat_xyzw"], 4) or []) > 1e-12:
                raise bad(f"quat_xyzw: a zero quaternion is no rotation, got {value['quat_xyzw']!r}")
    if t in ("float", "int"):
        if spec.min is not None and value < spec.min:
            raise bad(f"{value} is below the minimum {spec.min:g}" + (f" {spec.unit}" if spec.unit else ""))
        if spec.max is not None and value > spec.max:
            raise bad(f"{value} is above the maximum {spec.max:g}" + (f" {spec.unit}" if spec.unit else ""))
    return value


def bind_params(skill_name: str, params: dict[str, ParamSpec], given: dict[str, Any],
                location: Location | None = None) -> dict[str, Any]:
    """Given values checked and completed with the defaults; problems are ConfigErrors at
    ``location`` (the caller's file and line, e.g. a plan leaf)."""
    if not isinstance(given, dict):
        raise ConfigError(f"parameters of '{skill_name}' must be a mapping, got {type(given).__name__}", location)
    out: dict[str, Any] = {}
    for k, v in given.items():
        if k not in params:
            raise ConfigError(f"'{k}' is not a parameter of skill '{skill_name}'" + did_you_mean(str(k), params),
                              location)
        out[k] = _coerce(params[k], v, k, location)
    for k, spec in params.items():
        if k not in out:
            if spec.required:
                raise ConfigError(f"skill '{skill_name}' needs parameter '{k}'", location)
            out[k] = spec.default
    if "force_n" in out and isinstance(out["force_n"], (int, float)) and out["force_n"] > out["force_limit_n"]:
        raise ConfigError(f"parameter 'force_n' {out['force_n']:g} N is above force_limit_n "
                          f"{out['force_limit_n']:g} N", location)
    return out
