"""Tactile-SIFT: the gradient descriptor of low-resolution tactile images (seed 004, II.B).

SIFT reshaped for a tactile frame (seed 004, sec. II.B and Fig. 3-4):

- no scale pyramid and no key-point search: a frame is cut into ``sp`` overlapping 6×6
  sub-patches along its long axis (overlap 3, so stride 3), and each sub-patch centre is the
  "key point". ``sp`` patches need a long axis of ``L = 3 (sp + 1)`` pixels; the frame's
  long axis (14 on the WTS 0614) is linearly **resampled** to ``L`` (6 or 9: information is
  lost, sp = 1, 2), cropped to its central 12 columns for sp = 3 (no resampling, which
  would scale x against y and break the rotation invariance below; the outermost column on
  each side is not used) or **interpolated** (15, 18 for sp = 4, 5: "virtual information"). The short axis must be 6 (the sub-patch height).
- per sub-patch: a Gaussian blur (σ = ``blur_sigma_px``, "a Gaussian weighting function is
  applied independently to blur each sub-patch"), then the gradient magnitude and orientation
  at every pixel (central differences, one-sided at the patch border), each magnitude
  weighted by a Gaussian window about the patch centre (σ = ``window_sigma_px``, SIFT's
  half-width window).
- the sub-patch is divided into a grid of ``g × g`` cells (g = 4, 2 or 1); the histogram of
  a cell has ``nb`` = 8 or 4 orientation bins over 360°; a pixel adds to the bins of its
  orientation its gradient magnitude times the weight ``(1 − dx)(1 − dy)``, ``d`` the
  distance of the pixel to the cell centre in units of the cell spacing per axis (pixels
  within or intersecting the cell: weight > 0). Orientation ``binning="interpolate"``
  (default) shares the magnitude between the two nearest bin directions, linearly in the
  angle (SIFT); ``"project"`` adds the gradient projected on every bin direction, clipped
  at zero (the reading of Fig. 4's "each gradient vector ... is projected onto that
  direction"), which spreads one gradient over half the bins.
- the ``g² · nb`` entries are concatenated and L2-normalised: ``dn`` = 128, 64, 32, 16, 8, 4.
  A patch without any gradient (no contact, or uniform pressure) gives the zero vector.

Rotation. The paper claims invariance to object rotation but names no orientation step, and
absolute orientation bins are not rotation invariant. SIFT's own answer (Lowe 2004, sec. 5)
is kept by default: each sub-patch's **dominant orientation** is subtracted from the pixel
orientations, and the cell grid is laid out in the rotated patch frame. The dominant
orientation is the direction of the mean (window-weighted) gradient when that is strong, else
SIFT's peak of a 36-bin orientation histogram (:func:`_dominant_orientation`).
``orientation="absolute"`` turns that off (the bins are then fixed to the pad axes).

:func:`describe` takes ``(n, 6, cols)`` frames and returns ``(n, sp, dn)``; resampling, blur
and gradients are one precomputed linear operator. By default one compiled call
(:mod:`explore.recognize.bow_sift_kernel`) does all frames; ``use_kernel=False`` runs the
vectorised numpy reference, which gives the same values to rounding.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np
from numpy.typing import NDArray

try:  # the compiled path (numba); the numpy path below stays as the reference and fallback
    from explore.recognize.bow_sift_kernel import describe_kernel as _kernel
except Exception:  # pragma: no cover - numba missing or failing to compile
    _kernel = None  # type: ignore[assignment]  # the module-level fallback: the numpy path

__all__ = [
    "DESCRIPTOR_DIMS",
    "PATCH",
    "TactileSift",
    "describe",
    "grid_and_bins",
    "patch_length",
]

PATCH = 6  # sub-patch side in pixels (seed 004, II.B: "the size of all these sub-patches is set to 6×6")
_MAX_CROP = 2  # columns a frame may be cropped by (centred) instead of resampled
_STRIDE = 3  # overlap of 3 between adjacent sub-patches (seed 004, IV.2)
_ORI_BINS = 36  # SIFT's orientation-assignment histogram (Lowe 2004, sec. 5)
_MEAN_RATIO = 0.3  # mean gradient at least this share of the summed magnitudes: use its direction

#: dn → (grid cells per side, orientation bins) (seed 004, II.B)
DESCRIPTOR_DIMS: dict[int, tuple[int, int]] = {
    128: (4, 8), 64: (4, 4), 32: (2, 8), 16: (2, 4), 8: (1, 8), 4: (1, 4),
}

Orientation = Literal["dominant", "absolute"]
Binning = Literal["interpolate", "project"]


def grid_and_bins(dn: int) -> tuple[int, int]:
    """(g, nb) of a descriptor dimension: 128 → (4, 8), ..., 4 → (1, 4)."""
    try:
        return DESCRIPTOR_DIMS[int(dn)]
    except KeyError:
        raise ValueError(f"descriptor dimension dn={dn} is not one of {sorted(DESCRIPTOR_DIMS)}") from None


def patch_length(sp: int) -> int:
    """Long-axis length that ``sp`` 6-wide sub-patches overlapping by 3 cover: 3 (sp + 1)."""
    if sp < 1:
        raise ValueError(f"the number of sub-patches sp must be >= 1, got {sp}")
    return _STRIDE * (sp + 1)


def _resample_matrix(n_in: int, n_out: int) -> NDArray:
    """(n_out, n_in) linear interpolation from ``n_in`` samples to ``n_out`` over the same span."""
    if n_in == n_out:
        return np.eye(n_in)
    x = np.linspace(0.0, n_in - 1.0, n_out)
    M = np.zeros((n_out, n_in))
    i0 = np.clip(np.floor(x).astype(int), 0, n_in - 2)
    f = x - i0
    M[np.arange(n_out), i0] = 1.0 - f
    M[np.arange(n_out), i0 + 1] += f
    return M


def _blur_matrix(n: int, sigma: float) -> NDArray:
    """(n, n) 1-D Gaussian blur with replicated borders, rows sum to 1."""
    if sigma <= 0.0:
        return np.eye(n)
    r = int(math.ceil(3.0 * sigma))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    M = np.zeros((n, n))
    for i in range(n):
        for o, w in zip(range(-r, r + 1), k, strict=True):
            M[i, min(max(i + o, 0), n - 1)] += w
    return M


def _diff_matrix(n: int) -> NDArray:
    """(n, n) derivative as ``np.gradient``: central inside, one-sided at the ends."""
    D = np.zeros((n, n))
    D[0, 0], D[0, 1] = -1.0, 1.0
    D[-1, -2], D[-1, -1] = -1.0, 1.0
    for i in range(1, n - 1):
        D[i, i - 1], D[i, i + 1] = -0.5, 0.5
    return D


@lru_cache(maxsize=64)
def _operators(rows: int, cols: int, sp: int, blur_sigma_px: float) -> tuple[NDArray, NDArray]:
    """Linear maps from a flattened frame (rows·cols) to the x and y gradients of every
    sub-patch pixel, shape (sp·36, rows·cols) each: resample → cut → blur → differentiate."""
    L = patch_length(sp)
    if 0 <= cols - L <= _MAX_CROP:  # sp = 3 on 14 columns: the central 12, no resampling
        R = np.eye(cols)[(cols - L) // 2:(cols - L) // 2 + L]
    else:
        R = _resample_matrix(cols, L)  # (L, cols)
    B = _blur_matrix(PATCH, blur_sigma_px)
    D = _diff_matrix(PATCH)
    Gx_rows, Gy_rows = [], []
    for s in range(sp):
        C = R[_STRIDE * s:_STRIDE * s + PATCH]  # (6, cols): patch columns from frame columns
        # patch P = A @ F @ C.T (A = identity on the 6 rows); blurred Pb = B @ P @ B.T;
        # gx = Pb @ D.T (along columns, the long axis), gy = D @ Pb (along rows)
        left_x, right_x = B, D @ B @ C  # gx = B F (D B C).T
        left_y, right_y = D @ B, B @ C  # gy = (D B) F (B C).T
        # vec(L F R^T) = (L ⊗ R) vec(F) for row-major vec
        Gx_rows.append(np.kron(left_x, right_x))
        Gy_rows.append(np.kron(left_y, right_y))
    return np.vstack(Gx_rows), np.vstack(Gy_rows)


@lru_cache(maxsize=64)
def _sparse_operators(rows: int, cols: int, sp: int, blur_sigma_px: float) -> tuple[NDArray, NDArray, NDArray]:
    """:func:`_operators` as padded sparse rows for the kernel: (indices, x values, y values),
    each (sp·36, max nonzeros per row); padding has index 0 and value 0."""
    Gx, Gy = _operators(rows, cols, sp, blur_sigma_px)
    nz = (Gx != 0.0) | (Gy != 0.0)
    width = max(1, int(nz.sum(axis=1).max()))
    idx = np.zeros((len(Gx), width), dtype=np.int64)
    xv = np.zeros((len(Gx), width))
    yv = np.zeros((len(Gx), width))
    for r in range(len(Gx)):
        cols_r = np.flatnonzero(nz[r])
        idx[r, :len(cols_r)] = cols_r
        xv[r, :len(cols_r)] = Gx[r, cols_r]
        yv[r, :len(cols_r)] = Gy[r, cols_r]
    return idx, xv, yv


@lru_cache(maxsize=8)
def _pixel_geometry(window_sigma_px: float) -> tuple[NDArray, NDArray, NDArray]:
    """Pixel offsets from the patch centre (u along columns, v along rows) and the Gaussian
    window weight, flattened row-major (36,)."""
    c = (PATCH - 1) / 2.0
    v, u = np.meshgrid(np.arange(PATCH) - c, np.arange(PATCH) - c, indexing="ij")
    if window_sigma_px > 0.0:
        w = np.exp(-(u ** 2 + v ** 2) / (2.0 * window_sigma_px ** 2))
    else:
        w = np.ones_like(u)
    return u.ravel(), v.ravel(), w.ravel()


def _dominant_orientation(mag: NDArray, ang: NDArray, wgx: NDArray, wgy: NDArray) -> NDArray:
    """Reference orientation per patch (rad). ``mag``, ``ang``: (p, 36); ``wgx``, ``wgy``: the
    window-weighted gradient components.

    The direction of the mean gradient when it is strong (``|Σ g| ≥ _MEAN_RATIO · Σ |g|``: an
    edge, a corner — whose two edges' gradients add up along its bisector —, a bump's side),
    else the peak of the 36-bin, magnitude-weighted orientation histogram with a parabola
    through the peak and its neighbours (Lowe 2004, sec. 5): a ridge or a line, whose opposite
    gradients cancel. A corner has two histogram peaks of equal height, between which Lowe's
    peak alone would flip from one turn of the corner to the next.
    """
    p = mag.shape[0]
    sx, sy = wgx.sum(axis=1), wgy.sum(axis=1)
    strong = np.hypot(sx, sy) >= _MEAN_RATIO * mag.sum(axis=1)
    mean_dir = np.arctan2(sy, sx)
    width = 2.0 * math.pi / _ORI_BINS
    pos = np.mod(ang, 2.0 * math.pi) / width
    b0 = np.floor(pos).astype(np.int64) % _ORI_BINS
    f = pos - np.floor(pos)
    b1 = (b0 + 1) % _ORI_BINS
    rows = np.repeat(np.arange(p) * _ORI_BINS, mag.shape[1]).reshape(mag.shape)
    hist: NDArray = np.bincount((rows + b0).ravel(), (mag * (1.0 - f)).ravel(), minlength=p * _ORI_BINS)
    hist += np.bincount((rows + b1).ravel(), (mag * f).ravel(), minlength=p * _ORI_BINS)
    hist = hist.reshape(p, _ORI_BINS)
    # smooth circularly ([1, 1, 1] / 3 twice, as Lowe's implementation does six times)
    for _ in range(2):
        hist = (np.roll(hist, 1, axis=1) + hist + np.roll(hist, -1, axis=1)) / 3.0
    k = np.argmax(hist, axis=1)
    ar = np.arange(p)
    l, c, r = hist[ar, (k - 1) % _ORI_BINS], hist[ar, k], hist[ar, (k + 1) % _ORI_BINS]
    den = l - 2.0 * c + r
    off = np.where(np.abs(den) > 1e-12, 0.5 * (l - r) / np.where(den == 0.0, 1.0, den), 0.0)
    return np.where(strong, mean_dir, (k + 0.5 + off) * width)


def describe(
    frames: NDArray,
    dn: int = 8,
    sp: int = 3,
    *,
    orientation: Orientation = "dominant",
    binning: Binning = "interpolate",
    blur_sigma_px: float = 0.5,
    window_sigma_px: float = 3.0,
    min_norm: float = 0.0,
    use_kernel: bool = True,
) -> NDArray:
    """Tactile-SIFT descriptors of frames ``(n, rows, cols)`` (or one ``(rows, cols)``):
    ``(n, sp, dn)`` float64 (``(sp, dn)`` for one frame), each row L2-normalised or zero.

    ``rows`` must be 6 (the sub-patch height, the WTS 0614's short side); frames are taken
    as given (normalise them first, :func:`explore.recognize.bow.preprocess`).
    """
    f = np.asarray(frames, dtype=float)
    single = f.ndim == 2
    if single:
        f = f[None]
    if f.ndim != 3 or f.shape[1] != PATCH:
        raise ValueError(f"frames must have shape (n, {PATCH}, cols), got {np.asarray(frames).shape}")
    if orientation not in ("dominant", "absolute"):
        raise ValueError(f"orientation must be 'dominant' or 'absolute', got {orientation!r}")
    if binning not in ("interpolate", "project"):
        raise ValueError(f"binning must be 'interpolate' or 'project', got {binning!r}")
    g, nb = grid_and_bins(dn)
    n, rows, cols = f.shape
    Gx, Gy = _operators(rows, cols, int(sp), float(blur_sigma_px))
    flat = f.reshape(n, rows * cols)
    npx = PATCH * PATCH
    u, v, wwin = _pixel_geometry(float(window_sigma_px))
    if use_kernel and _kernel is not None:
        out = np.empty((n, int(sp), g * g * nb))
        gidx, gxv, gyv = _sparse_operators(rows, cols, int(sp), float(blur_sigma_px))
        _kernel(np.ascontiguousarray(flat), gidx, gxv, gyv, u, v, wwin, int(sp), g, nb, orientation == "dominant",
                binning == "interpolate", float(min_norm), _MEAN_RATIO, _ORI_BINS, out)
        return out[0] if single else out
    gx = (flat @ Gx.T).reshape(n * sp, npx)
    gy = (flat @ Gy.T).reshape(n * sp, npx)
    mag = np.hypot(gx, gy) * wwin
    ang = np.arctan2(gy, gx)
    if orientation == "dominant":
        theta = _dominant_orientation(mag, ang, gx * wwin, gy * wwin)[:, None]
        ang = ang - theta
        ct, st = np.cos(theta), np.sin(theta)
        ur = ct * u + st * v  # pixel offsets in the patch frame turned by theta
        vr = -st * u + ct * v
    else:
        ur = np.broadcast_to(u, mag.shape)
        vr = np.broadcast_to(v, mag.shape)
    dirs = 2.0 * math.pi * np.arange(nb) / nb
    if binning == "interpolate":
        # the magnitude shared between the two nearest bin directions, weight 1 − (angular
        # distance in bin widths) (SIFT's orientation interpolation)
        dist = np.abs(np.remainder(ang[:, :, None] - dirs + math.pi, 2.0 * math.pi) - math.pi)
        proj = mag[:, :, None] * np.maximum(1.0 - dist * (nb / (2.0 * math.pi)), 0.0)  # (p, 36, nb)
    else:
        # the gradient projected on each bin direction, clipped at zero (Fig. 4's reading)
        proj = mag[:, :, None] * np.maximum(np.cos(ang[:, :, None] - dirs), 0.0)
    # spatial weights (1 - dx)(1 - dy) to each of the g×g cell centres, d in cell spacings
    spacing = PATCH / g
    centres = (np.arange(g) + 0.5) * spacing - PATCH / 2.0
    wx = np.maximum(1.0 - np.abs(ur[:, :, None] - centres) / spacing, 0.0)  # (p, 36, g)
    wy = np.maximum(1.0 - np.abs(vr[:, :, None] - centres) / spacing, 0.0)
    wcell = (wy[:, :, :, None] * wx[:, :, None, :]).reshape(n * sp, npx, g * g)
    desc = np.einsum("pkc,pkb->pcb", wcell, proj).reshape(n * sp, g * g * nb)
    norm = np.linalg.norm(desc, axis=1, keepdims=True)
    floor = max(float(min_norm), 1e-12)
    desc = np.where(norm > floor, desc / np.where(norm > floor, norm, 1.0), 0.0)
    out = desc.reshape(n, sp, g * g * nb)
    return out[0] if single else out


@dataclass(frozen=True)
class TactileSift:
    """A configured descriptor: ``TactileSift(dn=8, sp=3)(frames)`` → ``(n, sp, dn)``."""

    dn: int = 8
    sp: int = 3
    orientation: Orientation = "dominant"
    binning: Binning = "interpolate"
    blur_sigma_px: float = 0.5
    window_sigma_px: float = 3.0

    def __post_init__(self) -> None:
        grid_and_bins(self.dn)
        patch_length(self.sp)

    def __call__(self, frames: NDArray) -> NDArray:
        return describe(frames, self.dn, self.sp, orientation=self.orientation, binning=self.binning,
                        blur_sigma_px=self.blur_sigma_px, window_sigma_px=self.window_sigma_px)
