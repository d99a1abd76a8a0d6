"""The recording's timeline: ``sim_time``, a duration in seconds of simulation time (the
wall-clock ``log_time``/``log_tick`` timelines are switched off: runs are deterministic)."""
from __future__ import annotations

from typing import Sequence

import numpy as np
import rerun as rr

TIMELINE = "sim_time"


def _durations(t: Sequence[float] | np.ndarray) -> rr.TimeColumn:
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=np.float64))

