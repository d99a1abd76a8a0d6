"""What the commands print: one JSON document (``--json``), the kernel-compile notice, the
summary at the end of ``explore run`` / ``explore replay``, a benchmark's result as short
readable lines (:func:`bench_text`)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from explore.io import to_jsonable


def _print_json(doc: object) -> None:
    """``--json``: the command's data as one JSON document on stdout (NaN and ±inf as null)."""
    print(json.dumps(to_jsonable(doc), allow_nan=False))


def _announce_compile() -> None:
    """A first run's kernel compile, said on stderr before it starts (:mod:`explore.app.kernels`)."""
    # deferred: rich (via explore.app.progress) adds to explore --help, loaded only for a run
    from explore.app.kernels import announce_compile

    announce_compile()


def _print_run_summary(d: dict[str, Any], out: Path) -> None:
    """The end of ``explore run``: status, contacts, edges, corners, times, force, trips."""
    timings = d["timings"]
    edges = d["estimates"]["edges"]
    trips = d.get("safety_trips") or []
    why = d.get("reason") or (f"{len(trips)} safety trip(s); not a success" if d["status"] == "degraded" else None)
    print(f"status      {d['status']}" + (f" ({why})" if why else ""))
    print(f"contacts    {len(d['contacts'])} (TS {d['counts']['ts']}, FTS {d['counts']['fts']})")
    print(f"edges       {len(edges)}" + "".join(
        f"\n            {e.get('source', '')}: {np.round(e['start'], 4).tolist()} -> {np.round(e['end'], 4).tolist()}"
        + (f"\n              evidence: {_evidence_line(e['evidence'])}" if e.get("evidence") else "")
        for e in edges if 'start' in e and 'end' in e))
    print(f"corners     {len(d['estimates']['corners'])}")
    rtf = timings.get("real_time_factor")
    print(f"time        {timings['sim_time_s']:.2f} s sim, {timings['wall_time_s']:.2f} s wall"
          + (f" ({rtf:.1f}x real time)" if rtf else ""))
    print(f"max force   {d['max_force_n']:.2f} N")
    if trips:
        # deferred: the haptic layer adds to explore --help, loaded only for a trip
        from explore.app.results import trip_line

        print(f"safety      {len(trips)} trip(s)" + "".join(f"\n            {trip_line(t)}" for t in trips[:3])
              + (f"\n            ... and {len(trips) - 3} more (result.json safety_trips)" if len(trips) > 3 else ""))
    ratio = d["extra"].get("max_joint_torque_over_limit")
    if ratio is not None:
        print(f"joint torque {ratio:.0%} of a joint's effort limit at most")
    detected = (d["extra"].get("sensor_health") or {}).get("detected")
    if detected:
        print(f"sensor faults detected: {', '.join(sorted(detected))}")
    raw_log = d["extra"].get("log") or {}  # explore run --log: the raw log, unless it failed
    print(f"written     {out / 'result.json'}" + (f", {d['extra'].get('rrd')}" if d['extra'].get('rrd') else "")
          + (f", {raw_log['path']}" if raw_log.get("path") and not raw_log.get("error") else "")
          + "".join(f", {p}" for p in d["extra"].get("summary_png") or []))
    if d["extra"].get("summary_png_warning"):
        print(f"warning     {d['extra']['summary_png_warning']}")


def _evidence_line(ev: dict) -> str:
    """One line of an edge's evidence (``fit_edge``): located contacts by kind and tactile
    type, bounds and face contacts left out, the rms about the line."""
    kinds = ", ".join(f"{k} {v}" for k, v in (ev.get("contacts") or {}).items())
    types = ", ".join(f"{k} {v}" for k, v in (ev.get("types") or {}).items())
    rms = ev.get("curve_rms_m", ev.get("rms_m"))
    return (f"{kinds} ({types}); {ev.get('bounds', 0)} bounds, {ev.get('face_contacts', 0)} face contacts "
            f"left out; rms {rms * 1e3:.1f} mm" if rms is not None else f"{kinds} ({types})")


#: the widest line ``explore bench NAME`` prints without ``--json``
TEXT_WIDTH = 100


_TABLE_ROWS = 12


def _scalar_text(v: object) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        text = f"{v:.6g}"
        return text + ".0" if text.lstrip("-").isdigit() else text  # 18.0, not 18
    if isinstance(v, (list, tuple)) and all(not isinstance(x, (dict, list, tuple)) for x in v):
        return "[" + ", ".join(_scalar_text(x) for x in v) + "]"
    if isinstance(v, (dict, list, tuple)):
        return json.dumps(v, separators=(",", ":"), default=str)
    return str(v)


def _clip(line: str, width: int, more: str = "") -> str:
    """``line`` cut to ``width`` characters; what was cut is said by ``…`` and ``more``."""
    if len(line) <= width:
        return line
    tail = "…" + (f" ({more})" if more else "")
    return line[: max(0, width - len(tail))] + tail


def bench_text(result: dict, width: int = TEXT_WIDTH) -> list[str]:
    """A benchmark's result as short readable lines: nested mappings as dotted keys, a list
    of rows as a small table (the first :data:`_TABLE_ROWS`), every line at most ``width``
    characters (``--json`` has everything)."""
    items: list[tuple[str, object]] = []

    def flatten(key: str, v: object) -> None:
        if isinstance(v, dict) and v:
            for k, x in v.items():
                flatten(f"{key}.{k}" if key else str(k), x)
        else:
            items.append((key, v))

    flatten("", result)
    key_w = min(40, max((len(k) for k, v in items if not _is_rows(v)), default=0))
    lines: list[str] = []
    for key, v in items:
        if _is_rows(v):
            lines.append(f"{key}: {len(v)} rows")  # type: ignore[arg-type]
            lines.extend(_table(v, width, indent="  "))  # type: ignore[arg-type]
            continue
        n = len(v) if isinstance(v, (list, tuple)) else 0
        lines.append(_clip(f"{key:<{key_w}}  {_scalar_text(v)}", width, f"{n} values, --json" if n else "--json"))
    return lines


def _is_rows(v: object) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(r, dict) for r in v)


def _table(rows: list[dict], width: int, indent: str) -> list[str]:
    columns = list(dict.fromkeys(k for r in rows for k in r))
    shown = rows[:_TABLE_ROWS]
    cells = [[_scalar_text(r.get(c)) for c in columns] for r in shown]
    widths = [max(len(str(c)), *(len(row[i]) for row in cells)) for i, c in enumerate(columns)]
    out = [_clip(indent + "  ".join(f"{c:<{w}}" for c, w in zip(columns, widths, strict=True)).rstrip(), width)]
    out += [_clip(indent + "  ".join(f"{x:<{w}}" for x, w in zip(row, widths, strict=True)).rstrip(), width) for row in cells]
    if len(rows) > len(shown):
        out.append(f"{indent}... and {len(rows) - len(shown)} more (--json)")
    return out
