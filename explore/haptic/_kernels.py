"""Compiled (numba) kernels of the Cartesian controller's 1 kHz tick.

The position-mode tick used to be ~25 numpy calls on 3- to 7-element arrays plus Pinocchio
calls, ~20-30 µs of Python-level overhead for ~1 µs of arithmetic. Here a whole tick is
one ``njit`` call, :func:`position_tick`:

1. advance the commanded pose: towards the target with its velocity speed- and
   acceleration-limited as a vector (:func:`_profile_velocity`), or along the
   acceleration-limited twist (:func:`advance_commanded_pose`), and smooth it
   (:func:`smooth_commanded_pose`: no acceleration steps);
2. up to ``n_iter`` damped-least-squares steps of differential IK, each with
   - the tool placement and ``LOCAL_WORLD_ALIGNED`` Jacobian at the iterate
     (:func:`frame_kinematics`: Pinocchio's forward pass for a chain of 1-DoF joints,
     from the model's joint placements, see ``CartesianController`` for how the
     description is taken from the ``pin.Model``),
   - the pose error ``[p_cmd - p; log3(R_cmd Rᵀ)]``, a null-space posture pull on the first
     step, the 6×6 ``(J Jᵀ + λ²I) x = b`` solved by Cholesky, and the joint ranges (a joint
     that would leave its range is held at its edge and the others take the rest;
     :func:`dls_iteration`);
3. the joint-speed and joint-acceleration limits and the commanded joint velocity
   (:func:`finish_position_step`).

Every function is plain Python over scalars, tuples and small arrays, so it reads as the
reference: ``NUMBA_DISABLE_JIT=1`` runs exactly this code uncompiled, and each dispatcher's
``.py_func`` is the pure-Python function. Rotations are row-major 9-tuples and vectors
3-tuples inside the kernels (tuples travel between compiled functions for free, array
views do not). ``log3``/``exp3`` and the kinematics follow Pinocchio's formulas
(``spatial/log.hxx``, ``spatial/explog.hxx``, ``joint-revolute.hxx``,
``algorithm/frames.hxx``: renormalisation, Taylor branches, the θ ≈ π case, the revolute
transform's cross product), so the commanded joints agree with the former numpy +
Pinocchio code to ~1e-15 rad. Compiled with ``fastmath=False``: IEEE semantics, no
reassociation.

State layout (views of these arrays are the controller's attributes, see
``CartesianController.__init__``):

- ``cart`` (26, 3): rows ``P_CMD``, ``R_CMD:R_CMD+3``, ``P_TGT``, ``R_TGT:R_TGT+3``,
  ``VEL_LIN``, ``VEL_ANG`` (commanded twist, world axes), ``ERR_LIN``, ``ERR_ANG`` (the
  last IK step's pose error), ``TWIST_LIN``, ``TWIST_ANG`` (velocity-mode set point),
  ``ARRIVED`` (1.0 / 0.0: the commanded pose is at the target, linear and angular),
  ``P_F1``, ``R_F1:R_F1+3`` (first smoothing stage), ``P_SM``, ``R_SM:R_SM+3`` (the
  smoothed commanded pose the IK tracks, :func:`smooth_commanded_pose`), ``EIG_U:EIG_U+2``
  and ``SIGMA2`` (the inverse iteration's vector and its estimate of σ_min², see
  :func:`dls_iteration`);
- ``joints`` (8, n): rows ``Q_CMD``, ``DQ_CMD``, ``Q_WORK`` (the IK iterate), ``LOWER``,
  ``UPPER``, ``INV_VEL_STEP`` (1 / (velocity limit · dt)), ``POSTURE``, ``ACC_STEP``
  (acceleration limit · dt², inf: none);
- ``dyn`` (n + 1, n): the joint-space inertia ``M(q)`` (rows 0..n-1, refreshed by the
  controller every few ticks) and the torque each joint's commanded acceleration may take
  (row n, N·m; inf: no such limit);
- ``params`` (12,): the controller's tunables, ``PAR_VMAX_LIN``, ``PAR_AMAX_LIN``,
  ``PAR_VMAX_ANG``, ``PAR_AMAX_ANG`` (speed and acceleration limits of the commanded pose),
  ``PAR_LAM2`` (DLS damping²), ``PAR_POSTURE_GAIN``, ``PAR_STEP_TOL`` (rad),
  ``PAR_N_ITER`` (IK steps per tick, as a float), ``PAR_SMOOTH`` (the smoothing stages'
  gain per tick, 1 − exp(−dt/τ); 1: none), ``PAR_ERR_TICKS`` (the pose error an IK step
  corrects is capped at this many ticks of motion at the speed limits; 0: no cap),
  ``PAR_SING_EPS``, ``PAR_SING_LAM2`` (singularity-robust damping: below this smallest
  singular value of the Jacobian the damping² grows to this at σ = 0; 0: none);
- kinematics: ``kin`` (n + 1, 5, 3) float, ``kin_idx`` (n + 1, 2) int. For joint ``j``:
  ``kin[j, 0:3]`` the rotation and ``kin[j, 3]`` the translation of its placement in its
  parent joint, ``kin[j, 4]`` its unit axis; ``kin_idx[j] = (parent joint or -1, kind)``
  with kind ``KIND_RX/RY/RZ`` (Pinocchio's axis-aligned revolute joints),
  ``KIND_REVOLUTE`` (any axis) or ``KIND_PRISMATIC``. ``kin[n, 0:4]`` is the tool frame's
  placement in joint ``kin_idx[n, 0]``. Joints are ordered parents first.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = [
    "P_CMD", "R_CMD", "P_TGT", "R_TGT", "VEL_LIN", "VEL_ANG", "ERR_LIN", "ERR_ANG",
    "TWIST_LIN", "TWIST_ANG", "ARRIVED", "P_F1", "R_F1", "P_SM", "R_SM", "N_CART", "Q_CMD",
    "DQ_CMD", "Q_WORK", "LOWER",
    "UPPER", "INV_VEL_STEP", "POSTURE", "ACC_STEP", "N_JOINT_ROWS", "PAR_VMAX_LIN",
    "PAR_AMAX_LIN",
    "PAR_VMAX_ANG", "PAR_AMAX_ANG", "PAR_LAM2", "PAR_POSTURE_GAIN", "PAR_STEP_TOL",
    "PAR_N_ITER", "PAR_SMOOTH", "PAR_ERR_TICKS", "PAR_SING_EPS", "PAR_SING_LAM2", "N_PARAMS",
    "EIG_U", "SIGMA2", "chol6", "chol_solve6", "smooth_commanded_pose",
    "MODE_TARGET",
    "MODE_TWIST_WORLD",
    "MODE_TWIST_TOOL", "KIND_RX", "KIND_RY", "KIND_RZ", "KIND_REVOLUTE", "KIND_PRISMATIC",
    "log3", "exp3", "spd_solve6", "frame_kinematics", "advance_commanded_pose",
    "dls_iteration", "finish_position_step", "joint_bounds", "position_tick", "advance", "tool_kinematics",
]

# rows of ``cart``
P_CMD, R_CMD, P_TGT, R_TGT = 0, 1, 4, 5
VEL_LIN, VEL_ANG, ERR_LIN, ERR_ANG, TWIST_LIN, TWIST_ANG, ARRIVED = 8, 9, 10, 11, 12, 13, 14
P_F1, R_F1, P_SM, R_SM = 15, 16, 19, 20
#: two rows: the unit 6-vector of the inverse iteration for J Jᵀ's smallest eigenvalue
#: (warm-started from tick to tick); then its estimate, σ_min² (column 0)
EIG_U, SIGMA2 = 23, 25
N_CART = 26
# rows of ``joints``
Q_CMD, DQ_CMD, Q_WORK, LOWER, UPPER, INV_VEL_STEP, POSTURE, ACC_STEP = 0, 1, 2, 3, 4, 5, 6, 7
N_JOINT_ROWS = 8
#: deceleration (rad/s²) of a commanded joint towards its (margin-reduced) limit: it stops
#: there instead of within one tick (see dls_iteration)
LIMIT_BRAKE_RAD_S2 = 2.0
# entries of ``params``
PAR_VMAX_LIN, PAR_AMAX_LIN, PAR_VMAX_ANG, PAR_AMAX_ANG = 0, 1, 2, 3
PAR_LAM2, PAR_POSTURE_GAIN, PAR_STEP_TOL, PAR_N_ITER = 4, 5, 6, 7
PAR_SMOOTH, PAR_ERR_TICKS, PAR_SING_EPS, PAR_SING_LAM2 = 8, 9, 10, 11
N_PARAMS = 12
# how the commanded pose moves
MODE_TARGET, MODE_TWIST_WORLD, MODE_TWIST_TOOL = 0, 1, 2
# joint kinds in ``kin_idx``
KIND_RX, KIND_RY, KIND_RZ, KIND_REVOLUTE, KIND_PRISMATIC = 0, 1, 2, 3, 4

_EPS = float(np.finfo(float).eps)
_PREC2 = _EPS ** (1.0 / 3.0)  # Pinocchio's TaylorSeriesExpansion<double>::precision<2>()
_PREC3 = _EPS ** (1.0 / 4.0)  # ... precision<3>()
_LinAlgError = np.linalg.LinAlgError

_jit = numba.njit(cache=True, fastmath=False, nogil=True)
# The array accessors are inlined at numba IR level: an array passed to a compiled function
# costs ~15 ns of reference counting, more than reading three numbers.
_jit_inline = numba.njit(cache=True, fastmath=False, nogil=True, inline="always")


# -- 3-vectors and 3×3 matrices as tuples ------------------------------------------------
@_jit_inline
def _vec(a: np.ndarray, row: int) -> tuple:
    return (a[row, 0], a[row, 1], a[row, 2])


@_jit_inline
def _put_vec(a: np.ndarray, row: int, v: tuple) -> None:
    a[row, 0], a[row, 1], a[row, 2] = v[0], v[1], v[2]


@_jit_inline
def _mat(a: np.ndarray, row: int) -> tuple:
    """Rows ``row:row+3`` of an (m, 3) array as a row-major 9-tuple."""
    return (a[row, 0], a[row, 1], a[row, 2], a[row + 1, 0], a[row + 1, 1], a[row + 1, 2],
            a[row + 2, 0], a[row + 2, 1], a[row + 2, 2])


@_jit_inline
def _put_mat(a: np.ndarray, row: int, M: tuple) -> None:
    a[row, 0], a[row, 1], a[row, 2] = M[0], M[1], M[2]
    a[row + 1, 0], a[row + 1, 1], a[row + 1, 2] = M[3], M[4], M[5]
    a[row + 2, 0], a[row + 2, 1], a[row + 2, 2] = M[6], M[7], M[8]


@_jit
def _norm(v: tuple) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@_jit
def _cross(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@_jit
def _mv(A: tuple, v: tuple) -> tuple:
    """A @ v"""
    return (A[0] * v[0] + A[1] * v[1] + A[2] * v[2],
            A[3] * v[0] + A[4] * v[1] + A[5] * v[2],
            A[6] * v[0] + A[7] * v[1] + A[8] * v[2])


@_jit
def _mm(A: tuple, B: tuple) -> tuple:
    """A @ B"""
    return (A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
            A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
            A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
            A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
            A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
            A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
            A[6] * B[2] + A[7] * B[5] + A[8] * B[8])


@_jit
def _transpose(A: tuple) -> tuple:
    return (A[0], A[3], A[6], A[1], A[4], A[7], A[2], A[5], A[8])


@_jit
def _from_columns(c0: tuple, c1: tuple, c2: tuple) -> tuple:
    return (c0[0], c1[0], c2[0], c0[1], c1[1], c2[1], c0[2], c1[2], c2[2])


# -- SO(3) ------------------------------------------------------------------------------
@_jit
def _theta_axis(i0: int, val: float, R: tuple) -> tuple:
    """Pinocchio's ``compute_theta_axis<i0>`` (log3 near θ = π): θ·axis."""
    i1 = (i0 + 1) % 3
    i2 = (i0 + 2) % 3
    s = math.sqrt(val + _EPS + _EPS * _EPS)
    if not R[3 * i2 + i1] >= R[3 * i1 + i2]:
        s = -s
    inv = 1.0 / (2.0 * s)
    axis = [0.0, 0.0, 0.0]
    axis[i0] = s / 2.0
    axis[i1] = inv * (R[3 * i1 + i0] + R[3 * i0 + i1])
    axis[i2] = inv * (R[3 * i2 + i0] + R[3 * i0 + i2])
    w = inv * (R[3 * i2 + i1] - R[3 * i1 + i2])
    norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    angle = 2.0 * math.atan2(norm, w)
    return (angle * (axis[0] / norm), angle * (axis[1] / norm), angle * (axis[2] / norm))


