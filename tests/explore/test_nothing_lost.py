"""Nothing measured is lost: Ctrl-C and failures mid-run still leave a valid result.json
(with the contacts so far) and a readable .rrd; the same seed gives the same contacts; an
unreachable start pose fails the skill with an IK message that reaches result.json."""
from __future__ import annotations

import json
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from explore.app.progress import RunProgress
from explore.app.run import USER_INTERRUPT, RunOptions, run_plan

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_PLAN = ROOT / "planner" / "plans" / "default.yaml"


def _rrd_entities(path: Path) -> set[str]:
    from rerun.chunk import RrdReader

    return {str(ch.entity_path) for ch in RrdReader(path).stream().to_chunks()}


def test_sigint_mid_run_keeps_the_contacts_so_far(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "explore.app.cli", "-v", "run", "default", "--out", str(out), "-q"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(ln) for ln in proc.stderr], daemon=True).start()
    seen = 0
    deadline = time.monotonic() + 600  # a slow shared machine: wait for contacts, not a fixed time
    try:
        while seen < 2:
            assert proc.poll() is None, "the run ended before it was interrupted"
            assert time.monotonic() < deadline, "no contacts within 600 s"
            try:
                line = lines.get(timeout=1.0)
            except queue.Empty:
                continue
            m = re.search(r"s: (\d+) contacts", line)
            if m:
                seen = int(m.group(1))
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert code == 130, proc.stdout.read() if proc.stdout else ""
    result = json.loads((out / "result.json").read_text())
    assert result["status"] == "interrupted" and result["reason"] == USER_INTERRUPT
    assert len(result["contacts"]) >= seen >= 2
    assert result["counts"]["ts"] + result["counts"]["fts"] == len(result["contacts"])
    assert "/world/contacts/ts" in _rrd_entities(out / "run.rrd") or \
        "/world/contacts/fts" in _rrd_entities(out / "run.rrd")
    assert not list(out.glob(".*.partial")) and not list(out.glob(".*.tmp"))


def test_same_seed_same_contacts_bit_for_bit(tmp_path: Path) -> None:
    """Two runs in one process (the second after the first's global state), one recorded."""
    a = run_plan("default", RunOptions(out_dir=tmp_path / "a", max_sim_time_s=40.0))
    b = run_plan("default", RunOptions(out_dir=tmp_path / "b", record=False, max_sim_time_s=40.0))
    assert len(a.contacts) >= 2
    assert a.contacts == b.contacts
    # and as written: the JSON files hold the same contact list, byte for byte
    ja = json.dumps(json.loads((tmp_path / "a" / "result.json").read_text())["contacts"])
    jb = json.dumps(json.loads((tmp_path / "b" / "result.json").read_text())["contacts"])
    assert ja == jb


def test_an_error_mid_run_writes_status_error_with_the_contacts(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    from skills.runtime import Runtime

    tick = Runtime.tick

    def breaking_tick(self: Runtime, *args: object, **kwargs: object) -> object:
        if len(self.ctx.estimate.contacts) >= 1:
            raise RuntimeError("simulated crash")
        return tick(self, *args, **kwargs)

    monkeypatch.setattr(Runtime, "tick", breaking_tick)
    result = run_plan("default", RunOptions(out_dir=tmp_path, max_sim_time_s=30.0))
    on_disk = json.loads((tmp_path / "result.json").read_text())
    assert on_disk["status"] == "error" == result.status
    assert on_disk["reason"] == "RuntimeError: simulated crash"
    assert len(on_disk["contacts"]) >= 1
    assert "/log" in _rrd_entities(tmp_path / "run.rrd")


def test_unreachable_start_pose_fails_the_skill_with_the_reason(tmp_path: Path) -> None:
    text = DEFAULT_PLAN.read_text()
    old = "region_center: [0.57, 0.08, 0.27]"
    assert old in text
    plan = tmp_path / "far.yaml"
    plan.write_text(text.replace(old, "region_center: [2.5, 0.08, 0.27]"))
    result = run_plan(plan, RunOptions(out_dir=tmp_path, record=False))
    on_disk = json.loads((tmp_path / "result.json").read_text())
    assert on_disk["status"] == "failure"
    assert on_disk["reason"].startswith("find_edge: ") and "IK for frame 'pad_surface' did not converge" \
        in on_disk["reason"] and "[2.5" in on_disk["reason"]
    assert result.max_force_n < 5.0  # the arm did not stretch into anything


def test_sigint_in_process_stops_within_a_tick_and_restores_the_handler(tmp_path: Path) -> None:
    import os

    before = signal.getsignal(signal.SIGINT)
    sent: list[float] = []

    def on_progress(p: RunProgress) -> None:
        t = p.time_s
        if t >= 1.0 and not sent:
            sent.append(t)
            os.kill(os.getpid(), signal.SIGINT)  # handled by run_plan's flag, not raised here

    result = run_plan("default", RunOptions(out_dir=tmp_path, record=False), on_progress=on_progress)
    assert result.status == "interrupted" and result.reason == USER_INTERRUPT
    assert sent and sent[0] <= result.sim_time_s <= sent[0] + 0.01
    assert json.loads((tmp_path / "result.json").read_text())["status"] == "interrupted"
    assert signal.getsignal(signal.SIGINT) is before


def test_a_world_that_fails_to_start_leaves_the_sigint_handler_alone(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import explore.app.run as run_module
    from explore.errors import SimulationError

    def no_world(**kwargs: object) -> None:
        raise SimulationError("cannot connect to the PyBullet GUI")

    monkeypatch.setattr(run_module, "World", no_world)
    before = signal.getsignal(signal.SIGINT)
    with pytest.raises(SimulationError, match="GUI"):
        run_plan("default", RunOptions(out_dir=tmp_path, record=False))
    assert signal.getsignal(signal.SIGINT) is before
