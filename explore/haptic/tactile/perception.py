"""The tactile perception object: one frame's calibration and features (seed 003's moments,
CoC/CoP/ZMP, the contact type; seed 000's boundary edges through :mod:`.edges`), in one
compiled kernel call per frame (:mod:`explore.haptic._tactile_kernels`) or the Python
reference; the package docstring has the pipeline and how the two agree.
"""
from __future__ import annotations

import math
import os
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from explore.errors import SensorError
from explore.haptic.tactile.edges import EdgeFitter, _canonical, edges_from_packed
from explore.haptic.tactile.features import BoundaryEdge, ContactType, FloatArray, TactileFeatures
from explore.haptic.tactile.geometry import _C1, _CREG, _CSIDE, _CX, _CXX, _CXY, _CY, _CYY, geometry_for
from explore.specs import TactilePerceptionParams, TactileSensorSpec
from explore.types import TactileFrame

__all__ = ["TactilePerception", "is_intentional"]

_MIN_PRESSURE_PA = 1e-3  # a pressure image's floor: below it a taxel reads 0 Pa


class TactilePerception:
    """Tactile perception bound to one sensor spec: calibration + features of a frame.

    Thresholds and classifier parameters: one frozen, validated
    :class:`~explore.specs.TactilePerceptionParams` (:attr:`params`, by default the sensor
    file's ``perception:`` section), with these documented defaults:

    - ``max_threshold_pa``, ``sum_threshold_pa``: a frame whose maximum or sum of pressure is
      below these is unintentional (seed 004 preprocessing) → not in contact;
    - ``min_active_taxels``: fewer taxels above threshold → not in contact;
    - ``border_taxels``: width of the border bands of the 9 regions, in taxels (default
      ``max(1, min(rows, cols) // 3)``: 2 for 6×14, 5 for 16×16); corners are square;
    - ``sigma_floor_m``: floor of the position σ (default pitch / 10).

    Position uncertainty model: a single taxel localises a contact to its cell, a uniform
    error of one pitch, σ = pitch/√12 (seed 003 measured 0.2 cm at 0.6 cm cell distance,
    ≈ pitch/3). Averaging over N active taxels with independent quantisation errors shrinks
    it by √N; calibration, threshold and foam spread bound the gain, hence the floor:
    ``σ = max(pitch / √12 / √N, sigma_floor_m)``. With no contact σ is the spread of a point
    uniform over the pad rectangle, ``sqrt((l_x² + l_y²) / 12)``.

    Contact classification (binary contact region: N active taxels, area fraction a,
    PCA eigenvalues λ1 ≥ λ2, the sides of the active area it touches):

    1. N < ``min_active_taxels`` or unintentional → NONE;
    2. a ≥ ``surface_fraction`` → SURFACE;
    3. *elongated* (width² ≤ ``edge_ratio`` · length², with width √(12·(λ2' − σ²)) and length
       √(12·(λ1' − σ²)): λ' the eigenvalues of the pressure-weighted covariance, eqs. 5-7
       over m00, σ the foam's point spread; and a length of at least ``min_edge_length_taxels``
       pitches), *thin* (width ≤ ``edge_max_width_taxels`` pitches) and not
       lying along a side of the active area (a line imprint; a band along a side is a
       surface's edge) → EDGE along the principal axis through the CoP (θ);
    4. touching no side → EDGE along the principal axis if elongated, else POINT (a contact
       wholly on the pad);
    5. otherwise (a thick region reaching the pad border) the boundary edges decide. Unless
       the outline is round (three or more edges whose taxels lie on one circle of radius
       ≤ 2·``point_max_radius_m``): two straight edges at least ``min_edge_length_taxels``
       long, ≥ ``corner_min_angle_deg`` apart, meeting convexly on the pad → CORNER (vertex
       in ``corner_m``). Else a small region (equivalent radius, less the overshoot, ≤
       ``point_max_radius_m``, not elongated) → POINT; else a boundary edge (straight and
       long enough, or curved with a radius above 2·``point_max_radius_m``; longest first)
       → EDGE with that edge as the line; else EDGE along the principal axis if elongated;
       else POINT.

    Boundary edges (seed 000): boundary taxels are contact taxels with a free 4-neighbour
    inside the image; their outward normals come from a Sobel-weighted sum of the free
    8-neighbours; sorted by normal angle, a jump larger than ``normal_gap_deg`` starts a new
    edge; edges with fewer than ``min_edge_taxels`` taxels are dropped. An edge is straight
    when its rms residual about the fitted line is at most ``straight_tol_taxels`` pitches.
    Curvature classes (Table III) read the radius in ``curvature_unit_m`` (default inch).

    The object holds no per-frame state (one instance may serve several threads); a result
    caches its lazily computed boundary edges on itself.
    """

    __slots__ = ("spec", "geometry", "_params", "_fitter", "_kprm", "_sigma_floor_m", "_edge_max_width_m",
                 "_min_length_m", "_inv_gain")

    def __init__(self, spec: TactileSensorSpec, params: TactilePerceptionParams | None = None) -> None:
        """Perception of ``spec``'s frames with ``params`` (default: the sensor file's
        ``perception:`` section, ``spec.perception``)."""
        if not isinstance(spec, TactileSensorSpec):
            raise SensorError(f"expected a TactileSensorSpec, got {type(spec).__name__}")
        self.spec = spec
        # the sensor file's per-taxel gain (explore calibrate): the inverse curve divides by
        # it; None when all 1 (the shared look-up table and the counts kernel then suffice)
        self._inv_gain = (1.0 / spec.gain_matrix()).reshape(-1) if spec.calibrated_per_taxel else None
        self.params = spec.perception if params is None else params

    @property
    def params(self) -> TactilePerceptionParams:
        """The thresholds and classifier parameters (frozen). Assigning a new object (e.g.
        ``tp.params = tp.params.replace(surface_fraction=0.3)``) rebuilds what depends on
        them, once: the geometry (border width), the edge fitter, and the kernels' parameter
        vector (on the next frame)."""
        return self._params

    @params.setter
    def params(self, params: TactilePerceptionParams) -> None:
        if not isinstance(params, TactilePerceptionParams):
            raise SensorError(f"expected TactilePerceptionParams, got {type(params).__name__}")
        g = geometry_for(self.spec, params.border_taxels)
        self._params = params
        self.geometry = g
        self._fitter = EdgeFitter(g, params)
        self._sigma_floor_m = float(params.sigma_floor_m) if params.sigma_floor_m is not None else g.pitch / 10.0
        self._edge_max_width_m = float(params.edge_max_width_taxels) * g.pitch
        self._min_length_m = float(params.min_edge_length_taxels) * g.pitch
        self._kprm: NDArray | None = None  # the kernels' parameter vector (built on first use)

    @property
    def edges(self) -> EdgeFitter:
        """The boundary-edge analysis (the Python reference) of this geometry and parameters."""
        return self._fitter

    # --- calibration -------------------------------------------------------------------

    def _check_shape(self, a: NDArray, what: str) -> None:
        if a.shape != self.geometry.shape:
            raise SensorError(
                f"tactile {what} shape {a.shape} does not match sensor '{self.spec.name}' "
                f"{self.geometry.shape}")

    def _calibrated(self, counts: object) -> tuple[NDArray, str | None]:
        """(n, 3) columns (pressure Pa, active, saturated) of a raw frame, and a fault."""
        c = counts if isinstance(counts, np.ndarray) else np.asarray(counts)
        self._check_shape(c, "frame")
        g = self.geometry
        if c.dtype.kind in "iu":
            V = g.lut.take(c.reshape(-1), axis=0, mode="clip")
            if self._inv_gain is not None:
                V[:, 0] *= self._inv_gain
            return V, None
        try:
            cf = np.asarray(c, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise SensorError(f"tactile frame of dtype {c.dtype} is not numeric: {exc}") from None
        fault = None
        finite = np.isfinite(cf)
        if not finite.all():
            bad = int(cf.size - np.count_nonzero(finite))
            fault = f"{bad} of {cf.size} taxels non-finite (read as 0 Pa)"
            cf = np.where(finite, cf, 0.0)
        active = (cf >= g.threshold) & (cf > 0.0)
        p = np.where(active, self.spec.counts_to_pressure(cf), 0.0)
        if self._inv_gain is not None:
            p = p * self._inv_gain
        sat = cf >= self.spec.max_counts
        return np.stack([p, active, sat], axis=1).astype(float), fault

    def calibrate(self, counts: object, *, nan_policy: Literal["raise", "zero"] = "raise") -> FloatArray:
        """Pressure image (rows, cols) in Pa of raw counts (see :func:`calibrate`)."""
        V, fault = self._calibrated(counts.counts if isinstance(counts, TactileFrame) else counts)
        if fault is not None and nan_policy == "raise":
            raise SensorError(f"tactile frame of '{self.spec.name}': {fault}")
        return V[:, 0].reshape(self.geometry.shape).copy()

    def is_intentional(self, pressure: NDArray) -> bool:
        p = self._params
        return is_intentional(pressure, self.spec, p.max_threshold_pa, p.sum_threshold_pa)

    # --- features ----------------------------------------------------------------------

    def process(self, frame: TactileFrame) -> TactileFeatures:
        """Features of one raw frame (never raises for NaN: see ``fault``)."""
        spec = frame.spec
        if spec is not self.spec and spec != self.spec:
            raise SensorError(
                f"frame from sensor '{spec.name}' given to the perception of '{self.spec.name}'")
        c = frame.counts
        if isinstance(c, np.ndarray) and c.dtype.kind in "iu" and self._inv_gain is None:  # the common case
            self._check_shape(c, "frame")
            g = self.geometry
            K = _KERNELS if _KERNELS is not None else _kernels()
            # narrower integers (the simulator's int32 counts) widen to int64 exactly
            if K and (c.dtype is _INT64 or c.dtype == _INT64 or c.dtype.itemsize < 8):
                prm = self._kprm
                if prm is None:
                    prm = self._kernel_params()
                if g._k_counts_ok:  # calibration and statistics in the kernel too: one call
                    cf = c.reshape(-1)
                    fl = cf.flags
                    if cf.dtype != _INT64:
                        cf = cf.astype(_INT64)
                    elif not (fl.c_contiguous and fl.writeable):  # one kernel specialisation
                        cf = cf.copy()
                    out, rc = K.frame_features_counts(cf, g._ktabs, prm)
                    return self._from_kernel(out, rc, None, None, frame.time_s, frame.sequence, c)
            V = g.lut.take(c.reshape(-1), axis=0, mode="clip")
            return self._features(V, None, frame.time_s, frame.sequence)
        V, fault = self._calibrated(c)
        return self._features(V, fault, frame.time_s, frame.sequence, self._overshoot_of_image(V))

    def features(self, pressure: NDArray) -> TactileFeatures:
        """Features of a calibrated pressure image (Pa); non-finite taxels → 0 Pa + fault;
        pressures below 1 mPa (and negative ones) read as 0 Pa."""
        p = pressure if isinstance(pressure, np.ndarray) else np.asarray(pressure, dtype=float)
        self._check_shape(p, "pressure image")
        p = np.asarray(p, dtype=float).reshape(-1)
        fault = None
        finite = np.isfinite(p)
        if not finite.all():
            bad = int(p.size - np.count_nonzero(finite))
            fault = f"{bad} of {p.size} taxels non-finite (read as 0 Pa)"
            p = np.where(finite, p, 0.0)
        p = np.where(p >= _MIN_PRESSURE_PA, p, 0.0)
        active = p > 0.0
        sat = p >= self.spec.saturation_pressure_pa
        V = np.stack([p, active, sat], axis=1).astype(float)
        return self._features(V, fault, 0.0, 0, self._overshoot_of_image(V))

    def _overshoot_of_image(self, V: NDArray) -> float:
        """Edge overshoot for the maximum pressure of calibrated rows ``V`` that need not come
        from the look-up table (float frames and pressure images)."""
        return self.geometry.edge_overshoot_m(float(V[:, 0].max()))

    def _features(self, V: NDArray, fault: str | None, time_s: float, sequence: int,
                  overshoot: float = math.nan) -> TactileFeatures:
        """Features of calibrated rows ``V`` (n, 3): one numba kernel call
        (:func:`~explore.haptic._tactile_kernels.frame_features`) after the one product with
        the design matrix, or the Python reference :meth:`_features_py` (no numba, or a
        decision the kernel leaves to numpy). ``overshoot``: the edge overshoot for the
        frame's maximum pressure; NaN: look it up (the maximum is a table pressure)."""
        K = _kernels()
        if K is None:
            return self._features_py(V, fault, time_s, sequence)
        g = self.geometry
        Sa = V.T @ g.B
        prm = self._kprm
        if prm is None:
            prm = self._kernel_params()
        out, rc = K.frame_features(V, Sa, g.kernel_tables(), prm, overshoot)
        return self._from_kernel(out, rc, V, fault, time_s, sequence, None)

    def _from_kernel(self, out: NDArray, rc: NDArray, V: NDArray | None, fault: str | None, time_s: float,
                     sequence: int, counts: NDArray | None) -> TactileFeatures:
        """The result of a kernel's output (layout ``_tactile_kernels.F_*``): array fields are
        views of ``out``, each its own slice; the boundary edges are built on first access.
        ``V``: the calibrated rows, or ``None`` when the kernel calibrated ``counts`` itself
        (the pressure image is then in ``out``)."""
        g = self.geometry
        if V is None:  # the pressure image closes the output
            img = out.size - g.n
            o = out[:img].tolist()
            pressure = out[img:].reshape(g.shape)
        else:
            o = out.tolist()
            pressure = V[:, 0].reshape(g.shape)
        status = o[0]
        if status == 2.0:  # a decision for numpy: the Python reference
            if V is None:
                assert counts is not None  # V is None: the kernel calibrated counts
                V = g.lut.take(counts.reshape(-1), axis=0, mode="clip")
            return self._features_py(V, fault, time_s, sequence)
        if status == 0.0:
            return self._no_contact(pressure, fault, time_s, sequence, o[1], o[2], int(o[3]), int(o[4]))
        ept: NDArray | None
        edir: NDArray | None
        if o[39] != 0.0:  # an edge line
            ept, edir, eang = out[17:19], out[19:21], o[35]
        else:
            ept = edir = eang = None
        # positional, in field order (checked where the kernels are imported)
        return TactileFeatures(
            True, _CONTACT_TYPES[int(o[38])], out[5:7], o[27], o[1], o[28], o[29], o[30],
            out[48:57] != 0.0, out[9:11], out[7:9], out[11:13], out[13:15], ept, edir, fault,
            o[31], out[25:27], (o[32], o[33], o[34]), out[15:17], eang, o[36] != 0.0,
            out[21:23] if o[40] != 0.0 else None, out[23:25] if o[41] != 0.0 else None,
            int(o[3]), o[37], o[2], int(o[4]), (o[42] != 0.0, o[43] != 0.0, o[44] != 0.0, o[45] != 0.0),
            float(time_s), int(sequence), pressure, self, *((None, (out, o, rc)) if o[46] else ([], None)))

    def _kernel_params(self) -> NDArray:
        """The kernels' parameter vector (layout ``_tactile_kernels.P_*``)."""
        K = _kernels()
        g = self.geometry
        prm = np.zeros(K.N_PRM)
        prm[K.P_R], prm[K.P_C] = g.shape
        prm[K.P_PITCH] = g.pitch
        prm[K.P_AREA] = g.area
        prm[K.P_X0], prm[K.P_Y0] = g.offset
        p = self._params
        e = self._fitter
        prm[K.P_MAXTH] = p.max_threshold_pa
        prm[K.P_SUMTH] = p.sum_threshold_pa
        prm[K.P_MINACT] = min(p.min_active_taxels, g.n + 1)  # beyond n: the same decisions
        prm[K.P_SURF] = p.surface_fraction
        prm[K.P_ERATIO] = p.edge_ratio
        prm[K.P_EMAXW] = self._edge_max_width_m
        prm[K.P_PMAXR] = p.point_max_radius_m
        prm[K.P_SIGFLOOR] = self._sigma_floor_m
        prm[K.P_PSFVAR] = g.psf_var
        prm[K.P_MINLEN] = self._min_length_m
        prm[K.P_SIGSINGLE] = g.sigma_single
        prm[K.P_HALFW] = g.pad_half_width_m
        prm[K.P_GAP] = e.normal_gap_rad
        prm[K.P_MINEDGE] = min(e.min_edge_taxels, g.n + 1)
        prm[K.P_TOL] = e.straight_tol_taxels
        prm[K.P_TOL2] = e.straight_tol_taxels ** 2
        prm[K.P_MINEDGELEN] = e.min_edge_length_taxels
        prm[K.P_COSMAX] = math.cos(e.corner_min_angle_rad)
        prm[K.P_SINMIN] = math.sin(e.corner_min_angle_rad)
        prm[K.P_ARC2] = e.arc_ratio ** 2
        prm[K.P_ROUND2] = e.round_tol_taxels ** 2
        prm[K.P_TWO] = 2.0  # exponents read at run time (libm pow, as CPython's x ** 2)
        prm[K.P_THREE] = 3.0
        tabs = g.kernel_tables()
        prm[K.P_NLUT], prm[K.P_TL3], prm[K.P_NCNT], prm[K.P_TB], prm[K.P_TREG] = g._k_layout
        g.counts_kernel_ok(K, tabs, prm)
        self._kprm = prm
        return prm

    def _features_py(self, V: NDArray, fault: str | None, time_s: float, sequence: int) -> TactileFeatures:
        """The Python reference of :meth:`_features` (numpy and scalars).

        Long because it is the reference :func:`~explore.haptic._tactile_kernels.frame_features`
        ports line by line (same operations in the same order), kept in one piece so the two
        read side by side; rule 5 of the classifier is :meth:`_by_boundary_edges`."""
        g = self.geometry
        Sa = V.T @ g.B
        S = Sa.tolist()  # [pressure row, mask row, saturated row]
        sp, sm = S[0], S[1]
        n_sat = int(round(S[2][_C1]))
        p = V[:, 0]
        pressure = p.reshape(g.shape)
        m00 = sp[_C1]
        n_act = int(round(sm[_C1]))
        pmax = float(p[p.argmax()]) if m00 > 0.0 else 0.0
        total_force = m00 * g.area
        prm = self._params
        intentional = pmax >= prm.max_threshold_pa and m00 >= prm.sum_threshold_pa
        if n_act < prm.min_active_taxels or m00 <= 0.0 or not intentional:
            return self._no_contact(pressure, fault, time_s, sequence, total_force, pmax, n_act, n_sat)

        # eqs. 1-3: raw moments and centre of gravity (the CoP)
        xc = sp[_CX] / m00
        yc = sp[_CY] / m00
        # eqs. 5-7 expanded: μ20 = m20 − m00·xc², μ02 = m02 − m00·yc², μ11 = m11 − m00·xc·yc
        mu20 = max(sp[_CXX] - m00 * xc * xc, 0.0)
        mu02 = max(sp[_CYY] - m00 * yc * yc, 0.0)
        mu11 = sp[_CXY] - m00 * xc * yc
        den = mu20 + mu02
        # eq. 8: ε = ((μ20 − μ02)² + 4 μ11²) / (μ20 + μ02)²; 0 for a single-taxel contact
        den2 = den * den
        if den > 1e-30 * m00 and den2 > 0.0:
            ecc = ((mu20 - mu02) ** 2 + 4.0 * mu11 * mu11) / den2
            ecc = min(max(ecc, 0.0), 1.0)
        else:
            ecc = 0.0
        # eq. 9: θ = ½ atan(2μ11 / (μ20 − μ02)); atan2 picks the major axis' quadrant, so θ is
        # the principal axis angle in (−π/2, π/2] (equal to eq. 9 where μ20 > μ02).
        theta = 0.5 * math.atan2(2.0 * mu11, mu20 - mu02)
        if theta <= -math.pi / 2.0:
            theta += math.pi
        # eq. 11: q2 = sqrt(y_p² − |y_c − y_p|²) with y_p the pad half-width and y_c counted from
        # the pad's edge; here y_c is counted from the pad centre, so |y_c − y_p| → |y_c|.
        h = g.pad_half_width_m
        q2 = math.sqrt(h * h - yc * yc) if abs(yc) < h else 0.0

        # CoC: centroid of the binarised image; PCA of the binary region
        n = sm[_C1]
        cx = sm[_CX] / n
        cy = sm[_CY] / n
        a = max(sm[_CXX] / n - cx * cx, 0.0)
        c = max(sm[_CYY] / n - cy * cy, 0.0)
        b = sm[_CXY] / n - cx * cy
        half_tr = 0.5 * (a + c)
        rad = math.sqrt(0.25 * (a - c) ** 2 + b * b)
        lam1 = half_tr + rad
        lam2 = max(half_tr - rad, 0.0)
        dzx, dzy = xc - cx, yc - cy

        regions = Sa[1, _CREG:_CREG + 9] > 0.5
        sides = (sm[_CSIDE] > 0.5, sm[_CSIDE + 1] > 0.5, sm[_CSIDE + 2] > 0.5, sm[_CSIDE + 3] > 0.5)
        n_sides = sides[0] + sides[1] + sides[2] + sides[3]
        frac = n_act / g.n

        sigma = max(g.sigma_single / math.sqrt(n_act), self._sigma_floor_m)

        # --- contact type -----------------------------------------------------------------
        edges: list[BoundaryEdge] | None = None
        edge_pt: tuple[float, float] | None = None
        edge_dir: tuple[float, float] | None = None
        corner: tuple[float, float] | None = None
        surf_n: NDArray | None = None
        # shape of the imprint from the pressure-weighted covariance (eqs. 5-7 / m00) less the
        # foam's point spread: width and length of a uniform band with those variances
        pa, pb, pc = mu20 / m00, mu11 / m00, mu02 / m00
        prad = math.sqrt(0.25 * (pa - pc) ** 2 + pb * pb)
        plam1 = 0.5 * (pa + pc) + prad
        plam2 = max(0.5 * (pa + pc) - prad, 0.0)
        width = math.sqrt(12.0 * max(plam2 - g.psf_var, 0.0))
        length = math.sqrt(12.0 * max(plam1 - g.psf_var, 0.0))
        elongated = length >= self._min_length_m and width * width <= prm.edge_ratio * length * length
        side_mean = [sp[_CSIDE + k] / sm[_CSIDE + k] if sides[k] else 0.0 for k in range(4)]
        thin = elongated and width <= self._edge_max_width_m and not self._along_side(
            side_mean, pmax, theta, cx, cy, lam2)
        if frac >= prm.surface_fraction:
            ctype = ContactType.SURFACE
        elif thin:
            ctype = ContactType.EDGE
            edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))
        elif n_sides == 0:
            if elongated:
                ctype = ContactType.EDGE
                edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))
            else:
                ctype = ContactType.POINT
        else:
            ctype, edges, edge_pt, edge_dir, corner, surf_n = self._by_boundary_edges(
                p, pmax, n_act, elongated, xc, yc, theta)

        edge_partial = False
        edge_angle = None
        if edge_dir is not None:
            edge_angle = math.atan2(edge_dir[1], edge_dir[0])
            edge_partial = n_sides <= 1

        cop = np.array((xc, yc))
        return TactileFeatures(
            in_contact=True,
            contact_type=ctype,
            contact_position_m=cop,
            position_sigma_m=sigma,
            total_force_n=total_force,
            theta_rad=theta,
            eccentricity=ecc,
            q2=q2,
            regions=regions,
            coc_m=np.array((cx, cy)),
            cop_m=cop.copy(),
            zmp=np.array((dzx, dzy)),
            eigenvalues=np.array((lam1, lam2)),
            pressure_eigenvalues=np.array((plam1, plam2)),
            edge_point_m=np.array(edge_pt) if edge_pt is not None else None,
            edge_direction=np.array(edge_dir) if edge_dir is not None else None,
            fault=fault,
            q2_norm=q2 / h if h > 0.0 else 0.0,
            zmp_moment_nm=np.array((-total_force * dzy, total_force * dzx)),
            central_moments=(mu20 / m00, mu11 / m00, mu02 / m00),
            edge_angle_rad=edge_angle,
            edge_partial=edge_partial,
            corner_m=np.array(corner) if corner is not None else None,
            edge_surface_normal=surf_n,
            n_active=n_act,
            active_fraction=frac,
            max_pressure_pa=pmax,
            saturated_taxels=n_sat,
            sides=sides,
            time_s=float(time_s),
            sequence=int(sequence),
            pressure_pa=pressure,
            _perception=self,
            _edges=edges,
        )

    def _by_boundary_edges(self, p: NDArray, pmax: float, n_act: int, elongated: bool, xc: float, yc: float,
                           theta: float) -> tuple[ContactType, list[BoundaryEdge], tuple[float, float] | None,
                                                  tuple[float, float] | None, tuple[float, float] | None,
                                                  NDArray | None]:
        """Rule 5 of the classifier (a thick region reaching the pad border): the boundary
        edges decide. (contact type, the edges, edge point, edge direction, corner, the edge's
        surface normal) of the flat pressures ``p``."""
        g = self.geometry
        prm = self._params
        fitter = self._fitter
        edge_pt = edge_dir = corner = surf_n = None
        overshoot = g.edge_overshoot_m(pmax)
        geo: list[tuple[float, ...]] = []
        edges = fitter.boundary_edges(p > 0.0, overshoot, geo)
        # equivalent radius of the region, less the overshoot of the binary outline
        r_eq = math.sqrt(n_act * g.area / math.pi) - overshoot + 0.5 * g.pitch
        small = r_eq <= prm.point_max_radius_m and not elongated
        corner_info = e = None
        if not fitter.round_outline(edges, geo):
            corner_info = fitter.find_corner(edges, geo)
            if corner_info is None and not small:
                e = fitter.edge_of(edges)
        if corner_info is None and (small or (e is None and not elongated)):
            ctype = ContactType.POINT
        elif corner_info is not None:
            ctype = ContactType.CORNER
            corner, e = corner_info
            edge_pt, edge_dir, surf_n = tuple(e.point_m), tuple(e.direction), e.surface_normal.copy()
        elif e is not None:
            ctype = ContactType.EDGE
            edge_pt, edge_dir, surf_n = tuple(e.point_m), tuple(e.direction), e.surface_normal.copy()
        else:
            ctype = ContactType.EDGE
            edge_pt, edge_dir = (xc, yc), _canonical(math.cos(theta), math.sin(theta))
        return ctype, edges, edge_pt, edge_dir, corner, surf_n

    def _along_side(self, side_mean: list[float], pmax: float, theta: float, cx: float, cy: float,
                    lam2: float) -> bool:
        """A band lying along a side of the active area: parallel to it within 15°, its CoC
        within half its width plus half a pitch of it, and pressed nearly as hard on that
        side as anywhere (mean active pressure there ≥ 0.7 × the maximum; a line passing near
        the side reaches it with the flank of the foam's spread only). That is a pressed
        surface whose edge is the band's far boundary, not a line imprint."""
        g = self.geometry
        reach = math.sqrt(3.0 * lam2) + 0.5 * g.pitch
        s, c = abs(math.sin(theta)), abs(math.cos(theta))
        lim = 0.2588  # sin 15°
        x0, y0 = g.offset
        hx, hy = g.shape[1] * g.pitch / 2.0, g.shape[0] * g.pitch / 2.0
        half = 0.7 * pmax
        if s < lim:  # along x: the ±y sides
            if side_mean[2] >= half and cy - (y0 - hy) <= reach:
                return True
            if side_mean[3] >= half and (y0 + hy) - cy <= reach:
                return True
        if c < lim:  # along y: the ±x sides
            if side_mean[0] >= half and cx - (x0 - hx) <= reach:
                return True
            if side_mean[1] >= half and (x0 + hx) - cx <= reach:
                return True
        return False

    def _no_contact(self, pressure: NDArray, fault: str | None, time_s: float, sequence: int,
                    total_force: float, pmax: float, n_act: int, n_sat: int) -> TactileFeatures:
        z = np.zeros(2)
        return TactileFeatures(
            in_contact=False,
            contact_type=ContactType.NONE,
            contact_position_m=z,
            position_sigma_m=self.geometry.sigma_no_contact_m,
            total_force_n=total_force,
            theta_rad=0.0,
            eccentricity=0.0,
            q2=0.0,
            regions=np.zeros(9, dtype=bool),
            coc_m=z.copy(),
            cop_m=z.copy(),
            zmp=z.copy(),
            eigenvalues=z.copy(),
            edge_point_m=None,
            edge_direction=None,
            fault=fault,
            n_active=n_act,
            active_fraction=n_act / self.geometry.n,
            max_pressure_pa=pmax,
            saturated_taxels=n_sat,
            time_s=float(time_s),
            sequence=int(sequence),
            pressure_pa=pressure,
            _perception=self,
            _edges=[],
        )

    # --- boundary edges (seed 000) -------------------------------------------------------

    # --- boundary edges (seed 000; the reference in :mod:`.edges`) ----------------------

    def edge_overshoot_m(self, plateau_pa: float | None) -> float:
        """How far the binary region overshoots a pressure step of ``plateau_pa`` (see
        :class:`BoundaryEdge`), in metres; 0 without a plateau pressure."""
        return self.geometry.edge_overshoot_m(plateau_pa)

    def boundary_edges(self, mask: NDArray, plateau_pa: float | None = None) -> list[BoundaryEdge]:
        """Edges of the boundary of a binary contact mask (rows, cols), seed 000 IV-A.

        ``plateau_pa`` (the pressure inside the region, e.g. the frame's maximum) lets the
        edge lines be corrected for the overshoot of the binary region (:class:`BoundaryEdge`).
        """
        m = np.asarray(mask, dtype=bool)
        self._check_shape(m, "mask")
        overshoot = self.geometry.edge_overshoot_m(plateau_pa)
        m = np.ascontiguousarray(m.reshape(-1))
        if not m.flags.writeable:  # one kernel specialisation
            m = m.copy()
        K = _kernels()
        if K is not None:
            prm = self._kprm
            if prm is None:
                prm = self._kernel_params()
            out, rc = K.mask_edges(m.view(np.uint8), self.geometry.kernel_tables(), prm, overshoot)
            if out[0] != K.FALLBACK:
                return edges_from_packed(out, out.tolist(), rc, self._fitter.curvature_unit_m)
        return self._fitter.boundary_edges(m, overshoot)

    def _edges_of(self, f: TactileFeatures) -> list[BoundaryEdge]:
        """The boundary edges of a result of this perception (:attr:`TactileFeatures.boundary_edges`):
        the objects of the kernel's packed output, or the reference's analysis of its image."""
        if f._packed is not None:  # computed with the features; only the objects are left
            out, o, rc = f._packed
            return edges_from_packed(out, o, rc, self._fitter.curvature_unit_m)
        assert f.pressure_pa is not None  # TactileFeatures.boundary_edges: packed or an image
        return self._fitter.boundary_edges(f.pressure_pa.reshape(-1) > 0.0,
                                          self.geometry.edge_overshoot_m(f.max_pressure_pa))


