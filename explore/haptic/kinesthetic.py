"""Kinesthetic perception: the wrist F/T sensor as a contact sensor (paper seed 003, sec. 3.2).

Per 1 kHz sample: bias removal → gravity compensation of the pad's weight → streaming
median filter (window 7) → contact detection on the force magnitude → FTS-contact
localisation on the pad border from the torques.

Sign convention of the raw reading (the simulator must produce exactly this)
----------------------------------------------------------------------------
``Robot.raw_wrench()`` is the wrench that everything outside the sensor exerts on the load
the sensor carries (the pad), as a real wrist F/T sensor reports it: F/T axes, torque about
the F/T origin, bias and noise added::

    raw.force  = f_c            + m * R_world_ft.T @ g         + bias[:3] + noise
    raw.torque = tau_c + c × (m * R_world_ft.T @ g)            + bias[3:] + noise

- ``f_c``, ``tau_c``: force the object(s) exert **on the pad**, and its moment about the
  F/T origin, in F/T axes. An object pressed by the pad pushes back along **−z_tool**
  (z_tool is the outward normal, from the arm towards the object), so a press reads
  ``f_c · z_tool < 0``.
- ``m = PadGeometry.mass_kg``, ``c = PadGeometry.com_in_ft_m``, ``g = Robot.gravity`` (world,
  ``(0, 0, -9.81)``), ``R_world_ft = Robot.ft_pose().R``.
- So a pad hanging in free space reads ``raw.force = m * R_world_ft.T @ g`` (weight pulls the
  pad "down", whatever that is in F/T axes), and with the tool pointing straight down and
  pressing a table with 8 N: ``raw.force = (0, 0, m*9.81 - 8)`` in tool-aligned F/T axes.
- PyBullet: ``w = getJointState(arm, ft_joint)[2]`` is *minus* the total external wrench on
  the pad link, gravity included, in pad-link axes about the pad link's CoM (keep the pad's
  ``<inertial><origin>`` at zero so that is the F/T origin). Hence ``raw = -w + bias + noise``.
- ``ForceTorqueSensorSpec.bias`` is the sensor's known calibration offset: the simulator adds
  it, this module subtracts it (``subtract_bias=True``); :meth:`KinestheticPerception.tare`
  estimates any further unknown offset from free-space samples.

After compensation: ``compensated = raw - bias - weight_wrench_in_ft`` is the contact wrench
``(f_c, tau_c)`` acting on the pad by the object, about the F/T origin, in F/T axes.
The compensation is quasi-static: inertial forces of an accelerating pad are not removed.

FTS-contact localisation (derivation)
-------------------------------------
In the pad surface frame (``tool``), a contact at the surface point ``r = (x, y, 0)`` with
force ``f = (f_x, f_y, f_z)`` gives the moment about the surface origin
``m = r × f = (y f_z, −x f_z, x f_y − y f_x)``. Tangential (friction) components do not
enter ``m_x, m_y``, so the centre of pressure of any set of contacts in the surface plane is
``x = −m_y / f_z``, ``y = m_x / f_z``; for a press (``f_z = −F_n < 0``) ``x = m_y / F_n``,
``y = −m_x / F_n``. The direction from the pad centre is therefore
``α = atan2(m_x / f_z, −m_y / f_z)`` (= ``atan2(−m_x, m_y)`` for a press); the paper's
``α = atan(m_x / m_y)`` is the same relation in its own sensor axes. The FTS cannot see
contacts inside the pad reliably (that is the tactile sensor's job, sec. 3), so the contact
is put where the ray from the centre along ``α`` leaves the pad rectangle
``[−l_x/2, l_x/2] × [−l_y/2, l_y/2]``. Near a corner the side of the contact is ambiguous:
such contacts are *unsafe* (within ``corner_margin_m`` of a corner, or ``α`` within
``corner_angle_tol_rad`` of the diagonal).

Uncertainty: the torque noise over the normal force moves the centre of pressure by
``σ_cop = sqrt(σ_m² + (|cop| σ_f)²) / F_n`` (σ after the median filter, ≈ sqrt(π/2n) of the
raw noise); its angular part ``σ_cop / |cop|`` slides the border point by
``|border| σ_cop / |cop|``. A floor (``sigma_floor_m``, default 3 mm) covers the model error
(contact not exactly on the border, not a point); the paper measured 6 mm RMS error for FTS
contacts against 2 mm for tactile ones (sec. 4.1).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields, is_dataclass
from enum import Enum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explore.errors import ConfigError, SensorError
from explore.specs import ForceTorqueSensorSpec
from explore.types import PadGeometry, Pose, Wrench

__all__ = [
    "WrenchFilter",
    "weight_wrench_in_ft",
    "compensate_gravity",
    "wrench_at_surface",
    "centre_of_pressure",
    "ray_to_border",
    "is_near_corner",
    "KinestheticEstimate",
    "KinestheticPerception",
    "SATURATION_FRACTION",
]

FloatArray = NDArray[np.float64]

#: An axis reading at or beyond this fraction of the sensor range counts as saturated.
SATURATION_FRACTION = 0.99
_AXES = ("fx", "fy", "fz", "mx", "my", "mz")


def _json_safe(obj: Any) -> Any:
    """Plain JSON data from numpy arrays/scalars, enums, poses, wrenches, dataclasses.

    Non-finite floats become ``None`` (strict JSON has no NaN); unknown objects their ``str``.
    """
    t = type(obj)  # fast paths for the plain types features mostly are (same results)
    if t is float:
        return obj if math.isfinite(obj) else None
    if t is dict:
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if t is list:
        return [_json_safe(v) for v in obj]
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, Enum):
        return _json_safe(obj.value)
    if isinstance(obj, np.ndarray):
        return [_json_safe(v) for v in obj.tolist()] if obj.ndim else _json_safe(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, Pose):
        return obj.to_dict()
    if isinstance(obj, Wrench):
        return {"force": _json_safe(obj.force), "torque": _json_safe(obj.torque),
                "time_s": _json_safe(obj.time_s), "frame": obj.frame}
    for name in ("as_dict", "to_dict"):
        method = getattr(obj, name, None)
        if callable(method):
            return _json_safe(method())
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _json_safe(getattr(obj, f.name)) for f in fields(obj)}
    return str(obj)


def _cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """``np.cross`` of two 3-vectors, the same float operations in the same order
    (numpy: ``a1 b2 − a2 b1, a2 b0 − a0 b2, a0 b1 − a1 b0``) at a tenth of its call cost."""
    a0, a1, a2 = a.tolist()
    b0, b1, b2 = b.tolist()
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _median_noise_factor(window: int) -> float:
    """Std of the median of ``window`` Gaussian samples over the std of one sample."""
    if window <= 1:
        return 1.0
    if window == 2:
        return 1.0 / math.sqrt(2.0)
    return math.sqrt(math.pi / (2.0 * window))


class WrenchFilter:
    """Streaming per-channel median filter over the last ``window`` wrenches (sec. 3.2: 7).

    Removes outliers (single-sample spikes) at a group delay of ``(window - 1) / 2`` samples;
    until ``window`` samples have arrived it returns the median of those it has. The output
    carries the newest sample's ``time_s`` and ``frame``.
    """

    def __init__(self, window: int = 7) -> None:
        if int(window) != window or window < 1:
            raise ConfigError(f"median filter window must be a positive integer, got {window!r}")
        self.window = int(window)
        self._buf = np.zeros((self.window, 6))
        self._n = 0
        self._next = 0

    def reset(self) -> None:
        self._n = 0
        self._next = 0

    def __len__(self) -> int:
        return self._n

    def push(self, wrench: Wrench) -> Wrench:
        """Add one sample and return the filtered wrench."""
        w = wrench.as_array()
        # the sum is finite for finite values unless it overflows: then the exact test decides
        if not math.isfinite(sum(w.tolist())) and not np.all(np.isfinite(w)):
            raise SensorError(f"non-finite wrench at t = {wrench.time_s} s: {w.tolist()}")
        self._buf[self._next] = w
        self._next = (self._next + 1) % self.window
        self._n = min(self._n + 1, self.window)
        # = np.median(buf, axis=0): the middle of the sorted column, or the mean of the two
        # middle ones, (a + b) / 2, while fewer than an odd number of samples have arrived
        n = self._n
        s = np.sort(self._buf[:n], axis=0)
        med = s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2.0
        return Wrench._trusted(med[:3].copy(), med[3:].copy(), wrench.time_s, wrench.frame)


def weight_wrench_in_ft(
    R_world_ft: ArrayLike, mass_kg: float, com_in_ft_m: ArrayLike, gravity: ArrayLike
) -> FloatArray:
    """(6,) wrench the pad's weight exerts on the pad, in F/T axes, about the F/T origin."""
    R = np.asarray(R_world_ft, dtype=float)
    w_ft = mass_kg * (R.T @ np.asarray(gravity, dtype=float))
    return np.concatenate([w_ft, np.cross(np.asarray(com_in_ft_m, dtype=float), w_ft)])


