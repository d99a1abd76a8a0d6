"""The module-level API of tactile perception: the default :class:`TactilePerception` of a
spec (its sensor file's parameters; cached) and the one-call functions built on it."""
from __future__ import annotations

from typing import Literal

from numpy.typing import NDArray

from explore.haptic.tactile.features import BoundaryEdge, FloatArray, TactileFeatures
from explore.haptic.tactile.perception import TactilePerception
from explore.specs import TactileSensorSpec
from explore.types import TactileFrame

__all__ = ["perception_for", "calibrate", "extract_features", "features_from_pressure", "boundary_edges"]

_PERCEPTION_BY_ID: dict[int, tuple[TactileSensorSpec, TactilePerception]] = {}
_CACHE_MAX = 32


def perception_for(spec: TactileSensorSpec) -> TactilePerception:
    """The default :class:`TactilePerception` of a spec (cached; identity lookup first)."""
    hit = _PERCEPTION_BY_ID.get(id(spec))
    if hit is not None and hit[0] is spec:
        return hit[1]
    if len(_PERCEPTION_BY_ID) >= _CACHE_MAX:
        _PERCEPTION_BY_ID.pop(next(iter(_PERCEPTION_BY_ID)))
    tp = TactilePerception(spec)
    _PERCEPTION_BY_ID[id(spec)] = (spec, tp)  # holding spec keeps its id from being reused
    return tp


def calibrate(frame: TactileFrame, *, nan_policy: Literal["raise", "zero"] = "raise") -> FloatArray:
    """Pressure image (rows, cols) in Pa of a raw frame: characteristic curve + threshold.

    ``spec.counts_to_pressure`` inverts the sensor's characteristic curve (seed 003, 3.1.1);
    taxels below ``spec.threshold_counts`` read 0 Pa; counts beyond the ADC range are clipped
    (negative → 0, above the maximum → saturation pressure). A wrong shape raises
    :class:`~explore.errors.SensorError`; non-finite taxels raise it too unless
    ``nan_policy="zero"``, which reads them as 0 Pa.
    """
    return perception_for(frame.spec).calibrate(frame.counts, nan_policy=nan_policy)


def extract_features(frame: TactileFrame) -> TactileFeatures:
    """Features of one raw frame with the spec's default :class:`TactilePerception`."""
    return perception_for(frame.spec).process(frame)


def features_from_pressure(pressure: NDArray, spec: TactileSensorSpec) -> TactileFeatures:
    """Features of a calibrated pressure image (Pa) with the spec's default perception."""
    return perception_for(spec).features(pressure)


def boundary_edges(mask: NDArray, spec: TactileSensorSpec) -> list[BoundaryEdge]:
    """Seed-000 boundary edges of a binary contact mask (rows, cols)."""
    return perception_for(spec).boundary_edges(mask)
