"""``explore bench interpret``: model-based interpretation of sparse tactile features
(seed 000) over random placements of the 9 ``rec_*`` objects, with uniform and active
choice of touches.

Per trial one object of the set is placed with a uniform rotation and its origin uniform
in a 40 × 40 mm square about the region centre (0.55, 0) m. Touches are approach lines in
the table plane (:mod:`explore.recognize.touch`: a 47.6 mm pad with a compliant wrist);
their features are generated geometrically from the true placed profile — a PyBullet run
per touch for hundreds of trials would take hours — with noise of the size the haptic layer
measures (seed 003: TS contact error ≈ 2 mm at 6 mm taxel distance; here 3.4 mm taxels):

- contact point: N(0, σ = 1 mm) per axis; pad heading φ_p: N(0, σ = 1.5°);
- contact width: N(0, 1 mm); travel to the first contact: N(0, 1 mm);
- radius of a curved side: × exp(N(0, 0.15)), then classified (Table III); flat sides read
  as class 0.

Each feature is given to the interpreter with those σ (its tolerances). A touch that met
nothing, or met the object without a readable feature, adds free space (the swept pad
strip) instead.

Figures: ``table_vi`` — interpretation counts after 1, 2, 3 features (median over trials
and one typical trial, Table VI style, with each feature's count alone);
``accuracy_at_3`` — fraction of uniform-touch trials whose best-ranked interpretation after
3 features has the right identity and a pose within 5 mm and 5° (``unique_at_3``: that it
is also the only one); ``mean_touches_uniform`` / ``mean_touches_active`` — touches
(misses included) until exactly one interpretation remains and it is correct, a trial that
does not get there within the budget counting as the budget; ``ms_per_update`` — mean wall
time of adding one feature to the network (candidates, free space, object and network
consistency).
"""
from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from explore.app.progress import Stages
from explore.profile import wrap_angle
from explore.recognize.active import ActiveConfig, choose_touch, random_touch
from explore.recognize.features import FeatureKind, TactileFeature
from explore.recognize.interpret import Interpreter, Sweep
from explore.recognize.models import RecognitionModel, classify_radius, load_models
from explore.recognize.touch import Touch, TouchModel, touch_result

__all__ = ["bench_interpret", "NoiseModel", "run_trial"]

CENTRE = np.array([0.55, 0.0])
HALF_SPREAD_M = 0.02
BUDGET = 15
SIGMA_M = 1e-3
SIGMA_ANGLE_RAD = math.radians(1.5)
RADIUS_LOG_SIGMA = 0.15
POS_TOL_M = 0.005
ANG_TOL_RAD = math.radians(5.0)


class NoiseModel:
    """Noise of a simulated contact (module docstring)."""

    def __init__(self, rng: np.random.Generator, sigma_m: float = SIGMA_M,
                 sigma_angle_rad: float = SIGMA_ANGLE_RAD) -> None:
        self.rng = rng
        self.sigma_m = sigma_m
        self.sigma_angle_rad = sigma_angle_rad

    def feature(self, f: TactileFeature, true_radius_m: float | None) -> TactileFeature:
        r = self.rng
        cls = f.curvature_class
        if f.kind is FeatureKind.SURFACE and true_radius_m is not None and math.isfinite(true_radius_m):
            cls = classify_radius(true_radius_m * math.exp(r.normal(0.0, RADIUS_LOG_SIGMA)))
        app = f.approach
        if app is not None:
            app = (app[0], app[1], app[2], app[3] + float(r.normal(0.0, self.sigma_m)))
        return replace(f, phi_p=float(wrap_angle(f.phi_p + r.normal(0.0, self.sigma_angle_rad))),
                       x_p=f.x_p + float(r.normal(0.0, self.sigma_m)), y_p=f.y_p + float(r.normal(0.0, self.sigma_m)),
                       width_m=max(0.0, f.width_m + float(r.normal(0.0, self.sigma_m))),
                       curvature_class=cls, sigma_m=self.sigma_m, sigma_angle_rad=self.sigma_angle_rad,
                       approach=app)


def _true_radius(prof: Any, f: TactileFeature) -> float | None:
    if f.kind is not FeatureKind.SURFACE:
        return None
    _, _, _, k = prof.closest(np.array([[f.x_p, f.y_p]]))
    return float(prof.pieces[int(k[0])].radius)


