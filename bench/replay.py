"""``explore bench replay``: a run logged (``--log``), replayed, and the two compared.

The plan (default: ``default``) runs once with the raw log; ``explore replay``'s function then
replays the log. Figures:

- ``log_mb_per_sim_minute``: the log's size per simulated minute (``extra.log``);
- ``logging_overhead_ratio``: wall time of the run with the log / the same run without (one
  each, interleaved: a shared machine makes it noisy);
- ``replay_real_time_factor``: simulated seconds per wall second of the whole replay (reading
  the file included; target ≥ 20); ``replay_real_time_factor_cpu``: the same per CPU second;
  where the time goes: ``read_s`` (opening and decoding every message,
  ``decode_us_per_message``) and ``loop_s`` (the haptic layer and the press detector,
  ``loop_us_per_tick``);
- ``contacts_identical``: every contact the live run's skills took is, bit for bit, the
  replayed haptic layer's fused contact of the same time as the skill took it (the keys a skill
  adds aside, ``skill`` and ``evidence``; a contact the skill kept as a border bound compared
  with the replayed one made a bound the same way); ``null`` when the run took none
  (``contacts_compared`` says how many);
- ``press_contacts``: how many contacts the replay's press detector took, and the distance of
  each live contact to the nearest of them;
- ``calibration_errors``: :func:`bench.calibration.bench_calibration` — recordings of presses
  simulated with known sensor parameters (a clean one, and one with 3 dead taxels and a 10 %
  gain error), written as bags, read back and fitted as ``explore calibrate`` does; each fitted
  parameter against the truth, and the worst of them (``calibration_errors.worst``).
"""
from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.calibration import bench_calibration
from explore.app.progress import RunProgress, Stages
from explore.app.rawlog.replay import replay_log
from explore.app.run import RunOptions, run_plan
from explore.haptic.fusion import Contact, ContactKind, as_border_bound

__all__ = ["bench_replay"]

#: features a skill adds to the fused contact it takes (not the haptic layer's output)
_SKILL_KEYS = ("skill", "evidence")


def _key(c: dict[str, Any]) -> str:
    d = dict(c)
    d["features"] = {k: v for k, v in (c.get("features") or {}).items() if k not in _SKILL_KEYS}
    return json.dumps(d, sort_keys=True)


def _as_taken(c: Contact, live: dict[str, Any], spec: Any) -> Contact:
    """The replayed contact as the skill turned it: a bound when the live one is
    (``record_contact``: :func:`explore.haptic.fusion.as_border_bound`)."""
    side = (live.get("features") or {}).get("border_bound")
    if side and c.kind is ContactKind.TS:
        return as_border_bound(c, side, 0.5 * spec.pad_size_m[1], spec.pitch_m)
    return c


def bench_replay(plan: str = "default", seed: int = 0, max_sim_time_s: float | None = None,
                 progress: bool = True) -> dict:
    """``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    with tempfile.TemporaryDirectory() as tmp, Stages(f"bench replay {plan}", enabled=progress) as bar:
        step = bar.stage("run with --log", total=4, unit="steps")

        def on_progress(p: RunProgress) -> None:
            step.update(description=f"run, {p.time_s:.0f} s sim")

        log = Path(tmp) / "run.mcap"
        live = run_plan(plan, RunOptions(seed=seed, out_dir=Path(tmp) / "live", record=False, log=log,
                                         max_sim_time_s=max_sim_time_s),
                        on_progress=on_progress if bar.enabled else None).to_dict()
        step.advance()
        step.update(description="run without the log")
        plain = run_plan(plan, RunOptions(seed=seed, out_dir=Path(tmp) / "plain", record=False,
                                          max_sim_time_s=max_sim_time_s)).to_dict()
        step.advance()
        step.update(description="replay")
        fused: list[Any] = []  # every tick's fused contact (compared after the timing)

        def on_tick(s: Any) -> None:
            if s.contact is not None:
                fused.append(s.contact)

        cpu0 = time.process_time()
        wall0 = time.perf_counter()
        out = replay_log(log, out_dir=Path(tmp) / "replay", record=False, on_tick=on_tick)
        wall = time.perf_counter() - wall0
        cpu = time.process_time() - cpu0
        step.advance()
        step.update(description="calibration: simulated presses fitted against their truth")
        calibration = bench_calibration(seed=seed, progress=False)
        step.advance()
    by_time: dict[float, list[Contact]] = {}
    for c in fused:
        by_time.setdefault(float(c.time_s), []).append(c)
    spec = out.setup.tactile
    info = live["extra"]["log"]
    compared = len(live["contacts"])
    matched = sum(_key(c) in {_key(_as_taken(r, c, spec).to_dict()) for r in by_time.get(float(c["time_s"]), [])}
                  for c in live["contacts"])
    press = [np.asarray(c.position_w) for c in out.result.contacts]
    gaps = [float(min(np.linalg.norm(np.asarray(c["position_w"]) - p) for p in press)) if press else None
            for c in live["contacts"]]
    messages = sum(out.result.extra["replay"]["messages"].values())
    loop_s = max(wall - out.read_s, 0.0)
    return {
        "plan": plan,
        "seed": seed,
        "status": live["status"],
        "sim_time_s": round(out.sim_time_s, 3),
        "log_bytes": info["bytes"],
        "log_mb_per_sim_minute": round(info["mb_per_sim_minute"], 3) if info.get("mb_per_sim_minute") else None,
        "log_messages": info["messages"],
        "logging_overhead_ratio": round(live["timings"]["wall_time_s"] / plain["timings"]["wall_time_s"], 3)
        if plain["timings"]["wall_time_s"] else None,
        "logging_changes_nothing": live["contacts"] == plain["contacts"] and live["estimates"] == plain["estimates"],
        "replay_wall_s": round(wall, 3),
        "replay_real_time_factor": round(out.sim_time_s / wall, 2) if wall > 0 else None,
        "replay_real_time_factor_cpu": round(out.sim_time_s / cpu, 2) if cpu > 0 else None,
        "read_s": round(out.read_s, 3),
        "decode_us_per_message": round(1e6 * out.read_s / messages, 1) if messages else None,
        "loop_s": round(loop_s, 3),
        "loop_us_per_tick": round(1e6 * loop_s / out.ticks, 1) if out.ticks else None,
        "contacts_compared": compared,
        "contacts_identical": (matched == compared) if compared else None,
        "press_contacts": len(press),
        "live_to_press_contact_m": [round(g, 5) if g is not None else None for g in gaps],
        "calibration_errors": calibration,
    }
