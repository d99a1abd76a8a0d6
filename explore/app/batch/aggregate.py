"""Episode records → one table (one row per episode), a summary, and plots.

Table columns, in order: ``id``, the sweep's axes (their table cells: scalars as written,
structures as compact JSON, a named axis's label), the metrics, then ``episode_status``
(``ok``/``failed``), ``attempts``, ``error`` (first line) and ``wall_time_s``. Only
``wall_time_s`` depends on the machine: two runs of a sweep give the same table without it
(:data:`TIMING_COLUMNS`). CSV is written with the standard library, Parquet with pyarrow.

The summary (``summary.json``) has, for every metric, ``overall`` figures over the ok
episodes — numbers: ``n, mean, std, min, max`` (``std`` is the sample standard deviation,
0 for one value); text: ``counts`` per value — and the same ``per_axis``, for every value
of every axis.
"""
from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, cast

from explore.app.batch.executor import EpisodeRecord
from explore.errors import ConfigError
from explore.io import write_bytes, write_json

__all__ = ["TIMING_COLUMNS", "episode_rows", "write_table", "read_table", "summarize",
           "summary_text", "write_summary", "plot_metric"]

#: Columns that depend on the machine and the load, left out when comparing tables.
TIMING_COLUMNS = ("wall_time_s",)


def _cell(v: Any) -> Any:
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    return json.dumps(v, separators=(",", ":"), sort_keys=True)


