"""Run many independent episodes on local processes or on Ray, resumably.

An :class:`Episode` names a top-level function (``"module:function"``) and its JSON-able
keyword arguments. :func:`run_episodes` calls ``fn(**kwargs)`` once per episode in a
worker process — a :class:`concurrent.futures.ProcessPoolExecutor` with the ``spawn``
start method by default (pybullet and numba are not fork-safe once initialised), or Ray
tasks when ``ray_address`` is given — and writes each finished episode at once, atomically,
to ``OUT/episodes/<id>.json``. There is no scheduler here beyond those two libraries: the
loop only keeps at most ``workers`` episodes in flight, writes what finishes and resubmits
what crashed.

Resume
    An episode whose file exists with ``status: ok`` and the same ``fn`` and ``kwargs`` is
    not run again; its record is read back (``skipped=True``). A ``failed`` record, or one
    written for other arguments, is run again and overwritten. Temporary files of a sweep
    killed mid-write are removed at the start (so one folder serves one sweep at a time).

Retries and crashes
    An episode is tried at most ``1 + retries`` times. A try fails when ``fn`` raises
    (any exception, ``SystemExit`` included; the traceback is kept), when it returns
    something that is not a mapping, or when its worker process dies (``os._exit``, a
    segfault, the OOM killer). A process pool cannot tell which of its running episodes
    killed a worker, so after a pool break the episodes that were in flight are run again
    one at a time (the other workers idle): a death there is the episode's own. Only such
    attributable tries count in ``attempts``; a neighbour's crash never fails an episode.
    On Ray every task has its own worker, so a death is always attributable. After the
    last try the episode is recorded ``failed`` and the sweep goes on.

Stopping
    Ctrl-C, or SIGTERM to the ``explore`` command (which treats it as Ctrl-C), stops the
    driver and terminates the running workers; their episodes are not recorded and run
    again on resume. Every worker also asks the kernel (Linux ``PR_SET_PDEATHSIG``) for a
    SIGTERM when the process that started it ends, so a driver killed outright (SIGKILL,
    the OOM killer) leaves no orphan computing at full speed.

Determinism
    Nothing here seeds anything: an episode's result may depend only on its ``kwargs``
    (pass the seed in them). Workers are reused between episodes, so ``fn`` must not keep
    state across calls that changes its result.

``OUT/episodes/<id>.json`` (``schema_version`` 1; :class:`EpisodeRecord`)
-------------------------------------------------------------------------
==================  =========================================================================
key                 meaning
==================  =========================================================================
``schema_version``  1
``id``              the episode id (``[A-Za-z0-9_.=+-]``, at most 200 characters)
``fn``              ``"module:function"`` that was called
``kwargs``          the keyword arguments it was called with
``tags``            free-form labels of the episode (e.g. a sweep's axis values), ``{}``
``status``          ``"ok"`` ``fn`` returned a mapping; ``"failed"`` every try failed
``attempts``        tries that ran to an outcome attributable to this episode (>= 1)
``result``          what ``fn`` returned, as plain JSON (``null`` when failed)
``error``           the last failure (exception type, message and traceback, or
                    ``"worker process died: ..."``); ``null`` when ok
``wall_time_s``     wall time of the last try inside the worker, s
``worker``          ``{"host", "pid", "backend": "process"|"ray"}`` of the last try
``finished_at``     UTC ISO time the record was written
==================  =========================================================================
"""
from __future__ import annotations

import ctypes
import importlib
import json
import logging
import multiprocessing
import os
import re
import signal
import socket
import sys
import time
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

from explore.app.progress import Stages
from explore.errors import ConfigError, ExploreError
from explore.io import to_jsonable, write_json

__all__ = [
    "Episode",
    "EpisodeRecord",
    "EpisodeStatus",
    "run_episodes",
    "read_episode_record",
    "read_episode_records",
    "episode_path",
    "RECORD_SCHEMA_VERSION",
    "die_with_parent",
    "process_pool",
    "terminate_pool",
]

log = logging.getLogger(__name__)

RECORD_SCHEMA_VERSION = 1
EpisodeStatus = Literal["ok", "failed"]
_ID_RE = re.compile(r"^[A-Za-z0-9_.=+-]{1,200}$")
_FN_RE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class Episode:
    """One unit of work: ``fn(**kwargs)`` in a worker; ``tags`` are copied to its record."""

    id: str
    fn: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    tags: dict[str, Any] = field(default_factory=dict)

    def check(self) -> None:
        """Raise :class:`ConfigError` unless the id is a safe file name, ``fn`` reads
        ``module:function`` and ``kwargs``/``tags`` are JSON-able."""
        if not isinstance(self.id, str) or not _ID_RE.match(self.id) or self.id in (".", ".."):
            raise ConfigError(f"episode id {self.id!r} is not a file name of [A-Za-z0-9_.=+-] "
                              "(at most 200 characters)")
        if not isinstance(self.fn, str) or not _FN_RE.match(self.fn):
            raise ConfigError(f"episode {self.id}: fn {self.fn!r} is not 'module:function'")
        for what, value in (("kwargs", self.kwargs), ("tags", self.tags)):
            if not isinstance(value, Mapping):
                raise ConfigError(f"episode {self.id}: {what} must be a mapping, got {type(value).__name__}")
            try:
                json.dumps(value, allow_nan=False)
            except (TypeError, ValueError) as exc:
                raise ConfigError(f"episode {self.id}: {what} are not plain JSON ({exc})") from None


