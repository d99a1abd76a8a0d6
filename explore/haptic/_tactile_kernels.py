"""Numba kernels of :mod:`explore.haptic.tactile`: the whole feature set of a frame in one call.

:func:`frame_features_counts` takes a raw integer frame (int64 counts, flat) and computes,
without leaving compiled code, everything :meth:`TactilePerception._features_py` computes:
calibration through the per-spec look-up table, the linear statistics (``V.T @ B``, the
moments and counts), ε, θ, q2, CoC/CoP, PCA, the contact type and the seed-000 boundary edges
(boundary taxels from the 3×3 neighbourhood codes, normal-angle grouping, line fits, the
corner split of bent edges, circle fits, round outlines, corners). :func:`frame_features` does
the same from calibrated rows and numpy's ``V.T @ B`` (float frames, pressure images, other
integer dtypes, and a BLAS the counts kernel does not match); :func:`mask_edges` is the
boundary analysis of a bare mask. They return one float array (layout below; the pressure
image closes it for the counts kernel) and the boundary taxels (k, 2), from which the Python
result objects are built.

The kernels are line-by-line ports of the Python reference in ``tactile.py`` and give the
same floats to the bit:

- the same IEEE operations in the same order (no fast-math, so no reassociation or FMA
  contraction); ``x ** 2`` and ``x ** 3`` call libm's ``pow`` with the exponent read at run
  time (CPython calls ``pow``, which differs from ``x * x`` in the last bit for about 0.1 % of
  values; a literal exponent would be folded into multiplications); ``math.atan2``, ``cos``,
  ``sin``, ``asin``, ``tan``, ``sqrt`` and ``hypot`` are libm's, as in CPython and numpy;
  Python's ``min``/``max`` are spelt out (:func:`_pymin`, :func:`_pymax`: first of equals);
- ``V.T @ B`` (:func:`_stats`): OpenBLAS's dgemm for these shapes is one fused multiply-add
  chain per entry over the taxels in order, which :func:`_stats` reproduces (zero terms
  skipped: ``fma(0, b, acc) == acc``). The order depends on the shapes only, so
  :meth:`tactile._Geometry.counts_kernel_ok` checks the kernel against numpy's product on
  random dense frames once per spec; a BLAS that sums otherwise keeps numpy's product;
- power sums of boundary taxels are exact (coordinates are multiples of ½, normals small
  integers), so prefix sums equal numpy's 0/1-matrix products;
- the principal axis of a bent edge (second split attempt) reproduces numpy's
  ``np.linalg.eigh(d.T @ d)`` and ``d @ V[:, 1]``: ``d.T @ d`` is OpenBLAS's syrk, one fused
  multiply-add chain per entry (:func:`_fma`); eigh of a 2×2 is LAPACK's dsyevd → dsteqr →
  dlaev2 path (:func:`_eigh2_major`); the matrix-vector product is
  ``fma(d0, v0, fma(d1, v1, +0))`` (OpenBLAS's gemv, signed zeros included). A test checks
  this against numpy on random segments;
- decisions the reference leaves to numpy's own summation (the circle-residual test, the
  angle between two split parts near its threshold) are taken here when they are clear by a
  wide margin; otherwise the kernel returns status :data:`FALLBACK` and the caller runs the
  Python reference for that frame (rare: a sum within 1e-12 of its bound).

Layout of ``prm`` (float64, per perception) and ``tabs`` (per spec) is given by the ``P_*``
and ``T_*`` constants; the output layout by ``F_*`` (frame block) and ``E_*`` (one block of
``EW`` values per boundary edge, from ``F_EDGES`` on).
"""
from __future__ import annotations

import math

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# --- statuses -----------------------------------------------------------------------------
NO_CONTACT = 0
CONTACT = 1
FALLBACK = 2

# --- parameter vector (prm) ---------------------------------------------------------------
(P_R, P_C, P_PITCH, P_AREA, P_X0, P_Y0, P_MAXTH, P_SUMTH, P_MINACT, P_SURF, P_ERATIO, P_EMAXW,
 P_PMAXR, P_SIGFLOOR, P_PSFVAR, P_MINLEN, P_SIGSINGLE, P_HALFW, P_GAP, P_MINEDGE, P_TOL, P_TOL2,
 P_MINEDGELEN, P_COSMAX, P_SINMIN, P_ARC2, P_ROUND2, P_TWO, P_THREE, P_NLUT, P_TL3, P_NCNT, P_TB,
 P_TREG) = range(34)
N_PRM = 34

# --- tables (tabs): 512-entry neighbourhood-code tables, then the overshoot look-up ----------
T_SEL = 0  # boundary taxel with an outward normal (0/1)
T_ANG = 512  # angle of the outward normal (numpy's arctan2)
T_NU = 1024  # outward normal (Sobel weights), u
T_NV = 1536  # and v
T_LUT = 2048  # sorted distinct pressures of the calibration table, then their overshoots (m)
# then (offsets in prm): the calibration table itself, P_NCNT rows of (pressure, active,
# saturated) from P_TL3 on; per taxel the design matrix' x, y, xx, xy, yy from P_TB on and the
# region index from P_TREG on

# --- output: frame block --------------------------------------------------------------------
F_STATUS = 0
F_FORCE = 1
F_PMAX = 2
F_NACT = 3
F_NSAT = 4
F_COP = 5  # 2: contact_position_m
F_COP2 = 7  # 2: cop_m (its own copy)
F_COC = 9  # 2
F_ZMP = 11  # 2
F_EIG = 13  # 2
F_PEIG = 15  # 2
F_EPT = 17  # 2: edge_point_m
F_EDIR = 19  # 2: edge_direction
F_CORNER = 21  # 2
F_SURFN = 23  # 2: edge_surface_normal
F_ZMPM = 25  # 2: zmp_moment_nm
F_SIGMA = 27
F_THETA = 28
F_ECC = 29
F_Q2 = 30
F_Q2N = 31
F_CM = 32  # 3: central moments
F_EANG = 35
F_EPART = 36
F_FRAC = 37
F_CTYPE = 38  # 0 none, 1 point, 2 edge, 3 corner, 4 surface
F_HAS_EDGE = 39
F_HAS_CORNER = 40
F_HAS_SURFN = 41
F_SIDES = 42  # 4
F_NEDGES = 46
F_IMG = 47  # where the pressure image starts (0: not in the output)
F_REG = 48  # 9: the region vector (0/1)
F_EDGES = 57  # first edge block

# --- output: edge block ---------------------------------------------------------------------
E_PT = 0  # 2: point_m
E_DIR = 2  # 2: direction
E_START = 4  # 2
E_END = 6  # 2
E_SURFN = 8  # 2: surface_normal
E_ANG = 10
E_LEN = 11
E_RIGHT = 12  # surface_side == "right"
E_STRAIGHT = 13
E_RADIUS = 14
E_CURV = 15
E_RMS = 16  # rms_residual_m
E_N = 17
E_CLOSED = 18
E_S0 = 19  # first taxel in the taxel array
E_SZ = 20
EW = 21

CT_NONE, CT_POINT, CT_EDGE, CT_CORNER, CT_SURFACE = 0, 1, 2, 3, 4

