"""Fusion of tactile and kinesthetic perception into one :class:`Contact` (seed 003, sec. 3),
and the alignment scores of edge tracking (sec. 4.2.2).

Decision rule (sec. 3):

1. the tactile sensor (TS) sees a contact → a **TS-contact**, inside the pad, at the tactile
   centre of pressure;
2. the TS is blind (or faulty) but the F/T sensor (FTS) sees one → an **FTS-contact**, on the
   pad border, from the torques (:mod:`explore.haptic.kinesthetic`);
3. neither → no contact.

A TS-contact whose imprint is cut off by a long side of the taxel array
(:func:`explore.haptic.tactile.truncated_side`) does not locate the object, it bounds it: the
object touches at or beyond the outermost taxel row. :func:`as_border_bound` marks such a
contact (``features["border_bound"]``: the side) and widens its σ to the distance from its
CoP to the pad border plus a pitch, so edge estimates weight it like the bound it is.

Alignment scores, 0 (bad) to 10 (good), for the current pad pose against an edge:

- **XY** (eq. 10/11): ``q2 = sqrt(y_p² − |y_c − y_p|²)`` with y measured from the pad's
  edge, ``y_p = l_y / 2`` the centre, is the circular function of the offset ``d = |y_c − y_p|``
  of the contact from the centre line; ``XY = 10 · q2 / y_p = 10 · sqrt(1 − (d / y_p)²)``:
  10 when centred, 0 on (or beyond) the pad border.
- **Z** (eq. 9): θ is the angle between the pad's long (x) axis and the edge. ``Z = 10 · (1 −
  θ / 45°)``, clipped at 0. Linear, because θ is fed to the controller directly as its error
  (sec. 3.1.2), so the score reads as that error; zero at 45° because eq. 9's
  ``½ atan(2μ11 / (μ20 − μ02))`` only spans ±45°: there the principal axes swap and the
  tactile image no longer tells the long side from the short one. (``z_zero_deg`` changes it.)

An edge estimate comes from contacts (``AlignmentTracker``): **2-Point**, the line through
the last two contacts; **Local**, the least-squares (PCA) line through all contacts so far,
weighted by ``1/σ²``. The scores project that line along the pad normal onto the pad plane:
Z from its angle to the pad x axis, XY from its perpendicular distance to the pad centre.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from enum import Enum
from typing import Any, Literal, Mapping, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explore.errors import ConfigError
from explore.haptic.kinesthetic import KinestheticEstimate, _json_safe
from explore.haptic.tactile import TactileFeatures
from explore.types import Pose

__all__ = [
    "ContactKind",
    "Contact",
    "TactileLike",
    "fuse",
    "as_border_bound",
    "q2_m",
    "xy_score",
    "z_score",
    "tactile_scores",
    "line_scores",
    "AlignmentTracker",
]

FloatArray = NDArray[np.float64]
SCORE_MAX = 10.0


class ContactKind(str, Enum):
    """Which sensor localised a contact."""

    TS = "TS"  # tactile sensor: inside the pad, accurate
    FTS = "FTS"  # force-torque sensor: on the pad border, less accurate


@runtime_checkable
class TactileLike(Protocol):
    """What fusion needs of the tactile perception's features (``explore.haptic.tactile``)."""

    in_contact: bool
    contact_position_m: NDArray  # (2,) x, y in the pad surface frame
    position_sigma_m: float
    total_force_n: float
    theta_rad: float  # eq. 9
    q2: float  # eq. 11
    fault: str | None

    def as_dict(self) -> dict[str, Any]: ...


def _vec(x: ArrayLike, n: int, name: str) -> FloatArray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (n,):
        raise ValueError(f"{name} must have {n} elements, got shape {np.shape(x)}")
    return a


