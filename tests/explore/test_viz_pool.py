"""Recorders in one process reuse one Rerun stream (rerun 0.41 never frees a stream's native
memory: a process recording many runs grew ~2 MB per run, `explore bench soak`)."""
from __future__ import annotations

from pathlib import Path

from rerun.chunk import RrdReader

from explore.app import recorder
from explore.app.recorder import Recorder


def _entities(path: Path) -> set[str]:
    return {str(ch.entity_path) for ch in RrdReader(path).stream().to_chunks()}


def test_sequential_recorders_share_one_stream_and_write_their_own_files(tmp_path: Path) -> None:
    a = Recorder(tmp_path / "a.rrd")
    a.log_event(0.0, "first run")
    a.close()
    b = Recorder(tmp_path / "b.rrd")
    assert b.rec is a.rec  # taken back from the pool
    c = Recorder(tmp_path / "c.rrd")
    assert c.rec is not b.rec  # b still owns its stream: c gets another one
    b.log_event(1.0, "second run")
    b.close()
    c.abort()
    assert "/log" in _entities(tmp_path / "a.rrd") and "/log" in _entities(tmp_path / "b.rrd")
    assert not (tmp_path / "c.rrd").exists()
    texts_b = [str(ch.to_record_batch()) for ch in RrdReader(tmp_path / "b.rrd").stream().to_chunks()
               if str(ch.entity_path) == "/log"]
    assert any("second run" in t for t in texts_b) and not any("first run" in t for t in texts_b)


def test_a_recorder_with_its_own_recording_id_gets_a_fresh_stream(tmp_path: Path) -> None:
    a = Recorder(tmp_path / "a.rrd")
    a.close()
    b = Recorder(tmp_path / "b.rrd", recording_id="mine")
    assert b.rec is not a.rec
    b.close()
    assert a.rec in recorder._STREAM_POOL["explore"] and b.rec not in recorder._STREAM_POOL["explore"]
