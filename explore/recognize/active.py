"""Choosing the next touch (seed 000, sec. VI: "draw conclusions about locations which are
most likely to offer useful constraining features").

The current interpretations are turned into weighted *particles* (object, placement): a
few placement values per interpretation, each interpretation weighing the same. For every
candidate touch (approach lines around the particles, filtered by the arm's reach) the
noise-free outcome under every particle is predicted with the geometric touch model
(:mod:`explore.recognize.touch`): the feature, or none, and the travel to the first
contact. Two outcomes are indistinguishable when they have the same type (and side and
curvature class) and agree within the feature tolerances. The expected number of
interpretations left after the touch is

    E[a] = Σ_p w_p · #{ interpretations I : some particle of I predicts an outcome
                        indistinguishable from particle p's }

and the touch with the smallest E (ties: the shortest travel) is chosen. The baseline
draws approach lines uniformly at random over the object region.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from explore.profile import wrap_angle
from explore.recognize.interpret import Interpretation
from explore.recognize.models import RecognitionModel
from explore.recognize.touch import Touch, TouchModel, touches_placed

__all__ = ["ActiveConfig", "TouchChoice", "particles", "hypotheses", "candidate_touches", "choose_touch",
           "same_touch", "random_touch", "annulus_reach", "Reach"]

Reach = Callable[[Touch], bool]


@dataclass(frozen=True)
class ActiveConfig:
    n_directions: int = 12
    n_offsets: int = 7
    standoff_m: float = 0.05
    max_particles: int = 32
    #: outcome tolerances (should match the features' σ and the interpreter's k)
    k_sigma: float = 3.0
    sigma_m: float = 1e-3
    sigma_angle_rad: float = math.radians(2.0)
    #: weight of outcomes without a feature (see :func:`choose_touch`)
    no_feature_penalty: float = 0.5
    #: particles of one interpretation farther apart than this are different hypotheses
    #: (an interpretation whose placement is not yet determined, e.g. touches on one arc,
    #: still has something to decide; the interpreter's ``pose_tol_*``)
    pose_tol_m: float = 0.005
    pose_tol_rad: float = math.radians(5.0)


@dataclass(frozen=True)
class TouchChoice:
    touch: Touch
    expected_remaining: float
    p_no_feature: float
    n_candidates: int
    #: mean, smallest and largest predicted travel to the first contact (finite ones)
    travel_m: float
    travel_min_m: float = math.inf
    travel_max_m: float = math.inf


def particles(its: Sequence[Interpretation], max_particles: int = 64) -> list[tuple[int, int, NDArray, float]]:
    """(interpretation index, object index, placement (θ, x, y), weight) for up to
    ``max_particles`` particles; each interpretation weighs the same."""
    if not its:
        return []
    its = list(its)[:max_particles]
    per = max(1, max_particles // len(its))
    out = []
    for k, it in enumerate(its):
        vals = it.values
        if len(vals) <= per:
            pick = vals
        else:
            idx = np.unique(np.round(np.linspace(0, len(vals) - 1, per)).astype(int))
            pick = vals[idx]
        w = 1.0 / (len(its) * len(pick))
        for v in pick:
            out.append((k, it.obj, np.asarray(v, float), w))
    return out


def hypotheses(parts: Sequence[tuple[int, int, NDArray, float]], pose_tol_m: float = 0.005,
               pose_tol_rad: float = math.radians(5.0)) -> NDArray[np.int64]:
    """Hypothesis index of every particle: particles of one interpretation share a
    hypothesis while their placements agree within the pose tolerance (greedy, in order)."""
    out = np.zeros(len(parts), dtype=np.int64)
    reps: list[tuple[int, NDArray]] = []
    for k, (ii, _, v, _) in enumerate(parts):
        for h, (ij, r) in enumerate(reps):
            if ij == ii and abs(float(wrap_angle(v[0] - r[0]))) <= pose_tol_rad and math.hypot(v[1] - r[1], v[2] - r[2]) <= pose_tol_m:
                out[k] = h
                break
        else:
            out[k] = len(reps)
            reps.append((ii, v))
    return out


def candidate_touches(parts: Sequence[tuple[int, int, NDArray, float]], models: Sequence[RecognitionModel],
                      cfg: ActiveConfig = ActiveConfig()) -> list[Touch]:
    """Approach lines from ``n_directions`` directions, ``n_offsets`` lateral offsets each,
    spanning the particles' outlines."""
    xy = np.array([p[2][1:] for p in parts])
    centre = xy.mean(axis=0)
    spread = float(np.max(np.linalg.norm(xy - centre, axis=1))) if len(xy) else 0.0
    R = max(m.radius_m for m in {id(models[p[1]]): models[p[1]] for p in parts}.values()) + spread
    out = []
    for ang in np.arange(cfg.n_directions) * 2 * math.pi / cfg.n_directions:
        for s in np.linspace(-R, R, cfg.n_offsets):
            out.append(Touch.towards(centre, float(ang), R + cfg.standoff_m, float(s)))
    return out