def compensate_gravity(
    wrench_ft: Wrench,
    R_world_ft: ArrayLike,
    mass_kg: float,
    com_in_ft_m: ArrayLike,
    gravity: ArrayLike,
) -> Wrench:
    """Remove the pad's weight: the paper's chain f_l → f_g → f_g,c → f_l,c (sec. 3.2).

    The local reading is rotated into world axes (torque still about the F/T origin), the
    weight ``m g`` and its moment ``(R c) × m g`` are subtracted there, and the result is
    rotated back into F/T axes.
    """
    R = np.asarray(R_world_ft, dtype=float)
    g = np.asarray(gravity, dtype=float)
    weight_g = mass_kg * g
    com_g = R @ np.asarray(com_in_ft_m, dtype=float)
    f_g = R @ wrench_ft.force
    t_g = R @ wrench_ft.torque
    f_gc = f_g - weight_g
    t_gc = t_g - _cross3(com_g, weight_g)
    return Wrench(R.T @ f_gc, R.T @ t_gc, wrench_ft.time_s, wrench_ft.frame)


def wrench_at_surface(wrench_ft: Wrench, surface_in_ft: Pose) -> Wrench:
    """The same wrench in pad-surface (``tool``) axes, torque about the surface origin."""
    p = surface_in_ft.position
    R = surface_in_ft.R
    torque_at_p = wrench_ft.torque - _cross3(p, wrench_ft.force)
    return Wrench(R.T @ wrench_ft.force, R.T @ torque_at_p, wrench_ft.time_s, "tool")


