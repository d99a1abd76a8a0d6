"""Progress on the terminal (explore.app.progress): when bars are drawn, what the benches and
`explore run` show, and where a run's expected sim time comes from."""
from __future__ import annotations

import io
import json
import logging
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console

import explore.app.progress as progress
from explore.app.cli import BENCHES, main
from explore.app.progress import RunBar, RunProgress, RunTimes, Stages, describe_run, show_progress

ROOT = Path(__file__).resolve().parents[2]
TAP_PLAN = ROOT / "examples" / "plans" / "tap_the_box.yaml"


def _terminal() -> Console:
    """A fake terminal: rich draws on it as on a tty, into a string."""
    return Console(file=io.StringIO(), force_terminal=True, width=200)


def _rendered(bars: Any) -> str:
    """The rows of a rich Progress as text, the way the terminal shows them."""
    rec = Console(file=io.StringIO(), record=True, width=200)
    rec.print(bars.progress.make_tasks_table(bars.progress.tasks))
    return rec.export_text()


# ------------------------------------------------------------------ when a bar is drawn
def test_a_bar_is_drawn_only_on_a_terminal_and_never_with_json_or_quiet() -> None:
    assert show_progress(console=_terminal()) is True
    assert show_progress(json_out=True, console=_terminal()) is False
    assert show_progress(quiet=True, console=_terminal()) is False
    assert show_progress(console=Console(file=io.StringIO())) is False  # stderr piped to a file
    assert Stages(console=_terminal()).enabled and not Stages(enabled=False, console=_terminal()).enabled
    assert not Stages(console=Console(file=io.StringIO())).enabled
    assert not RunBar("run x", console=Console(file=io.StringIO())).enabled


def test_stages_show_a_description_and_a_total_per_stage() -> None:
    with Stages("bench demo", console=_terminal()) as bar:
        presses = bar.stage("TS references", total=3, unit="presses")
        for _ in range(2):
            presses.advance()
        presses.update(description="FTS references")
        names = list(bar.track(["a", "b"], "objects"))
    text = _rendered(bar)
    assert names == ["a", "b"]
    assert "bench demo: FTS references" in text and "2/3 presses" in text
    assert "bench demo: objects" in text and "2/2" in text


def test_a_nested_bar_draws_on_the_console_of_the_bar_showing(monkeypatch: pytest.MonkeyPatch) -> None:
    """A bench's stages and the batch executor's episodes inside them: one console, drawn
    together; a job that redirected stderr (bench fuzz's command lines) gets a console of its own."""
    import sys

    term = Console(file=sys.stderr, force_terminal=True)  # a terminal on stderr
    monkeypatch.setattr(progress, "stderr_console", lambda: term)
    with Stages("outer") as outer:
        monkeypatch.undo()  # the real lookup from here on
        inner = progress.stderr_console()
        with io.StringIO() as elsewhere:
            import contextlib

            with contextlib.redirect_stderr(elsewhere):
                other = progress.stderr_console()
    assert outer.enabled and inner is term
    assert other is not term and not other.is_terminal


# ------------------------------------------------------------------ every bench command
class _Started(Exception):
    """Raised by a bar's start in the bench tests: the bench got that far, cheaply."""

    def __init__(self, enabled: bool, text: str) -> None:
        super().__init__(text)
        self.enabled = enabled
        self.text = text


