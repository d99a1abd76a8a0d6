"""How long this process has been alive: the ``timings.first_tick_wall_s`` of ``result.json``.

The kernel's process start time (``/proc/self/stat`` field 22, clock ticks since boot, 10 ms
resolution) against ``CLOCK_BOOTTIME`` now: the interpreter's own start-up and every import
are counted, which a stamp taken by a module at import time would miss. psutil's
``create_time()`` was not used: it adds the boot time, which ``/proc/stat`` gives in whole
seconds, so its age of a fresh process came out ~0.9 s too large on this machine.
Elsewhere than Linux there is no such clock: :func:`seconds_since_process_start` is ``None``.
"""
from __future__ import annotations

import os
import time

__all__ = ["seconds_since_process_start"]

_STARTTIME_FIELD = 19  # field 22 of /proc/PID/stat, counted after the ``(comm)`` field (fields 3…)


def seconds_since_process_start() -> float | None:
    """Wall seconds since this process started (10 ms resolution), ``None`` without ``/proc``."""
    try:
        with open("/proc/self/stat", encoding="ascii") as f:
            stat = f.read()
        ticks = int(stat.rsplit(")", 1)[1].split()[_STARTTIME_FIELD])
        now = time.clock_gettime(time.CLOCK_BOOTTIME)
        return max(0.0, now - ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError, AttributeError):
        return None