def centre_of_pressure(force_tool: ArrayLike, torque_tool: ArrayLike) -> FloatArray | None:
    """(x, y) in the surface frame where the force's line of action meets the surface plane.

    ``x = −m_y / f_z``, ``y = m_x / f_z`` (module docstring); ``None`` if ``f_z`` is zero.
    """
    f = np.asarray(force_tool, dtype=float)
    m = np.asarray(torque_tool, dtype=float)
    if abs(f[2]) < 1e-12:
        return None
    return np.array([-m[1] / f[2], m[0] / f[2]])


def ray_to_border(alpha_rad: float, size_m: tuple[float, float]) -> tuple[FloatArray, str]:
    """Where the ray from the pad centre at angle ``alpha_rad`` (from +x towards +y) leaves
    the ``l_x × l_y`` rectangle, and which side it crosses (``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``).
    """
    a, b = 0.5 * size_m[0], 0.5 * size_m[1]
    c, s = math.cos(alpha_rad), math.sin(alpha_rad)
    t_x = a / abs(c) if abs(c) > 1e-15 else math.inf
    t_y = b / abs(s) if abs(s) > 1e-15 else math.inf
    if t_x <= t_y:
        t, side = t_x, ("+x" if c > 0 else "-x")
    else:
        t, side = t_y, ("+y" if s > 0 else "-y")
    # land exactly on the border despite rounding (min/max: np.clip's values, no array calls)
    point = np.array([min(max(t * c, -a), a), min(max(t * s, -b), b)])
    return point, side


def is_near_corner(
    point_m: ArrayLike,
    alpha_rad: float,
    size_m: tuple[float, float],
    corner_margin_m: float,
    corner_angle_tol_rad: float,
) -> bool:
    """A border point within ``corner_margin_m`` of a corner, or a direction within
    ``corner_angle_tol_rad`` of the pad diagonal: the contact side is ambiguous."""
    a, b = 0.5 * size_m[0], 0.5 * size_m[1]
    p = np.asarray(point_m, dtype=float)
    corner = np.array([math.copysign(a, p[0]), math.copysign(b, p[1])])
    if float(np.linalg.norm(p - corner)) < corner_margin_m:
        return True
    folded = math.atan2(abs(math.sin(alpha_rad)), abs(math.cos(alpha_rad)))
    return abs(folded - math.atan2(b, a)) < corner_angle_tol_rad