@_jit
def log3(R: tuple) -> tuple:
    """``log(R)`` (rotation vector, norm in [0, π]) of a row-major 9-tuple, as ``pin.log3``."""
    # renormalise: columns 0, 1 to unit length, then c2 = c0 × c1, c0 = c1 × c2
    n0 = math.sqrt(R[0] * R[0] + R[3] * R[3] + R[6] * R[6])
    n1 = math.sqrt(R[1] * R[1] + R[4] * R[4] + R[7] * R[7])
    c0 = (R[0] / n0, R[3] / n0, R[6] / n0)
    c1 = (R[1] / n1, R[4] / n1, R[7] / n1)
    c2 = _cross(c0, c1)
    c0 = _cross(c1, c2)
    Rn = _from_columns(c0, c1, c2)
    tr = Rn[0] + Rn[4] + Rn[8]
    cos_value = (tr - 1.0) / 2.0
    if cos_value >= -1.0 + _PREC2:
        if tr <= 3.0 - _PREC2:
            theta = math.acos(cos_value)
        else:
            theta = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        # unSkew: 0.5 (R21 - R12, R02 - R20, R10 - R01)
        a0 = 0.5 * (Rn[7] - Rn[5])
        a1 = 0.5 * (Rn[2] - Rn[6])
        a2 = 0.5 * (Rn[3] - Rn[1])
        if theta >= _PREC2:
            t = theta / math.sin(theta)
        else:
            n2 = a0 * a0 + a1 * a1 + a2 * a2
            t = 1.0 + n2 / 6.0 + n2 * n2 * 3.0 / 40.0
        return (t * a0, t * a1, t * a2)
    # θ ≈ π: the axis from the largest diagonal term
    v0 = 2.0 * Rn[0] - tr + 1.0
    v1 = 2.0 * Rn[4] - tr + 1.0
    v2 = 2.0 * Rn[8] - tr + 1.0
    if v0 >= v1:
        if v0 >= v2:
            return _theta_axis(0, v0, Rn)
        return _theta_axis(2, v2, Rn)
    if v1 >= v2:
        return _theta_axis(1, v1, Rn)
    return _theta_axis(2, v2, Rn)


