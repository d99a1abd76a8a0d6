"""Reading a written ``.rrd`` back for tests, with Rerun's own reader (``rerun.chunk.RrdReader``,
rerun-sdk's public API; no viewer, no extra package)."""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

from rerun.chunk import RrdReader

TIMELINE = "sim_time"


def read_rrd(path: Path) -> dict[str, list[Any]]:
    """entity path → the record batches (pyarrow) of its chunks, in file order."""
    out: dict[str, list[Any]] = defaultdict(list)
    for chunk in RrdReader(path).stream().to_chunks():
        out[str(chunk.entity_path)].append(chunk.to_record_batch())
    return out


def rows(batches: list[Any], column: str) -> list[tuple[float, Any]]:
    """(sim_time in s, value) of every temporal row holding ``column``, in time order."""
    out = []
    for rb in batches:
        if column not in rb.schema.names or TIMELINE not in rb.schema.names:
            continue
        for t, v in zip(rb.column(TIMELINE).to_pylist(), rb.column(column).to_pylist(), strict=False):
            if v is not None:
                out.append((t.total_seconds(), v))
    return sorted(out, key=lambda r: r[0])


def static_value(batches: list[Any], column: str) -> Any:
    """The last static value of ``column``."""
    for rb in batches:
        if column in rb.schema.names and TIMELINE not in rb.schema.names:
            return rb.column(column).to_pylist()[-1]
    raise KeyError(column)