@dataclass(frozen=True, eq=False)
class KinestheticEstimate:
    """What the F/T sensor says at one tick.

    - ``wrench_ft``: compensated, filtered contact wrench on the pad (F/T axes, about the F/T
      origin); ``contact_wrench``: the same in ``tool`` axes about the pad surface origin.
    - ``force_n``: its force magnitude; ``normal_force_n``: the pressing component ``−f_z``
      (tool axes, positive when the object pushes on the pad).
    - ``cop_m``: centre of pressure (x, y) in the surface frame; ``alpha_rad``: its direction
      from the pad centre; ``border_point_m``: the FTS-contact on the border; ``side``: which
      border (``"+x"``, ``"-x"``, ``"+y"``, ``"-y"``); all ``None`` without a localisation.
    - ``position_w``: the border point in the world; ``normal_w``: the contact normal = unit
      direction of the force on the pad in the world (the object's outward surface normal for
      a frictionless contact); ``sigma_m``: 1-σ position uncertainty of the border point.
    - ``safe``: localised, not near a corner, direction resolvable, not saturated, no fault.
    - ``saturated``: a raw axis at ≥ 99 % of the sensor range; ``fault``: why the estimate is
      not to be trusted, or ``None``.
    """

    time_s: float
    wrench_ft: Wrench
    contact_wrench: Wrench
    in_contact: bool
    force_n: float
    normal_force_n: float
    cop_m: FloatArray | None
    alpha_rad: float | None
    border_point_m: FloatArray | None
    side: str | None
    near_corner: bool
    position_w: FloatArray | None
    normal_w: FloatArray | None
    sigma_m: float | None
    safe: bool
    saturated: bool
    fault: str | None

    def as_dict(self) -> dict[str, Any]:
        """JSON-safe plain data."""
        return {f.name: _json_safe(getattr(self, f.name)) for f in fields(self)}


