"""One exception hierarchy for the whole framework.

Every error a user can cause by bad input is an :class:`ExploreError`; the CLI prints
``str(err)`` on one line and exits non-zero instead of showing a traceback.
"""
from __future__ import annotations

from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import Iterable

__all__ = [
    "ExploreError",
    "ConfigError",
    "Location",
    "SimulationError",
    "IKError",
    "UnreachablePoseError",
    "SensorError",
    "did_you_mean",
]


@dataclass(frozen=True)
class Location:
    """Where in a file something is: 1-based line and column, and the dotted key path."""

    file: str | None = None
    line: int | None = None
    column: int | None = None
    key: str | None = None

    def __str__(self) -> str:
        parts = []
        if self.file is not None:
            parts.append(str(self.file))
        if self.line is not None:
            parts.append(str(self.line))
        return ":".join(parts)


class ExploreError(Exception):
    """Base of every error the framework raises on purpose."""


class ConfigError(ExploreError):
    """A declarative file (robot, sensor, scene, object, skill, plan) is malformed.

    The message reads ``file:line: key: what was wrong (what was expected)``.
    """

    def __init__(self, message: str, location: Location | None = None) -> None:
        self.location = location or Location()
        self.reason = message
        super().__init__(self._format())

    def _format(self) -> str:
        where = str(self.location)
        key = f"'{self.location.key}': " if self.location.key else ""
        return f"{where}: {key}{self.reason}" if where else f"{key}{self.reason}"


class SimulationError(ExploreError):
    """The simulated world could not be built or stepped (bad URDF, missing link, ...)."""


class SensorError(ExploreError):
    """A sensor reading is unusable (NaN frame, wrong shape, saturated beyond recovery)."""


class IKError(ExploreError):
    """Inverse kinematics did not converge."""


class UnreachablePoseError(IKError):
    """The requested pose lies outside the arm's reach or joint limits."""


def did_you_mean(word: str, choices: Iterable[object]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices``, or a list of the valid ones."""
    choices = sorted(set(str(c) for c in choices))
    close = get_close_matches(str(word), choices, n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    if not choices:
        return ""
    if len(choices) <= 12:
        return " (expected one of: " + ", ".join(choices) + ")"
    return " (expected one of: " + ", ".join(choices[:12]) + ", ...)"


def _relpath(path: str | Path) -> str:
    p = Path(path)
    try:
        return str(p.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(p)
