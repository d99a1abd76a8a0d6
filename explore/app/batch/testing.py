"""Cheap, deterministic episode functions for testing the batch machinery.

They are importable top-level functions (as :class:`~explore.app.batch.executor.Episode` needs)
that cost microseconds, so tests can exercise the executor — retries, crashes, resume, the
Ray backend — without a simulator.
"""
from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["noisy_square", "crash", "raise_error", "crash_first_time", "slow_square",
           "square_or_crash"]


def noisy_square(x: float, seed: int = 0) -> dict[str, Any]:
    """``x²`` plus seeded noise: the same arguments give the same numbers in any process."""
    rng = np.random.default_rng(seed)
    noise = float(rng.normal(0.0, 0.1))
    return {"y": x * x + noise, "noise": noise, "draws": rng.integers(0, 1000, 3).tolist()}


def slow_square(x: float, seed: int = 0, delay_s: float = 0.2) -> dict[str, Any]:
    """:func:`noisy_square` after sleeping ``delay_s`` (to stop a sweep half-way)."""
    time.sleep(delay_s)
    return noisy_square(x, seed)


def crash(code: int = 3) -> dict[str, Any]:
    """Kill the worker process without any Python clean-up (like a segfault would)."""
    os._exit(code)


def raise_error(message: str = "boom") -> dict[str, Any]:
    raise RuntimeError(message)


def crash_first_time(marker: str, x: float = 1.0) -> dict[str, Any]:
    """Kill the worker the first time (leaving ``marker``); succeed on the second try."""
    path = Path(marker)
    if not path.exists():
        path.write_text("crashed once\n")
        os._exit(4)
    return {"y": x * x}


def square_or_crash(x: float, crash_x: float | None = None, seed: int = 0) -> dict[str, Any]:
    """:func:`noisy_square`, but the worker dies when ``x == crash_x``."""
    if crash_x is not None and x == crash_x:
        os._exit(5)
    return noisy_square(x, seed)


def sleep_in_worker(pid_dir: str, delay_s: float = 120.0) -> dict[str, Any]:
    """Write this worker's pid as a file in ``pid_dir``, then sleep ``delay_s`` (a worker
    busy with a long episode, for the tests that stop its driver)."""
    Path(pid_dir, f"{os.getpid()}.pid").write_text(str(os.getpid()))
    time.sleep(delay_s)
    return {"pid": os.getpid()}