@_jit
def exp3(v: tuple) -> tuple:
    """``exp([v]×)`` as a row-major 9-tuple, as ``pin.exp3``."""
    v0, v1, v2 = v
    t2 = v0 * v0 + v1 * v1 + v2 * v2 + _EPS * _EPS
    t = math.sqrt(t2)
    if t > _PREC3:
        st, ct = math.sin(t), math.cos(t)
        a_vxvx = (1.0 - ct) / t2
        a_vx = st / t
    else:
        a_vxvx = 0.5 - t2 / 24.0
        a_vx = 1.0 - t2 / 6.0
        ct = 1.0 - t2 / 2.0
    return (a_vxvx * v0 * v0 + ct, a_vxvx * v0 * v1 - a_vx * v2, a_vxvx * v0 * v2 + a_vx * v1,
            a_vxvx * v1 * v0 + a_vx * v2, a_vxvx * v1 * v1 + ct, a_vxvx * v1 * v2 - a_vx * v0,
            a_vxvx * v2 * v0 - a_vx * v1, a_vxvx * v2 * v1 + a_vx * v0, a_vxvx * v2 * v2 + ct)


# -- linear algebra ----------------------------------------------------------------------
@_jit_inline
def chol6(A: np.ndarray, L: np.ndarray) -> bool:
    """Cholesky ``A = L Lᵀ`` of a symmetric 6×6 ``A`` (its lower triangle) into ``L``;
    ``False`` if ``A`` is not positive definite (also NaN, as LAPACK's ``dpotrf``)."""
    n = 6
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / d
    return True


@_jit_inline
def chol_solve6(L: np.ndarray, b: np.ndarray, x: np.ndarray) -> None:
    """``x = (L Lᵀ)⁻¹ b`` for the lower-triangular 6×6 Cholesky factor ``L``."""
    n = 6
    for i in range(n):  # L y = b
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]


