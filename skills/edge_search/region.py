"""The region prior of ``find_edge``: the box of the world the user believes the object is in
(``region_center``, ``region_size``: the object's size about 3x), the box the object itself is
taken to lie in (its middle third plus 3 cm: the links keep off it), and the ``run.scratch``
key of the search's state (``enter_region`` starts it, the scan updates it,
``place_across_edge`` reads it)."""
from __future__ import annotations

import numpy as np

from skills.base import SkillContext
from skills.geometry import unit
from skills.primitives import SkillRun

_SCAN = "edge_scan"   # run.scratch key of the scan's state


def _region(run: SkillRun, ctx: SkillContext) -> tuple[np.ndarray, np.ndarray]:
    """(centre, half size) of the region prior; an empty centre is below the pad now."""
    c = run.params.get("region_center") or []
    size = np.abs(np.asarray(run.params.get("region_size") or [0.5, 0.5, 0.5], dtype=float))
    if len(c) == 0:
        pad = ctx.controller.commanded_pose
        approach = unit(run.params.get("approach", (0.0, 0.0, -1.0)), "approach")
        centre = pad.position + approach * (0.5 * float(np.abs(size) @ np.abs(approach)))
    else:
        centre = np.asarray(c, dtype=float).reshape(3)
    return centre, 0.5 * size


def _object_box(run: SkillRun, ctx: SkillContext) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) corners of the box the object is believed to be in: the region's middle
    third (the prior is the object's size × 3) plus 3 cm."""
    centre, half = _region(run, ctx)
    return centre - (half / 3.0 + 0.03), centre + (half / 3.0 + 0.03)
