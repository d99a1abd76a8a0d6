"""Object models for model-based tactile recognition (seed 000, sec. IV).

A :class:`RecognitionModel` is built from the same object YAML (``kind: object``, an
extruded :class:`~explore.profile.Profile`) the simulator builds its bodies from. It keeps,
per side, the data of seed 000's Table IV (``explore.profile.Surface``: polar end points
(ρ1, θ1), (ρ2, θ2), entrance/exit angles (α_i, α_e), curvature c_s, length, orientation φ_s),
the convex corners, the home pose, and, per feature template of Table V, the discretised
*contact samples* in the model frame: pairs (pad heading h, contact point p) at which a flat
pad touching the object would produce that feature.

Pad conventions (2-D, table plane): the pad is a straight segment of ``pad_width_m``; its
heading ``h`` is the direction along the pad with the object on its left, so the object's
outward normal at the contact is ``h − 90°`` (flush on a side: h = the side's heading, the
profile being counter-clockwise). For a feature seen with pad heading φ_p at table point c,
a sample (h, p) of side s gives the object placement (Table V, every template alike)::

    φ_o = φ_p − h,      (x_o, y_o) = c − R(φ_o) p

Templates (samples per element; seed 000 Table V):

- ``surface`` on a planar side (flush, length ≥ pad contact width): h = φ_s, p slides along
  the side with the whole contact on it (one degree of freedom, a line: Fig. 6(c));
- ``surface`` on a convex curved side: the pad is tangent; h sweeps the side's tangent range
  [α_i, α_e], p the tangent point (one degree of freedom, Fig. 6(d));
- ``edge`` with the surface to the *left* (seen facing the object, i.e. on the −h side of
  the edge): the pad is flush at the side's end, h = α_e, p = end point (ρ2, θ2);
  surface to the *right*: h = α_i, p = start point (ρ1, θ1) (fully determined, Fig. 6(a));
  the corner there must turn by at least ``edge_min_turn_rad``; planar sides only (a pad
  tangent to a curved side touches it along one line, with no surface beside an edge);
- ``corner``: a convex vertex with the pad touching it at an angle at least
  ``corner_min_angle_rad`` from both sides: h ∈ [h_in + θ_min, h_out − θ_min], p = vertex
  (one degree of freedom, rotation about the vertex, Fig. 6(b)).

Samples where the pad would cut into another part of the object (a concave stretch, a
protruding neighbour) are dropped: the pad must be a supporting line over its width.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Literal, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from explore.config import load_model
from explore.profile import Arc, Corner, ObjectModel, Profile, Surface, wrap_angle

__all__ = [
    "CURVATURE_CLASSES_M",
    "curvature_classes",
    "classify_radius",
    "readable_classes",
    "ModelConfig",
    "ContactSamples",
    "RecognitionModel",
    "load_models",
    "LIBRARY_PREFIX",
    "library_names",
]

FloatArray = NDArray[np.float64]

#: seed 000 Table III (radius bands per curvature class, overlapping), scaled from the
#: paper's inches (its pad is "about one square inch") to metres: class 0 r > 2.0 in,
#: 1: 0.75–2.2 in, 2: 0.5–0.9 in, 3: 0.3–0.6 in, 4: 0–0.35 in.
_IN = 0.0254
CURVATURE_CLASSES_M: tuple[tuple[float, float], ...] = (
    (2.0 * _IN, math.inf),
    (0.75 * _IN, 2.2 * _IN),
    (0.5 * _IN, 0.9 * _IN),
    (0.3 * _IN, 0.6 * _IN),
    (0.0, 0.35 * _IN),
)

#: object files of the shipped recognition set: ``sim/objects/rec_*.yaml``
LIBRARY_PREFIX = "rec_"


def curvature_classes(radius_m: float) -> frozenset[int]:
    """Every Table III class whose band holds ``radius_m`` (``inf`` for a planar side)."""
    return frozenset(k for k, (lo, hi) in enumerate(CURVATURE_CLASSES_M) if lo <= radius_m <= hi)


def classify_radius(radius_m: float) -> int:
    """The one class a feature extractor reports for a measured radius: the band whose
    centre (in log radius) is nearest among those holding it."""
    ks = sorted(curvature_classes(radius_m))
    if not ks:  # pragma: no cover - the bands cover [0, inf]
        raise ValueError(f"radius {radius_m} fits no curvature class")
    if len(ks) == 1:
        return ks[0]
    r = max(radius_m, 1e-6)

    def dist(k: int) -> float:
        lo, hi = CURVATURE_CLASSES_M[k]
        c = math.sqrt(max(lo, 1e-4) * hi) if math.isfinite(hi) else 2 * lo
        return abs(math.log(r / c))

    return min(ks, key=dist)


def readable_classes(radius_m: float, log_sigma: float = 0.0, k_sigma: float = 3.0) -> frozenset[int]:
    """The classes a side of ``radius_m`` can be *read* as when the measured radius is
    ``radius_m · exp(N(0, log_sigma))``: the bands holding the radius itself and every class
    :func:`classify_radius` reports within ±``k_sigma`` σ of it (a tolerance from the
    feature extractor's σ, like the pose tolerances). ``log_sigma = 0``: Table III alone."""
    out = set(curvature_classes(radius_m))
    if log_sigma > 0 and math.isfinite(radius_m):
        for z in np.linspace(-k_sigma * log_sigma, k_sigma * log_sigma, 61):
            out.add(classify_radius(radius_m * math.exp(float(z))))
    return frozenset(out)


@dataclass(frozen=True)
class ModelConfig:
    """Discretisation and geometry of the templates.

    ``pad_width_m``: length of the pad's active area along the touching line (WTS 0614:
    14 × 3.4 mm). ``spacing_m`` / ``spacing_rad``: sample spacing of the one-DOF
    constraints (seed 000: "the precision ... reflected in terms of the spacings").
    """

    pad_width_m: float = 14 * 0.0034
    spacing_m: float = 0.001
    spacing_rad: float = math.radians(0.5)
    corner_min_angle_rad: float = math.radians(20.0)
    edge_min_turn_rad: float = math.radians(20.0)
    #: the pad may dent the object this much before a sample counts as cutting into it
    clearance_m: float = 3e-4
    #: σ of a measured radius, in log (the feature extractor's; the benchmark's noise), and
    #: how many σ a curved side may be misread by: its classes are :func:`readable_classes`
    radius_log_sigma: float = 0.15
    radius_k_sigma: float = 3.0


FeatureKey = Literal["surface", "edge_left", "edge_right", "corner"]


@dataclass(frozen=True, eq=False)
class ContactSamples:
    """The discretised constraint of one (object, element, template): headings ``h`` (n,)
    and contact points ``p`` (n, 2) in the model frame (home placement)."""

    key: FeatureKey
    #: "s3" (side 3) or "c2" (the corner where side 2 starts)
    label: str
    element: int
    heading: FloatArray
    point: FloatArray
    #: curvature classes the element can be read as (corners: empty)
    classes: frozenset[int]
    #: length of the side available under the pad (flush: side length; edge: side length)
    max_width_m: float
    #: 0: fully determined; 1: one free parameter
    dof: int
    #: "planar", "curved" or "corner": the template used
    template: str
    #: radius of the side (inf for planar and corners), for the discretisation allowance
    radius_m: float = math.inf
    #: discretisation allowances: half the spacing in angle and in position
    half_step_rad: float = 0.0
    half_step_m: float = 0.0

    def __len__(self) -> int:
        return int(len(self.heading))


@dataclass(eq=False)
class RecognitionModel:
    """One known object: profile at home, Table IV surfaces, convex corners, samples."""

    name: str
    profile: Profile
    home: tuple[float, float, float]
    surfaces: list[Surface]
    corners: list[Corner]
    samples: list[ContactSamples]
    config: ModelConfig
    source: Path | None = None
    _by_key: dict[str, list[ContactSamples]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._by_key = {}
        for s in self.samples:
            self._by_key.setdefault(s.key, []).append(s)

    def samples_for(self, key: str) -> list[ContactSamples]:
        return self._by_key.get(key, [])

    @property
    def radius_m(self) -> float:
        """Largest distance of the outline from the model origin."""
        return float(np.max(np.linalg.norm(self.profile.outline(1e-3), axis=1)))

    def placed(self, theta: float, x: float, y: float) -> Profile:
        """The outline moved by the placement (θ, x, y) from home (table frame)."""
        return self.profile.transformed(x, y, theta)

    def table_iv(self) -> list[dict[str, float | str]]:
        """Seed 000 Table IV per surface (home placement), JSON-safe."""
        out: list[dict[str, float | str]] = []
        for s in self.surfaces:
            out.append({
                "surface": f"s{s.index}", "kind": s.kind,
                "rho1": s.start_polar[0], "theta1": s.start_polar[1],
                "rho2": s.end_polar[0], "theta2": s.end_polar[1],
                "alpha_i": s.entrance_angle, "alpha_e": s.exit_angle,
                "curvature": s.curvature, "length": s.length, "orientation": s.orientation,
            })
        return out

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_object(cls, obj: ObjectModel, config: ModelConfig | None = None,
                    source: Path | None = None) -> "RecognitionModel":
        prof = obj.profile()
        if prof is None:
            raise ValueError(f"object '{obj.name}' is not a uniform cross-section prism (shape {obj.shape.type})")
        return cls.from_profile(prof, obj.name, config, source)

    @classmethod
    def from_profile(cls, profile: Profile, name: str, config: ModelConfig | None = None,
                     source: Path | None = None) -> "RecognitionModel":
        cfg = config or ModelConfig()
        home = tuple(profile.home)
        prof = profile.at_home()
        surfaces = prof.surfaces()
        corners = prof.convex_corners()
        samples: list[ContactSamples] = []
        check = _Clearance(prof, cfg)
        for s in surfaces:
            samples.extend(_side_samples(s, cfg, check))
        for c in corners:
            cs = _corner_samples(c, cfg, check)
            if cs is not None:
                samples.append(cs)
        return cls(name, prof, home, surfaces, corners, samples, cfg, source)  # type: ignore[arg-type]


class _Clearance:
    """Does a pad of the configured width, on the line through p with heading h and centred
    on the contact, stay outside the profile (a supporting line)?"""

    def __init__(self, prof: Profile, cfg: ModelConfig) -> None:
        self.prof = prof
        self.cfg = cfg
        self.s = np.linspace(-0.5, 0.5, 13) * cfg.pad_width_m

    def ok(self, h: FloatArray, p: FloatArray, centre_offset_m: FloatArray | float = 0.0) -> NDArray[np.bool_]:
        h = np.atleast_1d(h)
        p = np.atleast_2d(p)
        u = np.stack([np.cos(h), np.sin(h)], axis=-1)
        n_out = np.stack([np.sin(h), -np.cos(h)], axis=-1)
        off = np.broadcast_to(np.asarray(centre_offset_m, dtype=float), h.shape)
        pts = (p[:, None, :] + (self.s[None, :, None] + off[:, None, None]) * u[:, None, :]
               + n_out[:, None, :] * self.cfg.clearance_m)
        inside = self.prof.contains(pts.reshape(-1, 2)).reshape(len(h), -1)
        # any(axis=1) of a 2-D array is an array (numpy's stubs say "or a bool")
        return cast("NDArray[np.bool_]", ~inside.any(axis=1))


def _side_samples(s: Surface, cfg: ModelConfig, check: _Clearance) -> list[ContactSamples]:
    out: list[ContactSamples] = []
    if s.curvature < 0:  # concave: a flat pad cannot be flush or tangent
        return out
    classes = readable_classes(s.radius, cfg.radius_log_sigma, cfg.radius_k_sigma)
    W = cfg.pad_width_m
    lab = f"s{s.index}"
    if s.planar:
        if s.length >= W - 2 * cfg.spacing_m:
            lo, hi = W / 2, max(W / 2, s.length - W / 2)
            n = max(1, int(math.floor((hi - lo) / cfg.spacing_m)) + 1)
            lam = np.linspace(lo, hi, n) if n > 1 else np.array([(lo + hi) / 2])
            u = (s.end - s.start) / s.length
            p = s.start[None, :] + lam[:, None] * u[None, :]
            h = np.full(n, s.orientation)
            ok = check.ok(h, p)
            if ok.any():
                out.append(ContactSamples("surface", lab, s.index, h[ok], p[ok], classes, s.length, 1,
                                          "planar", half_step_m=cfg.spacing_m / 2))
    else:
        arc = s.piece
        assert isinstance(arc, Arc)
        n = max(2, int(math.ceil(abs(arc.sweep) / cfg.spacing_rad)) + 1)
        t = np.linspace(0.0, 1.0, n)
        h = np.asarray(arc.heading_at(t), dtype=float)
        p = arc.point_at(t)
        ok = check.ok(h, p)
        if ok.any():
            out.append(ContactSamples("surface", lab, s.index, h[ok], p[ok], classes, s.length, 1, "curved",
                                      radius_m=s.radius, half_step_rad=cfg.spacing_rad / 2,
                                      half_step_m=s.radius * cfg.spacing_rad / 2))
    # edges: the pad flush at a planar side's end, the outline turning away there (a pad
    # tangent to a curved side touches it along a line only: no surface beside an edge)
    if not s.planar:
        return out
    if s.corner_out >= cfg.edge_min_turn_rad:
        h = np.array([s.exit_angle])
        p = s.end[None, :]
        # the pad lies on the surface side (−h from the edge point) for the contact width
        if check.ok(h, p, centre_offset_m=-min(W, s.length) / 2)[0]:
            out.append(ContactSamples("edge_left", lab, s.index, h, p, classes, s.length, 0,
                                      "planar" if s.planar else "curved", radius_m=s.radius))
    if s.corner_in >= cfg.edge_min_turn_rad:
        h = np.array([s.entrance_angle])
        p = s.start[None, :]
        if check.ok(h, p, centre_offset_m=min(W, s.length) / 2)[0]:
            out.append(ContactSamples("edge_right", lab, s.index, h, p, classes, s.length, 0,
                                      "planar" if s.planar else "curved", radius_m=s.radius))
    return out


def _corner_samples(c: Corner, cfg: ModelConfig, check: _Clearance) -> ContactSamples | None:
    span = c.turn - 2 * cfg.corner_min_angle_rad
    if span <= 0:
        return None
    n = max(2, int(math.ceil(span / cfg.spacing_rad)) + 1)
    h = c.heading_in + cfg.corner_min_angle_rad + np.linspace(0.0, span, n)
    h = np.asarray(wrap_angle(h), dtype=float)
    p = np.repeat(c.point[None, :], n, axis=0)
    ok = check.ok(h, p)
    if not ok.any():
        return None
    return ContactSamples("corner", f"c{c.index}", c.index, h[ok], p[ok], frozenset(), 0.0, 1, "corner",
                          half_step_rad=cfg.spacing_rad / 2)


def library_names() -> list[str]:
    """Names of the shipped recognition objects (``sim/objects/rec_*.yaml``), sorted."""
    d = Path(__file__).resolve().parents[2] / "sim" / "objects"
    return sorted(p.stem for p in d.glob(f"{LIBRARY_PREFIX}*.yaml"))


def load_models(names_or_paths: Iterable[str | Path] | None = None,
                config: ModelConfig | None = None) -> list[RecognitionModel]:
    """Recognition models from object YAML files (shipped names or paths); default: the
    shipped recognition set. Loading goes through the object loader (located errors)."""
    base = Path(__file__).resolve().parents[2] / "sim" / "objects"
    items: Sequence[str | Path] = list(names_or_paths) if names_or_paths is not None else library_names()
    out = []
    for it in items:
        p = Path(it)
        if not p.suffix:
            p = base / f"{it}.yaml"
        obj = load_model(p, ObjectModel)
        if not obj.name:
            obj = obj.model_copy(update={"name": p.stem})
        out.append(RecognitionModel.from_object(obj, config, source=p))
    return out