@_jit_inline
def spd_solve6(A: np.ndarray, b: np.ndarray, x: np.ndarray, L: np.ndarray) -> None:
    """``x = A⁻¹ b`` for a symmetric positive-definite 6×6 ``A`` (Cholesky ``A = L Lᵀ``
    into the scratch ``L``, as LAPACK's ``dposv``). Falls back to LU with partial pivoting
    (as ``np.linalg.solve``; ``A`` is overwritten then) if ``A`` is not positive definite;
    raises ``LinAlgError`` if it is exactly singular."""
    n = 6
    if chol6(A, L):
        chol_solve6(L, b, x)
        return
    # LU with partial pivoting on A | b (zero damping at a singularity)
    for i in range(n):
        x[i] = b[i]
    for j in range(n):
        p = j
        m = abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > m:
                m = abs(A[i, j])
                p = i
        if A[p, j] == 0.0:
            raise _LinAlgError("Singular matrix")
        if p != j:
            for k in range(n):
                A[j, k], A[p, k] = A[p, k], A[j, k]
            x[j], x[p] = x[p], x[j]
        for i in range(j + 1, n):
            f = A[i, j] / A[j, j]
            for k in range(j + 1, n):
                A[i, k] -= f * A[j, k]
            x[i] -= f * x[j]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]


# -- kinematics ---------------------------------------------------------------------------
@_jit_inline
def frame_kinematics(kin: np.ndarray, kin_idx: np.ndarray, q: np.ndarray, T: np.ndarray,
                     J: np.ndarray) -> tuple:
    """Tool placement ``(R, p)`` (9-tuple, 3-tuple) at ``q`` and its Jacobian into ``J``.

    As ``pin.computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``: a forward pass
    ``oMi = oMi[parent] · placement · joint(q)`` (``T`` (n, 4, 3) holds each joint's
    rotation rows and translation), then for every joint on the tool's support the column
    ``[(p_i - p_tool) × ω_i; ω_i]`` (revolute) or ``[R_i a; 0]`` (prismatic).
    """
    n = q.shape[0]
    for j in range(n):
        parent, kind = kin_idx[j, 0], kin_idx[j, 1]
        Rp, pp = _mat(kin[j], 0), _vec(kin[j], 3)  # placement in the parent joint
        a = _vec(kin[j], 4)
        if kind == KIND_PRISMATIC:
            R = Rp
            pa = _mv(Rp, (a[0] * q[j], a[1] * q[j], a[2] * q[j]))
            p = (pp[0] + pa[0], pp[1] + pa[1], pp[2] + pa[2])
        else:
            s, c = math.sin(q[j]), math.cos(q[j])
            c0 = (Rp[0], Rp[3], Rp[6])
            c1 = (Rp[1], Rp[4], Rp[7])
            c2 = (Rp[2], Rp[5], Rp[8])
            if kind == KIND_RZ:  # Pinocchio's SE3 * TransformRevolute, axis z
                n0 = (c * c0[0] + s * c1[0], c * c0[1] + s * c1[1], c * c0[2] + s * c1[2])
                R = _from_columns(n0, _cross(c2, n0), c2)
            elif kind == KIND_RX:
                n1 = (c * c1[0] + s * c2[0], c * c1[1] + s * c2[1], c * c1[2] + s * c2[2])
                R = _from_columns(c0, n1, _cross(c0, n1))
            elif kind == KIND_RY:
                n2 = (c * c2[0] + s * c0[0], c * c2[1] + s * c0[1], c * c2[2] + s * c0[2])
                R = _from_columns(_cross(c1, n2), c1, n2)
            else:  # any axis: Pinocchio's toRotationMatrix(axis, cos, sin)
                sa = (s * a[0], s * a[1], s * a[2])
                ca = ((1.0 - c) * a[0], (1.0 - c) * a[1], (1.0 - c) * a[2])
                t01, t02, t12 = ca[0] * a[1], ca[0] * a[2], ca[1] * a[2]
                Rj = (ca[0] * a[0] + c, t01 - sa[2], t02 + sa[1],
                      t01 + sa[2], ca[1] * a[1] + c, t12 - sa[0],
                      t02 - sa[1], t12 + sa[0], ca[2] * a[2] + c)
                R = _mm(Rp, Rj)
            p = pp
        if parent >= 0:
            Rpar, ppar = _mat(T[parent], 0), _vec(T[parent], 3)
            Rpp = _mv(Rpar, p)
            R = _mm(Rpar, R)
            p = (ppar[0] + Rpp[0], ppar[1] + Rpp[1], ppar[2] + Rpp[2])
        _put_mat(T[j], 0, R)
        _put_vec(T[j], 3, p)
    jf = kin_idx[n, 0]  # the tool frame: oMf = oMi[jf] * placement
    if jf >= 0:
        Rj, pj = _mat(T[jf], 0), _vec(T[jf], 3)
        pf = _mv(Rj, _vec(kin[n], 3))
        R_tool = _mm(Rj, _mat(kin[n], 0))
        p_tool = (pj[0] + pf[0], pj[1] + pf[1], pj[2] + pf[2])
    else:  # fixed in the world
        R_tool, p_tool = _mat(kin[n], 0), _vec(kin[n], 3)
    for k in range(n):
        for i in range(6):
            J[i, k] = 0.0
    j = jf
    while j >= 0:  # the tool's support
        Ri, pi = _mat(T[j], 0), _vec(T[j], 3)
        w = _mv(Ri, _vec(kin[j], 4))
        if kin_idx[j, 1] == KIND_PRISMATIC:
            J[0, j], J[1, j], J[2, j] = w[0], w[1], w[2]
        else:
            v = _cross((pi[0] - p_tool[0], pi[1] - p_tool[1], pi[2] - p_tool[2]), w)
            J[0, j], J[1, j], J[2, j] = v[0], v[1], v[2]
            J[3, j], J[4, j], J[5, j] = w[0], w[1], w[2]
        j = kin_idx[j, 0]
    return R_tool, p_tool