@dataclass
class EpisodeRecord:
    """The outcome of one episode: the content of ``OUT/episodes/<id>.json`` (module doc).

    ``skipped`` is not stored: it is ``True`` on a record read back by a resumed sweep.
    """

    id: str
    fn: str
    kwargs: dict[str, Any]
    status: EpisodeStatus
    attempts: int
    result: dict[str, Any] | None = None
    error: str | None = None
    wall_time_s: float = 0.0
    worker: dict[str, Any] = field(default_factory=dict)
    tags: dict[str, Any] = field(default_factory=dict)
    finished_at: str | None = None
    schema_version: int = RECORD_SCHEMA_VERSION
    skipped: bool = False

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict[str, Any]:
        return {"schema_version": self.schema_version, "id": self.id, "fn": self.fn,
                "kwargs": self.kwargs, "tags": self.tags, "status": self.status,
                "attempts": self.attempts, "result": self.result, "error": self.error,
                "wall_time_s": self.wall_time_s, "worker": self.worker,
                "finished_at": self.finished_at}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "EpisodeRecord":
        if d.get("status") not in ("ok", "failed"):
            raise ValueError(f"status must be 'ok' or 'failed', got {d.get('status')!r}")
        return cls(id=str(d["id"]), fn=str(d["fn"]), kwargs=dict(d.get("kwargs") or {}),
                   status=d["status"], attempts=int(d["attempts"]), result=d.get("result"),
                   error=d.get("error"), wall_time_s=float(d.get("wall_time_s") or 0.0),
                   worker=dict(d.get("worker") or {}), tags=dict(d.get("tags") or {}),
                   finished_at=d.get("finished_at"),
                   schema_version=int(d.get("schema_version", RECORD_SCHEMA_VERSION)))


def episode_path(out_dir: str | Path, episode_id: str) -> Path:
    return Path(out_dir) / "episodes" / f"{episode_id}.json"


def read_episode_record(path: str | Path) -> EpisodeRecord | None:
    """The record in ``path``, or ``None`` when it is missing or unreadable (a torn or
    foreign file is treated as not done)."""
    try:
        with open(path, encoding="utf-8") as f:
            return EpisodeRecord.from_dict(json.load(f))
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        log.warning("ignoring unreadable episode record %s: %s", path, exc)
        return None


def read_episode_records(out_dir: str | Path) -> list[EpisodeRecord]:
    """Every readable record under ``OUT/episodes/``, sorted by id."""
    out = []
    for path in sorted((Path(out_dir) / "episodes").glob("*.json")):
        rec = read_episode_record(path)
        if rec is not None:
            out.append(rec)
    return sorted(out, key=lambda r: r.id)


# ---------------------------------------------------------------------------- worker side
#: ``prctl`` option: the signal a process gets when the thread that started it ends
_PR_SET_PDEATHSIG = 1


def die_with_parent() -> None:
    """Ask the kernel for a SIGTERM to this process when its parent ends (Linux; nothing
    elsewhere): the initializer of every worker pool, so a killed driver leaves no orphans."""
    if not sys.platform.startswith("linux"):
        return
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() == 1:  # the parent ended before the request was made
        os.kill(os.getpid(), signal.SIGTERM)


def process_pool(workers: int) -> ProcessPoolExecutor:
    """A pool of ``workers`` spawned processes (pybullet and numba are not fork-safe) that
    end with the process that made them (:func:`die_with_parent`)."""
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=die_with_parent)


def terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Terminate ``pool``'s worker processes now (a running episode is lost) and shut it down."""
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _resolve(fn: str) -> Callable[..., Any]:
    module, _, name = fn.partition(":")
    obj = getattr(importlib.import_module(module), name)
    if not callable(obj):
        raise TypeError(f"{fn} is not callable")
    return obj


