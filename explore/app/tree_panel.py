"""The behaviour tree's life in the recording: the tree panel of the ``.rrd``.

:class:`TreePanel` watches a built tree (:func:`planner.build_tree`) from the control loop —
:meth:`TreePanel.observe` after every tree tick, :meth:`TreePanel.finish` once the run has
halted the tree — and logs, on the ``sim_time`` timeline and only at the ticks where
something changed:

==================== ========================================================================
``/tree/status``     ``TextDocument`` (markdown): the tree as an indented list, each node with
                     its py_trees status (RUNNING / SUCCESS / FAILURE / INVALID), a running
                     skill with its current state; logged when a node's status or a running
                     skill's state changed
``/tree/graph``      ``GraphNodes`` (one per node, labelled ``name: STATUS``, coloured by the
                     status, laid out as a tree) at the same ticks; ``GraphEdges``
                     parent → child, static
``/tree/transitions`` ``TextLog``: one row per skill state transition (a discrete skill's
                     state, a continuous skill's phase; ``skills.base.StateTransition``):
                     ``skill (label): from → to`` and the reason where it has one (a failure
                     as ``WARN``), at the transition's own sim time
``/tree/skills``     ``TextLog``: how each skill execution ended (``SkillLeaf.outcomes``):
                     ``skill (label) SUCCESS|FAILURE|HALTED`` with the failure's reason, at the
                     tick it ended (``WARN`` unless a success)
==================== ========================================================================

Halting a tree that already ended (the run's clean-up) is not a change of its life: after
:meth:`finish` the last ``/tree/status`` row still shows how the root ended. A halt of a
running tree (the sim-time limit, Ctrl-C, an error) is logged. The panel also keeps every
transition (:attr:`TreePanel.transitions`, ``result.json``'s ``extra.transitions``), with or
without a recorder.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import py_trees
import rerun as rr
from py_trees.common import Status

from planner.behaviours import SkillLeaf

if TYPE_CHECKING:  # pragma: no cover
    from explore.app.recorder import Recorder

__all__ = ["TreePanel", "STATUS_COLORS", "status_markdown", "transition_line"]

#: RGBA per py_trees status (the graph's node colours)
STATUS_COLORS: dict[Status, tuple[int, int, int, int]] = {
    Status.RUNNING: (60, 130, 240, 255),
    Status.SUCCESS: (40, 180, 60, 255),
    Status.FAILURE: (220, 40, 40, 255),
    Status.INVALID: (150, 150, 150, 255),
}
_NODE_DX = 160.0  # graph layout: between neighbouring leaves
_NODE_DY = 90.0   # between depths
_MD_SPECIAL = str.maketrans({c: "\\" + c for c in "\\`*_[]<>#|~"})


@dataclass(frozen=True)
class _Node:
    behaviour: py_trees.behaviour.Behaviour
    id: str           # the path of child indices from the root: "0", "0.1", "0.1.0"
    depth: int
    parent: str | None


def _walk(root: py_trees.behaviour.Behaviour) -> list[_Node]:
    out: list[_Node] = []

    def visit(b: py_trees.behaviour.Behaviour, nid: str, depth: int, parent: str | None) -> None:
        out.append(_Node(b, nid, depth, parent))
        for i, child in enumerate(b.children):
            visit(child, f"{nid}.{i}", depth + 1, nid)

    visit(root, "0", 0, None)
    return out


def _symbol(b: py_trees.behaviour.Behaviour) -> str:
    """py_trees' own type symbols (``py_trees.display``)."""
    memory = getattr(b, "memory", False)
    if isinstance(b, py_trees.composites.Sequence):
        return "{-}" if memory else "[-]"
    if isinstance(b, py_trees.composites.Selector):
        return "{o}" if memory else "[o]"
    if isinstance(b, py_trees.composites.Parallel):
        return "/_/"
    if isinstance(b, py_trees.decorators.Decorator):
        return "-^-"
    return "-->"


def _md(text: str) -> str:
    return " ".join(str(text).split()).translate(_MD_SPECIAL)


def _runner_transitions(runner: Any) -> list[Any]:
    outputs = getattr(runner, "outputs", None) if runner is not None else None
    return list(getattr(outputs, "transitions", None) or ())


def _skill_state(b: py_trees.behaviour.Behaviour) -> str | None:
    """A running skill leaf's current state (its last transition's target)."""
    if not isinstance(b, SkillLeaf) or b.status != Status.RUNNING:
        return None
    tr = _runner_transitions(b.runner)
    return tr[-1].to_state if tr else None


def status_markdown(root: py_trees.behaviour.Behaviour, time_s: float | None = None) -> str:
    """The tree under ``root`` as a markdown list, one line per node: type symbol, name,
    **status**, a running skill's state, the node's feedback message."""
    nodes = _walk(root)
    head = f"**{_md(root.name)}**: **{root.status.value}**"
    if time_s is not None:
        head += f" at {time_s:.3f} s"
    lines = [head, ""]
    for n in nodes:
        b = n.behaviour
        line = f"{'  ' * n.depth}- `{_symbol(b)}` {_md(b.name)}: **{b.status.value}**"
        state = _skill_state(b)
        if state is not None:
            line += f" in state `{_md(state)}`"
        msg = (b.feedback_message or "").strip()
        if msg and msg.lower() != b.status.value.lower():
            line += f" — {_md(msg)}"
        lines.append(line)
    return "\n".join(lines) + "\n"