TWO_PI = 2.0 * math.pi
_EPS = 2.0 ** -53  # LAPACK dlamch('E')
_EPS2 = _EPS * _EPS
_SAFMIN = 2.0 ** -1022  # dlamch('S')

# 8-neighbourhood offsets (dj, di), as tactile._NB: axial first, then diagonal
_NB_DJ = (1, -1, 0, 0, 1, 1, -1, -1)
_NB_DI = (0, 0, 1, -1, 1, -1, 1, -1)

_jit = numba.njit(cache=True, nogil=True)


@intrinsic
def _fma(typingctx, a, b, c):
    """Fused multiply-add ``a·b + c`` with one rounding (llvm.fma)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d, d]), "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


# --------------------------------------------------------------------------------------------
# Scalar helpers (Python semantics)
# --------------------------------------------------------------------------------------------


@_jit
def _pymax(a, b):
    """Python's ``max(a, b)``: ``a`` unless ``b > a``."""
    return b if b > a else a


@_jit
def _pymin(a, b):
    """Python's ``min(a, b)``: ``a`` unless ``b < a``."""
    return b if b < a else a


@_jit
def _canonical(du, dv):
    if du < 0.0 or (du == 0.0 and dv < 0.0):
        return -du, -dv
    return du, dv


@_jit
def _line_fit(s, two):
    """tactile._line_fit of the power sums ``s`` (12,)."""
    n = s[0]
    cu = s[1] / n
    cv = s[2] / n
    suu = s[3] / n - cu * cu
    suv = s[4] / n - cu * cv
    svv = s[5] / n - cv * cv
    phi = 0.5 * math.atan2(2.0 * suv, suu - svv)
    du, dv = _canonical(math.cos(phi), math.sin(phi))
    rad = math.sqrt(0.25 * (suu - svv) ** two + suv * suv)
    lmin = _pymax(0.5 * (suu + svv) - rad, 0.0)
    return n, cu, cv, suu, suv, svv, du, dv, lmin


@_jit
def _kasa(s, cu, cv, suu, suv, svv, three):
    """tactile._kasa: (radius, centre u, centre v) in taxels; radius inf when degenerate."""
    n = s[0]
    ex3 = s[6] / n
    ex2y = s[7] / n
    exy2 = s[8] / n
    ey3 = s[9] / n
    exx = s[3] / n
    exy = s[4] / n
    eyy = s[5] / n
    a = cu
    b = cv
    u3 = ex3 - 3.0 * a * exx + 2.0 * a ** three
    v3 = ey3 - 3.0 * b * eyy + 2.0 * b ** three
    u2v = ex2y - b * exx - 2.0 * a * exy + 2.0 * a * a * b
    uv2 = exy2 - a * eyy - 2.0 * b * exy + 2.0 * a * b * b
    tu = u3 + uv2
    tv = u2v + v3
    det = suu * svv - suv * suv
    if det <= 1e-12 * _pymax(suu * svv, 1e-30):
        return math.inf, 0.0, 0.0
    D = -(svv * tu - suv * tv) / det
    E = -(suu * tv - suv * tu) / det
    F = -(suu + svv)
    uc = -D / 2.0
    vc = -E / 2.0
    r2 = uc * uc + vc * vc - F
    if r2 <= 0.0:
        return math.inf, 0.0, 0.0
    return math.sqrt(r2), cu + uc, cv + vc


@_jit
def _lmin6(n, s1, s2, s3, s4, s5):
    """tactile._lmin_1 of power sums [n, Σu, Σv, Σuu, Σuv, Σvv]."""
    mu = s1 / n
    mv = s2 / n
    a = s3 / n - mu * mu
    b = s4 / n - mu * mv
    c = s5 / n - mv * mv
    h = 0.5 * (a - c)
    return _pymax(0.5 * (a + c) - math.sqrt(h * h + b * b), 0.0)


@_jit
def _dir_of(s):
    """Unit direction (cos φ, sin φ) of the best line through power sums ``s``, as
    tactile._directions_cos (not canonical)."""
    n = s[0]
    mu = s[1] / n
    mv = s[2] / n
    a = s[3] / n - mu * mu
    b = s[4] / n - mu * mv
    c = s[5] / n - mv * mv
    phi = 0.5 * math.atan2(b, 0.5 * (a - c))
    return math.cos(phi), math.sin(phi)


@_jit
def _dlaev2(a, b, c):
    """LAPACK dlaev2: eigen-decomposition of [[a, b], [b, c]]: (rt1, rt2, cs1, sn1), rt1 the
    eigenvalue of larger absolute value, (cs1, sn1) its unit eigenvector."""
    sm = a + c
    df = a - c
    adf = abs(df)
    tb = b + b
    ab = abs(tb)
    if abs(a) > abs(c):
        acmx = a
        acmn = c
    else:
        acmx = c
        acmn = a
    if adf > ab:
        q = ab / adf
        rt = adf * math.sqrt(1.0 + q * q)
    elif adf < ab:
        q = adf / ab
        rt = ab * math.sqrt(1.0 + q * q)
    else:
        rt = ab * math.sqrt(2.0)
    if sm < 0.0:
        rt1 = 0.5 * (sm - rt)
        sgn1 = -1
        rt2 = (acmx / rt1) * acmn - (b / rt1) * b
    elif sm > 0.0:
        rt1 = 0.5 * (sm + rt)
        sgn1 = 1
        rt2 = (acmx / rt1) * acmn - (b / rt1) * b
    else:
        rt1 = 0.5 * rt
        rt2 = -0.5 * rt
        sgn1 = 1
    if df >= 0.0:
        cs = df + rt
        sgn2 = 1
    else:
        cs = df - rt
        sgn2 = -1
    if abs(cs) > ab:
        ct = -tb / cs
        sn1 = 1.0 / math.sqrt(1.0 + ct * ct)
        cs1 = ct * sn1
    else:
        if ab == 0.0:
            cs1 = 1.0
            sn1 = 0.0
        else:
            tn = -cs / tb
            cs1 = 1.0 / math.sqrt(1.0 + tn * tn)
            sn1 = tn * cs1
    if sgn1 == sgn2:
        tn = cs1
        cs1 = -sn1
        sn1 = tn
    return rt1, rt2, cs1, sn1


@_jit
def _eigh2_major(a, b, c):
    """``np.linalg.eigh([[a, b], [b, c]])[1][:, 1]`` (the eigenvector of the larger
    eigenvalue) as LAPACK computes it: dsyevd ('L', N = 2: no tridiagonal reduction) →
    dstedc → dsteqr, whose deflation tests leave the identity, or dlaev2 on the 2×2 block,
    then a selection sort of the eigenvalues (ascending)."""
    d1 = a
    d2 = c
    e = b
    z00 = 1.0
    z01 = 0.0
    z10 = 0.0
    z11 = 1.0
    tst = abs(e)
    if not (tst == 0.0 or tst <= (math.sqrt(abs(d1)) * math.sqrt(abs(d2))) * _EPS):
        anorm = _pymax(_pymax(abs(d1), abs(e)), abs(d2))
        if anorm != 0.0:
            t2 = tst * tst
            if abs(d2) < abs(d1):  # QR iteration
                small = t2 <= (_EPS2 * abs(d2)) * abs(d1) + _SAFMIN
            else:  # QL iteration
                small = t2 <= (_EPS2 * abs(d1)) * abs(d2) + _SAFMIN
            if not small:
                rt1, rt2, cs, sn = _dlaev2(d1, e, d2)
                d1 = rt1
                d2 = rt2
                z00 = cs
                z01 = -sn
                z10 = sn
                z11 = cs
    if d2 < d1:
        return z00, z10
    return z01, z11


