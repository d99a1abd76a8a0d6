"""``explore bench edge_anywhere``: find and track a box edge anywhere the arm can reach it,
from the home pose, with only a coarse region prior (issue 15, "exploration you can trust").

Poses (:func:`draw_poses`, all from ``seed``): a box of sides 0.1-0.4 m; the explored edge
runs along the box's local x (so it is 0.1-0.4 m long) where its +y and +z faces meet; the box
is rolled about that edge by 0-90° (both faces look upwards or sideways), pitched so the
edge leaves the table plane by 0-35° (either way) and turned by 0-360° about the vertical;
the edge's middle lies 0.3-0.8 m from the base axis at any azimuth, 0.05-0.7 m high. A draw
is rejected (and counted by reason) when a corner lies below the workspace floor (z = 0),
the box comes within 8 cm of the base column or of the arm at its home pose (its
links' centre lines, sampled every 2 cm), or an arm
cannot hold the pad across the edge (long side along the edge, normal against the faces'
bisector or rolled ±20° about the edge from it: 25° over either face, the plans' across
angle; either way round at the same point), level and pitched ±25° along it (the plans'
tracking tilts), 1 cm off it, at 5 points along it and 3 cm beyond either end (tracking passes
the ends to find the corners): IK of the kinematic URDF (from the last point's solution, else
from the home pose with 20 restarts)
the simulator builds (``explore.testing.padded_urdf``, the URDF's joint limits) with
:class:`explore.haptic.motion.ArmModel`, for *every* arm of the cases, so each pose is run
by every case (paired).

Every case (plan × robot) runs every pose from the robot's home pose. The box replaces
``box_edge`` of the plans' scene ``box_edge_tilted`` through scene overrides: the object
entry's ``model`` becomes an inline ``shape: {type: box, size}`` with the model's name,
mass, friction and colour (no change to the scene loader). The region prior is an
axis-aligned box 3× the object's world extent, its centre displaced by up to 3 cm (uniform
in a ball), passed as ``skill_params={"find_edge": {"region_center", "region_size"}}`` when
the plan has a ``find_edge`` leaf; a plan without one runs as it is (``prior_given: false``:
it starts from wherever its own skills take it). A plan that fails to load with the prior
(an unknown skill, a bad parameter) is a failure with status ``not_run`` and the reason.

Each run is one episode of :func:`explore.app.batch.executor.run_episodes` (spawned processes,
no retries: a crash is a failure), capped at the plan's sim-time limit or ``max_sim_time_s``,
and judged by :func:`bench.judge.judge_run` against :mod:`sim.truth`. Figures overall and
per case (``by_case``): ``runs``; ``success_rate`` = status success with a correct answer
(target ≥ 0.9); ``reported_success_rate`` = status success; ``false_success`` (count);
``direction_error_deg_p90`` (≤ 3) and ``endpoint_error_mm_p90`` (≤ 5, the worse end) over
the runs reporting success with an edge; ``max_force_over_limit`` (largest F/T force / the
plan's force limit); ``max_joint_torque_over_limit`` (``extra.max_joint_torque_over_limit``
of result.json when present, else the safety monitor's ``peak_ratio.joint_torque``, else
``null``); ``safety_trips``; ``sim_time_s_median``; ``wall_s`` (overall: the bench's elapsed time;
per case: the sum of its runs' wall times); ``statuses``; ``runs_without_prior``; and ``failures``: every
failed or falsely successful run with its case, seed, pose, box size, status, reason, errors,
its force and joint-torque ratios and trips, and where it came nearest those limits
(``peaks_at``: time, joint and the skill state then); ``joint_torque_over_target``: every run,
failed or not, whose joint torque went past :data:`JOINT_TORQUE_TARGET` of the effort.
"""
from __future__ import annotations

