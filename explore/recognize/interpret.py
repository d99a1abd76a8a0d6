"""Interpretation of sparse tactile features against object models (seed 000, sec. IV-B/C).

For every feature F_i the :class:`Interpreter` builds the *candidates list*
C_i = {(o_j, s_j, τ_j)}: every object element that can give rise to the feature (type,
side, curvature class, contact width — seed 000's extended features), each with its
*transformation constraint* τ_j, represented as in the paper's implementation: a list of
discretised values (θ, x, y) of the object placement (Table V templates, see
:mod:`explore.recognize.models`), with the spacing of the model's samples.

Then

1. **object consistency**: a candidate survives only if its object has a candidate in
   every other feature;
2. **network consistency** (Mackworth's arc consistency, AC-3): a candidate (o, s, τ) of
   F_i survives only if every other feature F_k keeps some candidate (o, s', τ') of the
   same object with τ ∩ τ' ≠ ∅. Two placement values are "the same" when their difference
   is within the tolerance (seed 000: "comparing this difference to a threshold"); the
   value lists are reduced to the compatible values as they are checked, and whenever a
   feature loses values, the arcs into it are revisited.

Tolerances follow each feature's 1-σ: for values a (of F_i) and b (of F_k),
``|θa − θb| ≤ k·√(σφ_i² + σφ_k²) + steps`` and
``‖ta − tb‖ ≤ k·√(σ_a² + σ_b²) + steps``, where a value's position σ combines the contact
σ and the lever arm of the angle error (σ_a² = σ_i² + (|p|·σφ_i)², |p| the contact's
distance from the model origin) and ``steps`` are the half spacings of the discretisation.

:meth:`Interpreter.interpretations` groups the surviving values into interpretations — one
per object and assignment of elements to features — each with the placement (θ, x, y) from
home of its joint least-squares fit over all features and the free space, ranked by that
fit's χ² (one feature: the value range, ranked by the best value's mismatch).
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any, Sequence, cast

import numpy as np
from numpy.typing import NDArray

from explore.profile import Arc, wrap_angle
from explore.recognize.features import FeatureKind, TactileFeature
from explore.recognize.models import ContactSamples, RecognitionModel

__all__ = ["InterpretConfig", "Candidate", "Interpretation", "Interpreter", "Sweep"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class InterpretConfig:
    """``k_sigma``: how many σ two values may differ and still be the same placement;
    ``width_tol_m``: slack on the contact-width test (object consistency of extended
    features); ``class_slack``: accept a surface whose class set is within this many
    classes of the feature's (0: Table III exactly)."""

    k_sigma: float = 3.0
    width_tol_m: float = 0.004
    class_slack: int = 0
    #: spacing of the outline points tested against free space, m
    free_space_spacing_m: float = 0.002
    #: merge interpretations of one object whose placements agree (different element
    #: labels for the same placement, e.g. an edge point that is also a corner)
    merge_same_pose: bool = True
    #: an interpretation is *determined* when its values spread at most this far from its
    #: placement (a single interpretation may still leave a placement range open, e.g.
    #: three touches on one circular side)
    pose_tol_m: float = 0.005
    pose_tol_rad: float = math.radians(5.0)
    #: joint test of an interpretation: its least-squares χ² must stay below this quantile
    joint_confidence: float = 0.999
    #: the joint fit also keeps the object out of free space (hinge residuals, see
    #: :meth:`Interpreter._refine`)
    fit_free_space: bool = True


@dataclass(frozen=True)
class Sweep:
    """Free space: the pad strip (``width_m`` wide, centred on the line) swept from
    ``origin`` along unit ``direction`` for ``length_m`` touched nothing (a touch's approach
    before its contact, or a whole miss). ``sigma_m``: uncertainty of the travel."""

    origin: tuple[float, float]
    direction: tuple[float, float]
    length_m: float
    width_m: float
    sigma_m: float = 1e-3

    @classmethod
    def of_feature(cls, f: TactileFeature, width_m: float) -> "Sweep | None":
        if f.approach is None:
            return None
        x0, y0, ang, travel = f.approach
        return cls((x0, y0), (math.cos(ang), math.sin(ang)), travel, width_m, f.sigma_m)


