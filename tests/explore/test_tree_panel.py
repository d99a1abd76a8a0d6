"""The tree panel of a recording (``explore.app.tree_panel``) on a small real tree: a
selector whose first skill fails on its force limit and whose second succeeds, run by the
skill engine on the scripted robot (no PyBullet), recorded to a ``.rrd`` and read back."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import py_trees
import pytest
from py_trees.common import Status

from explore.app.recorder import Recorder
from explore.app.tree_panel import STATUS_COLORS, TreePanel, status_markdown, transition_line
from planner import build_tree, halt_tree, load_plan, skill_leaves
from skills.runtime import Runtime
from skills.testing import plane_robot
from tests.explore.rrd import read_rrd, rows, static_value
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)
from tests.skills.test_engine import POKE, library

PLAN = """\
kind: plan
scene: box_edge_tilted
tree:
  selector:
    name: poke somehow
    memory: true
    children:
      - skill: poke
        name: gentle poke
        params: {force_limit_n: 2.0}
      - skill: poke
"""


RETRY = """\
kind: plan
scene: box_edge_tilted
tree:
  retry:
    name: twice
    attempts: 2
    child:
      skill: poke
      params: {force_limit_n: 2.0}
"""


class Recording:
    """One run of a plan (PLAN by default): the tree, the panel, what the test itself saw,
    and the file. The panel observes after every ``observe_every``-th tick (from tick
    ``offset``); the run stops (and the tree is halted, as ``explore run`` does) when the
    root ends or after ``max_ticks``."""

    def __init__(self, tmp_path: Path, record: bool = True, plan: str = PLAN, observe_every: int = 1,
                 offset: int = 0, max_ticks: int = 20000) -> None:
        lib = library(tmp_path, POKE)
        (tmp_path / "plan.yaml").write_text(plan)
        robot, _ = plane_robot(gap_m=0.01)
        rt = Runtime(robot)
        guarded = rt.guard(lib)
        self.runners: list[Any] = []  # every execution, as the library made it
        create = guarded.create

        def spy(name: str, params: dict) -> Any:
            runner = create(name, params)
            self.runners.append(runner)
            return runner

        guarded.create = spy  # type: ignore[method-assign]
        self.tree = build_tree(load_plan(tmp_path / "plan.yaml", lib), guarded, lambda: rt.ctx,
                               robot.time_s, time_limit=False)
        self.path = tmp_path / "tree.rrd"
        recorder = Recorder(self.path) if record else None
        self.panel = TreePanel(self.tree, recorder, robot.time_s)
        self.changes = 0  # ticks after which a node's status or a running skill's state changed
        last = None
        ticks = 0

        def on_tick() -> None:
            nonlocal last
            self.tree.tick()
            if (ticks - offset) % observe_every == 0:
                self.panel.observe()
            statuses = tuple(b.status for b in self.tree.root.iterate())
            states = tuple(r.inner.state for r in self.runners  # the engine's own current state
                           if r.inner.status.value == "RUNNING")
            self.changes += (statuses, states) != last
            last = (statuses, states)

        while self.tree.root.status in (Status.INVALID, Status.RUNNING) and ticks < max_ticks:
            rt.tick(on_tick)
            ticks += 1
        self.ticks = ticks
        halt_tree(self.tree)
        self.panel.finish()
        if recorder is not None:
            recorder.close()


@pytest.fixture
def recording(tmp_path: Path) -> Recording:
    return Recording(tmp_path)


def test_the_status_panel_has_a_row_per_change_and_ends_with_the_roots_status(recording: Recording) -> None:
    assert recording.tree.root.status == Status.INVALID  # halted by the clean-up ...
    data = read_rrd(recording.path)
    docs = rows(data["/tree/status"], "TextDocument:text")
    # ... which is no change of the tree's life: one row per tick that changed a status
    assert len(docs) == recording.changes == recording.panel.status_rows
    assert 4 <= len(docs) < recording.ticks / 100  # not every tick
    times = [t for t, _ in docs]
    assert times == sorted(times) and len(set(times)) == len(times)
    first, last = docs[0][1][0], docs[-1][1][0]
    # the root line, then one line per node: the selector and its two skills
    assert first.splitlines()[0].startswith("**poke somehow**: **RUNNING**")
    assert last.splitlines()[0].startswith("**poke somehow**: **SUCCESS**")
    nodes = [line for line in last.splitlines() if line.lstrip().startswith("- ")]
    # (py_trees' selector reset the failed child to INVALID once the next one ran; its
    # feedback message still says how it ended)
    assert nodes == ["- `{o}` poke somehow: **SUCCESS**",
                     "  - `-->` gentle poke: **INVALID** — failure",
                     "  - `-->` poke: **SUCCESS**"]
    assert any("  - `-->` gentle poke: **FAILURE**" in d[0] for _, d in docs)
    # while the first skill pressed, the panel showed it running in its state
    assert any("gentle poke: **RUNNING** in state `press`" in d[0] for _, d in docs)


def test_the_graph_shows_the_same_tree_with_statuses(recording: Recording) -> None:
    data = read_rrd(recording.path)
    assert static_value(data["/tree/graph"], "GraphEdges:edges") == [
        {"first": "0", "second": "0.0"}, {"first": "0", "second": "0.1"}]
    labels = rows(data["/tree/graph"], "GraphNodes:labels")
    assert len(labels) == len(rows(data["/tree/status"], "TextDocument:text"))
    assert labels[-1][1] == ["poke somehow: SUCCESS", "gentle poke: INVALID", "poke: SUCCESS"]
    assert ["poke somehow: RUNNING", "gentle poke: FAILURE", "poke: RUNNING"] in [v for _, v in labels]
    colors = rows(data["/tree/graph"], "GraphNodes:colors")[-1][1]
    rgba = [tuple(int(c).to_bytes(4, "big")) for c in colors]
    assert rgba == [STATUS_COLORS[Status.SUCCESS], STATUS_COLORS[Status.INVALID], STATUS_COLORS[Status.SUCCESS]]


def test_the_transitions_log_has_a_row_per_state_transition(recording: Recording) -> None:
    # every transition the two executions made (counted from their own outputs)
    made = [tr for r in recording.runners for tr in r.outputs.transitions]
    assert len(recording.runners) == 2 and len(made) >= 5
    assert len(recording.panel.transitions) == len(made)
    data = read_rrd(recording.path)
    logged = rows(data["/tree/transitions"], "TextLog:text")
    assert [text[0] for _, text in logged] == [transition_line(r) for r in recording.panel.transitions]
    assert [t for t, _ in logged] == pytest.approx([tr.time_s for tr in made])
    # start -> approach -> press -> failure, then the second poke through to success
    assert [(r["label"], r["from"], r["to"]) for r in recording.panel.transitions][:3] == [
        ("gentle poke", None, "approach"), ("gentle poke", "approach", "press"),
        ("gentle poke", "press", "failure")]
    assert recording.panel.transitions[-1]["to"] == "success"


def test_a_failed_skill_carries_its_reason_in_the_log(recording: Recording) -> None:
    failed = [r for r in recording.panel.transitions if r["to"] == "failure"]
    assert len(failed) == 1
    leaf = skill_leaves(recording.tree)[0]
    reason = leaf.outcomes[0]["failure"]
    assert "limit 2 N" in reason and failed[0]["reason"] == reason  # the trip, not "halted"
    data = read_rrd(recording.path)
    texts = rows(data["/tree/transitions"], "TextLog:text")
    levels = rows(data["/tree/transitions"], "TextLog:level")
    row = next(i for i, (_, text) in enumerate(texts) if "→ failure" in text[0])
    assert texts[row][1] == [f"poke (gentle poke): press → failure: {reason}"]
    assert levels[row][1] == ["WARN"]
    # and the end of each execution, at the tick it ended
    ends = rows(data["/tree/skills"], "TextLog:text")
    assert [text[0] for _, text in ends] == [f"poke (gentle poke) FAILURE: {reason}", "poke SUCCESS"]
    assert ends[0][0] == pytest.approx(failed[0]["time_s"], abs=0.002)


def test_without_a_recorder_the_panel_still_keeps_the_transitions(tmp_path: Path) -> None:
    run = Recording(tmp_path, record=False)
    assert not (tmp_path / "tree.rrd").exists()
    assert len(run.panel.transitions) == sum(len(r.outputs.transitions) for r in run.runners) >= 5


def test_status_markdown_escapes_names_and_shows_feedback() -> None:
    root = py_trees.composites.Sequence("a_b *c*", memory=False, children=[
        py_trees.behaviours.Failure(name="x[1]")])
    root.tick_once()
    root.children[0].feedback_message = "went `wrong`\nhere"
    text = status_markdown(root, 1.5)
    assert text.splitlines()[0] == r"**a\_b \*c\***: **FAILURE** at 1.500 s"
    assert text.splitlines()[3] == r"  - `-->` x\[1\]: **FAILURE** — went \`wrong\` here"


def test_a_tree_halted_while_a_skill_runs_logs_the_halt(tmp_path: Path) -> None:
    run = Recording(tmp_path, max_ticks=300)  # the first poke is still on its way down
    assert run.ticks == 300
    last = run.panel.transitions[-1]
    assert (last["label"], last["from"], last["to"], last["reason"]) == (
        "gentle poke", "approach", "failure", "halted")
    data = read_rrd(run.path)
    docs = rows(data["/tree/status"], "TextDocument:text")
    assert docs[-1][1][0].splitlines()[0].startswith("**poke somehow**: **INVALID**")  # the halt
    assert docs[-2][1][0].splitlines()[0].startswith("**poke somehow**: **RUNNING**")
    assert [text[0] for _, text in rows(data["/tree/skills"], "TextLog:text")] == [
        "poke (gentle poke) HALTED: halted"]


@pytest.mark.parametrize("offset", [0, 1])
def test_observing_every_other_tick_loses_no_transition(tmp_path: Path, offset: int) -> None:
    """The retry starts a new execution of its leaf the tick after the last one failed: a
    panel that did not look in between still takes the last one's final transitions."""
    run = Recording(tmp_path, record=False, plan=RETRY, observe_every=2, offset=offset)
    assert len(run.runners) == 2 and run.tree.root.status == Status.INVALID
    made = [(tr.from_state, tr.to_state) for r in run.runners for tr in r.outputs.transitions]
    assert [(r["from"], r["to"]) for r in run.panel.transitions] == made
    assert made.count(("press", "failure")) == 2