import math
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from bench.judge import judge_run
from explore.app.batch.executor import Episode, run_episodes
from explore.app.progress import Stages
from explore.app.run import RunOptions, run_plan
from explore.errors import ConfigError, ExploreError, UnreachablePoseError
from explore.haptic.motion import ArmModel
from explore.testing import padded_urdf
from explore.types import Pose
from planner import load_plan
from sim.arm import PAD_SURFACE_LINK, load_robot_file
from sim.scene import load_object
from sim.truth import SceneTruth, box_truth
from skills.testing import pose_over_edge

__all__ = ["bench_edge_anywhere", "draw_poses", "run_case", "PLANS", "ROBOTS"]

#: issue 15's target for the largest |joint torque| / URDF effort over a run
JOINT_TORQUE_TARGET = 0.8
#: the plans of the benchmark (what issue 15's edge exploration is judged on)
PLANS: tuple[str, ...] = ("edge_discrete", "combined_25deg", "edge_continuous")
#: the arms every plan runs on
ROBOTS: tuple[str, ...] = ("iiwa", "panda")
SCENE = "box_edge_tilted"
SIDE_M = (0.1, 0.4)
TILT_DEG = (0.0, 35.0)
ROLL_DEG = (0.0, 90.0)
REACH_M = (0.3, 0.8)
HEIGHT_M = (0.05, 0.7)
#: clearance kept between the box and the base column / the arm at its home pose
CLEARANCE_M = 0.08
#: the base column checked for clearance (m above the base)
BASE_COLUMN_M = 0.35
REGION_SCALE = 3.0
REGION_SHIFT_M = 0.03
IK_POINTS = (0.1, 0.3, 0.5, 0.7, 0.9)
#: the pad's normal rolled about the edge from the faces' bisector: 25° over either face of
#: a box's 90° edge (the plans' across_deg)
IK_ROLLS_DEG = (0.0, 20.0, -20.0)
#: the pad pitched along the edge as the plans track it (tilt_deg 10-25 deg, either way)
IK_PITCHES_DEG = (0.0, 25.0, -25.0)
#: tracking passes each end by about half the pad's length (the corner shows when the pad
#: leaves the edge) and steps with the pad lifted off it
IK_BEYOND_END_M = 0.03
IK_STANDOFF_M = 0.01


def _rotation(rpy_deg: Sequence[float]) -> np.ndarray:
    return Pose.from_xyz_rpy([0, 0, 0], [math.radians(a) for a in rpy_deg]).R


class _Reach:
    """IK reachability of pad poses across an edge for one arm (see the module doc)."""

    def __init__(self, robot: str) -> None:
        urdf, _ = padded_urdf(robot)
        rf, _ = load_robot_file(robot)
        self.arm = ArmModel(urdf, PAD_SURFACE_LINK)
        self.base = rf.base.to_pose()
        self.home = np.radians(np.asarray(rf.home_q_deg, dtype=float))
        self.ws = (np.asarray(rf.workspace.min_m), np.asarray(rf.workspace.max_m))
        self.home_points = self._link_points(self.home)

    def _link_points(self, q: np.ndarray, spacing_m: float = 0.02) -> np.ndarray:
        """World points along the arm's links at ``q``: every frame origin, and points every
        ``spacing_m`` on the segment from each frame to its parent joint's origin (a link's
        body lies between its joints; the frame origins alone miss a long link's middle)."""
        model, data = self.arm.model, self.arm.model.createData()
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        points: list[np.ndarray] = []
        for f, frame in enumerate(model.frames):
            a = data.oMf[f].translation
            b = data.oMi[frame.parentJoint].translation
            n = max(1, int(math.ceil(float(np.linalg.norm(a - b)) / spacing_m)))
            points.extend(b + (a - b) * t for t in np.linspace(0.0, 1.0, n + 1))
        for j in range(1, model.njoints):
            a, b = data.oMi[j].translation, data.oMi[model.parents[j]].translation
            n = max(1, int(math.ceil(float(np.linalg.norm(a - b)) / spacing_m)))
            points.extend(b + (a - b) * t for t in np.linspace(0.0, 1.0, n + 1))
        return np.array([self.base.transform_point(p) for p in points])

    def _ik(self, pose: Any, q: np.ndarray) -> np.ndarray:
        """IK from the last point's solution (4 restarts), else from the home pose with the
        skills' 20 restarts (a chain can get stuck where another configuration reaches)."""
        try:
            return self.arm.ik(pose, q0=q, restarts=4)
        except UnreachablePoseError:
            return self.arm.ik(pose, q0=self.home, restarts=20)

    def reaches(self, a: np.ndarray, b: np.ndarray, bisector: np.ndarray) -> bool:
        inv = self.base.inverse()
        length = float(np.linalg.norm(b - a))
        beyond = IK_BEYOND_END_M / max(length, 1e-9)
        points = (-beyond,) + IK_POINTS + (1.0 + beyond,)
        for pitch in IK_PITCHES_DEG:
            q = self.home
            for at in points:
                ok = False
                for roll in IK_ROLLS_DEG:
                    # the pad either way round at the same point (from b, the point is 1 - at)
                    for s, t, f in ((a, b, at), (b, a, 1.0 - at)):
                        pose = inv @ pose_over_edge(s, t, bisector, at=f, standoff_m=IK_STANDOFF_M,
                                                    roll_deg=roll, pitch_deg=pitch)
                        if np.any(pose.position < self.ws[0]) or np.any(pose.position > self.ws[1]):
                            continue
                        try:
                            q = self._ik(pose, q)
                        except UnreachablePoseError:
                            continue
                        ok = True
                        break
                    if ok:
                        break
                if not ok:
                    return False
        return True


