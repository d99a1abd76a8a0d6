"""Per-sensor geometry of tactile perception: everything that depends on the sensor spec (and
the border width of the 9 regions) only, computed once per spec and shared (:func:`geometry_for`).

The design matrix ``B`` (n taxels × 19 columns: 1, x, y, xx, xy, yy, 9 region and 4 side
indicators) turns a frame's calibrated rows into every linear statistic in one product
(seed 003, eqs. 1-7); the look-up table calibrates integer counts (pressure, active,
saturated); the 9-bit neighbourhood-code tables drive the boundary analysis (seed 000).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import erfcinv

from explore.specs import TactileSensorSpec

__all__ = ["SensorGeometry", "geometry_for"]

# Columns of the design matrix: every linear statistic of a frame in one product.
_C1, _CX, _CY, _CXX, _CXY, _CYY = 0, 1, 2, 3, 4, 5
_CREG = 6  # 9 region indicators
_CSIDE = 15  # 4 side indicators (-x, +x, -y, +y)
_K = 19

# 8-neighbourhood offsets (dj, di): axial first (4-connectivity), then diagonal.
_NB = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


class SensorGeometry:
    """What never changes for a spec (and border width): coordinates, design matrix, the
    calibration look-up table, neighbour tables, the kernels' tables, and the constants of the
    spec the features use (threshold pressure, pad half-width, σ without contact, …)."""

    def __init__(self, spec: TactileSensorSpec, border_taxels: int | None) -> None:
        R, C = spec.rows, spec.cols
        self.spec = spec
        self.shape = (R, C)
        self.n = R * C
        self.pitch = float(spec.pitch_m)
        self.area = float(spec.taxel_area_m2)
        self.offset = (float(spec.active_offset_m[0]), float(spec.active_offset_m[1]))
        self.cj = (C - 1) / 2.0
        self.ci = (R - 1) / 2.0
        xy = spec.taxel_centres_m().reshape(-1, 2)
        x, y = xy[:, 0], xy[:, 1]
        ii, jj = np.divmod(np.arange(self.n), C)

        w = border_taxels if border_taxels is not None else max(1, min(R, C) // 3)
        self.border_taxels = int(w)
        self._design_matrix(x, y, ii, jj)
        self._calibration_table()
        self._boundary_tables(ii, jj)
        # constants of the spec the features read
        positive = self.lut[:, 0][self.lut[:, 0] > 0.0]
        self.p_threshold_pa = float(positive.min()) if positive.size else 0.0  # lowest pressure read
        lx, ly = spec.pad_size_m
        self.pad_half_width_m = ly / 2.0
        self.sigma_no_contact_m = math.sqrt((lx * lx + ly * ly) / 12.0)
        self.psf_var = spec.psf_sigma_m ** 2
        self.sigma_single = self.pitch / math.sqrt(12.0)
        self._ktabs: NDArray | None = None
        self._k_layout: tuple[int, int, int, int, int] = (0, 0, 0, 0, 0)
        self._k_counts_ok: bool | None = None

    def _design_matrix(self, x: NDArray, y: NDArray, ii: NDArray, jj: NDArray) -> None:
        """``B`` (n, 19): 1, x, y, xx, xy, yy, the 9 region and the 4 side indicators per
        taxel (taxel coordinates ``x``, ``y``; row, column ``ii``, ``jj``); the region of each
        taxel (seed 003, Fig. 5; border bands ``border_taxels`` wide)."""
        (R, C), w = self.shape, self.border_taxels

        def band(k: NDArray, n: int) -> NDArray:
            return np.where(k < w, 0, np.where(k >= n - w, 2, 1))

        region = 3 * band(ii, R) + band(jj, C)
        B = np.zeros((self.n, _K))
        B[:, _C1] = 1.0
        B[:, _CX] = x
        B[:, _CY] = y
        B[:, _CXX] = x * x
        B[:, _CXY] = x * y
        B[:, _CYY] = y * y
        B[np.arange(self.n), _CREG + region] = 1.0
        B[:, _CSIDE + 0] = jj == 0
        B[:, _CSIDE + 1] = jj == C - 1
        B[:, _CSIDE + 2] = ii == 0
        B[:, _CSIDE + 3] = ii == R - 1
        self.B = B
        self.region_of_taxel = region.reshape(R, C)

    def _calibration_table(self) -> None:
        """The look-up table of integer counts, one row per ADC value: (pressure Pa, active
        0/1, saturated 0/1); below the threshold a taxel reads 0 Pa."""
        spec = self.spec
        cmax = spec.max_counts
        c = np.arange(cmax + 1)
        p = spec.counts_to_pressure(c)
        active = (c >= spec.threshold_counts) & (c > 0)
        p = np.where(active, p, 0.0)
        self.lut = np.ascontiguousarray(np.stack([p, active.astype(float), (c >= cmax).astype(float)], axis=1))
        self.threshold = int(spec.threshold_counts)

    def _boundary_tables(self, ii: NDArray, jj: NDArray) -> None:
        """The boundary analysis' tables (seed 000): neighbours, taxel coordinates and
        polynomial terms, and the per-neighbourhood-code tables."""
        R, C = self.shape
        # taxel units: u along columns, v along rows, centred
        nb = np.empty((8, self.n), dtype=np.int64)
        for k, (dj, di) in enumerate(_NB):
            nj = np.clip(jj + dj, 0, C - 1)  # replicate: beyond the image = the taxel itself
            ni = np.clip(ii + di, 0, R - 1)
            nb[k] = ni * C + nj
        self.nb = nb
        wts = np.array([2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0])
        self.normal_w = np.stack([wts * np.array([o[0] for o in _NB]),
                                  wts * np.array([o[1] for o in _NB])])  # (2, 8)
        u = jj - self.cj
        v = ii - self.ci
        self.uv = np.stack([u, v], axis=1).astype(float)
        self.rc = np.stack([ii, jj], axis=1).astype(np.int64)
        self.poly = np.stack([np.ones(self.n), u, v, u * u, u * v, v * v,
                              u * u * u, u * u * v, u * v * v, v * v * v], axis=1)
        self.u_list = self.uv[:, 0].tolist()
        self.v_list = self.uv[:, 1].tolist()
        # Per-neighbourhood tables: a taxel's code has bit k set when its neighbour _NB[k] is
        # in the mask (k < 8) and bit 8 when the taxel itself is; nb9 gathers those 9 taxels.
        self.nb9 = np.ascontiguousarray(np.vstack([nb, np.arange(self.n)[None, :]]))
        self.code_w = (1 << np.arange(9)).astype(np.uint16)
        bits = (np.arange(512)[None, :] >> np.arange(9)[:, None]) & 1  # (9, 512)
        free_c = bits[:8] == 0
        n_c = self.normal_w @ free_c  # (2, 512) outward normals (Sobel weights)
        # a boundary taxel: in the mask, a free 4-neighbour, and an outward normal (a
        # 1-taxel-wide line has none)
        self.code_sel = (bits[8] == 1) & free_c[:4].any(axis=0) & (np.abs(n_c).sum(axis=0) > 0.5)
        self.code_ang = np.arctan2(n_c[1], n_c[0])
        # rows of power sums per boundary taxel: the taxel's polynomial terms (poly12) plus its
        # code's outward normal (code_N12) in the last two columns
        self.poly12 = np.hstack([self.poly, np.zeros((self.n, 2))])
        self.code_N12 = np.hstack([np.zeros((512, 10)), n_c.T])

    def edge_overshoot_m(self, plateau_pa: float | None) -> float:
        """How far the binary region overshoots a pressure step of ``plateau_pa`` (see
        :class:`~explore.haptic.tactile.features.BoundaryEdge`), in metres; 0 without a plateau
        pressure."""
        if plateau_pa is None or not (plateau_pa > 2.0 * self.p_threshold_pa):
            return 0.0
        ratio = self.p_threshold_pa / plateau_pa
        if self.spec.psf_sigma_m <= 0.0:
            return self.pitch * max(0.5 - ratio, 0.0)
        sigma = math.sqrt(self.spec.psf_sigma_m ** 2 + self.pitch ** 2 / 12.0)
        return sigma * math.sqrt(2.0) * float(erfcinv(2.0 * ratio))

    def kernel_tables(self) -> NDArray:
        """The kernels' tables (layout ``_tactile_kernels.T_*``): per neighbourhood code the
        boundary flag, normal angle and normal; then the distinct pressures of the look-up
        table, sorted, and the edge overshoot of each (:meth:`edge_overshoot_m`), so an integer
        frame's overshoot is a look-up."""
        t = self._ktabs
        if t is None:
            pu = np.unique(self.lut[:, 0])
            ov = np.array([self.edge_overshoot_m(x) for x in pu.tolist()])
            parts = [self.code_sel.astype(float), self.code_ang, self.code_N12[:, 10], self.code_N12[:, 11], pu, ov]
            tl3 = sum(a.size for a in parts)
            parts.append(self.lut.reshape(-1))  # the calibration table, (pressure, active, saturated) rows
            tb = tl3 + self.lut.size
            parts.append(np.ascontiguousarray(self.B[:, _CX:_CYY + 1]).reshape(-1))  # x, y, xx, xy, yy
            treg = tb + 5 * self.n
            parts.append(self.region_of_taxel.reshape(-1).astype(float))
            t = np.concatenate(parts)
            # P_NLUT, P_TL3, P_NCNT, P_TB, P_TREG of the kernels' parameter vector
            self._k_layout = (pu.size, tl3, self.lut.shape[0], tb, treg)
            self._ktabs = t
        return t

    def counts_kernel_ok(self, K: Any, tabs: NDArray, prm: NDArray) -> bool:
        """Whether the counts kernel's statistics equal numpy's ``V.T @ B`` to the bit here (its
        fused multiply-add chains are OpenBLAS's dgemm order for these shapes; a BLAS summing
        otherwise fails this and integer frames take numpy's product). The order depends on
        the shapes only, so random dense frames decide; checked once per spec."""
        ok = self._k_counts_ok
        if ok is None:
            rng = np.random.default_rng(20261213)
            ok = True
            for trial in range(8):
                c = rng.integers(-5, self.lut.shape[0] + 5, size=self.n)
                if trial % 2:
                    c[rng.uniform(size=self.n) < 0.5] = 0
                V = self.lut.take(c, axis=0, mode="clip")
                Vk, Sk = K.counts_stats(c, tabs, prm)
                used = tuple(np.array(K.SA_USED).T)  # the entries the features read
                if (V.T @ self.B)[used].tobytes() != Sk[used].tobytes() or V.tobytes() != Vk.tobytes():
                    ok = False
                    break
            self._k_counts_ok = ok
        return ok


# --------------------------------------------------------------------------------------
# The perception object
# --------------------------------------------------------------------------------------


_GEOMETRY_CACHE: dict[tuple[TactileSensorSpec, int | None], SensorGeometry] = {}
_CACHE_MAX = 32


def geometry_for(spec: TactileSensorSpec, border_taxels: int | None) -> SensorGeometry:
    """The (cached) geometry of ``spec`` with border bands ``border_taxels`` wide (``None``:
    the default width)."""
    key = (spec, border_taxels)
    geo = _GEOMETRY_CACHE.get(key)
    if geo is None:
        if len(_GEOMETRY_CACHE) >= _CACHE_MAX:
            _GEOMETRY_CACHE.pop(next(iter(_GEOMETRY_CACHE)))
        geo = SensorGeometry(spec, border_taxels)
        _GEOMETRY_CACHE[key] = geo
    return geo
