"""``explore bench combined``: the combined-sensor plan from 25° on several seeds (seed 003, 4.2.3).

Runs the shipped plan ``combined_25deg`` (the pad starts tilted 25°, above the tactile
sensor's critical angle) once per seed, headless, and reads each run's ``result.json``
contacts in the order they were made. Per seed: the run's status, the FTS-contacts before
the first TS-contact (the paper: the tactile sensor takes over after two) and whether an
FTS-contact followed a TS-contact (the TS "lost" the edge). Target (issue 5): every seed
succeeds with TS control after at most 2 FTS-contacts and never loses it.

TS control starts with the first TS-contact that locates the object. A TS-contact whose
imprint was cut off by the taxel array's long side (``features.border_bound``, see
:func:`explore.haptic.fusion.as_border_bound`: the object touches at or beyond the outermost
row, e.g. the pad's corner on a face beside the edge) is a bound, not a position: it is
shown as ``B`` in ``kinds`` and counted in ``bounds_before_ts``, neither as TS control nor as
an FTS-contact; ``ts_lost_counting_bounds`` says whether an FTS-contact followed the first
TS-contact of either sort. ``contact_error_mm``: mean distance of the contacts recorded
under TS control from the nearest edge of the scene's box (ground truth from the scene
file): it tells tracking the edge from tracking the pad's border on a face.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from explore.app.progress import RunProgress, Stages
from explore.app.run import RunOptions, run_plan
from planner import load_plan
from skills.library import SkillLibrary
from skills.testing import SceneTruth

__all__ = ["bench_combined", "handover", "contact_kind"]

PLAN = "combined_25deg"
MAX_FTS_BEFORE_TS = 2
BOUND = "BOUND"


def contact_kind(contact: dict[str, Any]) -> str:
    """"TS", "FTS", or "BOUND" (a TS-contact cut off by the taxel array) of a result contact."""
    kind = str(contact["kind"])
    if kind == "TS" and (contact.get("features") or {}).get("border_bound"):
        return BOUND
    return kind


def handover(kinds: list[str]) -> tuple[int, bool, bool]:
    """``(fts_before_ts, ts_seen, ts_lost)`` of a sequence of contact kinds ("TS"/"FTS"/
    "BOUND"): FTS-contacts before the first TS-contact, whether there is one, and whether an
    FTS-contact follows it. Bounds count as neither."""
    if "TS" not in kinds:
        return kinds.count("FTS"), False, False
    first = kinds.index("TS")
    return kinds[:first].count("FTS"), True, "FTS" in kinds[first:]


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    t = float(np.clip((p - a) @ d / float(d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


def _edge_error_mm(contacts: list[dict[str, Any]], edges: list[tuple[np.ndarray, np.ndarray]]) -> float | None:
    if not contacts or not edges:
        return None
    ds = [min(_segment_distance(np.asarray(c["position_w"], dtype=float), a, b) for a, b in edges)
          for c in contacts]
    return float(np.mean(ds)) * 1e3


def bench_combined(seeds: tuple[int, ...] = (0, 1, 2, 3, 4), plan: str = PLAN,
                   progress: bool = True) -> dict[str, Any]:
    """Run ``plan`` once per seed; a plain dict of measured figures (JSON-safe). ``progress``:
    a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    with Stages(f"bench combined {plan}", enabled=progress) as bar:
        step = bar.stage(f"seed {seeds[0] if seeds else '-'}", total=len(seeds), unit="runs")

        def on_progress(p: RunProgress) -> None:
            step.update(description=f"seed {seed}, {p.time_s:.0f} s sim, {p.skill or 'starting'}")

        scene = load_plan(plan, SkillLibrary.default()).scene
        truth = SceneTruth.load(scene)
        try:
            box_edges = truth.box_edges()
        except AttributeError:  # not a box: no edge ground truth
            box_edges = []
        runs: list[dict[str, Any]] = []
        for seed in seeds:
            runs.append(_one_seed(plan, seed, box_edges, on_progress))
            step.advance()
    return _combined_summary(plan, seeds, runs)


def _one_seed(plan: str, seed: int, box_edges: list[tuple[np.ndarray, np.ndarray]],
              on_progress: Any) -> dict[str, Any]:
    """One run of ``plan`` with ``seed``, as a row of the bench."""
    letter = {"TS": "T", "FTS": "F", BOUND: "B"}
    with tempfile.TemporaryDirectory() as tmp:
        r = run_plan(plan, RunOptions(seed=seed, out_dir=Path(tmp) / str(seed), record=False),
                     on_progress=on_progress).to_dict()
    # the tracking's contacts: find_edge's touches of the face come before them
    contacts = [c for c in r.get("contacts", []) if (c.get("features") or {}).get("skill") != "find_edge"]
    kinds = [contact_kind(c) for c in contacts]
    before, seen, lost = handover(kinds)
    raw = ["TS" if k == BOUND else k for k in kinds]
    ok = r["status"] == "success" and seen and before <= MAX_FTS_BEFORE_TS and not lost
    first = kinds.index("TS") if seen else len(kinds)
    edges = (r.get("estimates") or {}).get("edges") or []
    return {
        "seed": seed, "status": r["status"], "reason": r.get("reason"),
        "kinds": "".join(letter.get(k, "?") for k in kinds),
        "fts_contacts_before_ts": before, "bounds_before_ts": kinds[:first].count(BOUND),
        "bounds": kinds.count(BOUND), "ts_took_over": seen, "ts_lost": lost,
        "ts_lost_counting_bounds": handover(raw)[2],
        "meets_target": ok,
        "contact_error_mm": _edge_error_mm(contacts[first:], box_edges),
        "edge_length_m": max((float(e["length_m"]) for e in edges), default=None),
        "sim_time_s": r["timings"]["sim_time_s"],
        "max_force_n": r.get("max_force_n"),
    }


def _combined_summary(plan: str, seeds: tuple[int, ...], runs: list[dict[str, Any]]) -> dict[str, Any]:
    return {
        "plan": plan, "seeds": list(seeds), "runs": len(runs),
        "successes": sum(1 for x in runs if x["status"] == "success"),
        "meets_target": sum(1 for x in runs if x["meets_target"]),
        "fts_contacts_before_ts_max": max((x["fts_contacts_before_ts"] for x in runs), default=None),
        "ts_lost": sum(1 for x in runs if x["ts_lost"]),
        "ts_lost_counting_bounds": sum(1 for x in runs if x["ts_lost_counting_bounds"]),
        "contact_error_mm_max": max((x["contact_error_mm"] for x in runs if x["contact_error_mm"] is not None),
                                    default=None),
        "max_force_n": max((x["max_force_n"] or 0.0 for x in runs), default=None),
        "per_run": runs,
    }