def _correct(it: Any, obj: int, pose: np.ndarray) -> bool:
    return (it.obj == obj and abs(float(wrap_angle(it.theta - pose[0]))) <= ANG_TOL_RAD
            and math.hypot(it.x - pose[1], it.y - pose[2]) <= POS_TOL_M)


def run_trial(models: list[RecognitionModel], obj: int, pose: np.ndarray, strategy: str,
              rng: np.random.Generator, first: Touch, tm: TouchModel, acfg: ActiveConfig,
              budget: int = BUDGET, min_features: int = 0) -> dict[str, Any]:
    """One trial: touch until one interpretation remains (and at least ``min_features``
    features are in) or the budget is spent."""
    prof = models[obj].placed(*pose)
    noise = NoiseModel(rng)
    interp = Interpreter(models)
    radius = max(m.radius_m for m in models)
    counts: list[int] = []
    feats: list[TactileFeature] = []
    correct_at: list[bool] = []
    touches_to_unique = None
    unique_correct = False
    choose_s: list[float] = []
    made: list[Touch] = []
    for n_touch in range(1, budget + 1):
        if n_touch == 1:
            t = first
        elif strategy == "active" and interp.nodes:
            tc = time.perf_counter()
            ch = choose_touch(interp.interpretations(), models, None, acfg, tm, exclude=made)
            choose_s.append(time.perf_counter() - tc)
            t = ch.touch if ch is not None else random_touch(rng, CENTRE, radius)
        else:
            t = random_touch(rng, CENTRE, radius)
        made.append(t)
        f, D = touch_result(prof, t, tm)
        if f is None:
            length = D if math.isfinite(D) else 2 * radius + 0.1
            interp.add_free_space(Sweep(tuple(t.origin), tuple(t.direction), length, tm.pad_width_m, SIGMA_M))
        else:
            f = replace(f, approach=(float(t.origin[0]), float(t.origin[1]),
                                     math.atan2(t.direction[1], t.direction[0]), D))
            f = noise.feature(f, _true_radius(prof, f))
            interp.add(f)
            feats.append(f)
        its = interp.interpretations()
        if f is not None:
            counts.append(len(its))
            correct_at.append(bool(its) and _correct(its[0], obj, pose))
        if interp.nodes and interp.resolved(its) is not None and touches_to_unique is None:
            touches_to_unique = n_touch
            unique_correct = _correct(its[0], obj, pose)
        if touches_to_unique is not None and len(feats) >= min_features:
            break
        if interp.nodes and not its:
            break  # the truth was lost (a misread feature): nothing more to learn
    return {"counts": counts, "features": feats, "correct_at": correct_at,
            "touches_to_unique": touches_to_unique, "unique_correct": unique_correct,
            "update_s": list(interp.update_times_s), "listing_s": list(interp.listing_times_s),
            "choose_s": choose_s}


def _alone_count(models: list[RecognitionModel], f: TactileFeature) -> int:
    it = Interpreter(models)
    return it.add(replace(f, approach=None))


def bench_interpret(trials: int = 200, seed: int = 0, progress: bool = True) -> dict[str, Any]:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    with Stages("bench interpret", enabled=progress) as bar:
        return _bench_interpret(trials, seed, bar)


