"""Progress on the terminal: ``explore run``'s bar, the benches' stages, the expected run time.

One rule for every command (:func:`show_progress`): a bar is drawn on **stderr**, and only
when stderr is a terminal and the command was not given ``--json`` (or ``-q``); stdout only
ever carries the command's result. Bars that are shown at the same time (a bench's stage and
the batch executor's episodes inside it) share one rich console (:func:`stderr_console`), so
rich draws them together instead of over each other.

``explore run`` (:class:`RunBar`): the bar's text is the plan, the running skill and its state
(``find_edge: scan``) and the contacts so far (``TS 3 FTS 1``); its length is the **expected
sim time** of the run, and the count says ``12.3/~28.2 s sim``. The expected time is
measured, not guessed: it is the sim time the last run of the same plan file, scene and robot
took on this machine (:class:`RunTimes`, a small JSON file in the user's cache folder,
:func:`user_cache_dir`), recorded only for runs that ended by their tree (``success``,
``degraded``, ``failure``; a run cut by its time limit, Ctrl-C or an error measures nothing).
Without one the bar is indeterminate (a pulse) and the count is the sim time alone. The plan's
time limit is never the bar's length: a run that succeeds after 28 s of a 300 s limit would
end at a tenth of the bar.

Benches (:class:`Stages`): one bar per stage, each with a description and a total (presses,
runs, trials, simulated seconds), so ``explore bench NAME`` never sits silent for minutes.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
import sys
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    Task,
    TaskID,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from explore.io import write_json

__all__ = ["RunProgress", "RunBar", "RunTimes", "Stages", "Stage", "show_progress", "stderr_console",
           "user_cache_dir", "run_progress", "run_key", "describe_run", "FINISHED_STATUSES"]

log = logging.getLogger(__name__)

T = TypeVar("T")

#: statuses of a run that ended by its tree: the only ones whose sim time is an expectation
FINISHED_STATUSES = frozenset({"success", "degraded", "failure"})
#: the most runs :class:`RunTimes` keeps (the least recently run are dropped)
MAX_RUN_TIMES = 200

_ACTIVE: list[Console] = []  # the consoles of the bars now showing, innermost last


def user_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/explore``, else ``~/.cache/explore`` (made when first written)."""
    base = os.environ.get("XDG_CACHE_HOME", "").strip()
    return (Path(base) if base else Path.home() / ".cache") / "explore"


def stderr_console() -> Console:
    """The console a new bar draws on: that of a bar already showing on the current stderr
    (rich draws the bars of one console together), else a new console on the current stderr
    (a job that redirected ``sys.stderr`` gets its own, which is no terminal)."""
    current = getattr(sys.stderr, "rich_proxied_file", sys.stderr)  # a showing bar proxies stderr
    for console in reversed(_ACTIVE):
        if console.file is current:
            return console
    return Console(file=sys.stderr)


def show_progress(*, json_out: bool = False, quiet: bool = False, console: Console | None = None) -> bool:
    """Whether a command draws its bar: stderr (``console``) is a terminal, and neither
    ``--json`` nor ``-q`` was given."""
    console = console if console is not None else stderr_console()
    return not (json_out or quiet) and console.is_terminal


def _number(x: float) -> str:
    return f"{x:.0f}" if float(x).is_integer() or abs(x) >= 100 else f"{x:.1f}"


class _CountColumn(ProgressColumn):
    """``3/12 presses``; ``3 presses`` while the total is unknown."""

    def render(self, task: Task) -> Text:
        unit = task.fields.get("unit") or ""
        done = _number(task.completed)
        text = done if task.total is None else f"{done}/{_number(task.total)}"
        return Text(f"{text} {unit}".rstrip(), style="progress.download")


class _LiveBars:
    """A rich :class:`Progress` on :func:`stderr_console`, registered while it shows."""

    def __init__(self, progress: Progress) -> None:
        self.progress = progress
        self._registered = False

    @property
    def enabled(self) -> bool:
        """Whether the bars are drawn (rich's ``disable`` decision, see :func:`show_progress`)."""
        return not self.progress.disable

    def start(self) -> None:
        self.progress.start()
        if self.enabled:
            _ACTIVE.append(self.progress.console)
            self._registered = True

    def stop(self) -> None:
        try:
            self.progress.stop()
        finally:
            if self._registered:
                _ACTIVE.remove(self.progress.console)
                self._registered = False