def _call(fn: str, kwargs: dict[str, Any], backend: str) -> dict[str, Any]:
    """Run one try in a worker; never raises for a failure of ``fn`` (only a dead process
    can lose a try)."""
    worker = {"host": socket.gethostname(), "pid": os.getpid(), "backend": backend}
    t0 = time.perf_counter()
    try:
        value = _resolve(fn)(**kwargs)
        if not isinstance(value, Mapping):
            raise TypeError(f"{fn} returned {type(value).__name__}, expected a dict")
        result = to_jsonable(dict(value))
        return {"ok": True, "result": result, "error": None,
                "wall_time_s": time.perf_counter() - t0, "worker": worker}
    except (Exception, SystemExit) as exc:
        tb = traceback.format_exc(limit=20)
        return {"ok": False, "result": None, "error": f"{type(exc).__name__}: {exc}\n{tb}",
                "wall_time_s": time.perf_counter() - t0, "worker": worker}


# ---------------------------------------------------------------------------- driver side
class _Book:
    """Attempts, records and the progress display of one :func:`run_episodes` call."""

    def __init__(self, out_dir: Path, retries: int, on_done: Callable[[EpisodeRecord], None]):
        self.out_dir = out_dir
        self.retries = retries
        self.attempts: dict[str, int] = {}
        self.on_done = on_done

    def outcome(self, ep: Episode, out: Mapping[str, Any]) -> bool:
        """Count one attributable try; write the record when it is final. Returns True
        when the episode should be tried again."""
        n = self.attempts.get(ep.id, 0) + 1
        self.attempts[ep.id] = n
        if not out["ok"] and n <= self.retries:
            log.info("episode %s failed (try %d), retrying: %s", ep.id, n,
                     str(out["error"]).splitlines()[0])
            return True
        rec = EpisodeRecord(id=ep.id, fn=ep.fn, kwargs=dict(ep.kwargs), tags=dict(ep.tags),
                            status="ok" if out["ok"] else "failed", attempts=n,
                            result=out["result"], error=out["error"],
                            wall_time_s=float(out["wall_time_s"]), worker=dict(out["worker"]),
                            finished_at=datetime.now(timezone.utc).isoformat(timespec="seconds"))
        write_json(episode_path(self.out_dir, ep.id), rec.to_dict())
        if not rec.ok:
            log.warning("episode %s failed after %d tries: %s", ep.id, n,
                        str(rec.error).splitlines()[0])
        self.on_done(rec)
        return False


def _died(backend: str, why: str) -> dict[str, Any]:
    return {"ok": False, "result": None, "error": f"worker process died: {why}",
            "wall_time_s": 0.0, "worker": {"backend": backend}}


def _run_local(todo: list[Episode], workers: int, book: _Book) -> None:
    pending: deque[Episode] = deque(todo)
    isolate: deque[Episode] = deque()  # in flight during a pool break: one at a time
    pool = process_pool(workers)
    inflight: dict[Future, Episode] = {}

    def submit(queue: deque[Episode]) -> bool:
        ep = queue.popleft()
        try:
            inflight[pool.submit(_call, ep.fn, ep.kwargs, "process")] = ep
            return True
        except BrokenProcessPool:  # broke after the last wait: its futures will tell
            queue.appendleft(ep)
            return False

    try:
        while pending or isolate or inflight:
            if isolate:
                if not inflight:
                    submit(isolate)
            else:
                while pending and len(inflight) < workers and submit(pending):
                    pass
            if not inflight:  # the pool broke with nothing in flight (an idle worker died)
                pool.shutdown(wait=True, cancel_futures=True)
                pool = process_pool(workers)
                continue
            done, _ = wait(inflight, return_when=FIRST_COMPLETED)
            if any(isinstance(f.exception(), BrokenProcessPool) for f in done):
                done, _ = wait(inflight)  # a broken pool fails every future at once
            crashed: list[tuple[Episode, BaseException]] = []
            for fut in done:
                ep = inflight.pop(fut)
                exc = fut.exception()
                if isinstance(exc, BrokenProcessPool):
                    crashed.append((ep, exc))
                elif exc is not None:  # pickling errors and the like: the try failed
                    if book.outcome(ep, _died("process", f"{type(exc).__name__}: {exc}")):
                        pending.appendleft(ep)
                elif book.outcome(ep, fut.result()):
                    pending.appendleft(ep)
            if not crashed:
                continue
            pool.shutdown(wait=True, cancel_futures=True)
            pool = process_pool(workers)
            if len(crashed) == 1:  # alone in flight: the death is its own
                ep, exc = crashed[0]
                if book.outcome(ep, _died("process", str(exc))):
                    isolate.append(ep)
            else:
                log.info("a worker died with %d episodes in flight; running them one at a time",
                         len(crashed))
                isolate.extend(sorted((ep for ep, _ in crashed), key=lambda e: e.id))
    except BaseException:  # Ctrl-C or an error of our own: do not wait for running episodes
        terminate_pool(pool)
        raise
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _run_ray(todo: list[Episode], workers: int | None, address: str, book: _Book) -> None:
    try:
        import ray  # deferred: ray: seconds to import, loaded only for --ray
    except ImportError as exc:  # pragma: no cover - ray is a dependency
        raise ExploreError(f"--ray needs the 'ray' package ({exc})") from None
    started = False
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False,
                     log_to_driver=False, configure_logging=False)
        else:
            ray.init(address=address, log_to_driver=False, configure_logging=False)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_call)
        ex = ray.exceptions
        deaths = tuple(getattr(ex, n) for n in ("WorkerCrashedError", "NodeDiedError",
                                                "LocalRayletDiedError", "OutOfMemoryError")
                       if hasattr(ex, n))
        limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        pending: deque[Episode] = deque(todo)
        inflight: dict[Any, Episode] = {}
        while pending or inflight:
            while pending and len(inflight) < limit:
                ep = pending.popleft()
                inflight[remote.remote(ep.fn, ep.kwargs, "ray")] = ep
            ready, _ = ray.wait(list(inflight), num_returns=1)
            for ref in ready:
                ep = inflight.pop(ref)
                try:
                    out = ray.get(ref)
                except ray.exceptions.RayError as exc:  # worker died, node lost, ...
                    first = str(exc).splitlines()[0] if str(exc) else ""
                    if isinstance(exc, deaths):
                        out = _died("ray", f"{type(exc).__name__}: {first}")
                    else:  # e.g. the package is not importable on the worker
                        out = {**_died("ray", ""), "error": f"ray task error: {type(exc).__name__}: {exc}"}
                if book.outcome(ep, out):
                    pending.appendleft(ep)
    finally:
        if started:
            ray.shutdown()