@dataclass(eq=False)
class Candidate:
    """(o_j, s_j, τ_j) of one feature: object index, element label, value list."""

    obj: int
    label: str
    template: str
    dof: int
    theta: FloatArray
    t: FloatArray  # (n, 2)
    sigma_xy: FloatArray  # (n,)
    step_rad: float
    step_m: FloatArray  # (n,)
    samples: ContactSamples | None = None
    alive: NDArray[np.bool_] = field(default=None)  # type: ignore[arg-type]  # None: __post_init__ fills it in

    def __post_init__(self) -> None:
        if self.alive is None:
            self.alive = np.ones(len(self.theta), dtype=bool)

    @property
    def n_alive(self) -> int:
        return int(self.alive.sum())


@dataclass
class _Node:
    feature: TactileFeature
    candidates: list[Candidate]

    def alive(self) -> list[Candidate]:
        return [c for c in self.candidates if c.n_alive > 0]

    def objects(self) -> set[int]:
        return {c.obj for c in self.candidates if c.n_alive > 0}


@dataclass
class Interpretation:
    """One consistent interpretation: object, its element per feature, placement from home
    (θ, x, y), the residual (χ² of the joint fit; one feature: the best value's squared
    normalised mismatch; lower is better) and the
    surviving placement values (for the recorder and active touch selection)."""

    object_name: str
    obj: int
    elements: tuple[str, ...]
    theta: float
    x: float
    y: float
    residual: float
    values: FloatArray  # (m, 3) θ, x, y

    @property
    def pose(self) -> tuple[float, float, float]:
        return (self.theta, self.x, self.y)

    @property
    def spread(self) -> tuple[float, float]:
        """(largest angle, largest distance) of the values from the placement."""
        if not len(self.values):
            return (0.0, 0.0)
        dth = np.abs(np.asarray(wrap_angle(self.values[:, 0] - self.theta)))
        dxy = np.hypot(self.values[:, 1] - self.x, self.values[:, 2] - self.y)
        return (float(dth.max()), float(dxy.max()))

    def to_dict(self) -> dict[str, Any]:
        th = self.values[:, 0]
        sp = self.spread
        return {"object": self.object_name, "elements": list(self.elements), "theta": self.theta,
                "spread_rad": sp[0], "spread_m": sp[1],
                "x": self.x, "y": self.y, "residual": self.residual, "n_values": int(len(self.values)),
                "theta_range": [float(th.min()), float(th.max())] if len(th) else None}


