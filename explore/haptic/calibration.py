"""Calibration of a tactile matrix from a recording of presses (``explore calibrate``).

Input: raw frames ``(N, rows, cols)`` in counts, the F/T normal force ``(N,)`` at each frame
(zeroed: :func:`zeroed_normal_force`), and the sensor file's geometry (rows, cols, pitch,
pad size, ADC bits, threshold). Output: one frozen :class:`CalibrationResult`.

The model (the simulator's, ``sim/tactile_array.py``): taxel ``k`` under pressure ``p_k`` reads
``c_k = c_max (1 − exp(−g_k p_k / p_c)) + N(0, σ_n)``, rounded, clipped to ``[0, c_max]``; the
pressure image is the contact's pressure spread by a Gaussian PSF of ``σ_psf``. What is
fitted, and from which frames (the frames are sorted by what they show):

- **unloaded frames** (every taxel below the threshold and the F/T force within its noise):
  the F/T zero (:func:`zeroed_normal_force`), and the read-out noise ``σ_n``: the maximum
  likelihood σ of a zero-mean normal rounded to integers and clipped at 0 (an unloaded taxel
  reads ``max(0, rint(N(0, σ_n)))``, so the plain standard deviation of its counts is biased
  low), ``scipy.optimize.minimize_scalar``;
- **dead / stuck taxels**: a taxel whose reading never changes over the recording, or that
  stays below the threshold in the flat presses while the others are loaded; "dead" at or
  below the threshold, "stuck" above it. They are left out of every fit below;
- **flat presses** (a flat plate over the whole pad face: at least ``flat_fraction`` of the
  live taxels active): the pressure is uniform over the pad face, ``p = F / A_pad`` (the
  pad's whole face, its blind border included, carries the force), so each taxel's own
  curve scale ``s_k = p_c / g_k`` is identified: ``c = c_max (1 − exp(−p / s_k))``, fitted
  per taxel by ``scipy.optimize.least_squares`` (saturated readings left out). Only
  ``s_k`` is identifiable from counts and force: ``p_c`` and ``g_k`` are split by fixing
  the gauge — ``p_c`` is the median of ``s_k`` over the live taxels, so the gains have median
  1 (a few taxels off by a gain error keep the curve scale the typical taxel's).
  ``c_max`` is ``2**adc_bits − 1`` in a sensor file; with ``fit_c_max`` it is fitted too
  (one value for every taxel) and reported: it is identifiable only from presses into the
  curve's bend (``p`` of the order of ``p_c``), its standard error says how well;
- **point contacts** (a sphere of known radius ``indenter_radius_m`` wholly on the active
  area: a compact imprint whose peak is off the array's outer ring): the PSF σ. Each frame's
  pressure before the spread is the sphere's cap ``w_k = max(0, h − (r − √(r² − d_k²)))`` at
  the taxel centres (``d_k`` from the contact point, ``h`` the depth of the cap, one for all
  frames; ``r`` fitted too, started at the given radius: the foam's — and Bullet's ray
  cast's — footprint of a small sphere is wider than its geometry's), scaled to the frame's
  amplitude; spread by ``scipy.ndimage.gaussian_filter``
  (σ in taxels, ``mode="reflect"``: mass-preserving) and read through each taxel's fitted
  curve. ``σ_psf``, ``h``, ``r`` and per frame (contact point, amplitude) are fitted to the counts
  by one ``least_squares``; its amplitude free, the fit needs no force, so the force
  balance ``Σ p_k A_taxel = F`` is a check (a residual), not an input.

Residuals reported: rms counts of the flat and point fits, the relative rms of the force
balance in flat presses (``mean p × A_pad`` vs F) and point contacts (``Σ p A_taxel`` vs F).
Tolerances measured on simulated recordings are in ``docs/calibration.md``.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize, sparse
from scipy.ndimage import gaussian_filter
from scipy.stats import norm

from explore.errors import SensorError
from explore.specs import TactileSensorSpec

__all__ = ["CalibrationError", "CalibrationResult", "fit_calibration", "zeroed_normal_force",
           "force_at_frames", "calibrated_spec"]


class CalibrationError(SensorError):
    """A recording cannot give a parameter (too few presses of a kind, wrong frame size)."""


#: fewest frames of each kind the fit accepts
MIN_UNLOADED_FRAMES = 10
MIN_FLAT_PRESSES = 2  # distinct force levels: one would fit any curve scale exactly
MIN_POINT_FRAMES = 4
_SATURATED = 0.98  # readings above this fraction of c_max are left out of the fits (clipping)
_MAX_POINT_FRAMES = 60  # point frames used by the PSF fit (evenly picked): its cost grows with them


@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`fit_calibration` found (units in the names; the array and the mappings
    are read-only)."""

    curve_pressure_pa: float          # p_c: the median taxel's curve scale
    c_max: float                      # 2**adc_bits − 1 unless fitted
    c_max_fitted: bool
    c_max_std: float                  # standard error of a fitted c_max (nan when fixed)
    taxel_gain: NDArray               # (rows, cols) g_k = p_c / s_k, median 1; 1 on bad taxels
    dead_taxels: tuple[tuple[int, int], ...]
    stuck_taxels: tuple[tuple[int, int], ...]
    noise_counts: float
    psf_sigma_m: float
    cap_depth_m: float                # the point fit's h
    indenter_radius_m: float          # the point fit's effective sphere radius (started at the given one)
    ft_zero_n: float                  # subtracted from the F/T normal axis
    ft_sign: float                    # normal force = sign · (F_z − zero)
    frames: Mapping[str, int]         # how many frames of each kind were used
    presses: Mapping[str, int]        # distinct presses (runs of consecutive frames) of each kind
    residuals: Mapping[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict:
        """Plain data (JSON-able)."""
        return {
            "curve_pressure_pa": self.curve_pressure_pa, "c_max": self.c_max,
            "c_max_fitted": self.c_max_fitted,
            "c_max_std": None if math.isnan(self.c_max_std) else self.c_max_std,
            "taxel_gain": self.taxel_gain.tolist(), "dead_taxels": [list(t) for t in self.dead_taxels],
            "stuck_taxels": [list(t) for t in self.stuck_taxels], "noise_counts": self.noise_counts,
            "psf_sigma_m": self.psf_sigma_m, "cap_depth_m": self.cap_depth_m,
            "indenter_radius_m": self.indenter_radius_m, "ft_zero_n": self.ft_zero_n,
            "ft_sign": self.ft_sign, "frames": dict(self.frames), "presses": dict(self.presses),
            "residuals": dict(self.residuals),
        }


# --------------------------------------------------------------------------- the F/T
def force_at_frames(frame_time_s: ArrayLike, wrench_time_s: ArrayLike, values: ArrayLike,
                    period_s: float) -> NDArray:
    """``values`` (one per wrench sample) at each frame: the mean of the samples in the
    frame's period ``(t − period_s, t]``, or the nearest sample where none falls in it."""
    tf = np.asarray(frame_time_s, dtype=float)
    tw = np.asarray(wrench_time_s, dtype=float)
    v = np.asarray(values, dtype=float)
    if tw.size == 0:
        raise CalibrationError("the recording has no F/T samples")
    order = np.argsort(tw, kind="stable")
    tw, v = tw[order], v[order]
    csum = np.concatenate([[0.0], np.cumsum(v)])
    hi = np.searchsorted(tw, tf, side="right")
    lo = np.searchsorted(tw, tf - period_s, side="right")
    n = hi - lo
    mean = (csum[hi] - csum[lo]) / np.maximum(n, 1)
    near = np.clip(np.searchsorted(tw, tf), 0, tw.size - 1)
    prev = np.clip(near - 1, 0, tw.size - 1)
    near = np.where(np.abs(tw[prev] - tf) < np.abs(tw[near] - tf), prev, near)
    return np.where(n > 0, mean, v[near])


def _tactile_unloaded(frames: NDArray, threshold: float) -> NDArray:
    """Frames in which no taxel reaches the threshold; taxels that never change over the
    recording (stuck) are not looked at."""
    flat = frames.reshape(len(frames), -1)
    changing = np.ptp(flat, axis=0) > 0 if len(flat) else np.ones(flat.shape[1], dtype=bool)
    # all(axis=1) of a 2-D array is an array (numpy's stubs say "or a bool")
    return cast(NDArray, (flat[:, changing] < threshold).all(axis=1))


def zeroed_normal_force(force_z_n: ArrayLike, frames: ArrayLike, threshold_counts: float
                        ) -> tuple[NDArray, float, float, NDArray]:
    """The F/T normal force at each frame from the raw force along the pad normal.

    The raw reading holds the pad's weight (and the sensor's bias): its zero is the median
    over the frames in which no taxel reaches the threshold (stuck taxels left out). The sign follows the F/T
    convention (``sim/ft_sensor.py`` reports the wrench the pad exerts on the sensor: a press
    reads −F_z; other sensors +F_z): it is taken so that the frames with a tactile imprint
    read a positive force. Returns ``(normal force, zero, sign, unloaded)``, ``unloaded``
    the frames with no imprint and a force within 5 robust standard deviations of the zero.
    """
    fz = np.asarray(force_z_n, dtype=float)
    f = np.asarray(frames)
    quiet = _tactile_unloaded(f, threshold_counts)
    if quiet.sum() < MIN_UNLOADED_FRAMES:
        raise CalibrationError(
            f"{int(quiet.sum())} unloaded frames (no taxel at {threshold_counts:g} counts): the F/T zero and the "
            f"noise need at least {MIN_UNLOADED_FRAMES} (record the pad in free space first)")
    zero = float(np.median(fz[quiet]))
    loaded = ~quiet
    if not loaded.any():
        raise CalibrationError("no frame shows an imprint: the recording has no presses")
    sign = -1.0 if float(np.mean(fz[loaded] - zero)) < 0.0 else 1.0
    force = sign * (fz - zero)
    mad = float(np.median(np.abs(force[quiet])))
    unloaded = quiet & (np.abs(force) <= max(5.0 * 1.4826 * mad, 1e-9))
    return force, zero, sign, unloaded


# --------------------------------------------------------------------------- pieces
def _runs(mask: NDArray) -> int:
    """Number of runs of consecutive True values."""
    m = np.asarray(mask, dtype=np.int8)
    return int(np.count_nonzero(np.diff(np.concatenate([[0], m])) == 1))


def _noise_sigma(counts: NDArray) -> float:
    """ML σ of ``max(0, rint(N(0, σ)))`` readings (integers ≥ 0)."""
    c = np.asarray(counts, dtype=float).ravel()
    values, n = np.unique(np.clip(np.rint(c), 0, None), return_counts=True)

    def nll(log_s: float) -> float:
        s = math.exp(log_s)
        up = norm.cdf((values + 0.5) / s)
        down = np.where(values > 0, norm.cdf((values - 0.5) / s), 0.0)
        return -float(np.sum(n * np.log(np.maximum(up - down, 1e-300))))

    res = optimize.minimize_scalar(nll, bounds=(math.log(0.05), math.log(500.0)), method="bounded")
    return float(math.exp(res.x))


def _bad_taxels(frames: NDArray, threshold: float, candidates: NDArray) -> tuple[NDArray, NDArray]:
    """(dead, stuck) flat masks: constant over the recording, or below the threshold in
    most of the ``candidates`` frames (nearly all taxels loaded) while the others read."""
    flat = frames.reshape(len(frames), -1)
    constant = np.ptp(flat, axis=0) == 0
    value = flat[0]
    dead = constant & (value <= threshold)
    stuck = constant & (value > threshold)
    if candidates.any():
        silent = (flat[candidates] < threshold).mean(axis=0) >= 0.9
        dead |= silent & ~stuck
    return dead, stuck


def _curve(p: NDArray, s: NDArray, c_max: float) -> NDArray:
    return c_max * -np.expm1(-p / s)


def _fit_flat(counts: NDArray, pressure: NDArray, live: NDArray, c_max: float, fit_c_max: bool
              ) -> tuple[NDArray, float, float, float]:
    """Per-taxel scales ``s_k`` (live taxels) from flat frames: ``counts (F, n)`` at uniform
    ``pressure (F,)``. Returns (s (n,), c_max, its std, rms residual counts)."""
    idx = np.flatnonzero(live)
    C = counts[:, idx].astype(float)
    P = np.broadcast_to(pressure[:, None], C.shape)
    use = C < _SATURATED * c_max
    rows, cols = np.nonzero(use)
    c_obs = C[rows, cols]
    p_obs = P[rows, cols]
    if not np.all(np.bincount(cols, minlength=idx.size) >= 1):
        raise CalibrationError("a live taxel is saturated in every flat press: press more lightly")
    # start: each taxel's scale from its own readings (the inverse curve), median over frames
    inv = -p_obs / np.log1p(-np.minimum(c_obs, 0.999 * c_max) / c_max)
    s0 = np.array([np.median(inv[cols == k]) for k in range(idx.size)])
    s0 = np.where(np.isfinite(s0) & (s0 > 0), s0, np.nanmedian(s0[s0 > 0]))
    n_s = idx.size

    def residual(x: NDArray) -> NDArray:
        s = np.exp(x[:n_s])
        cm = x[n_s] if fit_c_max else c_max
        return _curve(p_obs, s[cols], cm) - c_obs

    x0 = np.log(s0)
    if fit_c_max:
        x0 = np.concatenate([x0, [c_max]])
    n_x = x0.size
    sp = sparse.lil_matrix((c_obs.size, n_x), dtype=np.int8)
    sp[np.arange(c_obs.size), cols] = 1
    if fit_c_max:
        sp[:, n_s] = 1
    res = optimize.least_squares(residual, x0, jac_sparsity=sp, method="trf", x_scale="jac")
    s = np.full(live.size, np.nan)
    s[idx] = np.exp(res.x[:n_s])
    rms = float(np.sqrt(np.mean(res.fun ** 2)))
    cm, cm_std = c_max, math.nan
    if fit_c_max:
        cm = float(res.x[n_s])
        J = res.jac.toarray() if sparse.issparse(res.jac) else np.asarray(res.jac)
        dof = max(1, c_obs.size - n_x)
        try:
            cov = np.linalg.inv(J.T @ J) * float(np.sum(res.fun ** 2)) / dof
            cm_std = float(math.sqrt(max(cov[n_s, n_s], 0.0)))
        except np.linalg.LinAlgError:
            cm_std = math.inf
    return s, cm, cm_std, rms


def _point_frames(frames: NDArray, threshold: float, live: NDArray, max_fraction: float = 0.3) -> NDArray:
    """Frames with a compact imprint (at most ``max_fraction`` of the taxels) whose peak is
    off the array's outer ring of taxels: the contact itself lies on the active area (its
    spread may reach the sides: the PSF model keeps the mass there, ``mode="reflect"``)."""
    n, R, C = frames.shape
    act = (frames >= threshold) & live.reshape(1, R, C)
    n_act = act.reshape(n, -1).sum(axis=1)
    ring = np.zeros((R, C), dtype=bool)
    ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
    peak = np.argmax(np.where(live[None, :], frames.reshape(n, -1), -1), axis=1)
    on_ring = ring.reshape(-1)[peak]
    return (n_act >= 1) & (n_act <= max_fraction * R * C) & ~on_ring


def _fit_psf(counts: NDArray, s: NDArray, live: NDArray, spec: TactileSensorSpec, c_max: float,
             indenter_radius_m: float) -> tuple[float, float, float, NDArray, float]:
    """σ_psf (m), cap depth h (m), the indenter's effective radius (m), per-frame amplitude
    (N: total taxel force) and the rms residual counts, from point-contact frames
    ``counts (F, rows, cols)``."""
    R, C = spec.rows, spec.cols
    pitch, area = spec.pitch_m, spec.taxel_area_m2
    centres = spec.taxel_centres_m().reshape(-1, 2)
    r0 = float(indenter_radius_m)
    F = len(counts)
    flat = counts.reshape(F, -1).astype(float)
    use = live[None, :] & (flat < _SATURATED * c_max)
    s_safe = np.where(live, s, 1.0)

    # start per frame: the pressure-weighted centroid and the taxel sum of the inverse curve
    p0 = np.where(use, -s_safe * np.log1p(-np.minimum(flat, 0.999 * c_max) / c_max), 0.0)
    p0 = np.where(flat >= spec.threshold_counts, p0, 0.0)
    tot = np.maximum(p0.sum(axis=1), 1e-12)
    xy0 = (p0 @ centres) / tot[:, None]
    a0 = p0.sum(axis=1) * area
    h_max = spec.foam_thickness_m

    def images(x: NDArray) -> NDArray:
        sig_px = x[0] / pitch
        h, r = x[1], x[2]
        out = np.empty((F, R * C))
        for j in range(F):
            cx, cy, la = x[3 + 3 * j: 6 + 3 * j]
            d2 = (centres[:, 0] - cx) ** 2 + (centres[:, 1] - cy) ** 2
            w = np.maximum(0.0, h - (r - np.sqrt(np.maximum(r * r - d2, 0.0))))
            w = np.where(d2 < r * r, w, 0.0)
            ws = w.sum()
            if ws <= 0.0:  # the cap reaches no taxel centre: put it all on the nearest one
                w = np.zeros(R * C)
                w[int(np.argmin(d2))] = 1.0
                ws = 1.0
            pre = (math.exp(la) / area) * (w / ws)
            img = gaussian_filter(pre.reshape(R, C), sig_px, mode="reflect") if sig_px > 1e-6 else pre.reshape(R, C)
            out[j] = img.ravel()
        return out

    def residual(x: NDArray) -> NDArray:
        model = _curve(images(x), s_safe[None, :], c_max)
        return (model - flat)[use]

    x0 = [max(spec.psf_sigma_m, 0.2 * pitch), min(spec.contact_recess_m, 0.9 * h_max), r0]
    lo = [0.02 * pitch, 1e-6, 0.25 * r0]
    hi = [3.0 * pitch, h_max, 4.0 * r0]
    half = np.array([C, R]) * pitch / 2.0 + np.asarray(spec.active_offset_m)
    for j in range(F):
        x0 += [xy0[j, 0], xy0[j, 1], math.log(max(a0[j], 1e-6))]
        lo += [-half[0], -half[1], math.log(1e-6)]
        hi += [half[0], half[1], math.log(1e4)]
    x0 = np.clip(np.array(x0), np.array(lo) + 1e-12, np.array(hi) - 1e-12)
    # each frame's residuals depend on the three globals and its own three parameters
    n_res = use.sum(axis=1)
    frame_of = np.repeat(np.arange(F), n_res)
    sp = sparse.lil_matrix((int(n_res.sum()), x0.size), dtype=np.int8)
    sp[:, :3] = 1
    for k in range(3):
        sp[np.arange(frame_of.size), 3 + 3 * frame_of + k] = 1
    res = optimize.least_squares(residual, x0, bounds=(lo, hi), jac_sparsity=sp, method="trf", x_scale="jac")
    amp = np.exp(res.x[5::3])
    return (float(res.x[0]), float(res.x[1]), float(res.x[2]), amp, float(np.sqrt(np.mean(res.fun ** 2))))


# --------------------------------------------------------------------------- the fit
def fit_calibration(frames: ArrayLike, normal_force_n: ArrayLike, spec: TactileSensorSpec, *,
                    unloaded: ArrayLike | None = None, indenter_radius_m: float = 0.003,
                    fit_c_max: bool = False, flat_fraction: float = 0.95,
                    ft_zero_n: float = 0.0, ft_sign: float = 1.0) -> CalibrationResult:
    """Fit the tactile model to a recording (module docstring).

    ``frames``: (N, rows, cols) raw counts; ``normal_force_n``: (N,) the F/T normal force at
    each frame, zeroed (:func:`zeroed_normal_force`, whose ``unloaded`` mask may be given);
    ``spec``: the sensor's file (its geometry, ADC bits and threshold are used; its curve,
    gains, noise and PSF are what is fitted). ``ft_zero_n`` and ``ft_sign`` are only
    reported. Raises :class:`CalibrationError` when a kind of press the fit needs is
    missing or too rare.

    Long because the fit is the module docstring's recipe read top to bottom: the steady
    frames, the kinds of press, the curve, the gains, the noise and the PSF, each step
    working on the selections and fits of the steps before it.
    """
    f = np.asarray(frames)
    force = np.asarray(normal_force_n, dtype=float)
    R, C = spec.rows, spec.cols
    if f.ndim != 3 or f.shape[1:] != (R, C):
        raise CalibrationError(f"frames of shape {tuple(f.shape[1:]) if f.ndim == 3 else f.shape} do not match "
                               f"sensor '{spec.name}' ({R}, {C})")
    if force.shape != (len(f),):
        raise CalibrationError(f"{force.shape[0] if force.ndim else 0} force values for {len(f)} frames")
    if not (np.all(np.isfinite(f)) and np.all(np.isfinite(force))):
        keep = np.isfinite(f).reshape(len(f), -1).all(axis=1) & np.isfinite(force)
        f, force = f[keep], force[keep]
        if unloaded is not None:
            unloaded = np.asarray(unloaded)[keep]
    th = float(spec.threshold_counts)
    c_max = float(spec.max_counts)
    if unloaded is None:
        unloaded = _tactile_unloaded(f, th) & (np.abs(force) <= 0.05 * max(float(np.max(np.abs(force))), 1e-9))
    unloaded = np.asarray(unloaded, dtype=bool)
    if unloaded.sum() < MIN_UNLOADED_FRAMES:
        raise CalibrationError(f"{int(unloaded.sum())} unloaded frames: the noise needs at least "
                               f"{MIN_UNLOADED_FRAMES} (record the pad in free space)")
    flat = f.reshape(len(f), -1)

    # steady frames: the force within 2 % (and 4 noise σ of a difference) of both
    # neighbours' (no ramp: the F/T and the tactile frame may be sampled apart); the F/T
    # noise per frame is the unloaded frames' robust spread
    ft_noise = 1.4826 * float(np.median(np.abs(force[unloaded] - np.median(force[unloaded]))))
    prev = np.concatenate([[force[0]], force[:-1]])
    nxt = np.concatenate([force[1:], [force[-1]]])
    tol = 0.02 * np.abs(force) + 4.0 * math.sqrt(2.0) * ft_noise + 1e-6
    steady = (np.abs(force - prev) <= tol) & (np.abs(force - nxt) <= tol) & (force > 0)

    active = flat >= th
    candidates = steady & (active.mean(axis=1) >= 0.8)
    dead, stuck = _bad_taxels(f, th, candidates)
    bad = dead | stuck
    live = ~bad
    if live.sum() == 0:
        raise CalibrationError("every taxel is dead or stuck")
    flat_frames = candidates & (active[:, live].mean(axis=1) >= flat_fraction)
    n_flat_presses = _runs(flat_frames)
    levels = np.unique(np.round(force[flat_frames], 1))
    if n_flat_presses < MIN_FLAT_PRESSES or levels.size < MIN_FLAT_PRESSES:
        raise CalibrationError(
            f"{n_flat_presses} flat presses ({int(flat_frames.sum())} frames) at {levels.size} force levels: the "
            f"curve and the gains need at least {MIN_FLAT_PRESSES} at different forces (press a flat plate "
            "over the whole pad)")

    noise = _noise_sigma(flat[unloaded][:, live])

    pad_area = float(np.prod(spec.pad_size_m))
    p_flat = force[flat_frames] / pad_area
    s, cm, cm_std, flat_rms = _fit_flat(flat[flat_frames], p_flat, live, c_max, fit_c_max)
    p_c = float(np.median(s[live]))
    gain = np.where(live, p_c / np.where(live, s, 1.0), 1.0)

    # force balance of the flat presses: the live taxels' mean pressure over the pad face
    inv = -np.where(live, s, 1.0)[None, :] * np.log1p(-np.minimum(flat[flat_frames], 0.999 * cm) / cm)
    f_flat = inv[:, live].mean(axis=1) * pad_area
    flat_balance = float(np.sqrt(np.mean((f_flat / force[flat_frames] - 1.0) ** 2)))

    point = steady & _point_frames(f, th, live) & ~unloaded
    n_point = int(point.sum())
    if n_point < MIN_POINT_FRAMES:
        raise CalibrationError(
            f"{n_point} point-contact frames: the PSF needs at least {MIN_POINT_FRAMES} (press a small sphere "
            "on the active area, away from its sides)")
    pick = np.flatnonzero(point)
    if pick.size > _MAX_POINT_FRAMES:
        pick = pick[np.linspace(0, pick.size - 1, _MAX_POINT_FRAMES).round().astype(int)]
    sigma, h, r_eff, amp, point_rms = _fit_psf(f[pick], s, live, spec, cm, indenter_radius_m)
    # force balance of the point contacts: the fitted images' total force (all taxels, the
    # bad ones too) against the F/T
    point_balance = float(np.sqrt(np.mean((amp / force[pick] - 1.0) ** 2)))

    def pairs(mask: NDArray) -> tuple[tuple[int, int], ...]:
        return tuple((int(k // C), int(k % C)) for k in np.flatnonzero(mask))

    g = gain.reshape(R, C)
    g.setflags(write=False)
    return CalibrationResult(
        curve_pressure_pa=p_c, c_max=cm, c_max_fitted=bool(fit_c_max), c_max_std=cm_std, taxel_gain=g,
        dead_taxels=pairs(dead), stuck_taxels=pairs(stuck), noise_counts=noise, psf_sigma_m=sigma,
        cap_depth_m=h, indenter_radius_m=r_eff, ft_zero_n=float(ft_zero_n), ft_sign=float(ft_sign),
        frames=MappingProxyType({"total": int(len(f)), "unloaded": int(unloaded.sum()), "flat": int(flat_frames.sum()),
                "point": n_point, "point_used": int(pick.size)}),
        presses=MappingProxyType({"flat": n_flat_presses, "point": _runs(point)}),
        residuals=MappingProxyType({"flat_rms_counts": flat_rms, "point_rms_counts": point_rms,
                   "flat_force_balance_rel_rms": flat_balance, "point_force_balance_rel_rms": point_balance,
                   "taxels_used": int(live.sum()), "ft_noise_n": ft_noise}),
    )


def calibrated_spec(spec: TactileSensorSpec, result: CalibrationResult, *, decimals: int = 4) -> TactileSensorSpec:
    """``spec`` with the fitted fields replaced (curve scale, gains, noise, PSF σ; the dead
    and the stuck taxels both as ``dead_taxels``: neither gives a usable reading); gains
    rounded to ``decimals`` (all 1 after rounding: no ``taxel_gain``)."""
    g = np.round(np.asarray(result.taxel_gain, dtype=float), decimals)
    gain = None if np.all(g == 1.0) else tuple(tuple(float(v) for v in row) for row in g)
    dead = tuple(sorted(set(result.dead_taxels) | set(result.stuck_taxels)))
    data = spec.model_dump()
    data.update(curve_pressure_pa=float(f"{result.curve_pressure_pa:.6g}"),
                noise_counts=float(f"{result.noise_counts:.4g}"),
                psf_sigma_m=float(f"{result.psf_sigma_m:.4g}"),
                taxel_gain=gain, dead_taxels=dead)
    return TactileSensorSpec.model_validate(data)