def run_episodes(episodes: Iterable[Episode], out_dir: str | Path, workers: int | None = None,
                 ray_address: str | None = None, progress: bool = True,
                 retries: int = 1) -> list[EpisodeRecord]:
    """Run ``episodes`` (see the module doc); returns their records in the given order.

    ``workers``: processes (or Ray tasks in flight); ``None`` = one per core (on a Ray
    cluster: its CPU count). ``ray_address``: ``None`` = local processes, ``"local"`` = a
    Ray instance started here (or the one already initialised in this process), else the
    address of a running cluster (``"auto"``, ``"ray://host:10001"``, ...). ``retries``:
    extra tries after a failed one. ``progress``: a bar with ETA on a terminal (stderr,
    :class:`explore.app.progress.Stages`: inside a bench's own bar it is drawn with it).
    """
    episodes = list(episodes)
    seen: set[str] = set()
    for ep in episodes:
        ep.check()
        if ep.id in seen:
            raise ConfigError(f"episode id {ep.id!r} appears twice")
        seen.add(ep.id)
    if workers is not None and workers < 1:
        raise ConfigError(f"workers must be >= 1, got {workers}")
    if retries < 0:
        raise ConfigError(f"retries must be >= 0, got {retries}")
    out = Path(out_dir)
    (out / "episodes").mkdir(parents=True, exist_ok=True)
    for torn in (out / "episodes").glob(".*.json.*.tmp"):  # left by a sweep killed mid-write
        torn.unlink(missing_ok=True)

    records: dict[str, EpisodeRecord] = {}
    todo: list[Episode] = []
    for ep in episodes:
        rec = read_episode_record(episode_path(out, ep.id))
        same = (rec is not None and rec.fn == ep.fn
                and rec.kwargs == json.loads(json.dumps(ep.kwargs)))
        if rec is not None and rec.ok and same:
            rec.skipped = True
            records[ep.id] = rec
        else:
            if rec is not None and rec.ok and not same:
                log.warning("episode %s: stored record has other arguments; running it again", ep.id)
            todo.append(ep)

    failed = 0
    backend = "processes" if ray_address is None else f"ray {ray_address}"
    done_before = f", {len(episodes) - len(todo)} done before" if len(todo) < len(episodes) else ""
    with Stages(f"episodes ({backend}{done_before})", enabled=progress, transient=False) as bar:
        task = bar.stage("0 failed", total=len(todo), unit="episodes")

        def on_done(rec: EpisodeRecord) -> None:
            nonlocal failed
            records[rec.id] = rec
            failed += 0 if rec.ok else 1
            task.advance(description=f"{failed} failed")

        book = _Book(out, retries, on_done)
        if todo:
            if ray_address is None:
                n = workers or os.cpu_count() or 1
                _run_local(todo, min(n, len(todo)), book)
            else:
                _run_ray(todo, workers, ray_address, book)
    if len(todo) < len(episodes):
        log.info("%d of %d episodes were already done", len(episodes) - len(todo), len(episodes))
    return [records[ep.id] for ep in episodes]