def draw_poses(seed: int, n: int, robots: Sequence[str] = ROBOTS,
               max_draws: int | None = None) -> dict[str, Any]:
    """``n`` accepted box poses from ``seed`` (module doc): ``{"poses": [...], "draws",
    "rejected": {reason: count}}``; each pose has ``size``, ``xyz``, ``rpy_deg``, ``edge``
    (start, end), ``tilt_deg``, ``region_center``, ``region_size``."""
    rng = np.random.default_rng(seed)
    reach = {r: _Reach(r) for r in robots}
    poses: list[dict[str, Any]] = []
    rejected: dict[str, int] = {}
    draws = 0
    limit = max_draws if max_draws is not None else 200 * max(n, 1)
    while len(poses) < n:
        if draws >= limit:
            raise RuntimeError(f"only {len(poses)} of {n} poses accepted in {draws} draws: {rejected}")
        draws += 1
        size = rng.uniform(*SIDE_M, size=3)
        tilt = float(rng.uniform(*TILT_DEG)) * (1.0 if rng.random() < 0.5 else -1.0)
        rpy = [float(rng.uniform(*ROLL_DEG)), tilt, float(rng.uniform(0.0, 360.0))]
        R = _rotation(rpy)
        az = rng.uniform(-math.pi, math.pi)
        rho, z = rng.uniform(*REACH_M), rng.uniform(*HEIGHT_M)
        mid = np.array([rho * math.cos(az), rho * math.sin(az), z])
        centre = mid - R @ np.array([0.0, size[1] / 2, size[2] / 2])
        box = box_truth("box_edge", tuple(size), Pose.from_xyz_rpy(centre, [math.radians(a) for a in rpy]))
        edge = next(e for e in box.edges if e.index == 3)  # along x at (+y, +z): see box_truth
        why = None
        if float(box.corners[:, 2].min()) < 0.0:
            why = "below_workspace_floor"
        elif any(box.contains(np.array([0.0, 0.0, h]), CLEARANCE_M) for h in np.linspace(0, BASE_COLUMN_M, 8)):
            why = "hits_base"
        else:
            for r, rc in reach.items():
                if any(box.contains(p, CLEARANCE_M) for p in rc.home_points):
                    why = f"hits_{r}_at_home"
                    break
            else:
                for r, rc in reach.items():
                    if not rc.reaches(edge.start, edge.end, edge.bisector):
                        why = f"unreachable_{r}"
                        break
        if why is not None:
            rejected[why] = rejected.get(why, 0) + 1
            continue
        extent = np.abs(box.corners - box.pose.position).max(axis=0) * 2
        shift = rng.normal(size=3)
        shift *= REGION_SHIFT_M * rng.random() ** (1 / 3) / float(np.linalg.norm(shift))
        poses.append({
            "index": len(poses), "size": size.tolist(), "xyz": centre.tolist(), "rpy_deg": rpy,
            "edge": {"start": edge.start.tolist(), "end": edge.end.tolist(), "length_m": edge.length},
            "tilt_deg": math.degrees(math.asin(min(1.0, abs(float(edge.direction[2]))))),
            "region_center": (box.pose.position + shift).tolist(),
            "region_size": (REGION_SCALE * extent).tolist(),
        })
    return {"poses": poses, "draws": draws, "rejected": rejected}