def episode_rows(records: Iterable[EpisodeRecord], axes: Sequence[str],
                 metrics: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """One row per record (sorted by id). ``metrics`` ``None``: every key the results have,
    in first-seen order."""
    records = sorted(records, key=lambda r: r.id)
    if metrics is None:
        names: list[str] = []
        for r in records:
            for k in (r.result or {}):
                if k not in names and k not in axes:
                    names.append(k)
        metrics = names
    rows = []
    for r in records:
        row: dict[str, Any] = {"id": r.id}
        for a in axes:
            row[a] = _cell(r.tags.get(a))
        for m in metrics:
            row[m] = _cell((r.result or {}).get(m))
        row["episode_status"] = r.status
        row["attempts"] = r.attempts
        row["error"] = (r.error or "").splitlines()[0] if r.error else ""
        row["wall_time_s"] = round(float(r.wall_time_s), 4)
        rows.append(row)
    return rows


def write_table(rows: list[dict[str, Any]], path: str | Path) -> Path:
    """Write ``rows`` atomically as CSV, or as Parquet when ``path`` ends in ``.parquet``."""
    path = Path(path)
    columns = list(rows[0]) if rows else ["id"]
    if path.suffix == ".parquet":
        import pyarrow as pa  # deferred: pyarrow is optional (not a dependency), only for a .parquet table
        import pyarrow.parquet as pq  # deferred: pyarrow is optional (not a dependency), only for a .parquet table

        buf = pa.BufferOutputStream()
        pq.write_table(pa.Table.from_pylist(rows) if rows else pa.table({"id": pa.array([], pa.string())}), buf)
        return write_bytes(path, buf.getvalue().to_pybytes())
    if path.suffix != ".csv":
        raise ConfigError(f"table {path}: expected a .csv or .parquet file name")
    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: ("" if v is None else v) for k, v in row.items()})
    return write_bytes(path, text.getvalue().encode("utf-8"))


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Rows of a table written by :func:`write_table` (CSV cells come back as text)."""
    path = Path(path)
    if path.suffix == ".parquet":
        import pyarrow.parquet as pq  # deferred: pyarrow is optional (not a dependency), only for a .parquet table

        return pq.read_table(path).to_pylist()
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _stats(values: list[Any]) -> dict[str, Any]:
    nums = [float(v) for v in values if _is_number(v) or isinstance(v, bool)]
    if values and len(nums) == len(values):
        n = len(nums)
        mean = sum(nums) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in nums) / (n - 1)) if n > 1 else 0.0
        return {"n": n, "mean": mean, "std": std, "min": min(nums), "max": max(nums)}
    counts: dict[str, int] = {}
    for v in values:
        key = "" if v is None else str(v)
        counts[key] = counts.get(key, 0) + 1
    return {"n": len(values), "counts": dict(sorted(counts.items()))}


def summarize(rows: list[dict[str, Any]], axes: Sequence[str], metrics: Sequence[str]) -> dict[str, Any]:
    """``{"episodes", "ok", "failed", "metrics": {m: {"overall": stats, "per_axis":
    {axis: {value: stats}}}}}`` over the ok rows (module doc)."""
    ok = [r for r in rows if r.get("episode_status") == "ok"]
    out: dict[str, Any] = {"episodes": len(rows), "ok": len(ok), "failed": len(rows) - len(ok),
                           "metrics": {}}
    for m in metrics:
        entry: dict[str, Any] = {"overall": _stats([r.get(m) for r in ok]), "per_axis": {}}
        for a in axes:
            groups: dict[str, list[Any]] = {}
            for r in ok:
                groups.setdefault(str(r.get(a)), []).append(r.get(m))
            entry["per_axis"][a] = {k: _stats(v) for k, v in groups.items()}
        out["metrics"][m] = entry
    return out


def _fmt(st: dict[str, Any]) -> str:
    if "mean" in st:
        return f"{st['mean']:.4g} ± {st['std']:.2g} (n={st['n']})"
    return ", ".join(f"{k or '∅'}: {c}" for k, c in st.get("counts", {}).items()) or "-"


def summary_text(summary: dict[str, Any]) -> str:
    """The summary as plain text: overall, then per axis value (mean ± std (n))."""
    lines = [f"episodes {summary['episodes']}: {summary['ok']} ok, {summary['failed']} failed"]
    for m, entry in summary["metrics"].items():
        lines.append(f"{m}: {_fmt(entry['overall'])}")
        for a, groups in entry["per_axis"].items():
            for value, st in groups.items():
                lines.append(f"    {a} = {value}: {_fmt(st)}")
    return "\n".join(lines)


def write_summary(summary: dict[str, Any], path: str | Path) -> Path:
    return write_json(path, summary)


def _as_float(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if _is_number(v):
        return float(v)
    try:
        f = float(v)
        return f if math.isfinite(f) else None
    except (TypeError, ValueError):
        return None


def plot_metric(rows: list[dict[str, Any]], metric: str, axis: str, path: str | Path,
                title: str | None = None) -> Path:
    """A PNG of ``metric`` against ``axis`` over the ok rows: every episode as a dot, the
    mean ± std per axis value as an error bar. A numeric axis is drawn to scale, any other
    as evenly spaced categories."""
    import matplotlib  # deferred: matplotlib: heavy, loaded only for the plots

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred: matplotlib: heavy, loaded only for the plots

    ok = [r for r in rows if r.get("episode_status") == "ok"]
    if not ok or axis not in ok[0] or metric not in ok[0]:
        have = sorted(ok[0]) if ok else []
        raise ConfigError(f"cannot plot {metric!r} against {axis!r}: "
                          + ("no ok episodes" if not ok else f"columns are {', '.join(have)}"))
    groups: dict[Any, list[float]] = {}
    for r in ok:
        y = _as_float(r.get(metric))
        if y is not None:
            groups.setdefault(r.get(axis), []).append(y)
    if not groups:
        raise ConfigError(f"cannot plot {metric!r}: it has no numeric values")
    keys = list(groups)
    numeric = all(_as_float(k) is not None for k in keys)
    # numeric: every key has a float (cast: the checker does not follow `numeric`)
    keys.sort(key=lambda k: (cast(float, _as_float(k)) if numeric else str(k)))
    xs = [cast(float, _as_float(k)) if numeric else i for i, k in enumerate(keys)]
    fig, ax = plt.subplots(figsize=(6.4, 4.0), dpi=100)
    for x, k in zip(xs, keys, strict=False):
        ys = groups[k]
        ax.plot([x] * len(ys), ys, "o", color="tab:blue", alpha=0.35, ms=4)
    means = [sum(groups[k]) / len(groups[k]) for k in keys]
    stds = [math.sqrt(sum((y - m) ** 2 for y in groups[k]) / (len(groups[k]) - 1)) if len(groups[k]) > 1 else 0.0
            for k, m in zip(keys, means, strict=False)]
    ax.errorbar(xs, means, yerr=stds, fmt="s-", color="tab:red", capsize=4, label="mean ± std")
    if not numeric:
        ax.set_xticks(xs, [str(k) for k in keys], rotation=20, ha="right")
    ax.set_xlabel(axis)
    ax.set_ylabel(metric)
    ax.set_title(title or f"{metric} vs {axis} ({len(ok)} episodes)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    return write_bytes(Path(path), buf.getvalue())