@dataclass(frozen=True, eq=False)
class Contact:
    """One localised contact: the record every skill and the recognizer consume.

    - ``position_w`` (3,): contact point in the world, m; ``position_pad_m`` (2,): the same in
      the pad surface frame (x along the long side).
    - ``normal_w`` (3,): unit contact normal in the world, the object's outward surface normal
      (pointing from the object towards the pad): ``−z_tool`` for a TS-contact, the direction
      of the force on the pad for an FTS-contact.
    - ``force_n``: normal force magnitude on the pad, N (F/T along ``normal_w`` when the F/T
      sees the contact; else the tactile total force).
    - ``sigma_m``: 1-σ position uncertainty; ``safe``: trustworthy enough to align on
      (FTS corner contacts are not).
    - ``features``: JSON-safe extras (θ, q2, α, side, raw sensor summaries, ...).
    - ``tool_pose``: the pad surface pose in the world when the contact was taken.
    """

    time_s: float
    kind: ContactKind
    position_w: FloatArray
    normal_w: FloatArray
    force_n: float
    position_pad_m: FloatArray
    sigma_m: float
    safe: bool
    features: dict[str, Any] = field(default_factory=dict)
    tool_pose: Pose = field(default_factory=Pose.identity)

    def __post_init__(self) -> None:
        self._check_fields()
        object.__setattr__(self, "features", _json_safe(dict(self.features)))

    @classmethod
    def _fused(cls, features: dict[str, Any], tactile_key: str | None, **values: Any) -> "Contact":
        """What ``Contact(**values, features=features)`` makes, for :func:`fuse`: there
        ``features[tactile_key]`` is a tactile ``as_dict()`` (JSON-safe already: scalars and
        flat lists of them), copied with a dict and list copies instead of the recursive
        :func:`_json_safe`; every other feature goes through :func:`_json_safe`."""
        c = object.__new__(cls)
        for name, value in values.items():
            object.__setattr__(c, name, value)
        c._check_fields()
        safe = {}
        for k, v in features.items():
            if k == tactile_key:
                safe[k] = {kk: (vv[:] if type(vv) is list else vv) for kk, vv in v.items()}
            else:
                safe[str(k)] = _json_safe(v)
        object.__setattr__(c, "features", safe)
        return c

    def _check_fields(self) -> None:
        object.__setattr__(self, "kind", ContactKind(self.kind))
        object.__setattr__(self, "position_w", _vec(self.position_w, 3, "position_w"))
        n = _vec(self.normal_w, 3, "normal_w")
        norm = float(np.linalg.norm(n))
        if not math.isfinite(norm) or norm < 1e-12:
            raise ValueError(f"normal_w {n.tolist()} has no direction")
        object.__setattr__(self, "normal_w", n / norm)
        object.__setattr__(self, "position_pad_m", _vec(self.position_pad_m, 2, "position_pad_m"))
        object.__setattr__(self, "time_s", float(self.time_s))
        object.__setattr__(self, "force_n", float(self.force_n))
        object.__setattr__(self, "sigma_m", float(self.sigma_m))
        object.__setattr__(self, "safe", bool(self.safe))

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe plain data; :meth:`from_dict` inverts it."""
        return {
            "time_s": self.time_s,
            "kind": self.kind.value,
            "position_w": self.position_w.tolist(),
            "normal_w": self.normal_w.tolist(),
            "force_n": _json_safe(self.force_n),
            "position_pad_m": self.position_pad_m.tolist(),
            "sigma_m": _json_safe(self.sigma_m),
            "safe": self.safe,
            "features": _json_safe(self.features),
            "tool_pose": self.tool_pose.to_dict(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Contact":
        """The contact :meth:`to_dict` wrote, bit for bit: a normal (and the tool pose's
        quaternion, :meth:`Pose.from_dict`) written as a unit vector within 1e-12 is kept as
        written, not normalised again (that may move its last bits)."""
        c = cls(
            time_s=data["time_s"],
            kind=ContactKind(data["kind"]),
            position_w=data["position_w"],
            normal_w=data["normal_w"],
            force_n=math.nan if data.get("force_n") is None else data["force_n"],
            position_pad_m=data["position_pad_m"],
            sigma_m=math.nan if data.get("sigma_m") is None else data["sigma_m"],
            safe=data["safe"],
            features=dict(data.get("features") or {}),
            tool_pose=Pose.from_dict(data.get("tool_pose") or {}),
        )
        n = _vec(data["normal_w"], 3, "normal_w")
        if abs(float(np.linalg.norm(n)) - 1.0) <= 1e-12:
            object.__setattr__(c, "normal_w", n)
        return c

    def __eq__(self, other: object) -> bool:  # exact, for determinism tests
        if not isinstance(other, Contact):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            if isinstance(getattr(self, f.name), np.ndarray)
            else getattr(self, f.name) == getattr(other, f.name)
            for f in fields(self)
        )

    __hash__ = None  # type: ignore[assignment]


def _tactile_usable(tactile: TactileLike | None) -> bool:
    return tactile is not None and bool(tactile.in_contact) and tactile.fault is None


# The tactile features only change with a new frame (250 Hz) while fuse runs every control
# tick (1 kHz): their dict is built once per features object. It is never handed out as is
# (Contact copies its features into fresh JSON-safe data), so sharing it is safe.
_tactile_dict_cache: list[Any] = [None, None]


def _tactile_dict(tactile: TactileLike) -> dict[str, Any]:
    if _tactile_dict_cache[0] is not tactile:
        _tactile_dict_cache[1] = tactile.as_dict()
        _tactile_dict_cache[0] = tactile
    return _tactile_dict_cache[1]


def fuse(
    tactile: TactileLike | None, kinesthetic: KinestheticEstimate, tool_pose: Pose
) -> Contact | None:
    """The decision rule of sec. 3: TS-contact, else FTS-contact, else ``None``.

    A tactile reading with a ``fault`` counts as blind. An F/T contact that could not be
    localised (force not pressing the pad, centre of pressure undefined) gives ``None`` too:
    for a guarded stop use ``kinesthetic.in_contact``, which does not depend on localisation.
    ``tool_pose`` is the pad surface pose in the world at this tick.
    """
    ts_contact = tactile is not None and _tactile_usable(tactile)
    if not ts_contact and not (kinesthetic.in_contact and kinesthetic.border_point_m is not None):
        return None  # no contact: nothing below needs computing
    z_w = tool_pose.R[:, 2]
    f_tool = kinesthetic.contact_wrench.force
    features: dict[str, Any] = {
        "ft_in_contact": kinesthetic.in_contact,
        "ft_force_n": kinesthetic.force_n,
        "ft_normal_force_n": kinesthetic.normal_force_n,
        "saturated": kinesthetic.saturated,
        "ft_fault": kinesthetic.fault,
    }
    tactile_key = None
    if tactile is not None:
        features["tactile_fault"] = tactile.fault
        features["tactile"] = _tactile_dict(tactile)
        if type(tactile) is TactileFeatures:  # its as_dict() is JSON-safe: copied flat
            tactile_key = "tactile"

    if ts_contact:
        assert tactile is not None  # ts_contact says so
        p = _vec(tactile.contact_position_m, 2, "tactile.contact_position_m")
        normal_w = -z_w
        if kinesthetic.in_contact:
            force_n = max(float(-f_tool[2]), 0.0)
        else:
            force_n = float(tactile.total_force_n)
        features.update(
            theta_rad=float(tactile.theta_rad),
            q2=float(tactile.q2),
            tactile_force_n=float(tactile.total_force_n),
        )
        return Contact._fused(
            features, tactile_key,
            time_s=kinesthetic.time_s,
            kind=ContactKind.TS,
            position_w=tool_pose.transform_point([p[0], p[1], 0.0]),
            normal_w=normal_w,
            force_n=force_n,
            position_pad_m=p,
            sigma_m=float(tactile.position_sigma_m),
            safe=True,
            tool_pose=tool_pose,
        )

    if kinesthetic.in_contact and kinesthetic.border_point_m is not None:
        b = kinesthetic.border_point_m
        f_norm = float(np.linalg.norm(f_tool))
        normal_w = tool_pose.transform_vector(f_tool / f_norm) if f_norm > 0 else -z_w
        features.update(
            alpha_rad=kinesthetic.alpha_rad,
            side=kinesthetic.side,
            near_corner=kinesthetic.near_corner,
            cop_m=kinesthetic.cop_m,
        )
        return Contact._fused(
            features, tactile_key,
            time_s=kinesthetic.time_s,
            kind=ContactKind.FTS,
            position_w=tool_pose.transform_point([b[0], b[1], 0.0]),
            normal_w=normal_w,
            force_n=f_norm,
            position_pad_m=b,
            sigma_m=float(kinesthetic.sigma_m) if kinesthetic.sigma_m is not None else math.nan,
            safe=kinesthetic.safe,
            tool_pose=tool_pose,
        )
    return None


def as_border_bound(contact: Contact, side: str, pad_half_width_m: float, pitch_m: float) -> Contact:
    """``contact`` (a TS-contact cut off by the array's ``side``, "+y" or "-y") as a bound.

    The centre of pressure is clamped onto the outermost taxel row while the object may touch
    anywhere from that row to the pad border and beyond it, so the contact keeps its
    position but gets ``σ = max(σ, reach + pitch)`` with ``reach`` the distance from its CoP
    to the pad border on that side, and the features ``border_bound`` (the side) and
    ``border_reach_m`` (the reach). A skill correcting the pad from it moves the pad at least
    that far (``step_along_edge``).
    """
    if side not in ("+y", "-y"):
        raise ValueError(f"side must be '+y' or '-y', got {side!r}")
    if contact.kind is not ContactKind.TS:
        raise ValueError(f"only a TS-contact can be cut off by the taxel array, got {contact.kind.value}")
    s = 1.0 if side == "+y" else -1.0
    reach = max(float(pad_half_width_m) - s * float(contact.position_pad_m[1]), 0.0)
    sigma = max(float(contact.sigma_m), reach + float(pitch_m))
    features = dict(contact.features, border_bound=side, border_reach_m=reach)
    return replace(contact, sigma_m=sigma, features=features)


# ------------------------------------------------------------------ alignment scores
def q2_m(offset_m: float, half_width_m: float) -> float:
    """Eq. 11, ``sqrt(y_p² − |y_c − y_p|²)`` with ``offset_m = y_c − y_p``, ``half_width_m = y_p``;
    0 on or beyond the border."""
    return math.sqrt(max(half_width_m * half_width_m - offset_m * offset_m, 0.0))


def xy_score(offset_m: float, half_width_m: float) -> float:
    """XY score: ``10 · q2 / y_p`` — 10 for a centred contact, 0 at the pad border."""
    if half_width_m <= 0:
        raise ValueError(f"half_width_m must be positive, got {half_width_m}")
    return SCORE_MAX * q2_m(offset_m, half_width_m) / half_width_m


def z_score(angle_rad: float, zero_at_rad: float = math.radians(45.0)) -> float:
    """Z score: 10 at θ = 0, linear to 0 at ``zero_at_rad`` (45°), 0 beyond."""
    if zero_at_rad <= 0:
        raise ValueError(f"zero_at_rad must be positive, got {zero_at_rad}")
    return SCORE_MAX * max(0.0, 1.0 - abs(angle_rad) / zero_at_rad)


def tactile_scores(
    tactile: TactileLike, pad_size_m: tuple[float, float], z_zero_deg: float = 45.0
) -> dict[str, float | None]:
    """XY and Z of the current tactile image (the imprint's centre and eq. 9's θ)."""
    if not _tactile_usable(tactile):
        return {"xy": None, "z": None}
    y_c = float(np.asarray(tactile.contact_position_m, dtype=float).reshape(-1)[1])
    return {
        "xy": xy_score(y_c, 0.5 * pad_size_m[1]),
        "z": z_score(float(tactile.theta_rad), math.radians(z_zero_deg)),
    }


def line_scores(
    point_w: ArrayLike,
    direction_w: ArrayLike,
    tool_pose: Pose,
    pad_size_m: tuple[float, float],
    z_zero_deg: float = 45.0,
) -> tuple[float, float]:
    """(XY, Z) of the pad at ``tool_pose`` against the world line ``point + s·direction``.

    The line is projected along the pad normal onto the pad plane. Z: its angle to the pad
    x axis folded into [0°, 90°]; XY: its perpendicular distance to the pad centre through
    eq. 11. A line along the pad normal scores Z = 0 and XY from where it pierces the plane.
    """
    inv = tool_pose.inverse()
    p = inv.transform_point(np.asarray(point_w, dtype=float))
    d = inv.transform_vector(np.asarray(direction_w, dtype=float))
    u = d[:2]
    nu = float(np.linalg.norm(u))
    if nu < 1e-9:
        theta = 0.5 * math.pi
        dist = float(np.linalg.norm(p[:2]))
    else:
        u = u / nu
        theta = math.atan2(abs(u[1]), abs(u[0]))
        dist = abs(float(p[0] * u[1] - p[1] * u[0]))
    return (
        xy_score(dist, 0.5 * pad_size_m[1]),
        z_score(theta, math.radians(z_zero_deg)),
    )


class AlignmentTracker:
    """Edge estimates from the contacts of an edge-tracking run and the paper's four scores.

    ``add(contact)`` keeps a contact (unsafe ones are skipped unless ``accept_unsafe``);
    ``edge_estimate("2point"|"local")`` is a ``(point, unit direction)`` in the world, or
    ``None`` with fewer than two usable contacts; the direction points from older to newer
    contacts. ``scores(tool_pose)`` rates the pad pose against both estimates.
    """

    def __init__(
        self,
        pad_size_m: tuple[float, float],
        *,
        z_zero_deg: float = 45.0,
        accept_unsafe: bool = False,
        weighted: bool = True,
        min_separation_m: float = 1e-3,
    ) -> None:
        if min(pad_size_m) <= 0:
            raise ConfigError(f"pad_size_m must be positive, got {pad_size_m}")
        if not 0 < z_zero_deg <= 90:
            raise ConfigError(f"z_zero_deg must be in (0, 90], got {z_zero_deg}")
        self.pad_size_m = (float(pad_size_m[0]), float(pad_size_m[1]))
        self.z_zero_deg = float(z_zero_deg)
        self.accept_unsafe = bool(accept_unsafe)
        self.weighted = bool(weighted)
        self.min_separation_m = float(min_separation_m)
        self._contacts: list[Contact] = []

    @property
    def contacts(self) -> tuple[Contact, ...]:
        return tuple(self._contacts)

    def __len__(self) -> int:
        return len(self._contacts)

    def reset(self) -> None:
        self._contacts.clear()

    def add(self, contact: Contact) -> bool:
        """Keep ``contact`` for the edge estimates; ``False`` if it was skipped as unsafe."""
        if not contact.safe and not self.accept_unsafe:
            return False
        self._contacts.append(contact)
        return True

    def edge_estimate(
        self, kind: Literal["2point", "local"] = "2point"
    ) -> tuple[FloatArray, FloatArray] | None:
        if kind not in ("2point", "local"):
            raise ValueError(f"edge estimate kind must be '2point' or 'local', got {kind!r}")
        if len(self._contacts) < 2:
            return None
        if kind == "2point":
            p1 = self._contacts[-2].position_w
            p2 = self._contacts[-1].position_w
            d = p2 - p1
            n = float(np.linalg.norm(d))
            if n < self.min_separation_m:
                return None
            return p2.copy(), d / n
        pts = np.array([c.position_w for c in self._contacts])
        if self.weighted:
            s = np.array([c.sigma_m for c in self._contacts], dtype=float)
            ok = np.isfinite(s) & (s > 0)
            w = np.where(ok, 1.0 / np.where(ok, s, 1.0) ** 2, 0.0)
            if not np.any(w > 0):
                w = np.ones(len(pts))
            else:
                w = np.where(w > 0, w, w[w > 0].min())
        else:
            w = np.ones(len(pts))
        w = w / w.sum()
        centre = w @ pts
        dev = pts - centre
        cov = (dev * w[:, None]).T @ dev
        if float(np.ptp(pts, axis=0).max()) < self.min_separation_m:
            return None  # all contacts on one spot: no direction
        _, evecs = np.linalg.eigh(cov)
        d = evecs[:, -1]
        if float(d @ (pts[-1] - pts[0])) < 0:
            d = -d
        return centre, d / float(np.linalg.norm(d))

    def scores(self, tool_pose: Pose) -> dict[str, float | None]:
        """``xy_2point, z_2point, xy_local, z_local`` on 0–10 (``None`` without an estimate)."""
        out: dict[str, float | None] = {}
        for kind, tag in (("2point", "2point"), ("local", "local")):
            est = self.edge_estimate(kind)  # type: ignore[arg-type]
            if est is None:
                out[f"xy_{tag}"] = None
                out[f"z_{tag}"] = None
            else:
                xy, z = line_scores(est[0], est[1], tool_pose, self.pad_size_m, self.z_zero_deg)
                out[f"xy_{tag}"] = xy
                out[f"z_{tag}"] = z
        return {k: out[k] for k in ("xy_2point", "z_2point", "xy_local", "z_local")}