def _scene_overrides(pose: dict[str, Any]) -> dict[str, Any]:
    """The plan scene's box replaced by an inline box of the pose's size (same name, mass,
    friction and colour as the model) at the pose."""
    m = load_object("box_edge")
    return {"objects.0.model": None, "objects.0.name": m.name,
            "objects.0.shape": {"type": "box", "size": list(pose["size"])},
            "objects.0.mass_kg": m.mass_kg, "objects.0.friction": m.friction,
            "objects.0.color": list(m.color),
            "objects.0.pose.xyz": list(pose["xyz"]), "objects.0.pose.rpy_deg": list(pose["rpy_deg"])}


def _joint_torque_ratio(extra: dict[str, Any]) -> float | None:
    v = extra.get("max_joint_torque_over_limit")
    if v is not None:
        return float(v)
    peak = ((extra.get("safety") or {}).get("peak_ratio") or {}).get("joint_torque")
    return None if peak is None else float(peak)


def _peaks_at(extra: dict[str, Any]) -> dict[str, Any]:
    """Where the run came nearest its force and joint-torque limits: the safety monitor's
    ``peak_at`` (time, joint) with the skill and state running then (``extra.transitions``)."""
    out: dict[str, Any] = {}
    transitions = extra.get("transitions") or []
    for kind, at in (((extra.get("safety") or {}).get("peak_at")) or {}).items():
        if kind not in ("force", "joint_torque") or not isinstance(at, dict):
            continue
        t = float(at.get("t_s", 0.0))
        before = [tr for tr in transitions if float(tr.get("time_s", 0.0)) <= t]
        state = f"{before[-1]['skill']}/{before[-1]['to']}" if before else None
        out[kind] = {**at, "state": state}
    return out


def run_case(plan: str, robot: str, pose: dict[str, Any], seed: int,
             max_sim_time_s: float | None = None) -> dict[str, Any]:
    """Run ``plan`` on ``robot`` against one drawn pose and judge it (an episode)."""
    t0 = time.perf_counter()
    scene = _scene_overrides(pose)
    base: dict[str, Any] = {"plan": plan, "robot": robot, "pose": pose["index"], "seed": seed,
                            "size": pose["size"], "xyz": pose["xyz"], "rpy_deg": pose["rpy_deg"]}
    out = Path(tempfile.mkdtemp(prefix="edge_anywhere_"))
    try:
        prior = "find_edge" in {n.skill for n in load_plan(plan).skill_nodes()}
        skill_params = ({"find_edge": {"region_center": pose["region_center"],
                                       "region_size": pose["region_size"]}} if prior else None)
        opts = RunOptions(seed=seed, out_dir=out, record=False, plan_overrides={"robot": robot},
                          scene_overrides=scene, skill_params=skill_params, max_sim_time_s=max_sim_time_s)
        try:
            result = run_plan(plan, opts)
        except ExploreError as exc:  # the plan did not load with these settings
            return {**base, "status": "not_run", "reason": str(exc), "prior_given": prior,
                    "wall_s": time.perf_counter() - t0}
        truth = SceneTruth.load(load_plan(plan).scene, overrides=scene)
        j = judge_run(result, truth)
        limit = float(result.extra.get("force_limit_n") or 0.0)
        safety = result.extra.get("safety") or {}
        ans = j["answer"] or {}
        return {**base, "status": result.status, "reason": result.reason, "prior_given": prior,
                "false_success": j["false_success"], "edge_ok": j["edge_ok"],
                "direction_error_deg": ans.get("direction_error_deg"),
                "endpoint_error_mm": ans.get("endpoint_error_max_mm"),
                "length_error_frac": ans.get("length_error_frac"), "true_edge": ans.get("true_edge"),
                "edges": len(j["edges"]), "wrong_edges": j["wrong_edges"], "contacts": j["contacts"],
                "face_contacts": j["face_contacts"], "contact_edge_mm_median": j["contact_edge_mm_median"],
                "max_force_over_limit": result.max_force_n / limit if limit > 0 else None,
                "max_joint_torque_over_limit": _joint_torque_ratio(result.extra),
                "peaks_at": _peaks_at(result.extra),
                "safety_trips": int(safety.get("trips") or 0),
                "sim_time_s": result.sim_time_s, "wall_s": time.perf_counter() - t0}
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _p90(xs: list[float]) -> float | None:
    xs = [x for x in xs if x is not None and math.isfinite(x)]
    return float(np.percentile(xs, 90)) if xs else None


