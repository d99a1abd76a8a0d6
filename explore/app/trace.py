"""A light time series of one run, for its picture (:mod:`explore.app.summary_png`).

``result.json`` keeps what a run found (contacts, edges, the last alignment scores), not how
it got there. :class:`RunTrace` keeps, in plain lists the application owns:

- **samples** at ``rate_hz`` of simulation time (30 Hz by default, the recorder's rate): the
  contact force magnitude and the pressing (normal) force from the haptic state, N; the pad
  surface position in the world, m; the estimate's alignment scores (0..10, NaN = none);
- **activities**: which leaf of the behaviour tree ran when, and the state (discrete skill)
  or phase (continuous skill) of a running skill, as spans ``[start_s, end_s)``. These are
  followed on every tick of the tree (a state shorter than a sample period is still seen).

The control loop calls :meth:`RunTrace.note_leaf` after every tick of the tree and
:meth:`RunTrace.observe` after every control tick; :meth:`RunTrace.finish` closes the last
span. A 300 s run at 30 Hz keeps ~9,000 samples (well under a megabyte). Nothing here is
read by skills or the planner.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from explore.haptic.perception import HapticState

__all__ = ["Activity", "RunTrace", "append_scores", "leaf_activity"]


@dataclass
class Activity:
    """One span of the run's timeline: ``leaf`` (the running leaf's name: a skill leaf's
    label, a behaviour's or a condition's name; ``None`` when no leaf runs) and ``state``
    (the running skill's state or phase, ``None`` outside a skill), from ``start_s`` to
    ``end_s`` (s of simulation time)."""

    start_s: float
    end_s: float
    leaf: str | None
    state: str | None


def append_scores(columns: dict[str, list[float]], scores: dict[str, float | None], n: int) -> None:
    """One more row of score columns that hold ``n`` rows: each score's value (``None`` as
    NaN), a new score's column NaN before it, a column without a value this row NaN."""
    for name, v in scores.items():
        col = columns.get(name)
        if col is None:
            col = columns[name] = [math.nan] * n
        col.append(math.nan if v is None else float(v))
    for col in columns.values():
        if len(col) < n + 1:
            col.append(math.nan)


def leaf_activity(leaf: Any) -> tuple[str | None, str | None]:
    """``(leaf name, skill state)`` of the tree's tip (``tree.root.tip()``, or ``None``).

    A skill leaf (``planner.behaviours.SkillLeaf``) keeps its runner; the safety monitor's
    wrapper holds the engine's runner as ``inner``, whose ``run.state_name`` is the current
    state (discrete) or phase (continuous). Other leaves have no state."""
    if leaf is None:
        return None, None
    runner = getattr(leaf, "runner", None)
    runner = getattr(runner, "inner", runner)
    state = getattr(getattr(runner, "run", None), "state_name", None) or None
    return str(leaf.name), state


class RunTrace:
    """The sampled force, pad position and scores, and the timeline of leaves and states."""

    def __init__(self, rate_hz: float = 30.0) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {rate_hz}")
        self.rate_hz = float(rate_hz)
        self.t_s: list[float] = []
        self.force_n: list[float] = []
        self.normal_force_n: list[float] = []
        self.pad_xyz_m: list[tuple[float, float, float]] = []
        #: score name → one value per sample (NaN before the score first appears)
        self.scores: dict[str, list[float]] = {}
        self.activities: list[Activity] = []
        self._next_t = -math.inf
        self._current: tuple[str | None, str | None] | None = None
        self._since = 0.0

    # -- per tick ----------------------------------------------------------------------
    def note_leaf(self, time_s: float, leaf: Any) -> None:
        """The tree's tip after every tick of the tree (``tree.root.tip()``, or ``None``):
        a new leaf, or a new state of the running skill, starts a new span at ``time_s``."""
        now = leaf_activity(leaf)
        if now == self._current:
            return
        self._close(time_s)
        self._current, self._since = now, float(time_s)

    def observe(self, haptic_state: "HapticState", scores: dict[str, float | None] | None) -> None:
        """After every control tick, with the tick's haptic state and the estimate's
        alignment scores: every ``1/rate_hz`` of simulation time (the state's ``time_s``),
        keep a sample."""
        time_s = float(haptic_state.time_s)
        if time_s < self._next_t:
            return
        self._next_t = (math.floor(time_s * self.rate_hz + 1e-9) + 1) / self.rate_hz - 1e-9
        n = len(self.t_s)
        self.t_s.append(float(time_s))
        self.force_n.append(float(haptic_state.kinesthetic.force_n))
        self.normal_force_n.append(float(haptic_state.normal_force_n))
        p = haptic_state.tool_pose.position
        self.pad_xyz_m.append((float(p[0]), float(p[1]), float(p[2])))
        append_scores(self.scores, scores or {}, n)

    def _close(self, time_s: float) -> None:
        cur = self._current
        if cur is not None and cur != (None, None) and time_s > self._since:
            self.activities.append(Activity(self._since, float(time_s), cur[0], cur[1]))

    def finish(self, time_s: float) -> None:
        """Close the span still open at the end of the run (``time_s``)."""
        self._close(time_s)
        self._current, self._since = None, float(time_s)

    # -- reading -----------------------------------------------------------------------
    def leaf_spans(self) -> list[Activity]:
        """The activities merged by leaf (consecutive spans of one leaf, whatever its state)."""
        out: list[Activity] = []
        for a in self.activities:
            if out and out[-1].leaf == a.leaf and abs(out[-1].end_s - a.start_s) < 1e-9:
                out[-1] = Activity(out[-1].start_s, a.end_s, a.leaf, None)
            else:
                out.append(Activity(a.start_s, a.end_s, a.leaf, None))
        return out
