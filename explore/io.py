"""Small file helpers every floor may use: JSON-safe conversion and atomic writes.

:func:`to_jsonable` turns data into plain JSON (numpy arrays and scalars, dataclasses,
Enums, ``Path``; NaN and ±inf become ``null``). :func:`write_json` and :func:`write_bytes`
write to a temporary file in the target's folder, flush and fsync it, then ``os.replace`` it
over the target and fsync the folder (:func:`fsync_dir`): a reader sees the old file or the
new one, never a half-written one; on any error the temporary file is removed and the old
file stays as it was. :func:`file_sha256` names a file's content.
"""
from __future__ import annotations

import dataclasses
import enum
import hashlib
import json
import math
import os
import tempfile
from collections.abc import Iterable, Mapping
from datetime import date, datetime
from pathlib import Path, PurePath
from typing import Any

import numpy as np

__all__ = ["to_jsonable", "write_json", "write_bytes", "fsync_dir", "file_sha256"]


def to_jsonable(obj: Any, *, strict: bool = False) -> Any:
    """Plain JSON data from run data.

    numpy arrays → lists, numpy scalars → Python numbers, NaN/±inf → ``None``, Enums → their
    value, ``Path`` → string, objects with ``to_dict()`` (``Contact``, ``Pose``,
    ``ShapeEstimate``, :class:`RunResult`) → that, other dataclasses → their fields, mappings
    → dicts with string keys, sequences and sets → lists (sets sorted when possible),
    ``datetime``/``date`` → ISO strings, bytes → hex. Anything else: ``TypeError`` when
    ``strict``, else its ``repr`` (so a result is never lost over an odd value).
    """
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value, strict=strict)
    if obj is None or isinstance(obj, bool):
        return obj
    if isinstance(obj, str):
        return str(obj)
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.generic):
        if isinstance(obj, np.bool_):
            return bool(obj)
        return to_jsonable(obj.item(), strict=strict)
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" or obj.dtype == object:
            return to_jsonable(obj.tolist(), strict=strict)
        return obj.tolist()
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, (datetime, date)):
        return obj.isoformat()
    if isinstance(obj, (bytes, bytearray)):
        return bytes(obj).hex()
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict) and not isinstance(obj, type):
        return to_jsonable(to_dict(), strict=strict)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name), strict=strict)
                for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(to_jsonable(k, strict=strict)) if not isinstance(k, str) else k:
                to_jsonable(v, strict=strict) for k, v in obj.items()}
    if isinstance(obj, (set, frozenset)):
        items = [to_jsonable(v, strict=strict) for v in obj]
        try:
            return sorted(items)
        except TypeError:
            return items
    if isinstance(obj, Iterable):
        return [to_jsonable(v, strict=strict) for v in obj]
    if strict:
        raise TypeError(f"cannot convert {type(obj).__name__} to JSON: {obj!r}")
    return repr(obj)


def fsync_dir(folder: Path) -> None:
    """Flush a folder's entries to disk (after an ``os.replace`` into it); a no-op where
    folders cannot be opened."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def write_json(path: str | Path, data: Any, *, indent: int | None = 2) -> Path:
    """Write ``data`` (anything :func:`to_jsonable` takes) as JSON to ``path``, atomically.

    The JSON text is made first (a value that does not convert fails before any file is
    touched), then written by :func:`write_bytes`: a temporary file in the same folder
    (``.<name>.*.tmp``), flushed and fsynced, replacing ``path`` in one ``os.replace``; a
    disk error removes the temporary file and leaves an existing ``path`` untouched. Returns
    ``path``.
    """
    text = json.dumps(to_jsonable(data), indent=indent, allow_nan=False, ensure_ascii=False) + "\n"
    return write_bytes(path, text.encode("utf-8"))


def write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (as :func:`write_json`); returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)
    return path


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 16), b""):
            h.update(block)
    return h.hexdigest()