def _max(xs: list[Any]) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(max(xs)) if xs else None


def _summary(runs: list[dict[str, Any]]) -> dict[str, Any]:
    n = len(runs)
    claimed = [r for r in runs if r["status"] == "success"]
    good = [r for r in claimed if r.get("edge_ok")]
    with_edge = [r for r in claimed if r.get("direction_error_deg") is not None]
    sims = [r["sim_time_s"] for r in runs if r.get("sim_time_s") is not None]
    return {
        "runs": n,
        "success_rate": len(good) / n if n else None,
        "reported_success_rate": len(claimed) / n if n else None,
        "false_success": sum(1 for r in claimed if r.get("false_success")),
        "direction_error_deg_p90": _p90([r["direction_error_deg"] for r in with_edge]),
        "endpoint_error_mm_p90": _p90([r["endpoint_error_mm"] for r in with_edge]),
        "max_force_over_limit": _max([r.get("max_force_over_limit") for r in runs]),
        "max_joint_torque_over_limit": _max([r.get("max_joint_torque_over_limit") for r in runs]),
        "safety_trips": sum(int(r.get("safety_trips") or 0) for r in runs),
        "sim_time_s_median": float(np.median(sims)) if sims else None,
        "wall_s": float(sum(r.get("wall_s") or 0.0 for r in runs)),
        "statuses": {s: sum(1 for r in runs if r["status"] == s) for s in sorted({r["status"] for r in runs})},
        "runs_without_prior": sum(1 for r in runs if r.get("prior_given") is False),
    }


def bench_edge_anywhere(seed: int = 0, runs: int = 40, workers: int | None = None,
                        max_sim_time_s: float | None = None, plans: Sequence[str] = PLANS,
                        robots: Sequence[str] = ROBOTS, progress: bool = True,
                        out_dir: str | Path | None = None) -> dict[str, Any]:
    """Draw ``runs`` poses from ``seed``, run every plan × robot on each, judge them (module
    doc). ``out_dir`` keeps the episode records (default: a temporary folder, removed).
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`),
    the episodes drawn with it."""
    if runs < 1:
        raise ConfigError(f"--runs must be >= 1, got {runs}")
    if max_sim_time_s is not None and not max_sim_time_s > 0:
        raise ConfigError(f"--max-sim-time must be a positive number of seconds, got {max_sim_time_s:g}")
    with Stages("bench edge_anywhere", enabled=progress) as bar:
        return _bench_edge_anywhere(seed, runs, workers, max_sim_time_s, plans, robots, out_dir, bar)