def _layout(nodes: list[_Node]) -> dict[str, tuple[float, float]]:
    """Leaves side by side in depth-first order, a parent centred over its children."""
    children: dict[str, list[str]] = {}
    for n in nodes:
        if n.parent is not None:
            children.setdefault(n.parent, []).append(n.id)
    depth = {n.id: n.depth for n in nodes}
    x: dict[str, float] = {}
    next_leaf = [0.0]

    def place(nid: str) -> float:
        kids = children.get(nid, [])
        if not kids:
            x[nid] = next_leaf[0]
            next_leaf[0] += _NODE_DX
        else:
            xs = [place(k) for k in kids]
            x[nid] = 0.5 * (xs[0] + xs[-1])
        return x[nid]

    place(nodes[0].id)
    return {nid: (x[nid], depth[nid] * _NODE_DY) for nid in x}


class TreePanel:
    """Logs a behaviour tree's statuses, its skills' state transitions and their ends (see
    the module docstring). ``recorder`` may be ``None`` (only :attr:`transitions` is kept);
    ``clock`` gives the sim time of a tick."""

    def __init__(self, tree: py_trees.trees.BehaviourTree | py_trees.behaviour.Behaviour,
                 recorder: "Recorder | None", clock: Callable[[], float]) -> None:
        self.root = tree.root if isinstance(tree, py_trees.trees.BehaviourTree) else tree
        self.recorder = recorder if recorder is not None and recorder.enabled else None
        self.clock = clock
        self._nodes = _walk(self.root)
        self._positions = _layout(self._nodes)
        self._leaves = [(n, n.behaviour) for n in self._nodes if isinstance(n.behaviour, SkillLeaf)]
        #: every skill state transition of the run, in order: {skill, label, from, to, time_s, reason}
        self.transitions: list[dict[str, Any]] = []
        self.status_rows = 0      # /tree/status rows logged
        self._last: tuple[tuple[Status, str | None], ...] | None = None
        self._seen: dict[str, tuple[Any, int]] = {}  # leaf id -> (its runner, transitions taken)
        self._outcomes: dict[str, int] = {}           # leaf id -> outcomes taken
        if self.recorder is not None:
            self.recorder.log_at(0.0, "tree/graph", rr.GraphEdges(
                [(n.parent, n.id) for n in self._nodes if n.parent is not None],
                graph_type="directed"), static=True)

    # -- per tick --------------------------------------------------------------------------
    def observe(self) -> None:
        """After a tree tick: new transitions and ended skills, and the tree when a status
        changed."""
        t = float(self.clock())
        self._take_transitions()
        self._take_outcomes(t)
        now = self._snapshot()
        if now != self._last:
            self._last = now
            self._log_tree(t)

    def finish(self) -> None:
        """After the run halted the tree: the halt's transitions and skill ends; the tree
        once more only if the halt stopped it while it ran."""
        ran = self._last is None or self._last[0][0] == Status.RUNNING
        t = float(self.clock())
        self._take_transitions()
        self._take_outcomes(t)
        now = self._snapshot()
        if ran and now != self._last:
            self._last = now
            self._log_tree(t)

    def _snapshot(self) -> tuple[tuple[Status, str | None], ...]:
        """What the status document shows that can change: each node's status, a running
        skill's state."""
        return tuple((n.behaviour.status, _skill_state(n.behaviour)) for n in self._nodes)

    # -- what changed ----------------------------------------------------------------------
    def _take_transitions(self) -> None:
        for node, leaf in self._leaves:
            runner, taken = self._seen.get(node.id, (None, 0))
            if leaf.runner is not runner:  # a new execution: the last one's rest first
                self._emit(leaf, _runner_transitions(runner)[taken:])
                runner, taken = leaf.runner, 0
            new = _runner_transitions(runner)[taken:]
            self._emit(leaf, new)
            self._seen[node.id] = (runner, taken + len(new))

    def _emit(self, leaf: SkillLeaf, transitions: list[Any]) -> None:
        for tr in transitions:
            row = {"skill": leaf.skill, "label": leaf.name, "from": tr.from_state, "to": tr.to_state,
                   "time_s": float(tr.time_s), "reason": tr.reason}
            self.transitions.append(row)
            if self.recorder is not None:
                failed = tr.to_state == "failure"
                self.recorder.log_at(row["time_s"], "tree/transitions", rr.TextLog(
                    transition_line(row), level="WARN" if failed else "INFO"))

    def _take_outcomes(self, t: float) -> None:
        if self.recorder is None:
            return
        for node, leaf in self._leaves:
            done = self._outcomes.get(node.id, 0)
            for rec in leaf.outcomes[done:]:
                text = f"{_who(rec.get('name'), rec.get('label'))} {rec.get('status')}"
                if rec.get("failure"):
                    text += f": {rec['failure']}"
                self.recorder.log_at(t, "tree/skills", rr.TextLog(
                    text, level="INFO" if rec.get("status") == "SUCCESS" else "WARN"))
            self._outcomes[node.id] = len(leaf.outcomes)

    def _log_tree(self, t: float) -> None:
        self.status_rows += 1
        rec = self.recorder
        if rec is None:
            return
        rec.log_at(t, "tree/status", rr.TextDocument(status_markdown(self.root, t),
                                                     media_type="text/markdown"))
        nodes = self._nodes
        rec.log_at(t, "tree/graph", rr.GraphNodes(
            [n.id for n in nodes],
            positions=[self._positions[n.id] for n in nodes],
            labels=[f"{n.behaviour.name}: {n.behaviour.status.value}" for n in nodes],
            colors=[STATUS_COLORS[n.behaviour.status] for n in nodes],
            show_labels=True))


def _who(skill: Any, label: Any) -> str:
    return f"{skill}" + (f" ({label})" if label and label != skill else "")


def transition_line(row: dict[str, Any]) -> str:
    """One transition as the log shows it: ``skill (label): from → to: reason``."""
    text = f"{_who(row['skill'], row['label'])}: {row['from'] or '(start)'} → {row['to']}"
    return text + (f": {row['reason']}" if row.get("reason") else "")