def same_touch(a: Touch, b: Touch, pad_width_m: float, cfg: ActiveConfig = ActiveConfig()) -> bool:
    """``a`` repeats ``b``: its direction within half the candidates' angular step and its
    line within a quarter pad width of ``b``'s, so the pad meets the same place the same
    way (the pad spans both lines)."""
    if float(np.dot(a.direction, b.direction)) < math.cos(math.pi / cfg.n_directions):
        return False
    d = np.asarray(b.direction, float)
    r = np.asarray(a.origin, float) - np.asarray(b.origin, float)
    return abs(float(r[0] * d[1] - r[1] * d[0])) < 0.25 * pad_width_m


def choose_touch(its: Sequence[Interpretation], models: Sequence[RecognitionModel],
                 reach: Reach | None = None, cfg: ActiveConfig = ActiveConfig(),
                 touch_model: TouchModel | None = None,
                 exclude: Sequence[Touch] = ()) -> TouchChoice | None:
    """The candidate touch expected to leave the fewest interpretations (``None`` if no
    candidate is reachable or there is nothing to decide).

    Touches in ``exclude`` (made before) are skipped, and so is any candidate that is the
    same touch (:func:`same_touch`): when a touch taught nothing, the interpretations — and
    so the choice — would repeat, and the candidates, laid out round the particles' centre,
    move with every sub-millimetre change of the estimates. Outcomes without a feature are
    penalised by ``no_feature_penalty`` × (number of interpretations): a miss only adds free
    space, which prunes less than the prediction assumes."""
    tm = touch_model or TouchModel(pad_width_m=models[0].config.pad_width_m)
    parts = particles(its, cfg.max_particles)
    if not parts:
        return None
    hyp = hypotheses(parts, cfg.pose_tol_m, cfg.pose_tol_rad)
    n_its = int(hyp.max()) + 1
    def seen(t: Touch) -> bool:
        return any(same_touch(t, e, tm.pad_width_m, cfg) for e in exclude)

    touches = [t for t in candidate_touches(parts, models, cfg) if (reach is None or reach(t)) and not seen(t)]
    if not touches:
        return None
    table = [touches_placed(models[p[1]].profile, p[2], touches, tm) for p in parts]
    w = np.array([p[3] for p in parts])
    tol_xy = cfg.k_sigma * math.sqrt(2) * cfg.sigma_m + 1e-3
    tol_th = cfg.k_sigma * math.sqrt(2) * cfg.sigma_angle_rad
    keys = {"": 0, "surface": 1, "edge_left": 2, "edge_right": 3, "corner": 4}
    onehot = np.eye(n_its, dtype=bool)[hyp]  # (P, n_hypotheses)
    best: TouchChoice | None = None
    best_score: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    for a, t in enumerate(touches):
        outs = [table[i][a] for i in range(len(parts))]
        code = np.array([keys[o[0].key] * 8 + (o[0].curvature_class or 0) if o[0] is not None else 0 for o in outs])
        phi = np.array([o[0].phi_p if o[0] is not None else 0.0 for o in outs])
        xy = np.array([[o[0].x_p, o[0].y_p] if o[0] is not None else [0.0, 0.0] for o in outs])
        D = np.array([o[1] for o in outs])
        fin = np.isfinite(D)
        Df = np.where(fin, D, 0.0)
        same = (code[:, None] == code[None, :]) & (fin[:, None] == fin[None, :])
        same &= np.abs(Df[:, None] - Df[None, :]) <= tol_xy
        same &= np.abs(np.asarray(wrap_angle(phi[:, None] - phi[None, :]))) <= tol_th
        same &= np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1]) <= tol_xy
        alike = (same.astype(np.int32) @ onehot.astype(np.int32)) > 0  # (P, n_its)
        e = float(w @ alike.sum(axis=1))
        p_none = float(w[code == 0].sum())
        travel = float(D[fin].mean()) if fin.any() else math.inf
        cand = TouchChoice(t, e, p_none, n_its, travel, float(D[fin].min()) if fin.any() else math.inf,
                           float(D[fin].max()) if fin.any() else math.inf)
        score = (e + cfg.no_feature_penalty * p_none * n_its, p_none, travel)
        if best is None or score < best_score:
            best, best_score = cand, score
    return best


def random_touch(rng: np.random.Generator, centre: Sequence[float] | NDArray, radius_m: float,
                 standoff_m: float = 0.05) -> Touch:
    """Uniform baseline: a random approach direction and a lateral offset uniform over
    ±``radius_m`` about ``centre``."""
    ang = float(rng.uniform(-math.pi, math.pi))
    s = float(rng.uniform(-radius_m, radius_m))
    return Touch.towards(np.asarray(centre, float), ang, radius_m + standoff_m, s)


def annulus_reach(base_xy: Sequence[float] = (0.0, 0.0), r_min_m: float = 0.3, r_max_m: float = 0.8,
                  travel_m: float = 0.25) -> Reach:
    """A reach test for the arm: the approach start and the point ``travel_m`` along it
    lie within ``[r_min_m, r_max_m]`` of the arm base (a coarse workspace model)."""
    b = np.asarray(base_xy, float)

    def ok(t: Touch) -> bool:
        for p in (t.origin, t.origin + travel_m * t.direction):
            r = float(np.linalg.norm(np.asarray(p) - b))
            if not r_min_m <= r <= r_max_m:
                return False
        return True

    return ok
