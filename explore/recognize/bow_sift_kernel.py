"""Numba kernel of :func:`explore.recognize.tactile_sift.describe`: every frame in one call.

The same steps as the numpy path in the same order (linear gradient operators, window,
reference orientation, orientation bins, cell weights, L2 norm), looping over frames,
sub-patches and pixels without temporary arrays; the results agree with the numpy path to
rounding (sums are taken in another order), which a test checks. ``describe`` uses it when
numba compiled (``use_kernel=True``, the default) and falls back to numpy otherwise.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numpy.typing import NDArray

__all__ = ["describe_kernel"]

_TWO_PI = 2.0 * math.pi


@numba.njit(cache=True, nogil=True)
def describe_kernel(flat: NDArray, gidx: NDArray, gxv: NDArray, gyv: NDArray, u: NDArray, v: NDArray,
                    wwin: NDArray,
                    sp: int, g: int, nb: int, dominant: bool, interpolate: bool, min_norm: float,
                    mean_ratio: float, ori_bins: int, out: NDArray) -> None:
    """Descriptors of ``flat`` frames (n, rows·cols) into ``out`` (n, sp, g·g·nb).

    The gradient operators come as padded sparse rows: pixel ``r`` of the stacked sub-patches
    has ``gx = Σ_q gxv[r, q] · flat[gidx[r, q]]`` (padding: value 0).

    Long because it is one compiled loop nest per frame and sub-patch (gradients, the
    orientation histogram, spatial pooling, normalisation) over shared buffers; compiled as
    one function it pays no call overhead between the stages."""
    n = flat.shape[0]
    nnz = gidx.shape[1]
    npx = u.shape[0]
    patch = math.sqrt(npx)
    spacing = patch / g
    gx = np.empty(npx)
    gy = np.empty(npx)
    mag = np.empty(npx)
    ang = np.empty(npx)
    hist = np.empty(ori_bins)
    tmp = np.empty(ori_bins)
    dn = g * g * nb
    desc = np.empty(dn)
    centres = np.empty(g)
    for c in range(g):
        centres[c] = (c + 0.5) * spacing - patch / 2.0
    dirs = np.empty(nb)
    for b in range(nb):
        dirs[b] = _TWO_PI * b / nb
    width = _TWO_PI / ori_bins
    for i in range(n):
        for s in range(sp):
            base = s * npx
            for k in range(npx):
                ax = 0.0
                ay = 0.0
                r = base + k
                for q in range(nnz):
                    x = flat[i, gidx[r, q]]
                    ax += gxv[r, q] * x
                    ay += gyv[r, q] * x
                gx[k] = ax
                gy[k] = ay
                mag[k] = math.hypot(ax, ay) * wwin[k]
                ang[k] = math.atan2(ay, ax)
            theta = 0.0
            if dominant:
                sx = 0.0
                sy = 0.0
                smag = 0.0
                for k in range(npx):
                    sx += gx[k] * wwin[k]
                    sy += gy[k] * wwin[k]
                    smag += mag[k]
                if math.hypot(sx, sy) >= mean_ratio * smag:
                    theta = math.atan2(sy, sx)
                else:
                    for b in range(ori_bins):
                        hist[b] = 0.0
                    for k in range(npx):
                        a = ang[k] - _TWO_PI * math.floor(ang[k] / _TWO_PI)
                        pos = a / width
                        fl = math.floor(pos)
                        b0 = int(fl) % ori_bins
                        f = pos - fl
                        hist[b0] += mag[k] * (1.0 - f)
                        hist[(b0 + 1) % ori_bins] += mag[k] * f
                    for _ in range(2):
                        for b in range(ori_bins):
                            tmp[b] = (hist[(b - 1) % ori_bins] + hist[b] + hist[(b + 1) % ori_bins]) / 3.0
                        for b in range(ori_bins):
                            hist[b] = tmp[b]
                    kmax = 0
                    for b in range(1, ori_bins):
                        if hist[b] > hist[kmax]:
                            kmax = b
                    left = hist[(kmax - 1) % ori_bins]
                    centre = hist[kmax]
                    right = hist[(kmax + 1) % ori_bins]
                    den = left - 2.0 * centre + right
                    off = 0.5 * (left - right) / den if abs(den) > 1e-12 else 0.0
                    theta = (kmax + 0.5 + off) * width
            ct = math.cos(theta)
            st = math.sin(theta)
            for d in range(dn):
                desc[d] = 0.0
            for k in range(npx):
                if mag[k] == 0.0:
                    continue
                a = ang[k] - theta
                ur = ct * u[k] + st * v[k]
                vr = -st * u[k] + ct * v[k]
                for cy in range(g):
                    wy = 1.0 - abs(vr - centres[cy]) / spacing
                    if wy <= 0.0:
                        continue
                    for cx in range(g):
                        wx = 1.0 - abs(ur - centres[cx]) / spacing
                        if wx <= 0.0:
                            continue
                        wc = wy * wx * mag[k]
                        cell = (cy * g + cx) * nb
                        for b in range(nb):
                            if interpolate:
                                t = a - dirs[b] + math.pi
                                dist = abs(t - _TWO_PI * math.floor(t / _TWO_PI) - math.pi)
                                w = 1.0 - dist * (nb / _TWO_PI)
                            else:
                                w = math.cos(a - dirs[b])
                            if w > 0.0:
                                desc[cell + b] += wc * w
            norm = 0.0
            for d in range(dn):
                norm += desc[d] * desc[d]
            norm = math.sqrt(norm)
            floor = min_norm if min_norm > 1e-12 else 1e-12
            for d in range(dn):
                out[i, s, d] = desc[d] / norm if norm > floor else 0.0