# --------------------------------------------------------------------------------------------
# Boundary edges (seed 000)
# --------------------------------------------------------------------------------------------


@_jit
def _circle_le(rows, s0, sz, r, uc, vc, bound):
    """Σ (|taxel − centre| − r)² over the taxels rows[s0:s0+sz] (u, v in columns 1, 2) ≤
    ``bound``? 1 yes, 0 no, -1 too close to call (numpy's ddot summation order decides in the
    reference, also for its mean form (Σ/k)·k). The distances are numpy's (libm hypot); only
    the summation order differs, by far less than the margin."""
    acc = 0.0
    for q in range(s0, s0 + sz):
        d = math.hypot(rows[q, 1] - uc, rows[q, 2] - vc) - r
        acc += d * d
    if acc == 0.0:  # every distance exactly 0: numpy's sum is 0 too
        return 1 if 0.0 <= bound else 0
    if abs(acc - bound) > 1e-12 * _pymax(acc, abs(bound)):
        return 1 if acc <= bound else 0
    return -1


@_jit
def _edges_core(m, R, C, overshoot, tabs, prm):
    """tactile.TactilePerception._boundary_edges of a flat uint8 mask. Returns (status,
    number of edges, edge blocks (E, EW), their power sums (E, 12), the taxel order (k,)).

    Long because it ports ``TactilePerception._boundary_edges`` line by line into one
    compiled function (same operations in the same order: the same results to the bit), kept
    in one piece so the two read side by side; its phases share the scratch arrays."""
    two = prm[P_TWO]
    three = prm[P_THREE]
    n = R * C
    pitch = prm[P_PITCH]
    mn = int(prm[P_MINEDGE])
    thr = prm[P_GAP]
    tol = prm[P_TOL]
    tol2 = prm[P_TOL2]
    cj = (C - 1) / 2.0
    ci = (R - 1) / 2.0
    e_t = overshoot / pitch
    shift = _pymin(_pymax(0.5 - e_t, -1.0), 0.5)
    # boundary taxels (ascending flat index) with their neighbourhood codes and coordinates
    code = np.empty(n, np.int64)
    buv = np.empty((n, 2))
    k = 0
    t = 0
    for i in range(R):
        rI = i * C
        rU = (i + 1) * C if i + 1 < R else rI  # beyond the image: the taxel itself
        rD = (i - 1) * C if i > 0 else rI
        for j in range(C):
            if m[t] != 0:
                jr = j + 1 if j + 1 < C else j
                jl = j - 1 if j > 0 else j
                # bit q: neighbour _NB[q] = (dj, di) in the mask; bit 8: the taxel itself
                cd = (256 | (m[rI + jr] != 0) | (m[rI + jl] != 0) << 1 | (m[rU + j] != 0) << 2
                      | (m[rD + j] != 0) << 3 | (m[rU + jr] != 0) << 4 | (m[rD + jr] != 0) << 5
                      | (m[rU + jl] != 0) << 6 | (m[rD + jl] != 0) << 7)
                if tabs[T_SEL + cd] != 0.0:
                    code[k] = cd
                    buv[k, 0] = j - cj
                    buv[k, 1] = i - ci
                    k += 1
            t += 1
    if k < mn:
        return CONTACT, 0, np.empty((0, EW)), np.empty((0, 12)), np.empty((0, 12))
    # stable sort by normal angle (insertion sort: ties keep index order)
    ang = np.empty(k)
    order = np.empty(k, np.int64)
    for q in range(k):
        a = tabs[T_ANG + code[q]]
        p = q
        while p > 0 and ang[p - 1] > a:
            ang[p] = ang[p - 1]
            order[p] = order[p - 1]
            p -= 1
        ang[p] = a
        order[p] = q
    gaps = np.empty(k)
    for q in range(k - 1):
        gaps[q] = ang[q + 1] - ang[q]
    gaps[k - 1] = ang[0] + TWO_PI - ang[k - 1]
    gmax = gaps[0]
    big = 0
    for q in range(1, k):
        if gaps[q] > gmax:
            gmax = gaps[q]
            big = q
    closed = gmax <= thr
    start = (big + 1) % k
    starts = np.empty(2 * k + 2, np.int64)
    ne = 0
    if closed:
        starts[0] = 0
        ne = 1
    else:
        for q in range(k):
            if gaps[q] > thr:
                val = (q + 1 - start) % k
                p = ne
                while p > 0 and starts[p - 1] > val:
                    starts[p] = starts[p - 1]
                    p -= 1
                starts[p] = val
                ne += 1
    # taxels from ``start`` on, each with its row of power sums (u, v in columns 1, 2)
    rows = np.empty((k, 12))
    for q in range(k):
        src = order[(q + start) % k]
        u = buv[src, 0]
        v = buv[src, 1]
        cd = code[src]
        rows[q, 0] = 1.0
        rows[q, 1] = u
        rows[q, 2] = v
        rows[q, 3] = u * u
        rows[q, 4] = u * v
        rows[q, 5] = v * v
        rows[q, 6] = u * u * u
        rows[q, 7] = u * u * v
        rows[q, 8] = u * v * v
        rows[q, 9] = v * v * v
        rows[q, 10] = tabs[T_NU + cd]
        rows[q, 11] = tabs[T_NV + cd]
    sizes = np.empty(2 * k + 2, np.int64)
    for q in range(ne):
        sizes[q] = (starts[q + 1] if q + 1 < ne else k) - starts[q]
    Pl = np.zeros((2 * k + 2, 12))
    fits = np.empty((2 * k + 2, 9))
    for q in range(ne):
        for r_ in range(starts[q], starts[q] + sizes[q]):
            for c_ in range(12):
                Pl[q, c_] += rows[r_, c_]
        f = _line_fit(Pl[q], two)
        for c_ in range(9):
            fits[q, c_] = f[c_]
    if not closed:
        bent = False
        for q in range(ne):
            if sizes[q] >= 2 * mn and fits[q, 8] > tol2:
                bent = True
                break
        if bent:
            st = _split_bent(rows, starts, sizes, Pl, fits, ne, prm)
            if st < 0:
                return FALLBACK, 0, np.empty((0, EW)), np.empty((0, 12)), rows
            ne = st
    smax = 0
    for q in range(ne):
        if sizes[q] > smax:
            smax = sizes[q]
    if smax < mn:
        return CONTACT, 0, np.empty((0, EW)), np.empty((0, 12)), rows
    x0 = prm[P_X0]
    y0 = prm[P_Y0]
    nk = 0
    for q in range(ne):
        if sizes[q] >= mn:
            nk += 1
    eout = np.empty((nk, EW))
    eP = np.empty((nk, 12))
    w = 0
    for q in range(ne):
        sz = sizes[q]
        if sz < mn:
            continue
        s0 = starts[q]
        nn = fits[q, 0]
        cu = fits[q, 1]
        cv = fits[q, 2]
        suu = fits[q, 3]
        suv = fits[q, 4]
        svv = fits[q, 5]
        du = fits[q, 6]
        dv = fits[q, 7]
        lmin = fits[q, 8]
        t0 = 0.0
        t1 = 0.0
        for r_ in range(s0, s0 + sz):
            ts = (rows[r_, 1] - cu) * du + (rows[r_, 2] - cv) * dv
            if r_ == s0:
                t0 = ts
                t1 = ts
            else:
                if ts < t0:
                    t0 = ts
                if ts > t1:
                    t1 = ts
        pu = -dv
        pv = du
        s_left = Pl[q, 10] * pu + Pl[q, 11] * pv
        if s_left > 0:
            out_u = pu
            out_v = pv
        else:
            out_u = -pu
            out_v = -pv
        ou = cu + shift * out_u
        ov = cv + shift * out_v
        rms = math.sqrt(lmin)
        straight = (rms <= tol) and not closed
        radius = math.inf
        curv = 0.0
        if not straight:
            r_t, ccu, ccv = _kasa(Pl[q], cu, cv, suu, suv, svv, three)
            if math.isfinite(r_t) and r_t > 0.0:
                radius = r_t * pitch
                side = (ccu - cu) * (-out_u) + (ccv - cv) * (-out_v)
                curv = (1.0 if side > 0 or closed else -1.0) / radius
            elif not closed:
                straight = True
        e = eout[w]
        e[E_PT] = x0 + ou * pitch
        e[E_PT + 1] = y0 + ov * pitch
        e[E_DIR] = du
        e[E_DIR + 1] = dv
        e[E_START] = x0 + (ou + t0 * du) * pitch
        e[E_START + 1] = y0 + (ov + t0 * dv) * pitch
        e[E_END] = x0 + (ou + t1 * du) * pitch
        e[E_END + 1] = y0 + (ov + t1 * dv) * pitch
        e[E_SURFN] = -out_u
        e[E_SURFN + 1] = -out_v
        e[E_ANG] = math.atan2(dv, du)
        e[E_LEN] = (t1 - t0) * pitch
        e[E_RIGHT] = 1.0 if s_left > 0 else 0.0
        e[E_STRAIGHT] = 1.0 if straight else 0.0
        e[E_RADIUS] = radius
        e[E_CURV] = curv
        e[E_RMS] = rms * pitch
        e[E_N] = nn
        e[E_CLOSED] = 1.0 if closed else 0.0
        e[E_S0] = s0
        e[E_SZ] = sz
        for c_ in range(12):
            eP[w, c_] = Pl[q, c_]
        w += 1
    return CONTACT, nk, eout, eP, rows


