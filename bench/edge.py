"""``explore bench edge``: seed 003, sections 4.2-4.4, on one straight edge in space.

The edge is the highest long edge of the box of scene ``box_edge_tilted`` (rolled 20°,
pitched 10°, turned 30°); its true end points come from the scene file. Each configuration
runs ``reps`` times with different seeds (sensor noise) and start points (uniform over the
middle 30 % of the edge):

- ``discrete_ts``: discrete_edge_track, tactile sensor only, 10° initial misalignment;
- ``discrete_fts``: the same with the F/T sensor only;
- ``discrete_combined``: both sensors, 25° initial misalignment (above the critical angle);
- ``continuous``: continuous_edge_follow from a 10° misalignment (its default feed of
  4 cm/s while the force is in band; the return leg at 20 cm/s off the object);
- ``discrete_fts_datasheet``: ``discrete_fts`` with the datasheet model of the F/T sensor.

The F/T sensor of every other case is ``ftc50_40_drift`` (``FT_SENSOR``): the FTC 50-40 with
a wandering zero calibrated so that sec. 4.1's experiment (``explore bench contacts``) gives
the paper's 6 mm FTS-contact error. The datasheet model (white noise, a fixed calibration
matrix) gives 1.2 mm there, and FTS-contacts that scatter 0.3 mm about the edge in tracking:
FTS-only scores then come out nearly as good as TS ones, unlike the paper's (≈ 5 vs ≈ 9).
The tactile cases do not use the F/T torques for contacts, so the drift hardly touches them.

The pad normal is rolled 10° about the edge from the faces' bisector towards the world's −z
(see ``ROLL_DEG``). Misalignment φ: the pad's long axis is pitched by φ out of the edge direction (about the
pad's y axis — the angle the tactile sensor's critical angle limits, seed 003 4.1) and
turned by φ/2 in the pad plane. Per configuration: runs, successes and, over the successful
runs, the mean alignment scores of the contacts (XY and Z for the 2-Point and the Local
estimate, 0-10, seed 003 4.2.2), the error of the fitted edge direction and end points
against the truth, sim time and the largest F/T force; ``contact_error_mm`` is the mean
distance of the contacts from the true edge (bias and scatter), ``contact_scatter_mm`` the
RMS distance of the contacts from the fitted line (scatter only: what the scores feel). ``continuous_bent_bar`` follows the
bar of scene ``bent_bar`` and fits the radius of its bend (seed 001, 4.3.6).
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from bench.combined import BOUND, contact_kind, handover
from explore.app.progress import Stages
from explore.types import Pose
from skills.geometry import fit_circle
from skills.testing import SceneSession, SceneTruth, distance_to_segment, pose_over_edge

__all__ = ["bench_edge", "CONFIGS"]

CONFIGS: dict[str, dict[str, Any]] = {
    "discrete_ts": {"skill": "discrete_edge_track", "params": {"sensors": "ts"}, "misalign_deg": 10.0},
    "discrete_fts": {"skill": "discrete_edge_track", "params": {"sensors": "fts"}, "misalign_deg": 10.0},
    "discrete_combined": {"skill": "discrete_edge_track", "params": {"sensors": "combined"}, "misalign_deg": 25.0},
    "continuous": {"skill": "continuous_edge_follow", "params": {}, "misalign_deg": 10.0},
    # the F/T-only case again with the datasheet model of the sensor (no zero drift)
    "discrete_fts_datasheet": {"skill": "discrete_edge_track", "params": {"sensors": "fts"}, "misalign_deg": 10.0,
                               "ft_sensor": "ftc50_40"},
}
#: The F/T sensor of the experiments: the FTC 50-40 with the zero drift calibrated on the
#: paper's measured FTS-contact error (sec. 4.1, 6 mm; ``sim/sensors/ftc50_40_drift.yaml``).
#: The datasheet model alone gives 1.2 mm there, and FTS-contacts nearly as good as TS ones.
FT_SENSOR = "ftc50_40_drift"
SCORES = ("xy_2point", "z_2point", "xy_local", "z_local")
#: The pad normal is rolled this far about the edge from the faces' bisector towards the
#: world's −z (still a pure edge contact: within 45° of the bisector of a 90° edge): with the
#: bisector itself the iiwa's elbow (joint 4) is within 3° of its limit at the edge's upper
#: end (with 10°, 9°). More roll raises the tactile sensor's critical angle on this edge
#: (a shallower face beside the edge widens the imprint): 20-25° unrolled and at 10°,
#: 25-30° at 25° (8 N).
ROLL_DEG = 10.0


def _kinds(tr: Any) -> list[str]:
    """"TS" / "FTS" / "BOUND" of each contact of a skill trace (:func:`bench.combined.contact_kind`)."""
    return [contact_kind({"kind": c.kind.value, "features": c.features}) for c in tr.contacts]


def _mean(xs: list[float | None]) -> float | None:
    vals = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.mean(vals)) if vals else None


def _edge_errors(edge: dict[str, Any], a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    s, t = np.array(edge["start"]), np.array(edge["end"])
    if np.linalg.norm(s - a) + np.linalg.norm(t - b) > np.linalg.norm(s - b) + np.linalg.norm(t - a):
        s, t = t, s
    d = (b - a) / np.linalg.norm(b - a)
    ang = math.degrees(math.acos(min(1.0, abs(float(np.dot(edge["direction"], d))))))
    return ang, 0.5 * (float(np.linalg.norm(s - a)) + float(np.linalg.norm(t - b))) * 1e3


def region_prior(truth: SceneTruth, rng: np.random.Generator, scale: float = 3.0,
                 displace_m: float = 0.03) -> dict[str, list[float]]:
    """A coarse prior of where the scene's first object is, as a user knows it: an
    axis-aligned box ``scale`` times the object's world extent around it, its centre moved
    by up to ``displace_m`` in a random direction (``find_edge``'s region)."""
    o = truth.object()
    half = np.asarray(o.model.shape.size, dtype=float) / 2.0
    corners = np.array([o.pose.transform_point(half * np.array([sx, sy, sz]))
                        for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    v = rng.normal(size=3)
    centre = 0.5 * (lo + hi) + v / np.linalg.norm(v) * displace_m * float(rng.uniform(0.0, 1.0))
    return {"region_center": centre.tolist(), "region_size": (scale * (hi - lo)).tolist()}


def _one_run(name: str, cfg: dict[str, Any], seed: int, step_m: float,
             ft_sensor: str = FT_SENSOR, start_from: str = "edge") -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    with SceneSession("box_edge_tilted", seed=seed, ft_sensor=cfg.get("ft_sensor", ft_sensor)) as s:
        a, b, out = s.truth.highest_long_edge()
        phi = cfg["misalign_deg"]
        found: Any = None
        if start_from == "find_edge":  # from the home pose, a coarse region prior only
            s.runtime.settle(0.05)
            found = s.run("find_edge", {**region_prior(s.truth, rng), "tilt_deg": phi}, timeout_s=300.0)
            if found.status.value != "SUCCESS":
                return {"seed": seed, "success": False, "failure": f"find_edge: {found.failure}",
                        "sim_time_s": found.sim_time_s, "wall_time_s": found.wall_time_s,
                        "max_force_n": found.max_force_n, "contacts": 0, "kinds": ""}
        else:
            start = pose_over_edge(a, b, out, at=float(rng.uniform(0.35, 0.65)), pitch_deg=phi, yaw_deg=phi / 2,
                                   roll_deg=ROLL_DEG)
            s.place_pad(start)
        params = dict(cfg["params"])
        if cfg["skill"] == "discrete_edge_track":
            params["step_m"] = step_m
        tr = s.run(cfg["skill"], params, timeout_s=900.0)
    run: dict[str, Any] = {"seed": seed, "success": tr.status.value == "SUCCESS", "failure": tr.failure,
                           "sim_time_s": tr.sim_time_s, "wall_time_s": tr.wall_time_s,
                           "max_force_n": tr.max_force_n, "contacts": len(tr.contacts),
                           "kinds": "".join({"TS": "T", "FTS": "F"}.get(k, "B") for k in _kinds(tr))}
    if found is not None:  # the edge found may be any of the box's: judge against the nearest true edge
        run["find_edge_sim_time_s"] = found.sim_time_s
        run["sim_time_s"] += found.sim_time_s
        run["max_force_n"] = max(run["max_force_n"], found.max_force_n)
        if tr.outputs.edges:
            e = tr.outputs.edges[-1]
            mid = 0.5 * (np.asarray(e["start"]) + np.asarray(e["end"]))
            a, b = min(s.truth.box_edges(), key=lambda ab: distance_to_segment(mid, ab[0], ab[1]))
    scores = [x for x in tr.values.get("scores", []) if x.get("z_2point") is not None]
    for k in SCORES:
        run[k] = _mean([x[k] for x in scores])
    if tr.outputs.edges:
        run["direction_error_deg"], run["endpoint_error_mm"] = _edge_errors(tr.outputs.edges[-1], a, b)
        run["contact_scatter_mm"] = 1e3 * float(tr.outputs.edges[-1]["rms_m"])
    run["contact_error_mm"] = _mean([1e3 * distance_to_segment(c.position_w, a, b) for c in tr.contacts])
    # bounds (TS-contacts cut off by the taxel array) count as neither, as in bench combined
    before, _, lost = handover(_kinds(tr))
    run["fts_contacts_before_ts"], run["ts_lost"] = before, int(lost)
    run["bounds"] = _kinds(tr).count(BOUND)
    if cfg["skill"] == "continuous_edge_follow":
        run["phases"] = [p["name"] for p in tr.values.get("phases", [])]
    return run


def _summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r["success"]]
    out: dict[str, Any] = {"runs": len(runs), "successes": len(ok)}
    for k in SCORES + ("direction_error_deg", "endpoint_error_mm", "contact_error_mm", "contact_scatter_mm",
                       "sim_time_s"):
        out[k] = _mean([r.get(k) for r in ok])
    out["max_force_n"] = max((r["max_force_n"] for r in runs), default=None)
    out["per_run"] = runs
    return out


def _bend_radius(points: np.ndarray, top: np.ndarray) -> float | None:
    """Radius of the bend of a followed bar: a circle fitted to the contacts nearest to the
    bend's chords of the true top edge ``top`` (a polyline: a straight part, the bend's chords,
    a straight part). Selecting the contacts by their own local curvature instead (above half
    its peak, over 30 mm chords) made the figure hang on which few contacts passed: 0.254 and
    0.291 m for two runs of the same follow with 70 and 69 contacts, mean contact errors 1.24
    and 1.23 mm (the pad's backing split into cells between them); over the true arc both
    give 0.254-0.256 m."""
    if len(points) < 8 or len(top) < 4:
        return None
    nearest = np.array([int(np.argmin([distance_to_segment(p, top[i], top[i + 1]) for i in range(len(top) - 1)]))
                        for p in points])
    on_bend = (nearest > 0) & (nearest < len(top) - 2)
    if on_bend.sum() < 3:
        return None
    fit = fit_circle(points[on_bend])
    return None if fit is None else float(fit[1])


def _heading_error_deg(points: np.ndarray, polyline: np.ndarray, chord_m: float = 0.01) -> float | None:
    """Mean angle between chords of ``chord_m`` along the contacts and the tangent of the
    nearest segment of ``polyline`` (at the chord's middle)."""
    if len(points) < 2:
        return None
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    out = []
    for i in range(len(points)):
        j = int(np.searchsorted(s, s[i] + chord_m))
        if j >= len(points):
            break
        d = points[j] - points[i]
        mid = 0.5 * (points[i] + points[j])
        k = min(range(len(polyline) - 1), key=lambda q: distance_to_segment(mid, polyline[q], polyline[q + 1]))
        t = polyline[k + 1] - polyline[k]
        c = abs(float(d @ t)) / (float(np.linalg.norm(d)) * float(np.linalg.norm(t)))
        out.append(math.degrees(math.acos(min(1.0, c))))
    return float(np.mean(out)) if out else None


def _bent_bar(seed: int, ft_sensor: str = FT_SENSOR) -> dict[str, Any]:
    truth = SceneTruth.load("bent_bar")
    top = truth.bar_top_edge()
    bends = [pc for pc in truth.object().model.shape.pieces if getattr(pc, "type", "") == "bend"]
    d0 = (top[1] - top[0]) / np.linalg.norm(top[1] - top[0])
    z = np.array([0.0, 0.0, -1.0])
    R = np.column_stack([d0, np.cross(z, d0), z])
    start = Pose(top[0] + 0.03 * d0 + np.array([0.0, 0.0, 0.015]), Rotation.from_matrix(R).as_quat())
    with SceneSession("bent_bar", seed=seed, ft_sensor=ft_sensor) as s:
        s.place_pad(start)
        tr = s.run("continuous_edge_follow", {"both_directions": False, "max_length_m": 0.6, "edge_model": "curve"},
                   timeout_s=600.0)   # a bent bar: its contacts lie on a curve, not on one line
    pts = np.array([c.position_w for c in tr.contacts]) if tr.contacts else np.zeros((0, 3))
    dists = [min(distance_to_segment(p, top[i], top[i + 1]) for i in range(len(top) - 1)) for p in pts]
    scores = [x for x in tr.values.get("scores", []) if x.get("z_2point") is not None]
    corners = [np.asarray(c, dtype=float) for c in tr.outputs.corners]
    ok = tr.status.value == "SUCCESS"
    return {
        "runs": 1, "successes": int(ok),
        **{k: _mean([x[k] for x in scores]) for k in SCORES},
        # along a bent bar: the heading of the followed path against the bar's own direction
        "direction_error_deg": _heading_error_deg(pts, top),
        # the far end of the bar (where the skill reported its corner) against the truth
        "endpoint_error_mm": (min(float(np.linalg.norm(c - top[-1])) for c in corners) * 1e3
                              if corners else None),
        "success": ok, "failure": tr.failure,
        "phases": [(p["name"], p["end"]) for p in tr.values.get("phases", [])],
        "radius_true_m": float(bends[0].radius) if bends else None,
        "radius_fit_m": _bend_radius(pts, top),
        "path_m": float(sum(p.get("travel_m", 0.0) for p in tr.values.get("phases", []))),
        "contacts": len(pts), "contact_error_mm": _mean([1e3 * x for x in dists]),
        "sim_time_s": tr.sim_time_s, "wall_time_s": tr.wall_time_s, "max_force_n": tr.max_force_n,
    }


def bench_edge(reps: int = 5, step_m: float = 0.01, configs: list[str] | None = None,
               bent_bar: bool = True, seed: int = 0, ft_sensor: str = FT_SENSOR,
               start: str = "both", progress: bool = True) -> dict[str, Any]:
    """Run the edge experiments; a plain dict of measured figures (JSON-safe).

    ``ft_sensor``: the F/T sensor file of every case that does not name its own. ``start``:
    ``edge`` — the paper's experiments, the pad placed over the true edge with the
    misalignment φ (a test helper's pose: it knows the answer); ``find_edge`` — from the home
    pose with a coarse region prior only (3× the box, centre off by up to 3 cm), find_edge
    puts the pad across the edge pitched by φ, and the result is judged against the true edge
    nearest to it; ``both`` (default) — both, the second under ``from_find_edge``.
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    if start not in ("edge", "find_edge", "both"):
        raise ValueError(f"start must be edge, find_edge or both, got {start!r}")
    names = configs or list(CONFIGS)
    total = len(names) * reps * (2 if start == "both" else 1) + int(bent_bar)
    with Stages("bench edge", enabled=progress) as bar:
        step = bar.stage("starting", total=total, unit="runs")
        return _bench_edge(reps, step_m, names, bent_bar, seed, ft_sensor, start, step)


def _bench_edge(reps: int, step_m: float, names: list[str], bent_bar: bool, seed: int, ft_sensor: str,
                start: str, step: Any) -> dict[str, Any]:
    out: dict[str, Any] = {"scene": "box_edge_tilted", "ft_sensor": ft_sensor, "reps": reps, "step_m": step_m,
                           "misalignment": "pitch phi about the pad y axis, then phi/2 about its normal",
                           "roll_deg": ROLL_DEG, "start": start}
    limit = 20.0
    if start == "both":
        found = _bench_edge(reps, step_m, names, False, seed, ft_sensor, "find_edge", step)
        out["from_find_edge"] = {k: v for k, v in found.items() if k in names or k in (
            "max_force_n", "time_ratio_continuous_over_discrete")}
        start = "edge"
    for k, name in enumerate(names):
        cfg = CONFIGS[name]
        runs = []
        for r in range(reps):
            step.update(description=f"{name} from {'find_edge' if start == 'find_edge' else 'the edge'}, "
                                    f"run {r + 1}/{reps}")
            runs.append(_one_run(name, cfg, seed + 1000 * (k + 1) + r, step_m, ft_sensor, start))
            step.advance()
        out[name] = _summary(runs)
        if name == "discrete_combined":
            out[name]["fts_contacts_before_ts"] = max(r["fts_contacts_before_ts"] for r in runs)
            out[name]["ts_lost"] = sum(r["ts_lost"] for r in runs)
            out[name]["bounds"] = sum(r["bounds"] for r in runs)  # cut-off TS imprints (bench combined)
        if name.startswith("continuous"):
            out[name]["phases_completed"] = sum(
                1 for r in runs if r.get("phases") == ["approach", "align", "follow", "return", "follow_back", "finish"])
    if bent_bar:
        step.update(description="continuous_edge_follow on the bent bar")
        out["continuous_bent_bar"] = _bent_bar(seed + 7, ft_sensor)
        step.advance()
    out["force_limit_n"] = limit
    forces = [v["max_force_n"] for v in out.values() if isinstance(v, dict) and v.get("max_force_n") is not None]
    out["max_force_n"] = max(forces) if forces else None
    cont = out.get("continuous", {}).get("sim_time_s")
    disc = out.get("discrete_ts", {}).get("sim_time_s")
    out["time_ratio_continuous_over_discrete"] = (cont / disc) if cont and disc else None
    return out
