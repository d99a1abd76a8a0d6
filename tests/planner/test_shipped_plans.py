"""Every shipped plan loads, builds and runs on scripted skills; the combined scenario of 4.2.3."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from py_trees.common import Status

from planner import (
    PLANS,
    build_tree,
    load_plan,
    load_subtree,
    plan_names,
    read_blackboard,
    render_dot,
    render_unicode,
)
from planner.testing import FakeClock, ScriptedLibrary, ScriptedRun, make_contact, make_context
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)

#: a floor: the plan tests below run over every shipped plan ``plan_names()`` finds
EXPECTED = {"default", "edge_discrete", "edge_continuous", "combined_25deg", "bent_bar", "region_probe",
            "identify_object", "name_by_pressing"}
GOOD = {"xy_2point": 9.0, "z_2point": 9.0, "xy_local": 9.5, "z_local": 9.5}


def good_run() -> ScriptedRun:
    return ScriptedRun(("RUNNING", "SUCCESS"),
                       contacts=[make_contact("TS", (0.5, 0.0, 0.3)), make_contact("TS", (0.5, 0.01, 0.3))],
                       edges=[{"start": [0.5, 0.0, 0.3], "end": [0.5, 0.01, 0.3], "source": "scripted"}],
                       scores=GOOD)


def run_to_end(tree, clock: FakeClock, max_ticks: int = 200) -> Status:
    for _ in range(max_ticks):
        tree.tick()
        clock.advance()
        if tree.root.status != Status.RUNNING:
            return tree.root.status
    raise AssertionError(f"still running after {max_ticks} ticks")


def test_the_shipped_plans_are_there():
    assert EXPECTED <= set(plan_names())
    assert "align_fts" not in plan_names()      # a subtree, not a plan


#: plans whose end is up to a recognizer, not to the skills: with scripted skills that work
#: (touches that carry no evidence) each ends by its own stop rule, given here as
#: (skill runs, the node that fails, its reason)
RECOGNIZER_ENDS = {
    "identify_object": (6, "choose the next touch", "touch budget of 6 spent"),
    "name_by_pressing": (40, "recognize", "no recognizer model"),  # no data/bow_sim here
}


@pytest.mark.parametrize("name", plan_names())
def test_shipped_plan_builds_and_runs_to_its_end_with_skills_that_work(name, tmp_path, monkeypatch):
    """Every shipped plan: it binds against the scripted catalogue, builds, and ends with
    SUCCESS when its skills work; a recognizer's plan ends by its stop rule instead."""
    monkeypatch.chdir(tmp_path)  # relative data paths (data/bow_sim) find nothing
    lib = ScriptedLibrary()
    for skill in lib.names():
        lib.script(skill, good_run())
    plan = load_plan(name, lib)
    assert plan.name == name and plan.scene
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    tree = build_tree(plan, lib, lambda: ctx, clock)
    if name not in RECOGNIZER_ENDS:
        assert run_to_end(tree, clock) == Status.SUCCESS
        assert lib.created and all(s.halts == 0 for s in lib.created)
        return
    runs, node, reason = RECOGNIZER_ENDS[name]
    assert run_to_end(tree, clock, max_ticks=2000) == Status.FAILURE
    assert len(lib.created) == runs
    failed = {b.name: b.feedback_message for b in tree.root.iterate() if b.status == Status.FAILURE}
    assert reason in failed[node]


@pytest.mark.parametrize("name", plan_names())
def test_render_shows_the_skills(name):
    plan = load_plan(name)
    text, dot = render_unicode(plan), render_dot(plan)
    for node in plan.skill_nodes():
        assert node.skill in text and node.skill in dot
    assert text.splitlines()[0].startswith(f"plan {name} ")
    assert dot.startswith(f'digraph "{name}" {{') and dot.rstrip().endswith("}")


def test_render_unicode_of_the_default_plan():
    assert render_unicode("default").splitlines()[3:] == [
        '{-} sequence "explore edge" (memory: true)',
        "├── --> skill find_edge  region_center=[0.57, 0.08, 0.27] region_size=[0.9, 0.9, 0.75] tilt_deg=10",
        "├── --> skill discrete_edge_track  sensors=combined step_m=0.02 force_n=8 both_directions=true",
        '└── -?- condition "edge found?": n_edges >= 1',
    ]


def test_shipped_subtrees_load():
    subtrees = [p for p in PLANS.paths() if p.stem not in plan_names()]
    assert [p.stem for p in subtrees] == ["align_fts"]
    for p in subtrees:
        assert load_subtree(p).tree is not None


def combined_library(*tracking_scores: float) -> ScriptedLibrary:
    """find_edge puts the pad across the edge (its face contacts are no edge evidence: none
    here); the first combined tracking run aligns from its own two FTS-contacts and then adds
    TS-contacts; a realignment (later rounds) adds two FTS-contacts and aligns (z_local 8.5);
    each tracking run ends with the given z_local."""
    lib = ScriptedLibrary()
    lib.script("find_edge", ScriptedRun(("RUNNING", "SUCCESS")))
    runs = []
    for i, z in enumerate(tracking_scores):
        if i > 0:
            runs.append(ScriptedRun(("RUNNING", "RUNNING", "SUCCESS"),
                                    contacts=[make_contact("FTS"), make_contact("FTS")],
                                    scores={**GOOD, "z_local": 8.5}))
        first = [make_contact("FTS"), make_contact("FTS")] if i == 0 else []
        runs.append(ScriptedRun(("RUNNING", "RUNNING", "RUNNING", "SUCCESS"),
                                contacts=first + [make_contact("TS"), make_contact("TS"), make_contact("TS")],
                                scores={**GOOD, "z_local": z}))
    lib.script("discrete_edge_track", *runs)
    return lib


def run_combined(lib: ScriptedLibrary) -> Status:
    clock = FakeClock(step_s=0.01)
    ctx = make_context(clock)
    tree = build_tree(load_plan("combined_25deg", lib), lib, lambda: ctx, clock)
    return run_to_end(tree, clock)


def test_combined_aligns_from_two_fts_contacts_then_ts_takes_over():
    lib = combined_library(9.5)
    assert run_combined(lib) == Status.SUCCESS
    assert [(s.name, s.params.get("sensors")) for s in lib.created] == [
        ("find_edge", None),
        ("discrete_edge_track", "combined"),   # aligns from its FTS-contacts, then the TS takes over
    ]
    assert lib.created[0].params["tilt_deg"] == 25.0
    bb = read_blackboard()
    assert bb["scores"]["z_local"] == 9.5
    kinds = [c.kind.value for c in bb["estimate"].contacts]
    assert kinds == ["FTS", "FTS", "TS", "TS", "TS"]   # two FTS-contacts before the TS


def test_combined_realigns_when_the_alignment_is_lost():
    lib = combined_library(5.0, 9.5)   # the first tracking run ends misaligned
    assert run_combined(lib) == Status.SUCCESS
    assert [s.params.get("sensors") for s in lib.created[1:]] == ["combined", "fts", "combined"]
    assert lib.created[2].params["max_contacts"] == 2   # realign from two FTS-contacts


def test_combined_gives_up_after_three_rounds():
    lib = combined_library(5.0, 5.0, 5.0)
    assert run_combined(lib) == Status.FAILURE
    assert len(lib.created) == 1 + 1 + 2 * 2   # approach, track, then realign + track twice


def test_the_planner_imports_neither_pybullet_nor_sim():
    code = ("import sys, planner, planner.testing, planner.display; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('pybullet', 'sim')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