@_jit
def _keep_edge(starts, sizes, Pl, fits, w, s0, sz, P, f):
    """Edge ``w`` of the output arrays := (s0, sz, power sums P, fit f)."""
    starts[w] = s0
    sizes[w] = sz
    for c_ in range(12):
        Pl[w, c_] = P[c_]
    for c_ in range(9):
        fits[w, c_] = f[c_]


@_jit
def _split_bent(rows, starts, sizes, Pl, fits, ne, prm):
    """tactile.TactilePerception._split_bent, in place on (starts, sizes, Pl, fits) (the
    edges after the split are written from index 0 on; the arrays have room for two parts
    per edge). Returns the new number of edges, or -1 when a decision needs numpy.

    Long because it ports ``TactilePerception._split_bent`` line by line into one compiled
    function (same operations in the same order: the same results to the bit), kept in one
    piece so the two read side by side."""
    two = prm[P_TWO]
    three = prm[P_THREE]
    tol2 = prm[P_TOL2]
    mn = int(prm[P_MINEDGE])
    cos_max = prm[P_COSMAX]
    arc2 = prm[P_ARC2]
    # copy the input edges, then write the output ones over the arrays
    st_in = np.empty(ne, np.int64)
    sz_in = np.empty(ne, np.int64)
    P_in = np.empty((ne, 12))
    f_in = np.empty((ne, 9))
    for q in range(ne):  # explicit loops: array slice assignment is slow to compile
        st_in[q] = starts[q]
        sz_in[q] = sizes[q]
        for c_ in range(12):
            P_in[q, c_] = Pl[q, c_]
        for c_ in range(9):
            f_in[q, c_] = fits[q, c_]
    nout = 0
    ZA = np.empty(12)
    ZB = np.empty(12)
    for q in range(ne):
        s0 = st_in[q]
        sz = sz_in[q]
        P = P_in[q]
        if sz < 2 * mn or not f_in[q, 8] > tol2:
            _keep_edge(starts, sizes, Pl, fits, nout, s0, sz, P, f_in[q])
            nout += 1
            continue
        nsp = sz - 2 * mn + 1
        found = False
        f_tj = 0
        f_cost = 0.0
        f_perm = np.empty(0, np.int64)
        f_has_perm = False  # the order is attempt 1's (else the taxels stay as they are)
        for attempt in range(2):
            perm = np.empty(sz, np.int64)  # the taxel order of this attempt
            if attempt == 0:
                for r_ in range(sz):
                    perm[r_] = r_
            else:
                # principal axis of the taxels about their mean, as numpy's eigh(d.T @ d)
                mu = P[1] / sz
                mv = P[2] / sz
                a = 0.0
                b = 0.0
                c = 0.0
                for r_ in range(sz):
                    d0 = rows[s0 + r_, 1] - mu
                    d1 = rows[s0 + r_, 2] - mv
                    a = _fma(d0, d0, a)
                    b = _fma(d0, d1, b)
                    c = _fma(d1, d1, c)
                vx, vy = _eigh2_major(a, b, c)
                key = np.empty(sz)
                for r_ in range(sz):
                    d0 = rows[s0 + r_, 1] - mu
                    d1 = rows[s0 + r_, 2] - mv
                    key[r_] = _fma(d0, vx, _fma(d1, vy, 0.0))  # gemv: from +0, v first
                ks = np.empty(sz)
                for r_ in range(sz):  # stable insertion sort
                    kv = key[r_]
                    p = r_
                    while p > 0 and ks[p - 1] > kv:
                        ks[p] = ks[p - 1]
                        perm[p] = perm[p - 1]
                        p -= 1
                    ks[p] = kv
                    perm[p] = r_
            # prefix sums: the first t taxels and the rest, for t = mn .. sz - mn
            cum = np.zeros((sz + 1, 6))
            for r_ in range(sz):
                for c_ in range(6):
                    cum[r_ + 1, c_] = cum[r_, c_] + rows[s0 + perm[r_], c_]
            bj = 0
            bla = 0.0
            blb = 0.0
            bcost = 0.0
            for jj in range(nsp):
                t = mn + jj
                na_ = cum[t, 0]
                nb_ = cum[sz, 0] - na_
                la = _lmin6(na_, cum[t, 1], cum[t, 2], cum[t, 3], cum[t, 4], cum[t, 5])
                lb = _lmin6(nb_, cum[sz, 1] - cum[t, 1], cum[sz, 2] - cum[t, 2], cum[sz, 3] - cum[t, 3],
                            cum[sz, 4] - cum[t, 4], cum[sz, 5] - cum[t, 5])
                cost = na_ * la + nb_ * lb
                if jj == 0 or cost < bcost:
                    bj = jj
                    bla = la
                    blb = lb
                    bcost = cost
            if bla <= tol2 and blb <= tol2:
                t = mn + bj
                for c_ in range(12):
                    ZA[c_] = 0.0
                    ZB[c_] = 0.0
                for r_ in range(sz):
                    if r_ < t:
                        for c_ in range(12):
                            ZA[c_] += rows[s0 + perm[r_], c_]
                    else:
                        for c_ in range(12):
                            ZB[c_] += rows[s0 + perm[r_], c_]
                xa, ya = _dir_of(ZA)
                xb, yb = _dir_of(ZB)
                cos_ab = abs(xa * xb + ya * yb)
                if not abs(cos_ab - cos_max) > 1e-12:
                    return -1  # numpy's arctan2 decides in the reference
                if cos_ab <= cos_max:
                    found = True
                    f_tj = t
                    f_cost = bcost
                    f_perm = perm
                    f_has_perm = attempt == 1
                    break
        if found:
            fc = _line_fit(P, two)
            r_c, uc, vc = _kasa(P, fc[1], fc[2], fc[3], fc[4], fc[5], three)
            if math.isfinite(r_c):
                dec = _circle_le(rows, s0, sz, r_c, uc, vc, arc2 * f_cost)
                if dec < 0:
                    return -1
                if dec == 1:
                    found = False
        if not found:
            _keep_edge(starts, sizes, Pl, fits, nout, s0, sz, P, f_in[q])
            nout += 1
            continue
        if f_has_perm:
            rr = np.empty((sz, 12))
            for r_ in range(sz):
                for c_ in range(12):
                    rr[r_, c_] = rows[s0 + f_perm[r_], c_]
            for r_ in range(sz):
                for c_ in range(12):
                    rows[s0 + r_, c_] = rr[r_, c_]
        # the two (straight) parts; their power sums are ZA, ZB of the chosen order
        for c_ in range(12):
            ZA[c_] = 0.0
            ZB[c_] = 0.0
        for r_ in range(sz):
            if r_ < f_tj:
                for c_ in range(12):
                    ZA[c_] += rows[s0 + r_, c_]
            else:
                for c_ in range(12):
                    ZB[c_] += rows[s0 + r_, c_]
        starts[nout] = s0
        sizes[nout] = f_tj
        fa = _line_fit(ZA, two)
        for c_ in range(12):
            Pl[nout, c_] = ZA[c_]
        for c_ in range(9):
            fits[nout, c_] = fa[c_]
        nout += 1
        starts[nout] = s0 + f_tj
        sizes[nout] = sz - f_tj
        fb = _line_fit(ZB, two)
        for c_ in range(12):
            Pl[nout, c_] = ZB[c_]
        for c_ in range(9):
            fits[nout, c_] = fb[c_]
        nout += 1
    return nout


