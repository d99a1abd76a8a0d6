"""Synthetic tactile frames with known answers, rendered through the sensor's curve.

A shape is a pressure field ``f(x, y) -> Pa`` over the pad surface frame (metres). It is
averaged over ``sub × sub`` points per taxel, optionally blurred with the foam's Gaussian
point spread (in taxel units, like ``sim.tactile_array``), mapped to counts with
``spec.pressure_to_counts``, optionally given Gaussian count noise, rounded and clipped to
the ADC range: the same read-out as the simulator, without PyBullet.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from scipy.ndimage import gaussian_filter

from explore.specs import TactileSensorSpec
from explore.types import TactileFrame

Field = Callable[[np.ndarray, np.ndarray], np.ndarray]


def render_pressure(spec: TactileSensorSpec, field: Field, *, sub: int = 5, psf: bool = True) -> np.ndarray:
    """(rows, cols) taxel pressure (Pa) of a pressure field, area-averaged per taxel."""
    P = spec.pitch_m
    k = (np.arange(sub) + 0.5) / sub - 0.5  # sub-sample offsets within a taxel, in pitches
    c = spec.taxel_centres_m()  # (rows, cols, 2)
    X = c[:, :, 0][:, :, None, None] + k[None, None, None, :] * P
    Y = c[:, :, 1][:, :, None, None] + k[None, None, :, None] * P
    X, Y = np.broadcast_arrays(X, Y)
    p = field(X, Y).mean(axis=(2, 3))
    if psf and spec.psf_sigma_m > 0.0:
        p = gaussian_filter(p, spec.psf_sigma_m / P, mode="reflect")
    return p


def quantise(spec: TactileSensorSpec, pressure: np.ndarray, rng: np.random.Generator | None = None,
             noise_counts: float = 0.0) -> np.ndarray:
    """Counts of a pressure image: characteristic curve, noise, rounding, ADC clipping."""
    c = spec.pressure_to_counts(pressure)
    if rng is not None and noise_counts > 0.0:
        c = c + rng.normal(0.0, noise_counts, size=c.shape)
    return np.clip(np.rint(c), 0, spec.max_counts).astype(np.int64)


def frame(spec: TactileSensorSpec, field: Field, *, psf: bool = True, rng: np.random.Generator | None = None,
          noise_counts: float = 0.0, time_s: float = 0.0) -> TactileFrame:
    return TactileFrame(quantise(spec, render_pressure(spec, field, psf=psf), rng, noise_counts), time_s, spec)


# --- shapes (pressure fields) ---------------------------------------------------------


def line(angle_rad: float, point=(0.0, 0.0), width_m: float = 0.002, pressure_pa: float = 40_000.0,
         t_range: tuple[float, float] | None = None, slope_pa_per_m: float = 0.0) -> Field:
    """A band of ``width_m`` through ``point`` at ``angle_rad``; optionally only for
    ``t`` (position along the line from ``point``) in ``t_range``, with pressure rising by
    ``slope_pa_per_m`` along ``t`` (a partial or unevenly loaded edge)."""
    d = np.array([np.cos(angle_rad), np.sin(angle_rad)])

    def f(X, Y):
        u, v = X - point[0], Y - point[1]
        t = u * d[0] + v * d[1]
        s = -u * d[1] + v * d[0]
        inside = np.abs(s) <= width_m / 2.0
        if t_range is not None:
            inside &= (t >= t_range[0]) & (t <= t_range[1])
        return np.where(inside, np.maximum(pressure_pa + slope_pa_per_m * t, 0.0), 0.0)

    return f


def half_plane(normal_angle_rad: float, point=(0.0, 0.0), pressure_pa: float = 40_000.0) -> Field:
    """Pressure on the side of the line through ``point`` that ``normal_angle_rad`` points to."""
    n = np.array([np.cos(normal_angle_rad), np.sin(normal_angle_rad)])

    def f(X, Y):
        return np.where((X - point[0]) * n[0] + (Y - point[1]) * n[1] >= 0.0, pressure_pa, 0.0)

    return f


def quadrant(vertex, normal_a_rad: float, normal_b_rad: float, pressure_pa: float = 40_000.0) -> Field:
    """The intersection of two half-planes through ``vertex``: an object corner."""
    fa = half_plane(normal_a_rad, vertex, 1.0)
    fb = half_plane(normal_b_rad, vertex, 1.0)
    return lambda X, Y: pressure_pa * fa(X, Y) * fb(X, Y)


def disc(centre=(0.0, 0.0), radius_m: float = 0.004, pressure_pa: float = 40_000.0) -> Field:
    def f(X, Y):
        return np.where((X - centre[0]) ** 2 + (Y - centre[1]) ** 2 <= radius_m ** 2, pressure_pa, 0.0)

    return f


def uniform(pressure_pa: float) -> Field:
    return lambda X, Y: np.full(np.shape(X), float(pressure_pa))
