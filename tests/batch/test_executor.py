"""The episode executor: records on disk, resume, retries, crashes (local processes)."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from explore.app.batch.executor import (
    Episode,
    EpisodeRecord,
    episode_path,
    read_episode_record,
    read_episode_records,
    run_episodes,
)
from explore.app.batch.testing import noisy_square
from explore.errors import ConfigError

FN = "explore.app.batch.testing:noisy_square"


def _squares(n: int) -> list[Episode]:
    return [Episode(f"sq-{i:02d}", FN, {"x": float(i), "seed": 100 + i}, tags={"x": float(i)})
            for i in range(n)]


def test_records_are_written_and_returned_in_order(tmp_path):
    eps = _squares(5)
    recs = run_episodes(eps, tmp_path, workers=2, progress=False)
    assert [r.id for r in recs] == [e.id for e in eps]
    for ep, rec in zip(eps, recs, strict=False):
        assert rec.status == "ok" and rec.attempts == 1 and not rec.skipped
        assert rec.result == noisy_square(**ep.kwargs)  # same numbers as in this process
        assert rec.worker["backend"] == "process"
        on_disk = json.loads(episode_path(tmp_path, ep.id).read_text())
        assert on_disk["status"] == "ok" and on_disk["kwargs"] == ep.kwargs
        assert on_disk["tags"] == {"x": ep.kwargs["x"]}
        assert EpisodeRecord.from_dict(on_disk).result == rec.result
    assert [r.id for r in read_episode_records(tmp_path)] == [e.id for e in eps]


def test_finished_episodes_are_skipped_on_resume(tmp_path):
    eps = _squares(4)
    run_episodes(eps[:2], tmp_path, workers=1, progress=False)
    before = {e.id: episode_path(tmp_path, e.id).read_text() for e in eps[:2]}
    recs = run_episodes(eps, tmp_path, workers=2, progress=False)
    assert [r.skipped for r in recs] == [True, True, False, False]
    for eid, text in before.items():  # not rewritten
        assert episode_path(tmp_path, eid).read_text() == text
    # a record for other arguments is not a finished episode
    changed = [Episode("sq-00", FN, {"x": 7.0, "seed": 1})]
    rec = run_episodes(changed, tmp_path, workers=1, progress=False)[0]
    assert not rec.skipped and rec.result["y"] == pytest.approx(49.0, abs=1.0)


def test_exception_is_retried_once_then_failed_and_the_sweep_goes_on(tmp_path):
    eps = [Episode("bad", "explore.app.batch.testing:raise_error", {"message": "no luck"}),
           *_squares(2)]
    recs = run_episodes(eps, tmp_path, workers=2, progress=False, retries=1)
    bad = recs[0]
    assert bad.status == "failed" and bad.attempts == 2 and bad.result is None
    assert "RuntimeError: no luck" in bad.error and "Traceback" in bad.error
    assert [r.status for r in recs[1:]] == ["ok", "ok"]
    # failed episodes are run again on resume
    again = run_episodes(eps, tmp_path, workers=1, progress=False, retries=0)
    assert again[0].attempts == 1 and not again[0].skipped and again[1].skipped


def test_dead_worker_is_retried_once_then_failed_without_failing_neighbours(tmp_path):
    eps = [*_squares(3), Episode("crasher", "explore.app.batch.testing:crash", {"code": 9}),
           *[Episode(f"after-{i}", FN, {"x": 1.0, "seed": i}) for i in range(3)]]
    recs = {r.id: r for r in run_episodes(eps, tmp_path, workers=2, progress=False)}
    crasher = recs.pop("crasher")
    assert crasher.status == "failed" and crasher.attempts == 2
    assert crasher.error.startswith("worker process died")
    assert json.loads(episode_path(tmp_path, "crasher").read_text())["status"] == "failed"
    for rec in recs.values():  # in flight during the crash or not, every other one is fine
        assert rec.status == "ok" and rec.attempts == 1, rec


def test_a_crash_the_second_try_survives_is_ok(tmp_path):
    marker = tmp_path / "marker"
    eps = [Episode("flaky", "explore.app.batch.testing:crash_first_time",
                   {"marker": str(marker), "x": 3.0})]
    rec = run_episodes(eps, tmp_path / "out", workers=1, progress=False)[0]
    assert marker.exists()
    assert rec.status == "ok" and rec.attempts == 2 and rec.result == {"y": 9.0}


def test_bad_episodes_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(ConfigError, match="not 'module:function'"):
        run_episodes([Episode("a", "no_colon", {})], tmp_path, progress=False)
    with pytest.raises(ConfigError, match="not a file name"):
        run_episodes([Episode("a/b", FN, {})], tmp_path, progress=False)
    with pytest.raises(ConfigError, match="appears twice"):
        run_episodes([Episode("a", FN, {"x": 1}), Episode("a", FN, {"x": 2})], tmp_path,
                     progress=False)
    with pytest.raises(ConfigError, match="not plain JSON"):
        run_episodes([Episode("a", FN, {"x": object()})], tmp_path, progress=False)
    assert not list((tmp_path / "episodes").glob("*.json")) if (tmp_path / "episodes").exists() else True


def test_unreadable_record_counts_as_not_done(tmp_path):
    path = episode_path(tmp_path, "sq-00")
    path.parent.mkdir(parents=True)
    path.write_text("{ torn")
    assert read_episode_record(path) is None
    rec = run_episodes(_squares(1), tmp_path, workers=1, progress=False)[0]
    assert rec.status == "ok" and not rec.skipped


_DRIVER = """
import signal, sys
from explore.app.batch.executor import Episode, run_episodes
from explore.app.cli.entry import _sigterm_as_sigint
signal.signal(signal.SIGTERM, _sigterm_as_sigint)
if sys.argv[3] == "sigint-ignored":  # started by a script in the background: SIGINT is SIG_IGN
    signal.signal(signal.SIGINT, signal.SIG_IGN)