@_jit
def _round_outline(eout, eP, ne, rows, prm):
    """tactile.TactilePerception._round_outline (with the edges' power sums): 1, 0 or -1
    (a decision for numpy)."""
    if ne < 3 and not (ne == 1 and eout[0, E_CLOSED] != 0.0):
        return 0
    tot = 0
    for q in range(ne):
        tot += int(eout[q, E_N])
    if tot < 5:
        return 0
    s = np.zeros(12)
    for q in range(ne):
        for c_ in range(12):
            s[c_] += eP[q, c_]
    two = prm[P_TWO]
    fit = _line_fit(s, two)
    r_c, uc, vc = _kasa(s, fit[1], fit[2], fit[3], fit[4], fit[5], prm[P_THREE])
    if not (r_c * prm[P_PITCH] <= 2.0 * prm[P_PMAXR]):
        return 0
    # the taxels of all edges (sum order does not matter for the margin test)
    bound = prm[P_ROUND2] * tot
    acc = 0.0
    for q in range(ne):
        s0 = int(eout[q, E_S0])
        sz = int(eout[q, E_SZ])
        for r_ in range(s0, s0 + sz):
            d = math.hypot(rows[r_, 1] - uc, rows[r_, 2] - vc) - r_c
            acc += d * d
    if acc == 0.0:
        return 1 if 0.0 <= bound else 0
    if abs(acc - bound) > 1e-12 * _pymax(acc, abs(bound)):
        return 1 if acc <= bound else 0
    return -1


@_jit
def _find_corner(eout, ne, R, C, prm):
    """tactile.TactilePerception._find_corner: (edge index of the main edge or -1, vx, vy)."""
    pitch = prm[P_PITCH]
    lmin = (prm[P_MINEDGELEN] - 1.0) * pitch - 1e-9
    sel = np.empty(ne, np.int64)
    ns = 0
    for q in range(ne):
        if eout[q, E_STRAIGHT] != 0.0 and eout[q, E_CLOSED] == 0.0 and eout[q, E_LEN] >= lmin:
            sel[ns] = q
            ns += 1
    if ns < 2:
        return -1, 0.0, 0.0
    tol = 1.5 * pitch
    sin_min = prm[P_SINMIN]
    hx = C * pitch / 2.0 + tol
    hy = R * pitch / 2.0 + tol
    ox = prm[P_X0]
    oy = prm[P_Y0]
    best_score = -1
    best_main = -1
    bvx = 0.0
    bvy = 0.0
    for ia in range(ns):
        ea = eout[sel[ia]]
        sax = ea[E_START]
        say = ea[E_START + 1]
        dax = ea[E_DIR]
        day = ea[E_DIR + 1]
        pax = ea[E_PT]
        pay = ea[E_PT + 1]
        nax = ea[E_SURFN]
        nay = ea[E_SURFN + 1]
        for ib in range(ia + 1, ns):
            eb = eout[sel[ib]]
            sbx = eb[E_START]
            sby = eb[E_START + 1]
            dbx = eb[E_DIR]
            dby = eb[E_DIR + 1]
            pbx = eb[E_PT]
            pby = eb[E_PT + 1]
            nbx = eb[E_SURFN]
            nby = eb[E_SURFN + 1]
            cross = dax * dby - day * dbx
            if abs(cross) < sin_min:
                continue
            wx = sbx - sax
            wy = sby - say
            s = (wx * dby - wy * dbx) / cross
            r = (wx * day - wy * dax) / cross
            alpha = math.asin(_pymin(abs(cross), 1.0))
            reach = tol + pitch / math.tan(alpha / 2.0)
            if not (-reach <= s <= ea[E_LEN] + reach and -reach <= r <= eb[E_LEN] + reach):
                continue
            vx = sax + s * dax
            vy = say + s * day
            if abs(vx - ox) > hx or abs(vy - oy) > hy:
                continue
            if (pbx - vx) * nax + (pby - vy) * nay <= 0.0:
                continue
            if (pax - vx) * nbx + (pay - vy) * nby <= 0.0:
                continue
            score = int(ea[E_N]) + int(eb[E_N])
            if best_main < 0 or score > best_score:
                best_score = score
                best_main = sel[ia] if ea[E_LEN] >= eb[E_LEN] else sel[ib]
                bvx = vx
                bvy = vy
    return best_main, bvx, bvy