class Stage:
    """One stage of a :class:`Stages` display: a task with a description and a total."""

    def __init__(self, progress: Progress, task: TaskID, title: str) -> None:
        self._progress = progress
        self._task = task
        self._title = title

    def _label(self, description: str) -> str:
        return f"{self._title}: {description}" if self._title else description

    def advance(self, n: float = 1.0, description: str | None = None) -> None:
        """``n`` more done (and a new description, when given)."""
        if description is None:
            self._progress.advance(self._task, n)
        else:
            self._progress.update(self._task, advance=n, description=self._label(description))

    def update(self, completed: float | None = None, description: str | None = None,
               total: float | None = None) -> None:
        """Set how much is done, the description or the total (``None`` leaves each as it is)."""
        self._progress.update(self._task, completed=completed, total=total,
                              description=None if description is None else self._label(description))


class Stages(_LiveBars):
    """A long job's progress on stderr, one bar per stage (:meth:`stage`, :meth:`track`).

    ``title`` prefixes every stage's description (``bench sensor: critical angle at 8 N``).
    ``enabled=False`` (a command given ``--json``) or a stderr that is not a terminal draws
    nothing; the stages still count, so code is the same either way. ``console`` (default
    :func:`stderr_console`, which keeps the stderr it was made on even when a job redirects
    ``sys.stderr`` later): for tests, a rich ``Console(force_terminal=True)``.
    """

    def __init__(self, title: str = "", *, enabled: bool = True, console: Console | None = None,
                 transient: bool = True) -> None:
        console = console if console is not None else stderr_console()
        super().__init__(Progress(
            TextColumn("[bold]{task.description}"), BarColumn(), _CountColumn(), TimeElapsedColumn(),
            TextColumn("eta"), TimeRemainingColumn(), console=console,
            disable=not show_progress(json_out=not enabled, console=console), transient=transient))
        self.title = title

    def __enter__(self) -> "Stages":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def stage(self, description: str, total: float | None, unit: str = "") -> Stage:
        """A new stage of ``total`` steps (``None``: unknown) in ``unit`` (``runs``, ``s sim``)."""
        label = f"{self.title}: {description}" if self.title else description
        return Stage(self.progress, self.progress.add_task(label, total=total, unit=unit), self.title)

    def track(self, items: Iterable[T], description: str, total: int | None = None,
              unit: str = "") -> Iterator[T]:
        """``items`` one by one, a stage advancing after each (total: ``len(items)`` if it has one)."""
        if total is None and hasattr(items, "__len__"):
            total = len(items)  # type: ignore[arg-type]
        stage = self.stage(description, total, unit)
        for item in items:
            yield item
            stage.advance()


# ------------------------------------------------------------------------------ explore run
@dataclass(frozen=True)
class RunProgress:
    """Where a run is, as :func:`explore.app.run.run_plan` reports it every 0.1 s of sim time.

    ``expected_s``: the sim time the run is expected to take (:class:`RunTimes`; ``None``
    when unknown); ``skill`` and ``state``: the running skill (or behaviour) and its state or
    phase (``None`` when nothing runs or it has none); ``contacts_ts`` / ``contacts_fts``: the
    contacts so far, the running skill's included.
    """

    time_s: float
    expected_s: float | None = None
    skill: str | None = None
    state: str | None = None
    contacts_ts: int = 0
    contacts_fts: int = 0


def run_progress(tree: Any, estimate: Any, time_s: float, expected_s: float | None) -> RunProgress:
    """The :class:`RunProgress` of a run whose planner tree is ``tree`` and whose shape
    estimate is ``estimate``: the tree's tip (the running leaf), the state the skill is in
    (the last of its ``outputs.states``), and the contacts published so far together with
    those of the running skill (not published until it ends)."""
    from planner.behaviours import SkillLeaf  # deferred: heavy (the planner's numba kernels), only for a run

    skill = state = None
    contacts = list(estimate.contacts) if estimate is not None else []
    tip = tree.root.tip() if tree is not None else None
    if isinstance(tip, SkillLeaf):
        skill = tip.skill
        runner = tip.runner
        outputs = runner.outputs if runner is not None else None
        if outputs is not None:
            if outputs.states:
                state = outputs.states[-1]
            known = {id(c) for c in contacts}
            contacts += [c for c in outputs.contacts if id(c) not in known]
    elif tip is not None:
        skill = tip.name
    kinds = [str(getattr(c.kind, "value", c.kind)) for c in contacts]
    return RunProgress(time_s=float(time_s), expected_s=expected_s, skill=skill, state=state,
                       contacts_ts=kinds.count("TS"), contacts_fts=kinds.count("FTS"))