_FEATURE_FIELDS = (
    "in_contact", "contact_type", "contact_position_m", "position_sigma_m", "total_force_n", "theta_rad",
    "eccentricity", "q2", "regions", "coc_m", "cop_m", "zmp", "eigenvalues", "edge_point_m", "edge_direction",
    "fault", "q2_norm", "zmp_moment_nm", "central_moments", "pressure_eigenvalues", "edge_angle_rad",
    "edge_partial", "corner_m", "edge_surface_normal", "n_active", "active_fraction", "max_pressure_pa",
    "saturated_taxels", "sides", "time_s", "sequence", "pressure_pa", "_perception", "_edges", "_packed")
_CONTACT_TYPES = (ContactType.NONE, ContactType.POINT, ContactType.EDGE, ContactType.CORNER, ContactType.SURFACE)
_KERNELS: Any = None  # the kernel module once imported; False: not available or disabled
_INT64 = np.dtype(np.int64)


def _kernels() -> Any:
    """The numba kernels (:mod:`explore.haptic._tactile_kernels`), imported on first use, or
    ``None`` without numba or with ``EXPLORE_TACTILE_JIT=0`` (then the Python reference runs)."""
    global _KERNELS
    if _KERNELS is None:
        if os.environ.get("EXPLORE_TACTILE_JIT", "1").strip().lower() in ("0", "false", "no", "off"):
            _KERNELS = False
        else:
            try:
                # deferred: numba-compiled kernels, loaded (cache or compile) on first use; optional
                from explore.haptic import _tactile_kernels
            except ImportError:  # numba missing: the Python path
                _KERNELS = False
            else:
                _check_kernel_layout(_tactile_kernels)
                _KERNELS = _tactile_kernels
    return _KERNELS or None


