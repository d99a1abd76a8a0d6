"""Bad option values as one-line errors (:class:`~explore.errors.ConfigError`), before a
command builds anything: seeds, seconds, counts, output folders."""
from __future__ import annotations

import math
import os
from pathlib import Path

from explore.errors import ConfigError


def _check_seed(seed: int | None, option: str = "--seed") -> None:
    if seed is not None and seed < 0:
        raise ConfigError(f"{option} must be a non-negative integer, got {seed}")


def _check_seconds(value: float | None, option: str) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{option} must be a positive number of seconds, got {value:g}")


def _check_at_least(value: int | None, least: int, option: str) -> None:
    if value is not None and value < least:
        raise ConfigError(f"{option} must be >= {least}, got {value}")


def _writable_folder(folder: Path, option: str) -> None:
    """``folder`` exists as a writable folder or can be made (nothing is created here)."""
    existing = folder.absolute()
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise ConfigError(f"{option}: '{existing}' is a file, expected a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"{option}: folder '{existing}' is not writable")
