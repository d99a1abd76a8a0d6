"""The shipped sensor presets (``sim/sensors/*.yaml``) and their loader.

The models of a sensor file (:class:`explore.specs.SensorFile`) are the ground floor's; the
presets are the simulator's files, so their registry lives here, next to them.
"""
from __future__ import annotations

from pathlib import Path

from explore.config import ShippedFiles, load_model
from explore.specs import SensorFile

__all__ = ["SENSOR_FILES", "load_sensor_file"]

SENSOR_FILES = ShippedFiles("sensor", Path(__file__).resolve().parent / "sensors")


def load_sensor_file(name_or_path: str | Path) -> SensorFile:
    """Load a shipped sensor preset by name (``wts0614``) or any sensor YAML by path."""
    return load_model(SENSOR_FILES.resolve(name_or_path), SensorFile)