# -- the commanded pose -------------------------------------------------------------------
@_jit
def _profile_velocity(d: tuple, v: tuple, vmax: float, amax: float, dt: float) -> tuple:
    """The next velocity of a point ``d`` short of its target moving at ``v`` (3-tuples),
    and whether it arrives this tick: ``(velocity, arrived)``.

    The velocity heads for the target at ``min(vmax, ≈ sqrt(2 amax |d|))`` (the fastest
    speed that still stops at it) and changes by at most ``amax · dt`` per tick as a
    vector: a target that jumps sideways or behind the motion, a stop, or a hand-over from a twist
    bends the velocity at the acceleration limit instead of stepping it. It arrives (the
    step is ``d`` itself, then rest) once both that last step and the stop after it are
    within the acceleration limit.
    """
    dv_max = amax * dt
    last = (d[0] / dt, d[1] / dt, d[2] / dt)
    if _norm(last) <= dv_max and _norm((last[0] - v[0], last[1] - v[1], last[2] - v[2])) <= dv_max:
        return last, True
    dist = _norm(d)
    # the braking speed of the discrete profile: this tick's step v·dt and the ticks after
    # it at v − amax·dt, v − 2·amax·dt, ... cover v²/2amax + v·dt/2 ≤ dist (the continuous
    # sqrt(2·amax·dist) overshoots by a few µm on short moves and rings about the target)
    brake = amax * (math.sqrt(0.25 * dt * dt + 2.0 * dist / amax) - 0.5 * dt)
    sp = min(vmax, brake) / dist if dist > 0.0 else 0.0
    dv = (d[0] * sp - v[0], d[1] * sp - v[1], d[2] * sp - v[2])
    n = _norm(dv)
    if n > dv_max:
        f = dv_max / n
        dv = (dv[0] * f, dv[1] * f, dv[2] * f)
    return (v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]), False


@_jit_inline
def _step_to_target(cart: np.ndarray, dt: float, vmax_lin: float, amax_lin: float,
                    vmax_ang: float, amax_ang: float) -> None:
    """Step of the commanded pose towards the target, speed- and acceleration-limited as a
    vector (:func:`_profile_velocity`) for the translation and for the rotation (world
    axes), from the commanded twist it has: its velocity never jumps."""
    if cart[ARRIVED, 0] == 0.0:
        p_cmd, p_tgt = _vec(cart, P_CMD), _vec(cart, P_TGT)
        d = (p_tgt[0] - p_cmd[0], p_tgt[1] - p_cmd[1], p_tgt[2] - p_cmd[2])
        v, arrived = _profile_velocity(d, _vec(cart, VEL_LIN), vmax_lin, amax_lin, dt)
        _put_vec(cart, VEL_LIN, v)
        if arrived:
            _put_vec(cart, P_CMD, p_tgt)
            cart[ARRIVED, 0] = 1.0
        else:
            _put_vec(cart, P_CMD, (p_cmd[0] + v[0] * dt, p_cmd[1] + v[1] * dt, p_cmd[2] + v[2] * dt))
    else:
        _put_vec(cart, VEL_LIN, (0.0, 0.0, 0.0))
    if cart[ARRIVED, 1] == 0.0:
        R_cmd, R_tgt = _mat(cart, R_CMD), _mat(cart, R_TGT)
        r = log3(_mm(R_tgt, _transpose(R_cmd)))  # the rotation left, world axes
        w, arrived = _profile_velocity(r, _vec(cart, VEL_ANG), vmax_ang, amax_ang, dt)
        _put_vec(cart, VEL_ANG, w)
        if arrived:
            _put_mat(cart, R_CMD, R_tgt)
            cart[ARRIVED, 1] = 1.0
        else:
            _put_mat(cart, R_CMD, _mm(exp3((w[0] * dt, w[1] * dt, w[2] * dt)), R_cmd))
    else:
        _put_vec(cart, VEL_ANG, (0.0, 0.0, 0.0))


@_jit_inline
def _step_twist(cart: np.ndarray, tool_axes: bool, dt: float, amax_lin: float,
                amax_ang: float) -> None:
    """Acceleration-limited step of the commanded pose along the twist set point."""
    R_cmd = _mat(cart, R_CMD)
    v, w = _vec(cart, TWIST_LIN), _vec(cart, TWIST_ANG)
    if tool_axes:  # the set point in tool axes, turned with the commanded pose
        v, w = _mv(R_cmd, v), _mv(R_cmd, w)
    vel_v, vel_w = _vec(cart, VEL_LIN), _vec(cart, VEL_ANG)
    dv = (v[0] - vel_v[0], v[1] - vel_v[1], v[2] - vel_v[2])
    dw = (w[0] - vel_w[0], w[1] - vel_w[1], w[2] - vel_w[2])
    n = _norm(dv)
    if n > amax_lin * dt:
        f = amax_lin * dt / n
        dv = (dv[0] * f, dv[1] * f, dv[2] * f)
    n = _norm(dw)
    if n > amax_ang * dt:
        f = amax_ang * dt / n
        dw = (dw[0] * f, dw[1] * f, dw[2] * f)
    vel_v = (vel_v[0] + dv[0], vel_v[1] + dv[1], vel_v[2] + dv[2])
    vel_w = (vel_w[0] + dw[0], vel_w[1] + dw[1], vel_w[2] + dw[2])
    _put_vec(cart, VEL_LIN, vel_v)
    _put_vec(cart, VEL_ANG, vel_w)
    p_cmd = _vec(cart, P_CMD)
    p_cmd = (p_cmd[0] + vel_v[0] * dt, p_cmd[1] + vel_v[1] * dt, p_cmd[2] + vel_v[2] * dt)
    R_cmd = _mm(exp3((vel_w[0] * dt, vel_w[1] * dt, vel_w[2] * dt)), R_cmd)
    _put_vec(cart, P_CMD, p_cmd)
    _put_mat(cart, R_CMD, R_cmd)
    _put_vec(cart, P_TGT, p_cmd)
    _put_mat(cart, R_TGT, R_cmd)