@_jit
def _edge_of(eout, ne, prm):
    """tactile.TactilePerception._edge_of: the index of the edge, or -1."""
    pitch = prm[P_PITCH]
    lmin = (prm[P_MINEDGELEN] - 1.0) * pitch - 1e-9
    rmin = 2.0 * prm[P_PMAXR]
    best = -1
    for q in range(ne):
        e = eout[q]
        if e[E_CLOSED] != 0.0 or not e[E_LEN] >= lmin:
            continue
        if not (e[E_STRAIGHT] != 0.0 or e[E_RADIUS] > rmin):
            continue
        if best < 0:
            best = q
            continue
        b = eout[best]
        # key (straight, length, n_taxels): replace only when strictly greater
        ks, bs = e[E_STRAIGHT] != 0.0, b[E_STRAIGHT] != 0.0
        if ks != bs:
            if ks:
                best = q
        elif e[E_LEN] != b[E_LEN]:
            if e[E_LEN] > b[E_LEN]:
                best = q
        elif e[E_N] > b[E_N]:
            best = q
    return best


@_jit
def _along_side(sm0, sm1, sm2, sm3, pmax, theta, cx, cy, lam2, prm):
    """tactile.TactilePerception._along_side."""
    pitch = prm[P_PITCH]
    reach = math.sqrt(3.0 * lam2) + 0.5 * pitch
    s = abs(math.sin(theta))
    c = abs(math.cos(theta))
    lim = 0.2588
    x0 = prm[P_X0]
    y0 = prm[P_Y0]
    hx = prm[P_C] * pitch / 2.0
    hy = prm[P_R] * pitch / 2.0
    half = 0.7 * pmax
    if s < lim:
        if sm2 >= half and cy - (y0 - hy) <= reach:
            return True
        if sm3 >= half and (y0 + hy) - cy <= reach:
            return True
    if c < lim:
        if sm0 >= half and cx - (x0 - hx) <= reach:
            return True
        if sm1 >= half and (x0 + hx) - cx <= reach:
            return True
    return False


@_jit
def _pack(out_head, eout, ne, rows, R, C, V, img):
    """Output array (frame block, edge blocks, with ``img`` != 0 the pressure image
    ``V[:, 0]``) and the (k, 2) taxel array (row, column) of the boundary taxels in edge
    order (``rows`` columns 1, 2 hold u = column − (C−1)/2 and v = row − (R−1)/2, exactly)."""
    n = V.shape[0] if img != 0.0 else 0
    base = F_EDGES + ne * EW
    out = np.empty(base + n)
    for q in range(F_EDGES):  # explicit loops: array slice assignment is slow to compile
        out[q] = out_head[q]
    out[F_NEDGES] = ne
    out[F_IMG] = base if n else 0
    for q in range(ne):
        for c_ in range(EW):
            out[F_EDGES + q * EW + c_] = eout[q, c_]
    for t in range(n):
        out[base + t] = V[t, 0]
    k = rows.shape[0] if ne else 0
    cj = (C - 1) / 2.0
    ci = (R - 1) / 2.0
    rc = np.empty((k, 2), np.int64)
    for q in range(k):
        rc[q, 0] = int(rows[q, 2] + ci)
        rc[q, 1] = int(rows[q, 1] + cj)
    return out, rc


@_jit
def _overshoot_of(pmax, tabs, prm):
    """The tabulated overshoot of a calibrated maximum pressure (binary search over the sorted
    distinct pressures of the look-up table), NaN when not tabulated."""
    nl = int(prm[P_NLUT])
    lo = 0
    hi = nl
    while lo < hi:
        mid = (lo + hi) // 2
        if tabs[T_LUT + mid] < pmax:
            lo = mid + 1
        else:
            hi = mid
    if lo < nl and tabs[T_LUT + lo] == pmax:
        return tabs[T_LUT + nl + lo]
    return math.nan


# the entries of ``V.T @ B`` the features read: the pressure row's moments (1, x, y, xx, xy,
# yy) and sides, the mask row, the saturated count
SA_USED = ((0, 0), (0, 1), (0, 2), (0, 3), (0, 4), (0, 5), (0, 15), (0, 16), (0, 17), (0, 18)) + tuple(
    (1, c_) for c_ in range(19)) + ((2, 0),)


@_jit
def _stats(c, tabs, prm, V, Sa):
    """Calibration and statistics of raw counts ``c`` (n,) into ``V`` (n, 3) and ``Sa`` (3, 19,
    zeros): ``V`` = the table rows of the counts (clipped to the table, as numpy's
    ``take(mode="clip")``); of ``Sa`` = ``V.T @ B`` the entries :data:`SA_USED` (the others
    stay 0), as OpenBLAS's dgemm computes them for these shapes: per entry one fused
    multiply-add chain over the taxels in order. Zero terms are skipped
    (``fma(0, b, acc) == acc``); a 0/1 column adds the value (``fma(v, 1, acc)``); the mask
    and saturation rows' 0/1 sums are exact in any order.

    Long because every used entry's fused multiply-add chain is written out in OpenBLAS's
    order (that order is what makes the result bit-identical), in one compiled loop over the
    taxels."""
    C = int(prm[P_C])
    R = int(prm[P_R])
    tl3 = int(prm[P_TL3])
    top = int(prm[P_NCNT]) - 1
    tb = int(prm[P_TB])
    treg = int(prm[P_TREG])
    # the order-dependent sums in registers
    p0 = p1 = p2 = p3 = p4 = p5 = 0.0
    a1 = a2 = a3 = a4 = a5 = 0.0
    ps0 = ps1 = ps2 = ps3 = 0.0  # pressure on the sides -x, +x, -y, +y
    n_act = 0
    n_sat = 0
    t = 0
    for i in range(R):  # row by row: no integer division per taxel
        for j in range(C):
            ct = c[t]
            if ct < 0:
                ct = 0
            elif ct > top:
                ct = top
            o = tl3 + 3 * ct
            vp = tabs[o]
            va = tabs[o + 1]
            vs = tabs[o + 2]
            V[t, 0] = vp
            V[t, 1] = va
            V[t, 2] = vs
            if vp != 0.0 or va != 0.0:
                b = tb + 5 * t
                bx = tabs[b]
                by = tabs[b + 1]
                bxx = tabs[b + 2]
                bxy = tabs[b + 3]
                byy = tabs[b + 4]
                if vp != 0.0:
                    p0 = vp + p0
                    p1 = _fma(vp, bx, p1)
                    p2 = _fma(vp, by, p2)
                    p3 = _fma(vp, bxx, p3)
                    p4 = _fma(vp, bxy, p4)
                    p5 = _fma(vp, byy, p5)
                    if j == 0:
                        ps0 = vp + ps0
                    if j == C - 1:
                        ps1 = vp + ps1
                    if i == 0:
                        ps2 = vp + ps2
                    if i == R - 1:
                        ps3 = vp + ps3
                if va != 0.0:  # the mask row: 0/1 values
                    n_act += 1
                    a1 = _fma(va, bx, a1)
                    a2 = _fma(va, by, a2)
                    a3 = _fma(va, bxx, a3)
                    a4 = _fma(va, bxy, a4)
                    a5 = _fma(va, byy, a5)
                    g = 6 + int(tabs[treg + t])
                    Sa[1, g] += 1.0
                    if j == 0:
                        Sa[1, 15] += 1.0
                    if j == C - 1:
                        Sa[1, 16] += 1.0
                    if i == 0:
                        Sa[1, 17] += 1.0
                    if i == R - 1:
                        Sa[1, 18] += 1.0
            if vs != 0.0:
                n_sat += 1
            t += 1
    Sa[0, 0] = p0
    Sa[0, 1] = p1
    Sa[0, 2] = p2
    Sa[0, 3] = p3
    Sa[0, 4] = p4
    Sa[0, 5] = p5
    Sa[0, 15] = ps0
    Sa[0, 16] = ps1
    Sa[0, 17] = ps2
    Sa[0, 18] = ps3
    Sa[1, 0] = n_act
    Sa[1, 1] = a1
    Sa[1, 2] = a2
    Sa[1, 3] = a3
    Sa[1, 4] = a4
    Sa[1, 5] = a5
    Sa[2, 0] = n_sat