@pytest.fixture
def first_bar(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every bar stops its command when it starts (a stage-less bar: the title alone)."""

    def start(self: Any) -> None:
        raise _Started(self.enabled, getattr(self, "title", None) or self.progress.tasks[0].description)

    monkeypatch.setattr(progress._LiveBars, "start", start)


@pytest.mark.parametrize("name", BENCHES)
@pytest.mark.parametrize("json_out", [False, True])
def test_every_bench_shows_its_progress_on_a_terminal_and_none_with_json(
        name: str, json_out: bool, first_bar: None, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each bench's bar is its first step (before any simulation), on stderr when it is a
    terminal, off with --json."""
    monkeypatch.setattr(progress, "stderr_console", _terminal)
    with pytest.raises(_Started) as started:
        main(["bench", name] + (["--json"] if json_out else []))
    assert started.value.enabled is (not json_out)
    assert started.value.text.startswith(f"bench {name}")


def test_a_bench_keeps_quiet_when_stderr_is_no_terminal(first_bar: None, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(progress, "stderr_console", lambda: Console(file=io.StringIO()))
    with pytest.raises(_Started) as started:
        main(["bench", "interpret"])
    assert started.value.enabled is False


@pytest.mark.parametrize("flags, shown", [([], True), (["--json"], False), (["-q"], False)])
def test_dataset_collect_and_batch_show_their_episodes_on_a_terminal(
        flags: list[str], shown: bool, tmp_path: Path, first_bar: None, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(progress, "stderr_console", _terminal)
    for argv in (["dataset", "collect", "--out", str(tmp_path / "ds"), "--objects", "bow_bar", "--runs", "2"],
                 ["batch", "approach_force", "--out", str(tmp_path / "batch")]):
        with pytest.raises(_Started) as started:
            main(argv + flags)
        assert started.value.enabled is shown, argv
        assert started.value.text.startswith("episodes (processes"), argv


# ------------------------------------------------------------------ explore run
def test_the_run_bar_text_names_the_skill_its_state_and_the_contacts() -> None:
    p = RunProgress(time_s=3.2, expected_s=None, skill="find_edge", state="scan", contacts_ts=3, contacts_fts=1)
    assert describe_run("run default", p) == "run default | find_edge: scan | TS 3 FTS 1"
    assert describe_run("run default", RunProgress(time_s=0.0)) == "run default | TS 0 FTS 0"
    with RunBar("run default", console=_terminal()) as bar:
        bar.update(p)
        assert bar.total is None  # no expected time: an indeterminate bar
        bar.update(RunProgress(time_s=4.0, expected_s=28.2, skill="find_edge", state="level"))
    text = _rendered(bar)
    assert "find_edge: level" in text and "4.0/~28.2 s sim" in text and bar.total == 28.2


def test_run_times_keep_the_last_finished_run_only(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    times = RunTimes(tmp_path / "cache" / "run_times.json")
    assert times.expected_s("k") is None  # no file yet
    assert times.record("k", 12.5, "success") and times.expected_s("k") == 12.5
    assert times.record("k", 20.25, "failure") and times.expected_s("k") == 20.25  # the last one
    for status in ("timeout", "interrupted", "error"):  # cut short: measures nothing
        assert not times.record("k", 3.0, status)
    assert times.expected_s("k") == 20.25 and times.expected_s("other") is None
    times.path.write_text("{not json")  # a broken cache holds nothing and is replaced
    assert times.expected_s("k") is None
    assert times.record("k", 7.0, "degraded") and json.loads(times.path.read_text())["runs"]["k"]["sim_time_s"] == 7.0
    (tmp_path / "afile").write_text("x")
    blocked = RunTimes(tmp_path / "afile" / "run_times.json")  # its folder is a file
    with caplog.at_level(logging.WARNING):
        assert blocked.record("k", 7.0, "success") is False
    assert "could not record" in caplog.text


def test_explore_run_shows_skill_and_contacts_and_the_last_runs_time_as_total(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """A short run (tap the box twice, 4 s sim): the bar names the skill, its state and the
    contacts; with no earlier run it is indeterminate; the next run of the plan has the
    first one's sim time as its length, not the plan's time limit nor --max-sim-time; a
    numba compile during a run is announced on stderr."""
    from numba.core import event

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    term = _terminal()  # while its bar shows, rich sends what is printed on stderr through it
    monkeypatch.setattr(progress, "stderr_console", lambda: term)
    seen: list[tuple[RunBar, str, float | None]] = []
    update = RunBar.update

    def spy(self: RunBar, p: RunProgress) -> None:
        update(self, p)
        if not seen:  # what numba does on a first run (a cold cache), here with the kernels warm
            with event.trigger_event("numba:compile"):
                pass
        seen.append((self, self.description, self.total))

    monkeypatch.setattr(RunBar, "update", spy)
    monkeypatch.setattr("explore.app.kernels.cold_modules", lambda modules=None: ["explore.haptic.safety"])
    assert main(["run", str(TAP_PLAN), "--no-record", "--out", str(tmp_path / "a")]) == 0
    assert "explore: compiling numba kernels of explore.haptic.safety, once" in term.file.getvalue()
    bar = seen[-1][0]
    assert all(total is None for _, _, total in seen)
    assert any("tap_twice: press | TS 1 FTS 0" in text for _, text, _ in seen)
    rendered = _rendered(bar)
    assert "run tap_the_box | tap_twice" in rendered and "TS 2 FTS 0" in rendered and "/~" not in rendered
    sim_s = json.loads((tmp_path / "a" / "result.json").read_text())["timings"]["sim_time_s"]
    stored = json.loads((tmp_path / "cache" / "explore" / "run_times.json").read_text())["runs"]
    assert [e["sim_time_s"] for e in stored.values()] == [round(sim_s, 3)]

    seen.clear()
    term.file.seek(0)
    term.file.truncate()
    assert main(["run", str(TAP_PLAN), "--no-record", "-q", "--max-sim-time", "0.5", "--out", str(tmp_path / "b")]) == 1
    assert "compiling" not in capsys.readouterr().err + term.file.getvalue()  # -q: no notice
    limit = 60.0  # the plan's limits.max_sim_time_s
    assert {total for _, _, total in seen} == {round(sim_s, 3)} and round(sim_s, 3) not in (limit, 0.5)
    assert f"/~{sim_s:.1f} s sim" in _rendered(seen[-1][0])
    stored_after = json.loads((tmp_path / "cache" / "explore" / "run_times.json").read_text())["runs"]
    assert stored_after == stored  # a run cut by its limit measures nothing
