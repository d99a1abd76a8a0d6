"""``explore bench combined``: the combined-sensor plan from 25° on several seeds (seed 003, 4.2.3).

Runs the shipped plan ``combined_25deg`` (the pad starts tilted 25°, above the tactile
sensor's critical angle) once per seed, headless, and reads each run's ``result.json``
contacts in the order they were made. Per seed: the run's status, the FTS-contacts before
the first TS-contact (the paper: the tactile sensor takes over after two) and whether an
FTS-contact followed a TS-contact (the TS "lost" the edge). Target (issue 5): every seed
succeeds with TS control after at most 2 FTS-contacts and never loses it.
"""
from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from explore.run import RunOptions, run_plan

__all__ = ["bench_combined", "handover"]

PLAN = "combined_25deg"
MAX_FTS_BEFORE_TS = 2


def handover(kinds: list[str]) -> tuple[int, bool, bool]:
    """``(fts_before_ts, ts_seen, ts_lost)`` of a sequence of contact kinds ("TS"/"FTS")."""
    if "TS" not in kinds:
        return kinds.count("FTS"), False, False
    first = kinds.index("TS")
    return kinds[:first].count("FTS"), True, "FTS" in kinds[first:]


def bench_combined(seeds: tuple[int, ...] = (0, 1, 2, 3, 4), plan: str = PLAN) -> dict[str, Any]:
    """Run ``plan`` once per seed; a plain dict of measured figures (JSON-safe)."""
    runs: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            r = run_plan(plan, RunOptions(seed=seed, out_dir=Path(tmp) / str(seed), record=False)).to_dict()
            kinds = [str(c["kind"]) for c in r.get("contacts", [])]
            before, seen, lost = handover(kinds)
            ok = r["status"] == "success" and seen and before <= MAX_FTS_BEFORE_TS and not lost
            runs.append({
                "seed": seed, "status": r["status"], "reason": r.get("reason"),
                "kinds": "".join("T" if k == "TS" else "F" for k in kinds),
                "fts_contacts_before_ts": before, "ts_took_over": seen, "ts_lost": lost,
                "meets_target": ok, "sim_time_s": r["timings"]["sim_time_s"],
                "max_force_n": r.get("max_force_n"),
            })
    return {
        "plan": plan, "seeds": list(seeds), "runs": len(runs),
        "successes": sum(1 for x in runs if x["status"] == "success"),
        "meets_target": sum(1 for x in runs if x["meets_target"]),
        "fts_contacts_before_ts_max": max((x["fts_contacts_before_ts"] for x in runs), default=None),
        "ts_lost": sum(1 for x in runs if x["ts_lost"]),
        "max_force_n": max((x["max_force_n"] or 0.0 for x in runs), default=None),
        "per_run": runs,
    }