@_jit
def counts_stats(c, tabs, prm):
    """(V, Sa) of raw counts, as :func:`frame_features_counts` computes them (for the check
    against numpy's product that decides whether the counts kernel may be used)."""
    n = c.shape[0]
    V = np.empty((n, 3))
    Sa = np.zeros((3, 19))
    _stats(c, tabs, prm, V, Sa)
    return V, Sa


@_jit
def frame_features_counts(c, tabs, prm):
    """:func:`frame_features` of raw integer counts (n,): calibration and statistics in the
    kernel too (:func:`_stats`); the output holds the pressure image (``F_IMG``)."""
    n = c.shape[0]
    V = np.empty((n, 3))
    Sa = np.zeros((3, 19))
    _stats(c, tabs, prm, V, Sa)
    return _frame_core(V, Sa, tabs, prm, math.nan, 1.0)  # flags as floats: no literal specialisation


@_jit
def frame_features(V, Sa, tabs, prm, overshoot_in):
    """All features of a calibrated frame (see the module docstring): (out, taxels).

    ``V`` (n, 3) pressure / active / saturated per taxel, ``Sa`` = ``V.T @ B`` (3, K);
    ``overshoot_in``: the edge overshoot for the frame's maximum pressure, or NaN to look it
    up in ``tabs`` (integer frames: the maximum is a table pressure)."""
    return _frame_core(V, Sa, tabs, prm, overshoot_in, 0.0)


