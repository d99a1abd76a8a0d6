"""Synthetic tactile frames of simple shapes (the line and corner of seed 004, Fig. 12).

A shape is an indicator function on the pad plane (pad axes: x along the 14 columns, y along
the 6 rows, origin at the centre of the active area, metres); a frame is the covered fraction
of every taxel (8 × 8 sub-samples), spread by a Gaussian point-spread function (σ in taxels,
the WTS 0614 preset's 0.44) and scaled to ADC counts. Used by the rotation test (a line or a
corner turned 0-350° in 10° steps) and the two-class sanity test; no physics.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

__all__ = ["corner", "disc", "line", "render", "rotation_sweep"]

ROWS, COLS, PITCH_M = 6, 14, 0.0034  # WTS 0614 (sim/sensors/wts0614.yaml)
Shape = Callable[[NDArray, NDArray], NDArray]


def _rotated(x: NDArray, y: NDArray, angle_rad: float, cx: float, cy: float) -> tuple[NDArray, NDArray]:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    dx, dy = x - cx, y - cy
    return c * dx + s * dy, -s * dx + c * dy


def line(angle_rad: float, width_m: float = 0.007, cx: float = 0.0, cy: float = 0.0) -> Shape:
    """An infinite straight ridge ``width_m`` wide through (cx, cy) at ``angle_rad`` to x."""
    def f(x: NDArray, y: NDArray) -> NDArray:
        _, v = _rotated(x, y, angle_rad, cx, cy)
        return np.abs(v) <= width_m / 2
    return f


def corner(angle_rad: float, cx: float = 0.0, cy: float = 0.0, opening_deg: float = 90.0) -> Shape:
    """A convex corner (wedge of ``opening_deg``) with its apex at (cx, cy), bisector at
    ``angle_rad`` + opening/2 from x."""
    half = math.radians(opening_deg) / 2

    def f(x: NDArray, y: NDArray) -> NDArray:
        u, v = _rotated(x, y, angle_rad + half, cx, cy)
        return (u > 0) & (np.abs(np.arctan2(v, u)) <= half)
    return f


def disc(radius_m: float, cx: float = 0.0, cy: float = 0.0) -> Shape:
    def f(x: NDArray, y: NDArray) -> NDArray:
        return (x - cx) ** 2 + (y - cy) ** 2 <= radius_m ** 2
    return f


def render(shape: Shape, *, peak_counts: float = 2000.0, psf_sigma_px: float = 0.44, noise_counts: float = 0.0,
           rng: np.random.Generator | None = None, sub: int = 8) -> NDArray:
    """(6, 14) uint16 counts of ``shape`` pressed on the WTS 0614."""
    xs = (np.arange(COLS * sub) + 0.5) / sub * PITCH_M - COLS * PITCH_M / 2
    ys = (np.arange(ROWS * sub) + 0.5) / sub * PITCH_M - ROWS * PITCH_M / 2
    X, Y = np.meshgrid(xs, ys)
    cover = shape(X, Y).astype(float).reshape(ROWS, sub, COLS, sub).mean(axis=(1, 3))
    if psf_sigma_px > 0:
        cover = gaussian_filter(cover, psf_sigma_px, mode="reflect")
    counts = peak_counts * cover
    if noise_counts > 0:
        counts = counts + noise_counts * (rng or np.random.default_rng(0)).standard_normal(counts.shape)
    return np.clip(np.rint(counts), 0, 4095).astype(np.uint16)


def rotation_sweep(kind: str, step_deg: float = 10.0) -> NDArray:
    """Frames of a line or a corner through the pad centre turned 0, 10, ..., 350°: (36, 6, 14)."""
    make = {"line": line, "corner": corner}[kind]
    return np.stack([render(make(math.radians(a))) for a in np.arange(0.0, 360.0, step_deg)])
