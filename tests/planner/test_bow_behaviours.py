"""The bag-of-words plan behaviours (planner.bow_behaviours) on scripted tactile frames."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import py_trees
from py_trees.common import Status

from explore.recognize.bow_synthetic import disc, line, render
from explore.recognize.dataset import TactileRun, write_manifest, write_run
from planner import load_plan
from planner.bow_behaviours import NextPressParams, RecognizeParams
from planner.registry import BehaviourContext, get_behaviour
from tests.planner import clean_blackboard  # noqa: F401  (autouse fixture)


def _dataset(folder, rng):
    runs = []
    for label, make in enumerate((lambda: line(rng.uniform(0, 2 * math.pi), cx=rng.uniform(-0.01, 0.01)),
                                  lambda: disc(0.004, rng.uniform(-0.015, 0.015), rng.uniform(-0.004, 0.004)))):
        for run, split in ((0, "train"), (1, "test")):
            frames = np.stack([render(make(), noise_counts=2, rng=rng) for _ in range(30)])
            r = TactileRun(f"shape{label}", label, run, frames, np.full((30, 4), np.nan), np.full(30, np.nan),
                           split=split)
            write_run(folder / f"shape{label}" / f"run{run}.npz", r)
            runs.append(r)
    write_manifest(folder, runs, sensor="wts0614", rows=6, cols=14)


class _Robot:
    def __init__(self, frames):
        self.frames = list(frames)
        self.i = 0

    def raw_tactile(self):
        f = self.frames[min(self.i, len(self.frames) - 1)]
        self.i += 1
        return SimpleNamespace(counts=f)


def test_bow_recognize_feeds_one_frame_per_touch_and_reports(tmp_path) -> None:
    rng = np.random.default_rng(5)
    _dataset(tmp_path, rng)
    empty = np.zeros((6, 14), dtype=np.uint16)
    touches = [render(disc(0.004, rng.uniform(-0.01, 0.01), 0.0), noise_counts=2, rng=rng) for _ in range(4)]
    frames = []
    for t in touches:  # a touch rises, peaks and leaves: only its peak frame is used
        frames += [empty, (t * 0.3).astype(np.uint16), t, (t * 0.5).astype(np.uint16), empty]
    robot = _Robot(frames)
    from skills.base import ShapeEstimate

    estimate = ShapeEstimate()
    ctx = BehaviourContext(ctx_getter=lambda: SimpleNamespace(robot=robot, estimate=estimate), clock=lambda: 0.0,
                           namespace="/run")
    kind = get_behaviour("bow_recognize")
    b = kind.factory("rec", RecognizeParams(dataset=str(tmp_path), k=8), ctx)
    reader = py_trees.blackboard.Client(name="reader", namespace="/run")
    for key in ("bow_object", "bow_probability", "bow_touches"):
        reader.register_key(key, access=py_trees.common.Access.READ)
    b.setup_with_descendants()
    statuses = []
    for _ in range(len(frames)):
        b.tick_once()
        statuses.append(b.status)
    assert set(statuses) == {Status.RUNNING}
    assert reader.bow_touches == 4 and reader.bow_object == "shape1"
    assert reader.bow_probability > 0.9
    rec = ctx.report["recognition"]
    assert rec["object"] == "shape1" and rec["touches"] == 4
    assert abs(sum(rec["probabilities"].values()) - 1.0) < 1e-5
    # the decision in the estimate too (the recording plots it), the frames in the report only
    assert estimate.values["recognition"] == {k: v for k, v in rec.items() if k != "frames"}


def test_bow_recognize_fails_with_the_reason_without_a_dataset(tmp_path) -> None:
    ctx = BehaviourContext(ctx_getter=lambda: SimpleNamespace(robot=_Robot([np.zeros((6, 14))])),
                           clock=lambda: 0.0, namespace="/run")
    b = get_behaviour("bow_recognize").factory("rec", RecognizeParams(dataset=str(tmp_path / "none")), ctx)
    b.tick_once()
    assert b.status == Status.FAILURE and "no dataset manifest" in b.feedback_message


def test_bow_next_press_draws_points_in_its_box() -> None:
    rng = np.random.default_rng(0)
    ctx = BehaviourContext(ctx_getter=lambda: SimpleNamespace(rng=rng), clock=lambda: 0.0, namespace="/run")
    b = get_behaviour("bow_next_press").factory("next", NextPressParams(centre=(0.6, 0.0, 0.1),
                                                                        half_extent_m=(0.02, 0.01)), ctx)
    reader = py_trees.blackboard.Client(name="reader", namespace="/run")
    reader.register_key("touch", access=py_trees.common.Access.READ)
    pts = []
    for _ in range(20):
        b.tick_once()
        assert b.status == Status.SUCCESS
        pts.append(reader.touch["points"][0])
    pts = np.array(pts)
    assert (np.abs(pts[:, 0] - 0.6) <= 0.02).all() and (np.abs(pts[:, 1]) <= 0.01).all() and (pts[:, 2] == 0.1).all()
    assert len({tuple(p) for p in pts.tolist()}) == 20


def test_example_plan_loads() -> None:
    plan = load_plan("name_by_pressing")
    assert plan.scene == "bow_press"


def test_the_plan_without_a_dataset_fails_with_the_recognizers_reason(tmp_path, monkeypatch) -> None:
    """The parallel halts the palpation when the recognizer fails: the run names the recognizer's
    reason, not 'palpate: halted'."""
    import json

    from explore.app.cli import main

    monkeypatch.chdir(tmp_path)  # no data/bow_sim here
    code = main(["run", "name_by_pressing", "--no-record", "-q", "--max-sim-time", "3", "--out", "out"])
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert code != 0 and result["status"] == "failure"
    assert result["reason"].startswith("recognize: no recognizer model") and "explore dataset collect" in result["reason"]