@_jit  # not inlined: shared by position_tick and advance (compiled once)
def advance_commanded_pose(cart: np.ndarray, mode: int, dt: float, vmax_lin: float,
                           amax_lin: float, vmax_ang: float, amax_ang: float) -> None:
    """Move the commanded pose one tick towards the target (``MODE_TARGET``) or along the
    twist set point (``MODE_TWIST_WORLD`` / ``MODE_TWIST_TOOL``)."""
    if mode == MODE_TARGET:
        _step_to_target(cart, dt, vmax_lin, amax_lin, vmax_ang, amax_ang)
    else:
        _step_twist(cart, mode == MODE_TWIST_TOOL, dt, amax_lin, amax_ang)


@_jit
def _follow(cart: np.ndarray, p_row: int, r_row: int, p_src: tuple, R_src: tuple,
            alpha: float) -> None:
    """One first-order stage: the pose at ``p_row``/``r_row`` moves ``alpha`` of the way to
    ``(p_src, R_src)`` (the rotation along the geodesic, world axes)."""
    p = _vec(cart, p_row)
    _put_vec(cart, p_row, (p[0] + alpha * (p_src[0] - p[0]), p[1] + alpha * (p_src[1] - p[1]),
                           p[2] + alpha * (p_src[2] - p[2])))
    R = _mat(cart, r_row)
    r = log3(_mm(R_src, _transpose(R)))
    _put_mat(cart, r_row, _mm(exp3((alpha * r[0], alpha * r[1], alpha * r[2])), R))


@_jit
def smooth_commanded_pose(cart: np.ndarray, alpha: float) -> None:
    """Two first-order stages from the commanded pose to the pose the arm tracks.

    The profile limits speed and acceleration, but its acceleration steps (a move starts,
    brakes, or a twist set point changes), and a step of the commanded acceleration is a
    step of the joint torques (``M(q) q̈``): ``M · 2a`` where a short move turns from
    accelerating to braking. Two stages with time constant τ (``alpha = 1 − exp(−dt/τ)``)
    make a critically damped filter: its impulse response is non-negative, so the smoothed
    pose never overshoots a commanded move, and an acceleration step reaches the arm as a
    ramp over ~2τ (per tick at most ``alpha / e`` of it). The lag is ``2τ · v``.
    """
    if alpha >= 1.0:
        _put_vec(cart, P_F1, _vec(cart, P_CMD))
        _put_mat(cart, R_F1, _mat(cart, R_CMD))
        _put_vec(cart, P_SM, _vec(cart, P_CMD))
        _put_mat(cart, R_SM, _mat(cart, R_CMD))
        return
    _follow(cart, P_F1, R_F1, _vec(cart, P_CMD), _mat(cart, R_CMD), alpha)
    _follow(cart, P_SM, R_SM, _vec(cart, P_F1), _mat(cart, R_F1), alpha)


# -- differential IK ---------------------------------------------------------------------
@_jit_inline
def joint_bounds(joints: np.ndarray, k: int, dt: float) -> tuple:
    """The range joint ``k`` may be commanded to this tick: its limits (less the
    controller's margin), or the commanded joint where it is inside the margin already —
    never a step to the margin's edge in one tick — and, for a joint heading for a limit,
    no closer than it can stop from at ``LIMIT_BRAKE_RAD_S2``: a command that stops at the
    limit within one tick is a torque step to the effort limit."""
    qc = joints[Q_CMD, k]
    lo, hi = joints[LOWER, k], joints[UPPER, k]
    if qc <= lo:
        lo = qc
    else:
        lo = max(lo, qc - dt * math.sqrt(2.0 * LIMIT_BRAKE_RAD_S2 * (qc - lo)))
    if qc >= hi:
        hi = qc
    else:
        hi = min(hi, qc + dt * math.sqrt(2.0 * LIMIT_BRAKE_RAD_S2 * (hi - qc)))
    return lo, hi


@_jit_inline
def _clamp_norm3(e: np.ndarray, i0: int, cap: float) -> None:
    if cap > 0.0:
        s = math.sqrt(e[i0] * e[i0] + e[i0 + 1] * e[i0 + 1] + e[i0 + 2] * e[i0 + 2])
        if s > cap:
            f = cap / s
            e[i0] *= f
            e[i0 + 1] *= f
            e[i0 + 2] *= f


