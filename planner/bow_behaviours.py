"""Plan behaviours of the bag-of-words recognizer (seed 004): name an object by pressing.

- ``bow_next_press`` writes ``touch`` = ``{points: [[x, y, z]]}``, a point drawn uniformly
  (the run's RNG) from a box above the object, for a ``palpate`` leaf's ``params_from``.
- ``bow_recognize`` watches the raw tactile frame every tick (run it in a ``parallel`` beside
  the pressing skill). A touch starts when a frame passes the recognizer's preprocessing
  thresholds and ends when frames fall below them again; the frame of largest sum during the
  touch is fed to a :class:`~explore.recognize.bow.TouchRecognizer`. It writes ``bow_object``
  (decision by histogram intersection), ``bow_probability`` (its class probability) and
  ``bow_touches`` after each touch, and stays RUNNING (the parallel ends with the skill).
  The recognizer keeps its state across re-runs of the leaf (a ``retry`` around the press
  loop), so every touch of the run counts. Its model is trained from a dataset folder
  (``explore dataset collect``) the first time it runs; the run's report gets
  ``recognition`` = {object, probability, touches, probabilities, frames}.

``planner/plans/name_by_pressing.yaml`` presses until ``bow_probability`` passes a threshold.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import py_trees
from pydantic import Field

from explore.config import StrictModel
from explore.errors import ExploreError
from explore.recognize.dataset import TactileDataset
from planner.registry import BehaviourContext, register_behaviour

__all__ = ["BowNextPress", "BowRecognize", "NextPressParams", "RecognizeParams"]

log = logging.getLogger(__name__)


class NextPressParams(StrictModel):
    """A box in the world from which press points are drawn (metres)."""

    centre: tuple[float, float, float]
    half_extent_m: tuple[Annotated[float, Field(ge=0.0)], Annotated[float, Field(ge=0.0)]] = (0.02, 0.02)


class RecognizeParams(StrictModel):
    """Model and stop rule of ``bow_recognize``."""

    dataset: str = "data/bow_sim"
    dn: Annotated[int, Field(description="descriptor dimension")] = 8
    sp: Annotated[int, Field(ge=1, le=5)] = 3
    k: Annotated[int, Field(ge=2, le=1000)] = 50
    seed: int = 0


class BowNextPress(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, params: NextPressParams, ctx: BehaviourContext) -> None:
        super().__init__(name)
        self.params = params
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        self.bb.register_key("touch", access=py_trees.common.Access.WRITE)

    def update(self) -> py_trees.common.Status:
        rng = self.ctx.skill_ctx.rng
        c = np.array(self.params.centre, dtype=float)
        hx, hy = self.params.half_extent_m
        point = c + np.array([rng.uniform(-hx, hx), rng.uniform(-hy, hy), 0.0])
        self.bb.touch = {"points": [point.tolist()]}
        self.feedback_message = f"next press at {np.round(point, 4).tolist()}"
        return py_trees.common.Status.SUCCESS


_MODELS: dict[tuple, Any] = {}  # trained classifiers by (dataset, dn, sp, k, seed), per process


def _classifier(p: RecognizeParams) -> Any:
    # deferred: scikit-learn and the numba SIFT kernel, only for a recognizer
    from explore.recognize.bow import BowClassifier
    from explore.recognize.tactile_sift import TactileSift  # deferred: the numba SIFT kernel, only for a recognizer

    key = (str(Path(p.dataset).resolve()), p.dn, p.sp, p.k, p.seed)
    if key not in _MODELS:
        ds = TactileDataset(p.dataset)
        clf = BowClassifier(TactileSift(p.dn, p.sp), k=p.k, seed=p.seed)
        _MODELS[key] = clf.fit(ds.objects, [ds.frames(o, "train") for o in ds.objects])
    return _MODELS[key]


class BowRecognize(py_trees.behaviour.Behaviour):
    def __init__(self, name: str, params: RecognizeParams, ctx: BehaviourContext) -> None:
        super().__init__(name)
        self.params = params
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        for key in ("bow_object", "bow_probability", "bow_touches"):
            self.bb.register_key(key, access=py_trees.common.Access.WRITE)
        self.recognizer: Any = None
        self.error: str | None = None
        self._best: np.ndarray | None = None
        self._frames: list[list[list[int]]] = []
        self._best_sum = -1.0

    def initialise(self) -> None:
        if self.recognizer is None and self.error is None:
            # deferred: scikit-learn and the numba SIFT kernel, only for a recognizer
            from explore.recognize.bow import TouchRecognizer

            try:
                self.recognizer = TouchRecognizer(_classifier(self.params))
            except (ExploreError, ValueError) as exc:
                self.error = str(exc)
        self._best, self._best_sum = None, -1.0

    def _is_touch(self, counts: np.ndarray) -> bool:
        cfg = self.recognizer.classifier.preprocess_config
        return bool(counts.max() >= cfg.min_max_counts and counts.sum() >= cfg.min_sum_counts)

    def _end_touch(self) -> None:
        if self._best is None:
            return
        rec = self.recognizer
        if rec.add_frame(self._best):
            self._frames.append(self._best.astype(int).tolist())
            name, prob = rec.best()
            self.bb.bow_object, self.bb.bow_probability, self.bb.bow_touches = name, prob, rec.touches
            decision = {
                "method": "bag of words (Tactile-SIFT, seed 004)", "object": name, "probability": prob,
                "touches": rec.touches,
                "probabilities": dict(zip(rec.classifier.names, np.round(rec.probabilities, 6).tolist(), strict=False)),
            }
            # the raw frame of every touch used (counts) in the run report; the decision also
            # in the estimate, where the recording shows it (each class's probability over time)
            self.ctx.report["recognition"] = {**decision, "frames": self._frames}
            self.ctx.skill_ctx.estimate.values["recognition"] = decision
            self.feedback_message = f"touch {rec.touches}: {name} p={prob:.3f}"
            log.info("bow_recognize: %s", self.feedback_message)
        self._best, self._best_sum = None, -1.0

    def update(self) -> py_trees.common.Status:
        if self.error is not None:
            self.feedback_message = f"no recognizer model: {self.error}"
            return py_trees.common.Status.FAILURE
        counts = np.asarray(self.ctx.skill_ctx.robot.raw_tactile().counts)
        if self._is_touch(counts):
            s = float(counts.sum())
            if s > self._best_sum:
                self._best, self._best_sum = counts.copy(), s
        else:
            self._end_touch()
        return py_trees.common.Status.RUNNING

    def terminate(self, new_status: py_trees.common.Status) -> None:
        if self.recognizer is not None:
            self._end_touch()


@register_behaviour("bow_next_press", params=NextPressParams, writes=("touch",),
                    description="write a random press point above the object as 'touch' ({points: [[x, y, z]]})")
def make_next_press(name: str, params: NextPressParams, ctx: BehaviourContext) -> py_trees.behaviour.Behaviour:
    return BowNextPress(name, params, ctx)


@register_behaviour("bow_recognize", params=RecognizeParams,
                    writes=("bow_object", "bow_probability", "bow_touches"),
                    description="feed every touch's tactile frame to the bag-of-words recognizer; "
                                "write the decided object and its probability")
def make_recognize(name: str, params: RecognizeParams, ctx: BehaviourContext) -> py_trees.behaviour.Behaviour:
    return BowRecognize(name, params, ctx)