class Interpreter:
    """Feed features one at a time (:meth:`add`); read :meth:`interpretations`."""

    def __init__(self, models: Sequence[RecognitionModel], config: InterpretConfig | None = None) -> None:
        if not models:
            raise ValueError("the interpreter needs at least one object model")
        self.models = list(models)
        self.config = config or InterpretConfig()
        self.nodes: list[_Node] = []
        self.sweeps: list[Sweep] = []
        #: wall time of each :meth:`add` up to a consistent network, and of listing the
        #: interpretations after it
        self.update_times_s: list[float] = []
        self.listing_times_s: list[float] = []
        sp = self.config.free_space_spacing_m
        self._outline = [m.profile.point_at(np.arange(0.0, m.profile.perimeter, sp)) for m in self.models]

    # ----------------------------------------------------------------- candidates
    def candidates(self, f: TactileFeature) -> list[Candidate]:
        """C_i for one feature: every matching element of every model, with its value list."""
        out: list[Candidate] = []
        for oi, m in enumerate(self.models):
            for s in m.samples_for(f.key):
                if not self._matches(f, s):
                    continue
                theta = np.asarray(wrap_angle(f.phi_p - s.heading), dtype=float)
                c, si = np.cos(theta), np.sin(theta)
                px, py = s.point[:, 0], s.point[:, 1]
                t = np.stack([f.x_p - (c * px - si * py), f.y_p - (si * px + c * py)], axis=-1)
                lever = np.hypot(px, py)
                sig = np.sqrt(f.sigma_m ** 2 + (lever * f.sigma_angle_rad) ** 2)
                step_m = np.full(len(theta), s.half_step_m) + lever * s.half_step_rad
                out.append(Candidate(oi, s.label, s.template, s.dof, theta, t, sig, s.half_step_rad, step_m, s))
        return out

    def _matches(self, f: TactileFeature, s: ContactSamples) -> bool:
        cfg = self.config
        if f.kind is not FeatureKind.CORNER:
            cls = f.curvature_class
            assert cls is not None
            if not any(abs(cls - k) <= cfg.class_slack for k in s.classes):
                return False
            if s.max_width_m + cfg.width_tol_m < f.width_m:
                return False
        return True

    # ----------------------------------------------------------------- updates
    def add(self, feature: TactileFeature) -> int:
        """Add a feature, enforce free space, object and network consistency; returns the
        number of interpretations. Wall times go to ``update_times_s`` (the network
        update) and ``listing_times_s`` (grouping the interpretations)."""
        t0 = time.perf_counter()
        if not feature.name:
            feature = feature.with_name(f"F{len(self.nodes) + 1:05d}")
        node = _Node(feature, self.candidates(feature))
        self.nodes.append(node)
        changed_old = False
        sw = Sweep.of_feature(feature, self.models[0].config.pad_width_m)
        if sw is not None:
            self.sweeps.append(sw)
            for n in self.nodes[:-1]:
                changed_old |= self._apply_sweep(n, sw)
        for s in self.sweeps:
            self._apply_sweep(node, s)
        self._object_consistency()
        self._network_consistency(new=None if changed_old else len(self.nodes) - 1)
        self.update_times_s.append(time.perf_counter() - t0)
        t1 = time.perf_counter()
        n_interp = len(self.interpretations())
        self.listing_times_s.append(time.perf_counter() - t1)
        return n_interp

    def add_free_space(self, sweep: Sweep) -> int:
        """Add free space (e.g. a touch that met nothing); returns the interpretation count."""
        self.sweeps.append(sweep)
        changed = False
        for n in self.nodes:
            changed |= self._apply_sweep(n, sweep)
        if changed:
            self._object_consistency()
            self._network_consistency()
        return len(self.interpretations())

    def _apply_sweep(self, node: _Node, sw: Sweep) -> bool:
        """Drop the values that put some of the object inside the swept pad strip."""
        d = np.asarray(sw.direction, float)
        u = np.array([d[1], -d[0]])
        o = np.asarray(sw.origin, float)
        k = self.config.k_sigma
        changed = False
        for c in node.candidates:
            if not c.n_alive:
                continue
            ia = np.nonzero(c.alive)[0]
            P = self._outline[c.obj]
            th = c.theta[ia]
            cs, sn = np.cos(th)[:, None], np.sin(th)[:, None]
            wx = cs * P[None, :, 0] - sn * P[None, :, 1] + c.t[ia, 0][:, None] - o[0]
            wy = sn * P[None, :, 0] + cs * P[None, :, 1] + c.t[ia, 1][:, None] - o[1]
            along = wx * d[0] + wy * d[1]
            lat = wx * u[0] + wy * u[1]
            # a value's angle error (≤ k σφ) swings the outline about the feature's contact
            # point: far points move more, so the margin grows with the distance from it
            # (computed only where the plain margin already finds a hit)
            base = (k * np.sqrt(sw.sigma_m ** 2 + c.sigma_xy[ia] ** 2) + c.step_m[ia] + 1e-3)[:, None]
            hit = (along > 0) & (along < sw.length_m - base) & (np.abs(lat) < 0.5 * sw.width_m - base)
            r, q = np.nonzero(hit)
            if len(r):
                lever = np.hypot(wx[r, q] + o[0] - node.feature.x_p, wy[r, q] + o[1] - node.feature.y_p)
                m = k * np.sqrt(sw.sigma_m ** 2 + c.sigma_xy[ia[r]] ** 2 + (lever * node.feature.sigma_angle_rad) ** 2) \
                    + c.step_m[ia[r]] + 1e-3
                still = (along[r, q] < sw.length_m - m) & (np.abs(lat[r, q]) < 0.5 * sw.width_m - m)
                hit[r[~still], q[~still]] = False
            bad = hit.any(axis=1)
            if bad.any():
                c.alive[ia[bad]] = False
                changed = True
        return changed

    def reset(self) -> None:
        self.nodes.clear()
        self.sweeps.clear()

    @property
    def features(self) -> list[TactileFeature]:
        return [n.feature for n in self.nodes]

    def _object_consistency(self) -> None:
        if len(self.nodes) < 2:
            return
        common = set.intersection(*(n.objects() for n in self.nodes))
        for n in self.nodes:
            for c in n.candidates:
                if c.obj not in common:
                    c.alive[:] = False

    def _compatible(self, fa: TactileFeature, a: Candidate, ia: NDArray, fb: TactileFeature,
                    b: Candidate, ib: NDArray) -> NDArray[np.bool_]:
        """(len(ia), len(ib)) matrix: value ia of a is the same placement as value ib of b."""
        k = self.config.k_sigma
        tol_th = k * math.hypot(fa.sigma_angle_rad, fb.sigma_angle_rad) + a.step_rad + b.step_rad
        dth = np.abs(wrap_angle(a.theta[ia][:, None] - b.theta[ib][None, :]))
        ok = dth <= tol_th
        if not ok.any():
            return ok
        dxy = np.hypot(a.t[ia, 0][:, None] - b.t[ib, 0][None, :], a.t[ia, 1][:, None] - b.t[ib, 1][None, :])
        tol = k * np.sqrt(a.sigma_xy[ia][:, None] ** 2 + b.sigma_xy[ib][None, :] ** 2) \
            + a.step_m[ia][:, None] + b.step_m[ib][None, :]
        return ok & (dxy <= tol)

    def _revise(self, i: int, k: int) -> bool:
        """Keep the values of F_i's candidates that some value of F_k (same object) shares."""
        ni, nk = self.nodes[i], self.nodes[k]
        changed = False
        by_obj: dict[int, list[Candidate]] = {}
        for c in nk.candidates:
            if c.n_alive:
                by_obj.setdefault(c.obj, []).append(c)
        for a in ni.candidates:
            if not a.n_alive:
                continue
            others = by_obj.get(a.obj)
            if not others:
                a.alive[:] = False
                changed = True
                continue
            ia = np.nonzero(a.alive)[0]
            keep = np.zeros(len(ia), dtype=bool)
            for b in others:
                ib = np.nonzero(b.alive)[0]
                keep |= self._compatible(ni.feature, a, ia, nk.feature, b, ib).any(axis=1)
                if keep.all():
                    break
            if not keep.all():
                a.alive[ia[~keep]] = False
                changed = True
        return changed

    def _network_consistency(self, new: int | None = None) -> None:
        n = len(self.nodes)
        if n < 2:
            return
        if new is None:
            queue = deque((i, k) for i in range(n) for k in range(n) if i != k)
        else:  # only arcs touching the new node start out inconsistent
            queue = deque([(new, k) for k in range(n) if k != new] + [(i, new) for i in range(n) if i != new])
        queued = set(queue)
        while queue:
            i, k = queue.popleft()
            queued.discard((i, k))
            if self._revise(i, k):
                for j in range(n):
                    if j != i and j != k and (j, i) not in queued:
                        queue.append((j, i))
                        queued.add((j, i))

    # ----------------------------------------------------------------- results
    def counts(self) -> list[int]:
        """Surviving candidates per feature (seed 000's per-feature interpretation counts)."""
        return [len(n.alive()) for n in self.nodes]

    def interpretations(self) -> list[Interpretation]:
        """Ranked interpretations (best first). One feature: one per candidate (its value
        range); several: one per object and element assignment whose values agree."""
        if not self.nodes:
            return []
        # pivot: the feature with the fewest surviving values
        piv = min(range(len(self.nodes)), key=lambda i: sum(c.n_alive for c in self.nodes[i].candidates))
        fp = self.nodes[piv].feature
        groups: dict[tuple[int, tuple[str, ...]], list[tuple[float, FloatArray]]] = {}
        for a in self.nodes[piv].alive():
            ia = np.nonzero(a.alive)[0]
            labels = np.empty((len(ia), len(self.nodes)), dtype=object)
            labels[:, piv] = a.label
            resid = np.zeros(len(ia))
            sums = np.stack([np.cos(a.theta[ia]), np.sin(a.theta[ia]), a.t[ia, 0], a.t[ia, 1]], axis=1)
            wsum = np.ones(len(ia))
            ok = np.ones(len(ia), dtype=bool)
            for k, nk in enumerate(self.nodes):
                if k == piv:
                    continue
                best = np.full(len(ia), np.inf)
                best_lab = np.empty(len(ia), dtype=object)
                best_val = np.zeros((len(ia), 4))
                for b in nk.alive():
                    if b.obj != a.obj:
                        continue
                    ib = np.nonzero(b.alive)[0]
                    comp = self._compatible(fp, a, ia, nk.feature, b, ib)
                    if not comp.any():
                        continue
                    d2 = self._norm_d2(fp, a, ia, nk.feature, b, ib)
                    d2 = np.where(comp, d2, np.inf)
                    j = np.argmin(d2, axis=1)
                    dj = d2[np.arange(len(ia)), j]
                    better = dj < best
                    best[better] = dj[better]
                    best_lab[better] = b.label
                    bj = ib[j[better]]
                    best_val[better] = np.stack([np.cos(b.theta[bj]), np.sin(b.theta[bj]), b.t[bj, 0], b.t[bj, 1]], axis=1)
                ok &= np.isfinite(best)
                labels[:, k] = best_lab
                resid = resid + np.where(np.isfinite(best), best, 0.0)
                sums = sums + best_val
                wsum = wsum + 1
            for r in np.nonzero(ok)[0]:
                key = (a.obj, tuple(labels[r]))
                m = sums[r] / wsum[r]
                val = np.array([math.atan2(m[1], m[0]), m[2], m[3]])
                groups.setdefault(key, []).append((float(resid[r]), val))
        out = []
        for (obj, labs), items in groups.items():
            res = np.array([r for r, _ in items])
            vals = np.array([v for _, v in items])
            bi = int(np.argmin(res))
            score = float(res[bi])
            if len(self.nodes) > 1:
                # placement: the joint least-squares fit over all features and free space;
                # rank: its χ² (not the pairwise distance of the best grid sample)
                (th, x, y), chi2, dof = self._refine(obj, labs, vals[bi], vals)
                if dof > 0 and chi2 > self._chi2_limit(dof):
                    continue  # no placement fits all features jointly
                score = chi2
            else:
                th, x, y = vals[bi]
            out.append(Interpretation(self.models[obj].name, obj, labs, float(th), float(x), float(y),
                                      score, vals))
        out.sort(key=lambda it: (it.residual, it.object_name, it.elements))
        if self.config.merge_same_pose:
            out = self._merge(out)
        return out

    def _chi2_limit(self, dof: int) -> float:
        from scipy.stats import chi2  # deferred: scipy.stats: 0.8 s to import, only for a fit's test

        return float(chi2.ppf(self.config.joint_confidence, dof))

    def _refine(self, obj: int, labels: tuple[str, ...], start: FloatArray,
                values: FloatArray | None = None) -> tuple[FloatArray, float, int]:
        """Least-squares placement for one assignment of elements to features (each
        feature's residuals normalised by its σ), started from the best value; returns
        (placement, χ² of the normalised residuals, degrees of freedom). The pairwise
        tolerances of the network are loose where angle errors swing a lever arm; this
        joint fit is the final test (seed 000: "usually only one object placement ...
        will meet the constraints imposed by all the features").

        Long because the residual functions (free space, each feature by its template) are
        closures over the assignment's arrays, defined where the fit uses them."""
        from scipy.optimize import least_squares  # deferred: scipy.optimize: heavy, only for a fit

        m = self.models[obj]
        terms = []
        for node, lab in zip(self.nodes, labels, strict=False):
            cs = next((c.samples for c in node.candidates if c.obj == obj and c.label == lab), None)
            if cs is None:
                return start, 0.0, 0
            terms.append((node.feature, cs))

        # free space (every sweep: the pad strip before its contact, or a whole miss): one
        # hinge residual per sweep, the deepest outline point inside the strip over its σ
        # (the travel's and the contact's: √2 σ), 0 when the strip is clear
        P = self._outline[obj]
        sweeps = [sw for sw in self.sweeps if sw.length_m > 0]
        if sweeps and self.config.fit_free_space:
            SO = np.array([sw.origin for sw in sweeps], float)
            SD = np.array([sw.direction for sw in sweeps], float)
            SU = np.stack([SD[:, 1], -SD[:, 0]], axis=1)
            SL = np.array([sw.length_m for sw in sweeps])[:, None]
            SW = 0.5 * np.array([sw.width_m for sw in sweeps])[:, None]
            SS = np.array([math.hypot(sw.sigma_m, 1e-3) for sw in sweeps])
        else:
            sweeps = []

        def free(R: FloatArray, t: FloatArray) -> FloatArray:
            W = P @ R.T + t  # (n, 2) outline in the world
            rel = W[None, :, :] - SO[:, None, :]  # (S, n, 2)
            along = np.einsum("snk,sk->sn", rel, SD)
            lat = np.abs(np.einsum("snk,sk->sn", rel, SU))
            depth = np.minimum(np.minimum(along, SL - along), SW - lat)
            return np.maximum(depth.max(axis=1), 0.0) / SS

        def resid(v: FloatArray) -> FloatArray:
            th, x, y = v
            c, s = math.cos(th), math.sin(th)
            R = np.array([[c, -s], [s, c]])
            t = np.array([x, y])
            out: list[float] = list(free(R, t)) if sweeps else []
            for f, cs in terms:
                cp = f.point
                if cs.template == "corner" or cs.dof == 0:  # corner, edge: the point itself
                    q = R @ cs.point[0] + t
                    out.extend((cp - q) / f.sigma_m)
                    if cs.dof == 0:
                        out.append(float(wrap_angle(f.phi_p - th - cs.heading[0])) / f.sigma_angle_rad)
                elif cs.template == "planar":
                    side = m.surfaces[cs.element]
                    a = R @ side.start + t
                    hd = th + side.orientation
                    nrm = np.array([math.sin(hd), -math.cos(hd)])
                    out.append(float(nrm @ (cp - a)) / f.sigma_m)
                    out.append(float(wrap_angle(f.phi_p - hd)) / f.sigma_angle_rad)
                else:  # curved: on the circle, pad tangent there
                    arc = cast(Arc, m.surfaces[cs.element].piece)  # a curved surface's piece
                    cc = R @ arc.centre + t
                    r = cp - cc
                    out.append((float(np.linalg.norm(r)) - arc.radius) / f.sigma_m)
                    out.append(float(wrap_angle(f.phi_p - math.atan2(r[1], r[0]) - math.pi / 2)) / f.sigma_angle_rad)
            return np.array(out)

        r0 = resid(np.asarray(start, float))
        dof = len(r0) - len(sweeps) - 3  # a hinge is 0 for a clear strip: no degree of freedom
        try:
            sol = least_squares(resid, np.asarray(start, float), method="lm" if len(r0) >= 3 else "trf",
                                x_scale=[0.05, 0.005, 0.005], max_nfev=60)
        except ValueError:
            return start, float(r0 @ r0), dof
        v = sol.x
        chi2 = float(sol.fun @ sol.fun)
        # keep the refinement only if it stays near the consistent values (any of them: a
        # placement that slides along a side may move far from the start value)
        near = np.asarray(start, float)[None, :] if values is None else np.asarray(values, float)
        dth = np.abs(np.asarray(wrap_angle(near[:, 0] - v[0])))
        if not ((dth <= math.radians(10)) & (np.hypot(near[:, 1] - v[1], near[:, 2] - v[2]) <= 0.01)).any():
            return start, float(r0 @ r0), dof
        return np.array([float(wrap_angle(v[0])), v[1], v[2]]), chi2, dof

    def _merge(self, its: list[Interpretation]) -> list[Interpretation]:
        """Keep the best of interpretations of one object at the same placement."""
        fs = self.features
        k = self.config.k_sigma
        sth = k * max(f.sigma_angle_rad for f in fs) * math.sqrt(2) + math.radians(0.5)
        sxy = k * max(f.sigma_m for f in fs) * math.sqrt(2) + 0.002
        kept: list[Interpretation] = []
        for it in its:
            if any(o.obj == it.obj and abs(float(wrap_angle(o.theta - it.theta))) <= sth
                   and math.hypot(o.x - it.x, o.y - it.y) <= sxy for o in kept):
                continue
            kept.append(it)
        return kept

    def _norm_d2(self, fa: TactileFeature, a: Candidate, ia: NDArray, fb: TactileFeature,
                 b: Candidate, ib: NDArray) -> FloatArray:
        sth = math.hypot(fa.sigma_angle_rad, fb.sigma_angle_rad) + a.step_rad + b.step_rad
        dth = np.asarray(wrap_angle(a.theta[ia][:, None] - b.theta[ib][None, :]))
        dxy2 = (a.t[ia, 0][:, None] - b.t[ib, 0][None, :]) ** 2 + (a.t[ia, 1][:, None] - b.t[ib, 1][None, :]) ** 2
        sxy2 = a.sigma_xy[ia][:, None] ** 2 + b.sigma_xy[ib][None, :] ** 2 + (a.step_m[ia][:, None] + b.step_m[ib][None, :]) ** 2
        return (dth / sth) ** 2 + dxy2 / sxy2

    def resolved(self, its: list[Interpretation] | None = None) -> Interpretation | None:
        """The interpretation if exactly one remains and its placement is determined."""
        its = self.interpretations() if its is None else its
        if len(its) != 1:
            return None
        th, xy = its[0].spread
        return its[0] if th <= self.config.pose_tol_rad and xy <= self.config.pose_tol_m else None

    def summary(self) -> dict[str, Any]:
        its = self.interpretations()
        return {"features": [n.feature.to_dict() for n in self.nodes], "candidates": self.counts(),
                "count": len(its), "interpretations": [i.to_dict() for i in its[:20]]}