def describe_run(label: str, p: RunProgress) -> str:
    """The bar's text: ``run default | find_edge: scan | TS 3 FTS 1``."""
    doing = p.skill if not p.state else f"{p.skill or '?'}: {p.state}"
    parts = [label] + ([doing] if doing else []) + [f"TS {p.contacts_ts} FTS {p.contacts_fts}"]
    return " | ".join(parts)


class _SimTimeColumn(ProgressColumn):
    """``12.3/~28.2 s sim`` (``~``: the last run's time); ``12.3 s sim`` without one."""

    def render(self, task: Task) -> Text:
        expected = "" if task.total is None else f"/~{task.total:.1f}"
        return Text(f"{task.completed:.1f}{expected} s sim", style="progress.download")


class RunBar(_LiveBars):
    """``explore run``'s bar: a context manager whose :meth:`update` is ``run_plan``'s
    ``on_progress``. The length is the expected sim time (indeterminate without one)."""

    def __init__(self, label: str, *, enabled: bool = True, console: Console | None = None) -> None:
        console = console if console is not None else stderr_console()
        super().__init__(Progress(TextColumn("[bold]{task.description}"), BarColumn(bar_width=20), _SimTimeColumn(),
                                  TimeElapsedColumn(), console=console,
                                  disable=not show_progress(json_out=not enabled, console=console),
                                  transient=True))
        self.label = label
        self.task = self.progress.add_task(label, total=None)
        self.last: RunProgress | None = None

    def __enter__(self) -> "RunBar":
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def update(self, p: RunProgress) -> None:
        """Show ``p``; the first expected time fixes the bar's length."""
        self.last = p
        total = p.expected_s if p.expected_s is not None and p.expected_s > 0 else None
        self.progress.update(self.task, completed=p.time_s, total=total, description=describe_run(self.label, p))

    @property
    def description(self) -> str:
        return self.progress.tasks[0].description

    @property
    def total(self) -> float | None:
        return self.progress.tasks[0].total


def run_key(plan: Path, scene: Path, robot: Path) -> str:
    """The :class:`RunTimes` key of a run: a hash of its resolved plan, scene and robot files."""
    text = "\0".join(str(Path(p).resolve()) for p in (plan, scene, robot))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class RunTimes:
    """The sim time of the last finished run of each plan + scene + robot (:func:`run_key`),
    in one JSON file (default ``user_cache_dir() / "run_times.json"``), written atomically.

    A missing or unreadable file holds nothing (it is a cache: the next record replaces it);
    a file that cannot be written is logged, never an error of the run.
    """

    def __init__(self, path: str | Path | None = None) -> None:
        self.path = Path(path) if path is not None else user_cache_dir() / "run_times.json"

    def _read(self) -> dict[str, Any]:
        try:
            doc = json.loads(self.path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        runs = doc.get("runs") if isinstance(doc, dict) else None
        return runs if isinstance(runs, dict) else {}

    def expected_s(self, key: str) -> float | None:
        """The recorded sim time of ``key``'s last finished run, or ``None``."""
        entry = self._read().get(key)
        value = entry.get("sim_time_s") if isinstance(entry, dict) else None
        return float(value) if isinstance(value, (int, float)) and value > 0 else None

    def record(self, key: str, sim_time_s: float, status: str, **about: Any) -> bool:
        """Keep ``sim_time_s`` as ``key``'s expected time if ``status`` is one of
        :data:`FINISHED_STATUSES` (``about``: what the entry is, for a reader of the file);
        returns whether it was written."""
        if status not in FINISHED_STATUSES or not sim_time_s > 0:
            return False
        runs = self._read()
        runs.pop(key, None)
        runs[key] = {"sim_time_s": round(float(sim_time_s), 3), "status": status,
                     "recorded": time.strftime("%Y-%m-%dT%H:%M:%S"), **{k: str(v) for k, v in about.items()}}
        while len(runs) > MAX_RUN_TIMES:
            runs.pop(next(iter(runs)))
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_json(self.path, {"runs": runs})
        except OSError as exc:
            log.warning("could not record the run's sim time in %s: %s", self.path, exc)
            return False
        return True