def _bench_edge_anywhere(seed: int, runs: int, workers: int | None, max_sim_time_s: float | None,
                         plans: Sequence[str], robots: Sequence[str], out_dir: str | Path | None,
                         bar: Any) -> dict[str, Any]:
    t0 = time.perf_counter()
    step = bar.stage(f"drawing {runs} box poses the arms reach", total=None)
    drawn = draw_poses(seed, runs, robots)
    step.update(completed=len(drawn["poses"]), total=len(drawn["poses"]),
                description=f"{len(drawn['poses'])} poses drawn ({drawn['draws']} draws)")
    episodes = []
    # pose by pose (every case of a pose before the next pose): a run stopped early has
    # covered the same poses in every case
    for pose in drawn["poses"]:
        for plan in plans:
            for robot in robots:
                episodes.append(Episode(
                    id=f"{plan}.{robot}.{pose['index']:03d}", fn="bench.edge_anywhere:run_case",
                    kwargs={"plan": plan, "robot": robot, "pose": pose, "seed": seed * 1000 + pose["index"],
                            "max_sim_time_s": max_sim_time_s},
                    tags={"case": f"{plan}/{robot}"}))
    folder = Path(out_dir) if out_dir is not None else Path(tempfile.mkdtemp(prefix="bench_edge_anywhere_"))
    try:
        records = run_episodes(episodes, folder, workers=workers, progress=bar.enabled, retries=0)
    finally:
        if out_dir is None:
            shutil.rmtree(folder, ignore_errors=True)
    results: list[dict[str, Any]] = []
    for ep, rec in zip(episodes, records, strict=False):
        if rec.ok and rec.result is not None:
            results.append({"case": ep.tags["case"], **rec.result})
        else:  # the worker crashed or run_case raised: a failure
            kw = ep.kwargs
            results.append({"case": ep.tags["case"], "plan": kw["plan"], "robot": kw["robot"],
                            "pose": kw["pose"]["index"], "seed": kw["seed"], "size": kw["pose"]["size"],
                            "xyz": kw["pose"]["xyz"], "rpy_deg": kw["pose"]["rpy_deg"], "status": "crashed",
                            "reason": str(rec.error).splitlines()[0] if rec.error else None,
                            "error": rec.error, "wall_s": rec.wall_time_s})
    out: dict[str, Any] = {"seed": seed, "poses": len(drawn["poses"]), "draws": drawn["draws"],
                           "rejected": drawn["rejected"], "plans": list(plans), "robots": list(robots),
                           "max_sim_time_s": max_sim_time_s,
                           "targets": {"success_rate": ">= 0.9", "false_success": 0,
                                       "direction_error_deg_p90": "<= 3", "endpoint_error_mm_p90": "<= 5",
                                       "max_force_over_limit": "<= 1",
                                       "max_joint_torque_over_limit": f"<= {JOINT_TORQUE_TARGET:g}"}}
    out.update(_summary(results))
    out["wall_s"] = time.perf_counter() - t0
    cases = [f"{plan}/{robot}" for plan in plans for robot in robots]
    results.sort(key=lambda r: (cases.index(r["case"]), r["pose"]))
    out["by_case"] = {case: _summary([r for r in results if r["case"] == case]) for case in cases}
    keys = ("case", "seed", "pose", "size", "xyz", "rpy_deg", "status", "reason", "false_success",
            "direction_error_deg", "endpoint_error_mm", "length_error_frac", "edges", "wrong_edges",
            "contacts", "face_contacts", "max_force_over_limit", "max_joint_torque_over_limit",
            "safety_trips", "peaks_at", "error")
    out["failures"] = [{k: r.get(k) for k in keys if k in r} for r in results
                       if r["status"] != "success" or r.get("false_success")]
    # every run past the joint-torque target, failed or not: where it came (issue 15: <= 0.8)
    out["joint_torque_over_target"] = [
        {k: r.get(k) for k in ("case", "pose", "status", "max_joint_torque_over_limit", "peaks_at")}
        for r in results if (r.get("max_joint_torque_over_limit") or 0.0) > JOINT_TORQUE_TARGET]
    return out
