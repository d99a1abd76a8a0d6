"""The data model shared by every layer: poses, wrenches, joint states, tactile frames.

Conventions (see ``docs/conventions.md``):
- lengths in metres, angles in radians unless a name says ``_deg``, forces in newtons,
  torques in newton-metres, time in seconds of *simulation* time;
- quaternions are ``(x, y, z, w)`` as in scipy and PyBullet;
- a :class:`Pose` ``T_a_b`` maps coordinates in frame ``b`` to frame ``a``
  (``p_a = T_a_b.transform_point(p_b)``).
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

if TYPE_CHECKING:  # pragma: no cover
    from explore.specs import TactileSensorSpec

__all__ = ["Pose", "Wrench", "JointState", "TactileFrame", "PadGeometry"]

FloatArray = NDArray[np.float64]
_F64 = np.dtype(np.float64)
_sqrt = math.sqrt


def _matrix_from_quat(q: FloatArray) -> FloatArray:
    """(1, 3, 3) rotation matrix of ``q`` (x, y, z, w), bit for bit what
    ``Rotation.from_quat(q).as_matrix()`` gives (scipy's Cython backend: normalise in
    ``from_quat``, then ``as_matrix``), in Python floats: ~2 µs instead of ~25 µs.
    ``tests/explore/test_types.py`` checks the equality against scipy."""
    x, y, z, w = q.tolist()
    norm = _sqrt(x * x + y * y + z * z + w * w)
    x /= norm
    y /= norm
    z /= norm
    w /= norm
    x2, y2, z2, w2 = x * x, y * y, z * z, w * w
    xy, zw, xz, yw, yz, xw = x * y, z * w, x * z, y * w, y * z, x * w
    return np.array([[[x2 - y2 - z2 + w2, 2 * (xy - zw), 2 * (xz + yw)],
                      [2 * (xy + zw), -x2 + y2 - z2 + w2, 2 * (yz - xw)],
                      [2 * (xz - yw), 2 * (yz + xw), -x2 - y2 + z2 + w2]]])


def _vec(x: ArrayLike, n: int, name: str) -> FloatArray:
    if type(x) is np.ndarray and x.dtype == _F64 and x.shape == (n,):
        return x  # what asarray + reshape return for such an array: the array itself
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {np.shape(x)}")
    return a


@dataclass(frozen=True)
class Pose:
    """A rigid transform: ``position`` (3,) in metres and unit quaternion ``quat_xyzw`` (4,)."""

    position: FloatArray = field(default_factory=lambda: np.zeros(3))
    quat_xyzw: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        p = _vec(self.position, 3, "position")
        q = _vec(self.quat_xyzw, 4, "quat_xyzw")
        n = _sqrt(float(q.dot(q)))  # what np.linalg.norm computes for a 1-D float vector
        if not np.isfinite(n) or n < 1e-9:
            raise ValueError(f"quaternion {q} has no direction")
        object.__setattr__(self, "position", p)
        object.__setattr__(self, "quat_xyzw", q / n)

    @classmethod
    def identity(cls) -> "Pose":
        return cls()

    @classmethod
    def _trusted(cls, position: FloatArray, quat_xyzw: FloatArray) -> "Pose":
        """Internal fast path: ``position`` (3,) and a *normalised* ``quat_xyzw`` (4,) must
        already be float64 arrays the pose may own (no copy, no validation)."""
        pose = object.__new__(cls)
        pose.__dict__.update(position=position, quat_xyzw=quat_xyzw)
        return pose

    @classmethod
    def from_matrix(cls, T: NDArray) -> "Pose":
        T = np.asarray(T, dtype=float)
        return cls(T[:3, 3].copy(), Rotation.from_matrix(T[:3, :3]).as_quat())

    @classmethod
    def from_rotation(cls, position: object, rotation: Rotation) -> "Pose":
        return cls(np.asarray(position, dtype=float), rotation.as_quat())

    @classmethod
    def from_xyz_rpy(cls, xyz: object, rpy: object = (0.0, 0.0, 0.0)) -> "Pose":
        """URDF convention: fixed-axis roll, pitch, yaw (extrinsic x-y-z)."""
        return cls(np.asarray(xyz, dtype=float), Rotation.from_euler("xyz", rpy).as_quat())

    # A Pose is immutable: its scipy Rotation and rotation matrix are made once, on first
    # use, and kept in the instance dict (not dataclass fields: eq, repr, hash ignore them).
    @property
    def rotation(self) -> Rotation:
        r = self.__dict__.get("_rotation")
        if r is None:
            r = Rotation.from_quat(self.quat_xyzw)
            self.__dict__["_rotation"] = r
        return r

    def _matrix(self) -> FloatArray:
        """The cached (1, 3, 3) matrix (shape as scipy's ``apply`` uses it); never hand out."""
        m = self.__dict__.get("_R")
        if m is None:
            m = _matrix_from_quat(self.quat_xyzw)
            self.__dict__["_R"] = m
        return m

    @property
    def R(self) -> FloatArray:
        """3×3 rotation matrix (a fresh array each call)."""
        return self._matrix()[0].copy()

    def matrix(self) -> FloatArray:
        T = np.eye(4)
        T[:3, :3] = self.R
        T[:3, 3] = self.position
        return T

    def __matmul__(self, other: "Pose") -> "Pose":
        return Pose(
            self.position + self.rotation.apply(other.position),
            (self.rotation * other.rotation).as_quat(),
        )

    def inverse(self) -> "Pose":
        inv = self.rotation.inv()
        return Pose(-inv.apply(self.position), inv.as_quat())

    def _apply(self, v: ArrayLike) -> FloatArray:
        """``Rotation.apply`` for one vector (3,) or a stack (N, 3): the same matmul calls
        scipy's Cython backend makes, on the cached matrix."""
        v = np.asarray(v, dtype=float)
        if v.ndim == 1 and v.shape == (3,):
            return np.matmul(self._matrix(), v)[0]
        if v.ndim == 2 and v.shape[1] == 3:
            if v.shape[0] == 1:
                return np.matmul(self._matrix(), v[0])
            return np.matmul(self._matrix(), v, axes=[(-2, -1), (-1, -2), (-1, -2)])[0]
        return self.rotation.apply(v)  # other shapes: scipy's checks and messages

    def transform_point(self, p: ArrayLike) -> FloatArray:
        """Map point(s) ``p`` (…, 3) from this pose's child frame to its parent frame."""
        return self._apply(p) + self.position

    def transform_vector(self, v: ArrayLike) -> FloatArray:
        return self._apply(v)

    def distance_to(self, other: "Pose") -> tuple[float, float]:
        """(translation error in m, rotation error in rad) between two poses."""
        dp = float(np.linalg.norm(self.position - other.position))
        dr = float((self.rotation.inv() * other.rotation).magnitude())
        return dp, dr

    def __eq__(self, other: object) -> bool:  # exact, for determinism tests
        if not isinstance(other, Pose):
            return NotImplemented
        return bool(
            np.array_equal(self.position, other.position)
            and np.array_equal(self.quat_xyzw, other.quat_xyzw)
        )

    def __hash__(self) -> int:
        return hash((self.position.tobytes(), self.quat_xyzw.tobytes()))

    def to_dict(self) -> dict[str, list[float]]:
        return {"position": self.position.tolist(), "quat_xyzw": self.quat_xyzw.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Pose":
        """The pose :meth:`to_dict` wrote, bit for bit (missing keys: the identity's). A
        quaternion written as a unit one (within 1e-12) is kept as it is: normalising it again
        may move its last bits."""
        pose = cls(data.get("position", (0.0, 0.0, 0.0)), data.get("quat_xyzw", (0.0, 0.0, 0.0, 1.0)))
        q = np.asarray(data.get("quat_xyzw", (0.0, 0.0, 0.0, 1.0)), dtype=float).reshape(-1)
        if abs(_sqrt(float(q.dot(q))) - 1.0) <= 1e-12:
            object.__setattr__(pose, "quat_xyzw", q)
        return pose


@dataclass(frozen=True)
class Wrench:
    """Force (N) and torque (N·m) in a named frame, about that frame's origin."""

    force: FloatArray
    torque: FloatArray
    time_s: float = 0.0
    frame: str = "ft"

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _vec(self.force, 3, "force"))
        object.__setattr__(self, "torque", _vec(self.torque, 3, "torque"))

    @classmethod
    def _trusted(cls, force: FloatArray, torque: FloatArray, time_s: float, frame: str) -> "Wrench":
        """Internal fast path for sensor models: ``force`` and ``torque`` must already be
        float64 arrays of shape (3,) (no copy, no validation: ~0.3 µs instead of ~1.6 µs
        for the checked constructor)."""
        w = object.__new__(cls)
        # the fields go straight into the instance dict (a frozen dataclass's __setattr__
        # raises; this is what object.__setattr__ does, in one call)
        w.__dict__.update(force=force, torque=torque, time_s=time_s, frame=frame)
        return w

    @classmethod
    def from_array(cls, w: NDArray, time_s: float = 0.0, frame: str = "ft") -> "Wrench":
        w = np.asarray(w, dtype=float).reshape(6)
        return cls(w[:3].copy(), w[3:].copy(), time_s, frame)

    def as_array(self) -> FloatArray:
        return np.concatenate([self.force, self.torque])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Wrench):
            return NotImplemented
        return bool(
            np.array_equal(self.force, other.force)
            and np.array_equal(self.torque, other.torque)
            and self.time_s == other.time_s
            and self.frame == other.frame
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class JointState:
    """Joint positions (rad or m), velocities and measured torques, in URDF joint order."""

    q: FloatArray
    dq: FloatArray
    tau: FloatArray
    time_s: float = 0.0

    def __post_init__(self) -> None:
        q = np.asarray(self.q, dtype=float).reshape(-1)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "dq", _vec(self.dq, q.size, "dq"))
        object.__setattr__(self, "tau", _vec(self.tau, q.size, "tau"))

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class TactileFrame:
    """One raw frame of the tactile matrix: ADC counts, shape ``(rows, cols)``.

    ``counts[i, j]`` is the taxel in row ``i`` (along the pad's y axis) and column ``j``
    (along the pad's x axis, the long side); see ``docs/conventions.md`` for where taxel
    centres lie. ``time_s`` is when the frame was sampled (sample-and-hold: it can be older
    than the robot's clock). Calibration to pressure is the haptic layer's job.
    """

    counts: NDArray[np.integer]
    time_s: float
    spec: "TactileSensorSpec"
    sequence: int = 0

    def __post_init__(self) -> None:
        c = np.asarray(self.counts)
        if c.shape != (self.spec.rows, self.spec.cols):
            raise ValueError(
                f"tactile frame shape {c.shape} does not match sensor "
                f"'{self.spec.name}' ({self.spec.rows}, {self.spec.cols})"
            )
        object.__setattr__(self, "counts", c)

    @classmethod
    def _trusted(cls, counts: NDArray[np.integer], time_s: float, spec: "TactileSensorSpec",
                 sequence: int) -> "TactileFrame":
        """Internal fast path for the tactile model: ``counts`` must already be an array of
        shape ``(spec.rows, spec.cols)`` (no validation)."""
        f = object.__new__(cls)
        f.__dict__.update(counts=counts, time_s=time_s, spec=spec, sequence=sequence)
        return f

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class PadGeometry:
    """What the haptic layer must know about the pad mounted on the F/T sensor.

    - ``size_m``: (l_x, l_y) of the pad's contact rectangle (x = long side);
    - ``surface_in_ft``: pose of the pad *surface frame* (origin at the centre of the
      contact surface, z = outward normal) in the F/T sensor frame;
    - ``mass_kg`` and ``com_in_ft_m``: the load the F/T sensor carries beyond itself (pad),
      for gravity compensation.
    """

    size_m: tuple[float, float]
    surface_in_ft: Pose
    mass_kg: float
    com_in_ft_m: FloatArray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "com_in_ft_m", _vec(self.com_in_ft_m, 3, "com_in_ft_m"))