def _bench_interpret(trials: int, seed: int, bar: Any) -> dict[str, Any]:
    step = bar.stage("loading the models", total=trials, unit="trials")
    models = load_models()
    tm = TouchModel(pad_width_m=models[0].config.pad_width_m)
    acfg = ActiveConfig(sigma_m=SIGMA_M, sigma_angle_rad=SIGMA_ANGLE_RAD)
    master = np.random.default_rng(seed)
    radius = max(m.radius_m for m in models)
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    step.update(description="trials, uniform and active touches")
    for _ in range(trials):
        rs = master.spawn(3)
        obj = int(rs[0].integers(len(models)))
        pose = np.array([rs[0].uniform(-math.pi, math.pi), *(CENTRE + rs[0].uniform(-HALF_SPREAD_M, HALF_SPREAD_M, 2))])
        first = random_touch(rs[0], CENTRE, radius)
        # the uniform run goes on to 3 features even when unique earlier (accuracy_at_3)
        uni = run_trial(models, obj, pose, "uniform", rs[1], first, tm, acfg, min_features=3)
        act = run_trial(models, obj, pose, "active", rs[2], first, tm, acfg)
        rows.append({"obj": obj, "pose": pose, "uniform": uni, "active": act})
        step.advance()
    step.update(description="summarising")
    wall = time.perf_counter() - t0

    def touches(r: dict) -> int:
        return r["touches_to_unique"] if (r["touches_to_unique"] is not None and r["unique_correct"]) else BUDGET

    # accuracy at 3 features needs 3 features: extend uniform runs that stopped early
    acc3, uniq3, n3 = 0, 0, 0
    counts3: list[list[int]] = []
    for r in rows:
        u = r["uniform"]
        n3 += len(u["counts"]) >= 3
        if len(u["counts"]) < 3:  # the truth was lost or the budget spent: a failure
            continue
        c, ok = u["counts"][:3], u["correct_at"][:3]
        counts3.append(c)
        acc3 += ok[2]
        uniq3 += ok[2] and c[2] == 1
    med = np.median(np.array(counts3), axis=0).tolist() if counts3 else []
    typical = _typical(models, rows, tm, med)
    upd = [s for r in rows for strat in ("uniform", "active") for s in r[strat]["update_s"]]
    ch = [s for r in rows for s in r["active"]["choose_s"]]
    lst = [s for r in rows for strat in ("uniform", "active") for s in r[strat]["listing_s"]]
    return {
        "trials": trials,
        "objects": [m.name for m in models],
        "noise": {"sigma_m": SIGMA_M, "sigma_angle_deg": math.degrees(SIGMA_ANGLE_RAD),
                  "radius_log_sigma": RADIUS_LOG_SIGMA, "pad_width_m": tm.pad_width_m},
        "table_vi": {"median_counts_after_1_2_3": med, "typical_trial": typical},
        "accuracy_at_3": acc3 / trials,
        "unique_at_3": uniq3 / trials,
        "trials_with_3_features": n3,
        "mean_touches_uniform": float(np.mean([touches(r["uniform"]) for r in rows])),
        "mean_touches_active": float(np.mean([touches(r["active"]) for r in rows])),
        "unique_correct_uniform": float(np.mean([r["uniform"]["unique_correct"] for r in rows])),
        "unique_correct_active": float(np.mean([r["active"]["unique_correct"] for r in rows])),
        "touch_budget": BUDGET,
        "ms_per_update": 1e3 * float(np.mean(upd)) if upd else None,
        "ms_per_update_median": 1e3 * float(np.median(upd)) if upd else None,
        "ms_per_listing": 1e3 * float(np.mean(lst)) if lst else None,
        "ms_per_active_choice": 1e3 * float(np.mean(ch)) if ch else None,
        "wall_s": wall,
    }


def _typical(models: list[RecognitionModel], rows: list[dict], tm: TouchModel, med: list[float]) -> list[dict]:
    best, bd = None, math.inf
    for r in rows:
        c = r["uniform"]["counts"][:3]
        if len(c) < 3 or c[2] != 1 or not r["uniform"]["correct_at"][2]:
            continue
        d = sum(abs(math.log((a + 1) / (b + 1))) for a, b in zip(c, med, strict=False))
        if d < bd:
            best, bd = r, d
    if best is None:
        return []
    feats = [f.with_name(f"F{k + 1:05d}") for k, f in enumerate(best["uniform"]["features"][:3])]
    out = [{"features": f.name, "type": f.type_label, "theta_p": round(f.phi_p, 2), "x_p": round(f.x_p, 3),
            "y_p": round(f.y_p, 3), "interpretations": _alone_count(models, f)} for f in feats]
    it = Interpreter(models)
    for k, f in enumerate(feats):
        n = it.add(f)
        if k >= 1:
            out.append({"features": " & ".join(g.name for g in feats[:k + 1]), "type": "",
                        "interpretations": n})
    out.append({"object": models[best["obj"]].name, "true_pose": [round(float(v), 4) for v in best["pose"]]})
    return out
