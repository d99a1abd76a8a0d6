"""Live viewers beside the ``.rrd`` (``explore run --connect ADDRESS``, ``--serve-web``,
``--spawn`` with ``--rrd``): each run is a short ``explore run default`` (a fraction of a second
of simulated time) in a fresh process or in this one; the file is complete in every case."""
from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import urllib.request
from pathlib import Path
from typing import Any

import pytest
import rerun_bindings

from explore.app.cli import main
from tests.explore.rrd import read_rrd, rows

ROOT = Path(__file__).resolve().parents[2]
DEADLINE_S = 240.0  # far above what any of these runs needs: a hang fails, a slow machine does not


def _explore(tmp_path: Path, *args: str, **kw: Any) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    return subprocess.Popen([sys.executable, "-m", "explore.app.cli", "run", "default", "-q",
                             "--out", str(tmp_path / "out"), *args], cwd=tmp_path, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _unused_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def _assert_complete(rrd: Path, result: dict[str, Any]) -> None:
    """The file is published, has its footer, and holds the run to its end."""
    assert rrd.is_file() and not list(rrd.parent.glob(f".{rrd.name}.*.partial"))
    assert rerun_bindings.check_for_rrd_footer(str(rrd))
    data = read_rrd(rrd)
    log = rows(data["/log"], "TextLog:text")
    assert log[0][1] == ["plan 'default' seed 0"]
    assert log[-1][1] == [f"run {result['status']}: {result['reason']}"]
    assert rows(data["/tree/status"], "TextDocument:text")
    assert len(rows(data["/tree/transitions"], "TextLog:text")) == len(result["extra"]["transitions"]) >= 1


def test_connect_to_an_address_with_nothing_listening_ends_and_writes_the_whole_file(tmp_path: Path) -> None:
    port = _unused_port()
    assert not _listening(port)
    rrd = tmp_path / "live.rrd"
    proc = _explore(tmp_path, "--max-sim-time", "0.3", "--rrd", str(rrd),
                    "--connect", f"rerun+http://127.0.0.1:{port}/proxy")
    out, err = proc.communicate(timeout=DEADLINE_S)  # rerun tries, buffers, gives up: no hang
    assert proc.returncode == 1, err  # the run's own status (a timeout), not a crash
    assert "Traceback" not in out + err
    assert "a live viewer did not get the whole recording" in err  # said once, as a warning
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["status"] == "timeout" and result["extra"]["rrd"] == str(rrd)
    _assert_complete(rrd, result)


def _lines(stream: Any) -> tuple["queue.Queue[str]", threading.Thread]:
    """The lines of ``stream`` as they come (a thread reads it to its end)."""
    q: queue.Queue[str] = queue.Queue()

    def pump() -> None:
        for line in stream:
            q.put(line)

    reader = threading.Thread(target=pump, daemon=True)
    reader.start()
    return q, reader


def _wait_for(q: "queue.Queue[str]", prefix: str, seen: list[str]) -> str:
    while True:
        line = q.get(timeout=DEADLINE_S)
        seen.append(line)
        if line.startswith(prefix):
            return line.strip()


def test_serve_web_serves_the_viewer_while_the_run_lives_and_after_it_until_ctrl_c(tmp_path: Path) -> None:
    rrd = tmp_path / "web.rrd"
    proc = _explore(tmp_path, "--max-sim-time", "0.5", "--rrd", str(rrd), "--serve-web")
    try:
        assert proc.stderr is not None
        err, reader = _lines(proc.stderr)
        seen: list[str] = []
        url = _wait_for(err, "Rerun web viewer: ", seen).split(": ", 1)[1]
        assert url.startswith("http://127.0.0.1:") and "?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A" in url
        with urllib.request.urlopen(url, timeout=30) as page:  # the viewer's page, over HTTP
            assert page.status == 200 and b"Rerun" in page.read()
        # the run ends; the process keeps serving the recording ...
        assert _wait_for(err, "serving the recording at ", seen).endswith(f"{url} until Ctrl-C")
        relay_port = int(url.split("%3A")[-1].split("%2F")[0])
        assert _listening(relay_port)  # the relay the page reads
        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200
        # ... with the file already complete
        result = json.loads((tmp_path / "out" / "result.json").read_text())
        _assert_complete(rrd, result)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=DEADLINE_S) == 1  # the run's code (a timeout), Ctrl-C only ended the serving
        reader.join(timeout=DEADLINE_S)
        while not err.empty():
            seen.append(err.get_nowait())
        assert not any("Traceback" in line for line in seen), "".join(seen)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_rrd_and_spawn_go_together(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``--rrd FILE --spawn``: the viewer is spawned (here: the call to rerun's ``spawn``
    recorded, no viewer can open headless) and the file written all the same."""
    import rerun as rr

    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(rr, "spawn", lambda **kw: calls.append(kw))
    rrd = tmp_path / "spawned.rrd"
    code = main(["run", "default", "--max-sim-time", "0.2", "-q", "--out", str(tmp_path / "out"),
                 "--rrd", str(rrd), "--spawn"])
    assert code == 1 and calls == [{"connect": False}]
    _assert_complete(rrd, json.loads((tmp_path / "out" / "result.json").read_text()))
