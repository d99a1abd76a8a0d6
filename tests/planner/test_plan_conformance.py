"""Conformance: every shipped plan (each ``kind: plan`` file in planner/plans/) runs to its end
on its own scene in PyBullet for seeds 0-2, succeeds, and its estimates agree with the
scene's truth (sim.truth):

- every plan: status ``success``, the largest F/T force within the plan's force limit, no
  safety trip;
- a plan with an edge skill (``discrete_edge_track``, ``continuous_edge_follow``): its
  answer — the last reported edge — matches a true edge (bench.judge: direction within 5°,
  both ends within 10 mm, length within 10 %; on a bar scene, both ends within 10 mm of
  the bar's top edge), so a success without a true edge fails; on a bar scene also every
  contact within 3 mm of the bar's top edge (the followed path itself);
- a plan with ``probe_region``: the class of every probed point (``values.classes``)
  equals the class the scene's geometry gives with the plan's own parameters (a ray along
  the approach vector from start_offset_m before the point: hit within cavity_travel_m past
  the plane → surface, deeper within max_travel_m → cavity, none → hole);
- a plan with the ``recognize`` behaviour: the recognized object is the scene's object
  model and its pose in the recognition plane is within 10 mm and 5° of the scene's;
- a plan with ``bow_recognize``: the named object is the scene's object model (its dataset
  folder is collected first when it is missing or of another sensor model, as
  ``explore dataset collect`` makes it: in a fresh clone, ``data/bow_sim``, ~1-2 min).

The runs go to worker processes (both cores) once per session, only for the tests that were
selected (``-k``); ``record=False``. Run alone with ``pytest -m conformance``.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

import planner
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

pytestmark = pytest.mark.conformance

PLANS_DIR = Path(planner.__file__).resolve().parent / "plans"
SEEDS = (0, 1, 2)
EDGE_SKILLS = {"discrete_edge_track", "continuous_edge_follow"}
#: recognized poses: the judge's limits for edges (bench.judge)
POSE_TOL_MM, POSE_TOL_DEG = 10.0, 5.0


def shipped_plans() -> list[str]:
    """Every ``kind: plan`` file of planner/plans/ (subtrees are not run alone)."""
    out = []
    for path in sorted(PLANS_DIR.glob("*.yaml")):
        with open(path, encoding="utf-8") as f:
            if (yaml.safe_load(f) or {}).get("kind") == "plan":
                out.append(path.stem)
    return out


def _leaves(plan: Any) -> tuple[set[str], dict[str, Any]]:
    skills = {n.skill for n in plan.skill_nodes()}
    behaviours = {n.behaviour: n.params for n in plan.walk() if getattr(n, "type", "") == "behaviour"}
    return skills, behaviours


def _prepare_dataset(plan_name: str) -> str | None:
    """Collect the dataset a ``bow_recognize`` plan reads when it is missing or stale (as
    ``bench safety`` does: a plan that cannot run is a failure, not a skip); the error when
    the collection fails, else ``None``."""
    from explore.app.dataset import collect, dataset_ready
    from planner import load_plan

    _, behaviours = _leaves(load_plan(plan_name))
    params = behaviours.get("bow_recognize")
    if params is None or dataset_ready(params.dataset):
        return None
    try:
        collect(params.dataset, workers=max(1, min(2, os.cpu_count() or 1)), progress=False)
    except Exception as exc:  # noqa: BLE001 - reported by the plan's tests
        return f"plan {plan_name}: collecting its dataset {params.dataset} failed: {type(exc).__name__}: {exc}"
    return None


def _region_truth(truth: Any, params: dict[str, Any]) -> list[str]:
    a = np.asarray(params["approach"], dtype=float)
    a = a / float(np.linalg.norm(a))
    out = []
    for p in params["points"]:
        start = np.asarray(p, dtype=float) - params["start_offset_m"] * a
        hit = truth.ray_hit(start, a)
        depth = None if hit is None else hit[1] - params["start_offset_m"]
        if depth is None or depth > params["max_travel_m"]:
            out.append("hole")
        elif depth > params["cavity_travel_m"]:
            out.append("cavity")
        else:
            out.append("surface")
    return out


def conformance_run(plan: str, seed: int) -> dict[str, Any]:
    """Run ``plan`` with ``seed`` and check it against its scene's truth (a worker episode):
    ``{"status", "reason", "checks": [{"check", "ok", "detail"}]}``."""
    from bench.judge import judge_run
    from explore.app.run import RunOptions, run_plan
    from planner import load_plan
    from sim.truth import SceneTruth
    from skills.library import SkillLibrary

    library = SkillLibrary.default()
    spec = load_plan(plan, library)
    skills, behaviours = _leaves(spec)
    truth = SceneTruth.load(spec.scene)
    with tempfile.TemporaryDirectory(prefix="conformance_") as out:
        result = run_plan(plan, RunOptions(seed=seed, out_dir=Path(out), record=False))
    checks: list[dict[str, Any]] = []

    def check(name: str, ok: bool, detail: Any) -> None:
        checks.append({"check": name, "ok": bool(ok), "detail": detail})

    check("success", result.status == "success", f"{result.status}: {result.reason}")
    limit = spec.limits.force_limit_n
    check("force within the limit", result.max_force_n <= limit, f"{result.max_force_n:.2f} N of {limit:g} N")
    trips = int((result.extra.get("safety") or {}).get("trips") or 0)
    check("no safety trip", trips == 0, f"{trips} trips")
    if skills & EDGE_SKILLS:
        j = judge_run(result, truth)
        if truth.bars:  # the followed path, apart from the straight edge reported for it
            check("the contacts lie on the bar's top edge", j["contacts"] > 0 and j["face_contacts"] == 0,
                  {"contacts": j["contacts"], "farther than 3 mm": j["face_contacts"],
                   "median_mm": j["contact_edge_mm_median"], "max_mm": j["contact_edge_mm_max"]})
        check("the answer is a true edge", j["edge_ok"],
              {"answer": j["answer"], "edges": len(j["edges"]), "wrong_edges": j["wrong_edges"],
               "contacts": j["contacts"], "face_contacts": j["face_contacts"],
               "contact_edge_mm_median": j["contact_edge_mm_median"]})
    if "probe_region" in skills:
        node = next(n for n in spec.skill_nodes() if n.skill == "probe_region")
        defaults = {k: getattr(v, "default", v) for k, v in library.get("probe_region").params.items()}
        params = {**defaults, **node.params}
        want = _region_truth(truth, params)
        got = result.estimates.get("values", {}).get("classes")
        check("region classes as the geometry gives", got == want, {"reported": got, "truth": want})
    if "recognize" in behaviours:
        got = (result.recognition or {}).get("recognized") or {}
        obj = truth.objects[0]
        plane = behaviours["recognize"].plane()
        p = plane.R.T @ (obj.pose.position - plane.position)
        R = plane.R.T @ obj.pose.R
        theta = math.atan2(R[1, 0], R[0, 0])
        if got:
            d_mm = 1e3 * math.hypot(got["x"] - p[0], got["y"] - p[1])
            d_deg = abs(math.degrees(math.remainder(got["theta"] - theta, 2 * math.pi)))
            ok = got.get("object") == obj.model and d_mm <= POSE_TOL_MM and d_deg <= POSE_TOL_DEG
        else:
            d_mm = d_deg = None
            ok = False
        check("recognized object and pose", ok,
              {"reported": got.get("object"), "truth": obj.model, "pose_error_mm": d_mm, "theta_error_deg": d_deg})
    if "bow_recognize" in behaviours:
        got = (result.recognition or {}).get("object")
        check("named object", got == truth.objects[0].model, {"reported": got, "truth": truth.objects[0].model})
    return {"status": result.status, "reason": result.reason, "checks": checks}


CASES = [(plan, seed) for plan in shipped_plans() for seed in SEEDS]


@pytest.fixture(scope="session")
def conformance_results(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict:
    """Run the selected cases in parallel worker processes, once."""
    from explore.app.batch.executor import Episode, run_episodes

    wanted = []
    for item in request.session.items:
        cs = getattr(item, "callspec", None)
        if item.module is not None and item.module.__name__ == __name__ and cs and "plan" in cs.params:
            wanted.append((cs.params["plan"], cs.params["seed"]))
    unprepared = {plan: why for plan in dict.fromkeys(p for p, _ in wanted) if (why := _prepare_dataset(plan))}
    request.session.conformance_unprepared = unprepared  # type: ignore[attr-defined]  # read by the tests
    runnable = [c for c in dict.fromkeys(wanted) if c[0] not in unprepared]
    episodes = [Episode(id=f"{plan}.{seed}", fn=f"{__name__}:conformance_run", kwargs={"plan": plan, "seed": seed})
                for plan, seed in runnable]
    records = run_episodes(episodes, tmp_path_factory.mktemp("conformance"),
                           workers=max(1, min(2, os.cpu_count() or 1)), progress=False, retries=0)
    return {(e.kwargs["plan"], e.kwargs["seed"]): r for e, r in zip(episodes, records, strict=False)}


def test_the_plans_are_found_by_listing_the_folder():
    plans = shipped_plans()
    assert "edge_discrete" in plans and "region_probe" in plans
    assert "align_fts" not in plans  # a subtree


@pytest.mark.parametrize(("plan", "seed"), CASES, ids=[f"{p}-{s}" for p, s in CASES])
def test_plan_runs_to_its_end_and_agrees_with_the_truth(plan, seed, conformance_results, request):
    assert (plan, seed) in conformance_results, request.session.conformance_unprepared.get(plan)
    rec = conformance_results[(plan, seed)]
    assert rec.ok, f"the run crashed: {rec.error}"
    failed = [c for c in rec.result["checks"] if not c["ok"]]
    assert not failed, f"{plan} seed {seed}: " + "; ".join(f"{c['check']}: {c['detail']}" for c in failed)