eps = [Episode(f"s{i}", "explore.app.batch.testing:sleep_in_worker", {"pid_dir": sys.argv[1]}) for i in range(4)]
try:
    run_episodes(eps, sys.argv[2], workers=2, progress=False)
except KeyboardInterrupt:
    sys.exit(130)
"""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (ended, not yet reaped by init) counts as gone
        return Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def _start_driver(tmp_path, sigint="default"):
    pids = tmp_path / "pids"
    pids.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", _DRIVER, str(pids), str(tmp_path / "out"), sigint])
    deadline = time.monotonic() + 120
    while len(list(pids.glob("*.pid"))) < 2:
        assert proc.poll() is None, "the driver ended before its workers started"
        assert time.monotonic() < deadline, "the workers did not start within 120 s"
        time.sleep(0.2)
    return proc, [int(p.stem) for p in pids.glob("*.pid")]


def _wait_gone(pids: list[int], timeout_s: float = 20.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
@pytest.mark.parametrize("sigint", ["default", "sigint-ignored"])
def test_sigterm_to_the_driver_stops_it_and_its_busy_workers(tmp_path, sigint):
    # "sigint-ignored": a bench started in the background by a shell script ignores SIGINT;
    # SIGTERM passed on as a SIGINT was then ignored too (a bench ran on for an hour)
    proc, workers = _start_driver(tmp_path, sigint)
    try:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 130
        assert _wait_gone(workers) == []
        assert not list((tmp_path / "out" / "episodes").glob("*.json"))  # nothing finished, nothing recorded
    finally:
        proc.kill()
        for p in workers:
            if _alive(p):
                os.kill(p, signal.SIGKILL)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_workers_of_a_killed_driver_end_with_it(tmp_path):
    proc, workers = _start_driver(tmp_path)
    try:
        proc.kill()  # SIGKILL: no handler runs in the driver
        proc.wait(timeout=30)
        assert _wait_gone(workers) == []
    finally:
        for p in workers:
            if _alive(p):
                os.kill(p, signal.SIGKILL)