class KinestheticPerception:
    """The per-sample pipeline of sec. 3.2 for one F/T sensor carrying one pad.

    ``process(raw, ft_pose, tool_pose)`` is called once per 1 kHz sample with the raw reading
    (convention in the module docstring) and the poses at that sample. Stateful: the median
    filter and the contact hysteresis (contact on at ``|f| ≥ contact_threshold_n``, off below
    ``release_threshold_n``, default 0.8 × the threshold).

    The weight is compensated per sample with that sample's orientation and the *compensated*
    stream is median-filtered (the paper filters first, then compensates; the two agree while
    the pad is still, and filtering the compensated wrench keeps rotating motions from mixing
    samples of the weight seen in different orientations).
    """

    def __init__(
        self,
        pad: PadGeometry,
        ft_spec: ForceTorqueSensorSpec,
        gravity: ArrayLike = (0.0, 0.0, -9.81),
        window: int = 7,
        contact_threshold_n: float = 0.5,
        release_threshold_n: float | None = None,
        *,
        corner_margin_m: float = 0.003,
        corner_angle_tol_rad: float = math.radians(5.0),
        sigma_floor_m: float = 0.003,
        min_normal_fraction: float = 0.3,
        outside_tolerance_m: float = 0.005,
        subtract_bias: bool = True,
    ) -> None:
        if contact_threshold_n <= 0:
            raise ConfigError(f"contact_threshold_n must be positive, got {contact_threshold_n}")
        release = 0.8 * contact_threshold_n if release_threshold_n is None else release_threshold_n
        if not 0 < release <= contact_threshold_n:
            raise ConfigError(
                f"release_threshold_n {release} must be in (0, contact_threshold_n "
                f"{contact_threshold_n}]"
            )
        if min(pad.size_m) <= 0:
            raise ConfigError(f"pad size must be positive, got {pad.size_m}")
        if not 0 <= min_normal_fraction < 1:
            raise ConfigError(f"min_normal_fraction must be in [0, 1), got {min_normal_fraction}")
        g = np.asarray(gravity, dtype=float).reshape(-1)
        if g.shape != (3,):
            raise ConfigError(f"gravity must have 3 elements, got {np.shape(gravity)}")
        self.pad = pad
        self.ft_spec = ft_spec
        self.gravity = g
        self.contact_threshold_n = float(contact_threshold_n)
        self.release_threshold_n = float(release)
        self.corner_margin_m = float(corner_margin_m)
        self.corner_angle_tol_rad = float(corner_angle_tol_rad)
        self.sigma_floor_m = float(sigma_floor_m)
        self.min_normal_fraction = float(min_normal_fraction)
        self.outside_tolerance_m = float(outside_tolerance_m)
        self.filter = WrenchFilter(window)
        self._bias = np.asarray(ft_spec.bias, dtype=float) if subtract_bias else np.zeros(6)
        self._offset = np.zeros(6)
        self._zero = np.zeros(6)  # the drifted zero found out of contact (explore.haptic.ft_zero)
        self._zero_on = False
        self._range = ft_spec.range
        k = _median_noise_factor(self.filter.window)
        self._sigma_f = ft_spec.noise_force_n * k
        self._sigma_t = ft_spec.noise_torque_nm * k
        self._in_contact = False
        self._last: KinestheticEstimate | None = None

    # ----------------------------------------------------------------- state
    @property
    def in_contact(self) -> bool:
        return self._in_contact

    @property
    def last(self) -> KinestheticEstimate | None:
        """The most recent estimate."""
        return self._last

    @property
    def offset(self) -> FloatArray:
        """Extra offset found by :meth:`tare`, subtracted after the spec's bias."""
        return self._offset.copy()

    @property
    def zero_correction(self) -> FloatArray:
        """The force zero's drift found out of contact, subtracted after the tare offset
        (:meth:`correct_zero`; (6,), torques 0)."""
        return self._zero.copy()

    def correct_zero(self, force_n: ArrayLike) -> None:
        """Subtract ``force_n`` (3,), F/T axes, from every later sample's force: the sensor's
        force zero as :class:`explore.haptic.ft_zero.ForceZeroTracker` found it out of contact."""
        f = np.asarray(force_n, dtype=float).reshape(3)
        self._zero = np.concatenate([f, np.zeros(3)])
        self._zero_on = bool(np.any(f != 0.0))

    def reset(self) -> None:
        """Forget the filter history and the contact state (keeps the tare offset)."""
        self.filter.reset()
        self._in_contact = False
        self._last = None

    def tare(self, samples: Iterable[tuple[Wrench, Pose]]) -> FloatArray:
        """Estimate the residual offset from ``(raw, ft_pose)`` samples taken in free space.

        Sets and returns the mean of ``raw − bias − weight``; later readings subtract it.
        """
        residuals = [
            raw.as_array() - self._bias - self._weight(pose.R) for raw, pose in samples
        ]
        if not residuals:
            raise SensorError("tare needs at least one free-space F/T sample")
        r = np.asarray(residuals)
        if not np.all(np.isfinite(r)):
            raise SensorError("tare samples contain non-finite readings")
        self._offset = r.mean(axis=0)
        return self._offset.copy()

    def _weight(self, R_world_ft: FloatArray) -> FloatArray:
        return weight_wrench_in_ft(R_world_ft, self.pad.mass_kg, self.pad.com_in_ft_m, self.gravity)

    # --------------------------------------------------------------- process
    def compensate(self, raw: Wrench, ft_pose: Pose) -> Wrench:
        """Bias-, offset- and gravity-compensated single sample (not filtered)."""
        a = raw.as_array() - self._bias - self._offset
        if self._zero_on:
            a = a - self._zero
        unbiased = Wrench.from_array(a, raw.time_s, raw.frame)
        return compensate_gravity(
            unbiased, ft_pose.R, self.pad.mass_kg, self.pad.com_in_ft_m, self.gravity
        )

    def process(self, raw: Wrench, ft_pose: Pose, tool_pose: Pose | None = None) -> KinestheticEstimate:
        """One sample: raw F/T reading and the poses at that sample → estimate.

        ``tool_pose`` defaults to ``ft_pose @ pad.surface_in_ft``.

        Long because it is the per-sample path (every F/T sample, at the control rate):
        compensation, filtering, contact detection and localisation read top to bottom,
        without the Python call overhead of a helper per step and sample.
        """
        if tool_pose is None:
            tool_pose = ft_pose @ self.pad.surface_in_ft
        raw_arr = raw.as_array()
        fault: str | None = None
        raw_list = raw_arr.tolist()  # Python floats: the same values, cheaper per element
        if math.isfinite(sum(raw_list)) or np.all(np.isfinite(raw_arr)):
            saturated_axes = [
                _AXES[i] for i in range(6) if abs(raw_list[i]) >= SATURATION_FRACTION * self._range[i]
            ]
            filtered = self.filter.push(self.compensate(raw, ft_pose))
        else:
            # keep the filter's history; report on what it holds
            fault = f"non-finite F/T reading at t = {raw.time_s} s"
            saturated_axes = []
            if self._last is not None:
                filtered = Wrench(self._last.wrench_ft.force, self._last.wrench_ft.torque, raw.time_s, raw.frame)
            else:
                filtered = Wrench(np.zeros(3), np.zeros(3), raw.time_s, raw.frame)
        saturated = bool(saturated_axes)

        f_ft = filtered.force
        force_n = math.sqrt(float(f_ft.dot(f_ft)))  # = np.linalg.norm: sqrt of x.dot(x)
        if self._in_contact:
            self._in_contact = force_n >= self.release_threshold_n
        else:
            self._in_contact = force_n >= self.contact_threshold_n
        in_contact = self._in_contact

        surface = wrench_at_surface(filtered, self.pad.surface_in_ft)
        f_t, m_t = surface.force, surface.torque
        normal_force_n = float(-f_t[2])

        cop = alpha = border = side = position_w = normal_w = sigma = None
        near_corner = False
        resolvable = False
        if in_contact:
            normal_w = tool_pose.transform_vector(f_t / force_n)
            if normal_force_n <= max(1e-9, self.min_normal_fraction * force_n):
                fault = fault or (
                    f"contact force does not press the pad surface (normal share "
                    f"{normal_force_n / force_n:.2f} of {force_n:.2f} N): not localised"
                )
            else:
                cop = centre_of_pressure(f_t, m_t)
            if cop is not None:
                r_cop = float(np.linalg.norm(cop))
                sigma_cop = math.hypot(self._sigma_t, r_cop * self._sigma_f) / normal_force_n
                if r_cop < 1e-9:
                    fault = fault or "centre of pressure at the pad centre: direction undefined"
                else:
                    alpha = math.atan2(cop[1], cop[0])
                    border, side = ray_to_border(alpha, self.pad.size_m)
                    near_corner = is_near_corner(
                        border, alpha, self.pad.size_m, self.corner_margin_m, self.corner_angle_tol_rad
                    )
                    resolvable = r_cop > 3.0 * sigma_cop
                    r_border = float(np.linalg.norm(border))
                    sigma_slide = min(sigma_cop * r_border / r_cop, float(max(self.pad.size_m)))
                    sigma = math.hypot(self.sigma_floor_m, sigma_slide)
                    position_w = tool_pose.transform_point([border[0], border[1], 0.0])
                    outside = self._outside_distance(cop)
                    if outside > self.outside_tolerance_m:
                        fault = fault or (
                            f"centre of pressure {outside * 1000:.1f} mm outside the pad: "
                            f"contact not on the pad surface?"
                        )
        safe = bool(
            in_contact and border is not None and not near_corner and resolvable
            and not saturated and fault is None
        )
        est = KinestheticEstimate(
            time_s=float(raw.time_s),
            wrench_ft=filtered,
            contact_wrench=surface,
            in_contact=bool(in_contact),
            force_n=force_n,
            normal_force_n=normal_force_n,
            cop_m=cop,
            alpha_rad=alpha,
            border_point_m=border,
            side=side,
            near_corner=bool(near_corner),
            position_w=position_w,
            normal_w=normal_w,
            sigma_m=sigma,
            safe=safe,
            saturated=saturated,
            fault=fault,
        )
        self._last = est
        return est

    def _outside_distance(self, point: FloatArray) -> float:
        a, b = 0.5 * self.pad.size_m[0], 0.5 * self.pad.size_m[1]
        dx = max(abs(point[0]) - a, 0.0)
        dy = max(abs(point[1]) - b, 0.0)
        return math.hypot(dx, dy)