@_jit_inline
def dls_iteration(J: np.ndarray, R: tuple, p: tuple, cart: np.ndarray, joints: np.ndarray,
                  first: bool, dt: float, lam2: float, posture_gain: float,
                  err_lin: float, err_ang: float, sing_eps: float, sing_lam2: float,
                  S: np.ndarray, w: np.ndarray) -> float:
    """One damped-least-squares step of ``joints[Q_WORK]`` towards the smoothed commanded
    pose (``P_SM``, ``R_SM``).

    ``J`` (6, n) and ``(R, p)`` are the tool Jacobian (world-aligned, ``[v; ω]``) and
    placement at ``joints[Q_WORK]``. Writes the pose error (world axes) into
    ``cart[ERR_LIN], cart[ERR_ANG]`` and returns ``max |dq|`` of the step. Scratch:
    ``S`` (2, 6, 6), ``w`` (8, ≥ max(6, n)).

    The error the step corrects is capped at ``err_lin`` (m) and ``err_ang`` (rad) (0: no
    cap): an arm held back by its joint limits, speed or acceleration falls behind its
    commanded pose, and one linearised step towards a far pose is a large, wrongly directed
    joint motion. A joint whose step would leave its range this tick (:func:`joint_bounds`)
    is held at the range's edge and drops out of the solve; the other joints take the rest
    of the error (repeated until no joint leaves its range).

    Long because it is one compiled step of the 1 kHz tick, kept whole: the error, the solve
    and the joint-range loop share the scratch arrays and many scalars, which a split would
    pass between compiled functions (array views do not travel for free; module docstring).
    """
    n = J.shape[1]
    q = joints[Q_WORK]
    A, L = S[0], S[1]
    e, x, z, dq, lo_b, hi_b = w[0], w[1], w[2], w[3], w[4], w[5]
    p_cmd = _vec(cart, P_SM)  # the smoothed commanded pose
    e[0], e[1], e[2] = p_cmd[0] - p[0], p_cmd[1] - p[1], p_cmd[2] - p[2]
    # rotation error in world axes: R log3(Rᵀ R_cmd) = log3(R_cmd Rᵀ)
    r = log3(_mm(_mat(cart, R_SM), _transpose(R)))
    e[3], e[4], e[5] = r[0], r[1], r[2]
    _put_vec(cart, ERR_LIN, (e[0], e[1], e[2]))
    _put_vec(cart, ERR_ANG, r)
    _clamp_norm3(e, 0, err_lin)
    _clamp_norm3(e, 3, err_ang)
    for k in range(n):
        z[k] = 0.0
        lo_b[k], hi_b[k] = joint_bounds(joints, k, dt)
        lo_b[k] -= q[k]  # as bounds of this step
        hi_b[k] -= q[k]
        dq[k] = math.nan  # NaN: free; a number: held at the range's edge
    if first and posture_gain > 0.0:
        # null-space posture pull: dq = z + Jᵀ A⁻¹ (e - J z)
        g = posture_gain * dt
        for k in range(n):
            z[k] = g * (joints[POSTURE, k] - q[k])
        for i in range(6):
            s = 0.0
            for k in range(n):
                s += J[i, k] * z[k]
            e[i] -= s
    for _ in range(n + 1):
        for i in range(6):  # A = J Jᵀ + λ² I over the free joints
            for j in range(i, 6):
                s = 0.0
                for k in range(n):
                    if dq[k] != dq[k]:
                        s += J[i, k] * J[j, k]
                A[i, j] = s
                A[j, i] = s
            A[i, i] += lam2
        # singularity-robust damping: one step of inverse iteration (from the last
        # tick's vector) estimates A's smallest eigenvalue, σ_min² + λ², and its
        # direction; below σ_min = sing_eps the damping along it grows to sing_lam2 at
        # σ_min = 0 (Nakamura & Hanafusa; Chiaverini): the step along a near-singular
        # direction stays bounded
        u, y = w[6], w[7]
        nu = 0.0
        for i in range(6):
            u[i] = cart[EIG_U + i // 3, i % 3]
            nu += u[i] * u[i]
        if not nu > 0.0:
            for i in range(6):
                u[i] = 1.0 / math.sqrt(6.0)
        ok = chol6(A, L)
        if ok:
            chol_solve6(L, u, y)
            yy, uy = 0.0, 0.0
            for i in range(6):
                yy += y[i] * y[i]
                uy += u[i] * y[i]
            s2 = uy / yy - lam2  # the Rayleigh quotient of A at y, less λ²
            if not s2 > 0.0:
                s2 = 0.0
            ny = math.sqrt(yy)
            if ny == ny:
                for i in range(6):
                    cart[EIG_U + i // 3, i % 3] = y[i] / ny
            cart[SIGMA2, 0] = s2
            if sing_eps > 0.0 and s2 < sing_eps * sing_eps and ny == ny and ny > 0.0:
                # damped along the near-singular direction only (numerical filtering,
                # Maciejewski & Klein): the other directions keep their exact solution
                extra = sing_lam2 * (1.0 - s2 / (sing_eps * sing_eps)) / yy
                for i in range(6):
                    for j in range(6):
                        A[i, j] += extra * y[i] * y[j]
                ok = chol6(A, L)
        if ok:
            chol_solve6(L, e, x)
        else:  # not positive definite (no damping, NaN): LU, as np.linalg.solve
            spd_solve6(A, e, x, L)
        held = 0
        for k in range(n):
            if dq[k] == dq[k]:
                continue
            s = z[k]
            for i in range(6):
                s += J[i, k] * x[i]
            if s < lo_b[k] or s > hi_b[k]:
                # hold it at the edge; its motion there is part of the task motion
                d = lo_b[k] if s < lo_b[k] else hi_b[k]
                dq[k] = d
                for i in range(6):
                    e[i] -= J[i, k] * (d - z[k])
                held += 1
        if held == 0:
            break
    m = 0.0
    for k in range(n):
        d = dq[k]
        if d != d:  # free: its step in the last solve
            d = z[k]
            for i in range(6):
                d += J[i, k] * x[i]
            if d < lo_b[k]:  # NaN (from a NaN pose) passes through, as before
                d = lo_b[k]
            if d > hi_b[k]:
                d = hi_b[k]
        a = abs(d)
        if a > m or a != a:  # max with NaN propagation, as abs(dq).max()
            m = a
        q[k] = q[k] + d
    return m


@_jit_inline
def finish_position_step(joints: np.ndarray, dyn: np.ndarray, dt: float) -> None:
    """``Q_WORK`` → ``Q_CMD``/``DQ_CMD`` under the joint-speed limit, then the joint
    acceleration limits (``ACC_STEP``: the largest change of a joint's step from the last
    tick's; and the torque of that change, ``M(q) q''`` with ``dyn[:n]`` the joint-space
    inertia, at most ``dyn[n]`` per joint), each by a uniform slow-down of the step (the rest
    is caught up on the next ticks). The accelerated step lies between the last tick's and the speed-limited one, so
    both limits hold; then the joint ranges of :func:`joint_bounds`.

    A jump of the commanded joint velocity is a jump of joint torque: the position servo
    makes it within one physics step.
    """
    n = joints.shape[1]
    ratio = -np.inf
    for k in range(n):
        r = abs(joints[Q_WORK, k] - joints[Q_CMD, k]) * joints[INV_VEL_STEP, k]
        if r > ratio or r != r:
            ratio = r
    acc = 0.0
    for k in range(n):
        step = joints[Q_WORK, k] - joints[Q_CMD, k]
        if ratio > 1.0:
            step = step / ratio
        joints[Q_WORK, k] = step  # the step, for now
        r = abs(step - joints[DQ_CMD, k] * dt) / joints[ACC_STEP, k]
        if r > acc or r != r:
            acc = r
    # the torque the step's change asks of each joint, M(q) q'' (q'' = change of step / dt²),
    # within its budget (dyn's last row; inf: none)
    inv_dt2 = 1.0 / (dt * dt)
    for k in range(n):
        budget = dyn[n, k]
        if budget == np.inf:
            continue
        tau = 0.0
        for j in range(n):
            tau += dyn[k, j] * (joints[Q_WORK, j] - joints[DQ_CMD, j] * dt)
        r = abs(tau * inv_dt2) / budget
        if r > acc or r != r:
            acc = r
    for k in range(n):
        step = joints[Q_WORK, k]
        if acc > 1.0:
            last = joints[DQ_CMD, k] * dt
            step = last + (step - last) / acc
        lo, hi = joint_bounds(joints, k, dt)
        qk = joints[Q_CMD, k] + step
        if qk < lo:
            qk = lo
        if qk > hi:
            qk = hi
        joints[DQ_CMD, k] = (qk - joints[Q_CMD, k]) / dt
        joints[Q_CMD, k] = qk
        joints[Q_WORK, k] = qk


@_jit
def position_tick(cart: np.ndarray, joints: np.ndarray, dyn: np.ndarray, kin: np.ndarray,
                  kin_idx: np.ndarray, params: np.ndarray, mode: int, dt: float) -> int:
    """One position-mode tick; afterwards ``joints[Q_CMD]``/``joints[DQ_CMD]`` hold the
    command. Returns the number of IK steps taken (at most ``params[PAR_N_ITER]``; stops
    early once a step is below ``params[PAR_STEP_TOL]``: the linearisation error of such a
    step is negligible)."""
    vmax_lin, amax_lin = params[PAR_VMAX_LIN], params[PAR_AMAX_LIN]
    vmax_ang, amax_ang = params[PAR_VMAX_ANG], params[PAR_AMAX_ANG]
    lam2, posture_gain = params[PAR_LAM2], params[PAR_POSTURE_GAIN]
    step_tol, n_iter = params[PAR_STEP_TOL], int(params[PAR_N_ITER])
    # the error an IK step corrects: at most PAR_ERR_TICKS ticks of motion at the speed limits
    err_lin, err_ang = params[PAR_ERR_TICKS] * vmax_lin * dt, params[PAR_ERR_TICKS] * vmax_ang * dt
    n = joints.shape[1]
    J = np.empty((6, n))  # scratch
    T = np.empty((n, 4, 3))
    S = np.empty((2, 6, 6))
    w = np.empty((8, max(6, n)))
    advance_commanded_pose(cart, mode, dt, vmax_lin, amax_lin, vmax_ang, amax_ang)
    smooth_commanded_pose(cart, params[PAR_SMOOTH])
    for k in range(n):
        joints[Q_WORK, k] = joints[Q_CMD, k]
    it = 0
    while it < n_iter:
        R, p = frame_kinematics(kin, kin_idx, joints[Q_WORK], T, J)
        m = dls_iteration(J, R, p, cart, joints, it == 0, dt, lam2, posture_gain, err_lin,
                          err_ang, params[PAR_SING_EPS], params[PAR_SING_LAM2], S, w)
        it += 1
        if m < step_tol:
            break
    finish_position_step(joints, dyn, dt)
    return it


@_jit
def advance(cart: np.ndarray, params: np.ndarray, mode: int, dt: float) -> None:
    """:func:`advance_commanded_pose` and :func:`smooth_commanded_pose` as their own entry
    point (impedance mode)."""
    advance_commanded_pose(cart, mode, dt, params[PAR_VMAX_LIN], params[PAR_AMAX_LIN],
                           params[PAR_VMAX_ANG], params[PAR_AMAX_ANG])
    smooth_commanded_pose(cart, params[PAR_SMOOTH])


@_jit
def tool_kinematics(kin: np.ndarray, kin_idx: np.ndarray, q: np.ndarray, R: np.ndarray,
                    p: np.ndarray, J: np.ndarray) -> None:
    """:func:`frame_kinematics` into arrays (for tests against Pinocchio)."""
    n = q.shape[0]
    Rt, pt = frame_kinematics(kin, kin_idx, q, np.empty((n, 4, 3)), J)
    for i in range(3):
        p[i] = pt[i]
        for j in range(3):
            R[i, j] = Rt[3 * i + j]