def _check_kernel_layout(K: Any) -> None:
    """The output layout the result builders read by number, and the result's field order
    (:meth:`TactilePerception._from_kernel` passes the fields by position)."""
    frame = (K.F_FORCE, K.F_PMAX, K.F_NACT, K.F_NSAT, K.F_COP, K.F_COP2, K.F_COC, K.F_ZMP, K.F_EIG, K.F_PEIG,
             K.F_EPT, K.F_EDIR, K.F_CORNER, K.F_SURFN, K.F_ZMPM, K.F_SIGMA, K.F_THETA, K.F_ECC, K.F_Q2, K.F_Q2N,
             K.F_CM, K.F_EANG, K.F_EPART, K.F_FRAC, K.F_CTYPE, K.F_HAS_EDGE, K.F_HAS_CORNER, K.F_HAS_SURFN,
             K.F_SIDES, K.F_NEDGES, K.F_IMG, K.F_REG, K.F_EDGES)
    edge = (K.E_PT, K.E_DIR, K.E_START, K.E_END, K.E_SURFN, K.E_ANG, K.E_LEN, K.E_RIGHT, K.E_STRAIGHT,
            K.E_RADIUS, K.E_CURV, K.E_RMS, K.E_N, K.E_CLOSED, K.E_S0, K.E_SZ, K.EW)
    if (frame != (1, 2, 3, 4, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 28, 29, 30, 31, 32, 35, 36, 37, 38,
                  39, 40, 41, 42, 46, 47, 48, 57)
            or edge != (0, 2, 4, 6, 8, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21)
            or (K.NO_CONTACT, K.CONTACT, K.FALLBACK) != (0, 1, 2)
            or tuple(TactileFeatures.__dataclass_fields__) != _FEATURE_FIELDS):
        raise RuntimeError("explore.haptic._tactile_kernels: output layout out of step with explore.haptic.tactile")


def is_intentional(pressure: NDArray, spec: TactileSensorSpec, max_threshold_pa: float,
                   sum_threshold_pa: float) -> bool:
    """Seed 004's preprocessing: a frame whose maximum *or* sum of pressure is below the
    thresholds "is considered to be collected unintentionally" (False). Non-finite taxels
    count as 0 Pa; a wrong shape raises :class:`~explore.errors.SensorError`."""
    p = np.asarray(pressure, dtype=float)
    if p.shape != (spec.rows, spec.cols):
        raise SensorError(f"pressure image shape {p.shape} does not match sensor '{spec.name}' "
                          f"({spec.rows}, {spec.cols})")
    p = np.where(np.isfinite(p), p, 0.0)
    if not p.any():
        return False
    return bool(p.max() >= max_threshold_pa and p.sum() >= sum_threshold_pa)