@_jit
def _frame_core(V, Sa, tabs, prm, overshoot_in, img):
    """The features of one calibrated frame (``V``, ``Sa`` as in :func:`frame_features`), for
    :func:`frame_features` (``img`` 0) and :func:`frame_features_counts` (``img`` 1: the
    output holds the pressure image too).

    Long because it ports ``TactilePerception._features_py`` line by line into one compiled
    function (same operations in the same order: the same results to the bit), kept in one
    piece so the two read side by side."""
    head = np.zeros(F_EDGES)
    two = prm[P_TWO]
    R = int(prm[P_R])
    C = int(prm[P_C])
    n = R * C
    area = prm[P_AREA]
    pitch = prm[P_PITCH]
    m00 = Sa[0, 0]
    n_act = int(round(Sa[1, 0]))
    n_sat = int(round(Sa[2, 0]))
    pmax = 0.0
    if m00 > 0.0:
        pmax = V[0, 0]
        for t in range(1, n):
            if V[t, 0] > pmax:
                pmax = V[t, 0]
    total_force = m00 * area
    head[F_FORCE] = total_force
    head[F_PMAX] = pmax
    head[F_NACT] = n_act
    head[F_NSAT] = n_sat
    intentional = pmax >= prm[P_MAXTH] and m00 >= prm[P_SUMTH]
    if n_act < int(prm[P_MINACT]) or m00 <= 0.0 or not intentional:
        head[F_STATUS] = NO_CONTACT
        return _pack(head, np.empty((0, EW)), 0, np.empty((0, 12)), R, C, V, img)
    sp = Sa[0]
    sm = Sa[1]
    # eqs. 1-3, 5-9
    xc = sp[1] / m00
    yc = sp[2] / m00
    mu20 = _pymax(sp[3] - m00 * xc * xc, 0.0)
    mu02 = _pymax(sp[5] - m00 * yc * yc, 0.0)
    mu11 = sp[4] - m00 * xc * yc
    den = mu20 + mu02
    den2 = den * den
    if den > 1e-30 * m00 and den2 > 0.0:
        ecc = ((mu20 - mu02) ** two + 4.0 * mu11 * mu11) / den2
        ecc = _pymin(_pymax(ecc, 0.0), 1.0)
    else:
        ecc = 0.0
    theta = 0.5 * math.atan2(2.0 * mu11, mu20 - mu02)
    if theta <= -math.pi / 2.0:
        theta += math.pi
    h = prm[P_HALFW]
    q2 = math.sqrt(h * h - yc * yc) if abs(yc) < h else 0.0
    # CoC and PCA of the binary region
    nn = sm[0]
    cx = sm[1] / nn
    cy = sm[2] / nn
    a = _pymax(sm[3] / nn - cx * cx, 0.0)
    c = _pymax(sm[5] / nn - cy * cy, 0.0)
    b = sm[4] / nn - cx * cy
    half_tr = 0.5 * (a + c)
    rad = math.sqrt(0.25 * (a - c) ** two + b * b)
    lam1 = half_tr + rad
    lam2 = _pymax(half_tr - rad, 0.0)
    dzx = xc - cx
    dzy = yc - cy
    s0_ = sm[15] > 0.5
    s1_ = sm[16] > 0.5
    s2_ = sm[17] > 0.5
    s3_ = sm[18] > 0.5
    n_sides = int(s0_) + int(s1_) + int(s2_) + int(s3_)
    frac = n_act / n
    sigma = _pymax(prm[P_SIGSINGLE] / math.sqrt(n_act), prm[P_SIGFLOOR])
    # shape of the imprint (pressure-weighted covariance less the point spread)
    pa = mu20 / m00
    pb = mu11 / m00
    pc = mu02 / m00
    prad = math.sqrt(0.25 * (pa - pc) ** two + pb * pb)
    plam1 = 0.5 * (pa + pc) + prad
    plam2 = _pymax(0.5 * (pa + pc) - prad, 0.0)
    psf = prm[P_PSFVAR]
    width = math.sqrt(12.0 * _pymax(plam2 - psf, 0.0))
    length = math.sqrt(12.0 * _pymax(plam1 - psf, 0.0))
    minlen = prm[P_MINLEN]
    elongated = length >= minlen and width * width <= prm[P_ERATIO] * length * length
    sm0 = sp[15] / sm[15] if s0_ else 0.0
    sm1 = sp[16] / sm[16] if s1_ else 0.0
    sm2 = sp[17] / sm[17] if s2_ else 0.0
    sm3 = sp[18] / sm[18] if s3_ else 0.0
    thin = elongated and width <= prm[P_EMAXW] and not _along_side(sm0, sm1, sm2, sm3, pmax, theta, cx, cy,
                                                                   lam2, prm)
    # the boundary edges (always: one call gives the full feature set)
    overshoot = overshoot_in
    if math.isnan(overshoot):
        overshoot = _overshoot_of(pmax, tabs, prm)
        if math.isnan(overshoot):
            head[F_STATUS] = FALLBACK
            return _pack(head, np.empty((0, EW)), 0, np.empty((0, 12)), R, C, V, 0.0)
    m = np.empty(n, np.uint8)
    for t in range(n):
        m[t] = 1 if V[t, 0] > 0.0 else 0
    st, ne, eout, eP, rows = _edges_core(m, R, C, overshoot, tabs, prm)
    if st == FALLBACK:
        head[F_STATUS] = FALLBACK
        return _pack(head, np.empty((0, EW)), 0, np.empty((0, 12)), R, C, V, 0.0)
    has_edge = False
    has_corner = False
    has_surfn = False
    ept0 = ept1 = edir0 = edir1 = cor0 = cor1 = sn0 = sn1 = 0.0
    if frac >= prm[P_SURF]:
        ctype = CT_SURFACE
    elif thin:
        ctype = CT_EDGE
        has_edge = True
        ept0 = xc
        ept1 = yc
        edir0, edir1 = _canonical(math.cos(theta), math.sin(theta))
    elif n_sides == 0:
        if elongated:
            ctype = CT_EDGE
            has_edge = True
            ept0 = xc
            ept1 = yc
            edir0, edir1 = _canonical(math.cos(theta), math.sin(theta))
        else:
            ctype = CT_POINT
    else:
        r_eq = math.sqrt(n_act * area / math.pi) - overshoot + 0.5 * pitch
        small = r_eq <= prm[P_PMAXR] and not elongated
        corner_e = -1
        e_i = -1
        ro = _round_outline(eout, eP, ne, rows, prm)
        if ro < 0:
            head[F_STATUS] = FALLBACK
            return _pack(head, np.empty((0, EW)), 0, np.empty((0, 12)), R, C, V, 0.0)
        vx = vy = 0.0
        if ro == 0:
            corner_e, vx, vy = _find_corner(eout, ne, R, C, prm)
            if corner_e < 0 and not small:
                e_i = _edge_of(eout, ne, prm)
        if corner_e < 0 and (small or (e_i < 0 and not elongated)):
            ctype = CT_POINT
        elif corner_e >= 0:
            ctype = CT_CORNER
            has_corner = True
            cor0 = vx
            cor1 = vy
            e_i = corner_e
        elif e_i >= 0:
            ctype = CT_EDGE
        else:
            ctype = CT_EDGE
            has_edge = True
            ept0 = xc
            ept1 = yc
            edir0, edir1 = _canonical(math.cos(theta), math.sin(theta))
        if ctype != CT_POINT and e_i >= 0:
            e = eout[e_i]
            has_edge = True
            has_surfn = True
            ept0 = e[E_PT]
            ept1 = e[E_PT + 1]
            edir0 = e[E_DIR]
            edir1 = e[E_DIR + 1]
            sn0 = e[E_SURFN]
            sn1 = e[E_SURFN + 1]
    head[F_STATUS] = CONTACT
    head[F_COP] = xc
    head[F_COP + 1] = yc
    head[F_COP2] = xc
    head[F_COP2 + 1] = yc
    head[F_COC] = cx
    head[F_COC + 1] = cy
    head[F_ZMP] = dzx
    head[F_ZMP + 1] = dzy
    head[F_EIG] = lam1
    head[F_EIG + 1] = lam2
    head[F_PEIG] = plam1
    head[F_PEIG + 1] = plam2
    head[F_EPT] = ept0
    head[F_EPT + 1] = ept1
    head[F_EDIR] = edir0
    head[F_EDIR + 1] = edir1
    head[F_CORNER] = cor0
    head[F_CORNER + 1] = cor1
    head[F_SURFN] = sn0
    head[F_SURFN + 1] = sn1
    head[F_ZMPM] = -total_force * dzy
    head[F_ZMPM + 1] = total_force * dzx
    head[F_SIGMA] = sigma
    head[F_THETA] = theta
    head[F_ECC] = ecc
    head[F_Q2] = q2
    head[F_Q2N] = q2 / h if h > 0.0 else 0.0
    head[F_CM] = mu20 / m00
    head[F_CM + 1] = mu11 / m00
    head[F_CM + 2] = mu02 / m00
    if has_edge:
        head[F_EANG] = math.atan2(edir1, edir0)
        head[F_EPART] = 1.0 if n_sides <= 1 else 0.0
    head[F_FRAC] = frac
    head[F_CTYPE] = ctype
    head[F_HAS_EDGE] = 1.0 if has_edge else 0.0
    head[F_HAS_CORNER] = 1.0 if has_corner else 0.0
    head[F_HAS_SURFN] = 1.0 if has_surfn else 0.0
    head[F_SIDES] = 1.0 if s0_ else 0.0
    head[F_SIDES + 1] = 1.0 if s1_ else 0.0
    head[F_SIDES + 2] = 1.0 if s2_ else 0.0
    head[F_SIDES + 3] = 1.0 if s3_ else 0.0
    for q in range(9):
        head[F_REG + q] = 1.0 if sm[6 + q] > 0.5 else 0.0
    return _pack(head, eout, ne, rows, R, C, V, img)


@_jit
def mask_edges(m, tabs, prm, overshoot):
    """Boundary edges of a flat uint8 mask: (out, taxels) as :func:`frame_features` (only
    ``F_STATUS``, ``F_NEDGES`` and the edge blocks are set)."""
    R = int(prm[P_R])
    C = int(prm[P_C])
    head = np.zeros(F_EDGES)
    st, ne, eout, eP, rows = _edges_core(m, R, C, overshoot, tabs, prm)
    head[F_STATUS] = st
    V = np.empty((0, 3))
    if st == FALLBACK:
        return _pack(head, np.empty((0, EW)), 0, np.empty((0, 12)), R, C, V, 0.0)
    return _pack(head, eout, ne, rows, R, C, V, 0.0)


@_jit
def split_axis_order(uv, mu, mv):
    """The second split attempt's taxel order of a segment (uv (k, 2) taxel coordinates, its
    mean (mu, mv)): what ``argsort(d @ eigh(d.T @ d)[1][:, 1], stable)`` gives in numpy, for
    the test of the emulation. Returns (order, (d.T @ d) entries a, b, c, axis)."""
    k = uv.shape[0]
    a = 0.0
    b = 0.0
    c = 0.0
    for r_ in range(k):
        d0 = uv[r_, 0] - mu
        d1 = uv[r_, 1] - mv
        a = _fma(d0, d0, a)
        b = _fma(d0, d1, b)
        c = _fma(d1, d1, c)
    vx, vy = _eigh2_major(a, b, c)
    key = np.empty(k)
    for r_ in range(k):
        d0 = uv[r_, 0] - mu
        d1 = uv[r_, 1] - mv
        key[r_] = _fma(d0, vx, _fma(d1, vy, 0.0))  # gemv: from +0, v first
    perm = np.empty(k, np.int64)
    ks = np.empty(k)
    for r_ in range(k):
        kv = key[r_]
        p = r_
        while p > 0 and ks[p - 1] > kv:
            ks[p] = ks[p - 1]
            perm[p] = perm[p - 1]
            p -= 1
        ks[p] = kv
        perm[p] = r_
    return perm, np.array([a, b, c, vx, vy]), key
