"""Bag-of-words object recognition from tactile frames (seed 004, II.C-D and III).

- :func:`preprocess`: drop frames whose maximum or sum is below a threshold ("collected
  unintentionally"), then divide each frame by its maximum so it lies in [0, 1] (sec. III).
- :class:`Dictionary`: k-means (scikit-learn) over training descriptors; the centroids are the
  codewords, a descriptor is coded by its nearest centroid in Euclidean distance (eq. 1).
- :func:`histogram`: the occurrence histogram of codewords, L1-normalised (eq. 2).
- :class:`BowClassifier`: one training histogram per object from all its training touches;
  a test histogram goes to the object of highest histogram intersection
  ``Σ_i min(h_i, h^o_i)`` (eq. 3), i.e. 1-NN.
- :class:`TouchRecognizer`: the same model used online; after each touch it updates class
  probabilities (below) and reports whether one class passed a threshold.

Class probabilities. The paper classifies only; for a probability after each touch the
training histograms are read as per-object codeword distributions ``p(w | o)`` (add-α
smoothed) and the codewords of the touches so far as independent draws: ``log P(o | W) =
log P(o) + τ Σ_w n_w log p(w | o)`` up to a constant. The ``sp`` descriptors of one frame
overlap and are far from independent, so each is counted with weight ``τ = 1 / sp`` (one
observation per touch). The decision of :meth:`TouchRecognizer.best` is the paper's
(intersection); the probabilities rank the classes the same way in practice and give the
stop rule.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from explore.recognize.tactile_sift import TactileSift

__all__ = [
    "BowClassifier",
    "Dictionary",
    "PreprocessConfig",
    "TouchRecognizer",
    "histogram",
    "histogram_intersection",
    "preprocess",
]


@dataclass(frozen=True)
class PreprocessConfig:
    """Thresholds of :func:`preprocess`, in ADC counts (seed 004, III: "if in a tactile image
    the maximum value or the sum of all the readings is lower than the predefined thresholds,
    it is considered to be collected unintentionally and deleted"). The defaults sit well
    above the WTS 0614 preset's read-out noise (σ = 2 counts) and contact threshold (40)."""

    min_max_counts: float = 100.0
    min_sum_counts: float = 400.0


def preprocess(frames: NDArray, config: PreprocessConfig = PreprocessConfig()) -> tuple[NDArray, NDArray]:
    """(kept frames divided by their maximum, boolean keep mask) of raw frames ``(n, rows, cols)``."""
    f = np.asarray(frames, dtype=float)
    if f.ndim == 2:
        f = f[None]
    mx = f.reshape(len(f), -1).max(axis=1)
    sm = f.reshape(len(f), -1).sum(axis=1)
    keep = (mx >= config.min_max_counts) & (sm >= config.min_sum_counts)
    kept = f[keep] / mx[keep, None, None]
    return kept, keep


def histogram(codes: NDArray, k: int) -> NDArray:
    """L1-normalised occurrence histogram of codeword indices (eq. 2); zeros if empty."""
    h = np.bincount(np.asarray(codes, dtype=np.int64).ravel(), minlength=k).astype(float)
    s = h.sum()
    return h / s if s > 0 else h


def histogram_intersection(h: NDArray, H: NDArray) -> NDArray:
    """Intersection ``Σ_i min(h_i, H_oi)`` of histogram ``h`` (k,) (or (t, k)) with each row of
    ``H`` (n_objects, k): (n_objects,) (or (t, n_objects)) (eq. 3)."""
    h = np.asarray(h, dtype=float)
    if h.ndim == 1:
        return np.minimum(h[None, :], H).sum(axis=1)
    return np.minimum(h[:, None, :], H[None, :, :]).sum(axis=2)


class Dictionary:
    """k codewords from k-means over descriptors (scikit-learn ``KMeans``, Euclidean)."""

    def __init__(self, k: int = 50, *, seed: int = 0, n_init: int = 1, max_iter: int = 300) -> None:
        if k < 1:
            raise ValueError(f"dictionary size k must be >= 1, got {k}")
        self.k = int(k)
        self.seed = int(seed)
        self.n_init = int(n_init)
        self.max_iter = int(max_iter)
        self.centroids: NDArray | None = None

    def fit(self, descriptors: NDArray) -> "Dictionary":
        from sklearn.cluster import KMeans  # deferred: scikit-learn: over a second to import, only to fit a dictionary

        X = np.asarray(descriptors, dtype=float).reshape(-1, np.shape(descriptors)[-1])
        if len(X) < self.k:
            raise ValueError(f"{len(X)} descriptors cannot make a dictionary of k={self.k} words")
        km = KMeans(n_clusters=self.k, n_init=self.n_init, max_iter=self.max_iter, random_state=self.seed)
        km.fit(X)
        self.centroids = km.cluster_centers_.copy()
        return self

    def encode(self, descriptors: NDArray) -> NDArray:
        """Nearest codeword of each descriptor (any leading shape, last axis = dn)."""
        if self.centroids is None:
            raise RuntimeError("the dictionary is not fitted")
        d = np.asarray(descriptors, dtype=float)
        X = d.reshape(-1, d.shape[-1])
        C = self.centroids
        # ‖x − c‖² = ‖x‖² − 2 x·c + ‖c‖²; ‖x‖² is the same for every c
        dist = (C * C).sum(axis=1)[None, :] - 2.0 * X @ C.T
        return np.argmin(dist, axis=1).reshape(d.shape[:-1])


@dataclass
class BowClassifier:
    """Tactile-SIFT + dictionary + one histogram per object + 1-NN by histogram intersection."""

    descriptor: TactileSift = field(default_factory=TactileSift)
    k: int = 50
    seed: int = 0
    preprocess_config: PreprocessConfig = field(default_factory=PreprocessConfig)
    names: list[str] = field(default_factory=list)
    dictionary: Dictionary | None = None
    train_histograms: NDArray | None = None  # (n_objects, k), L1-normalised
    train_counts: NDArray | None = None  # (n_objects, k), raw codeword counts

    def fit_descriptors(self, names: Sequence[str], descriptors: Sequence[NDArray]) -> "BowClassifier":
        """Fit from per-object descriptor arrays ``(n_i, sp, dn)`` (already described)."""
        if len(names) != len(descriptors) or not names:
            raise ValueError("give one descriptor array per object name")
        self.names = list(names)
        all_d = np.concatenate([np.asarray(d).reshape(-1, self.descriptor.dn) for d in descriptors])
        self.dictionary = Dictionary(self.k, seed=self.seed).fit(all_d)
        counts = np.stack([np.bincount(self.dictionary.encode(d).ravel(), minlength=self.k)
                           for d in descriptors]).astype(float)
        self.train_counts = counts
        self.train_histograms = counts / np.maximum(counts.sum(axis=1, keepdims=True), 1.0)
        return self

    def fit(self, names: Sequence[str], frames: Sequence[NDArray]) -> "BowClassifier":
        """Fit from per-object raw frames ``(n_i, rows, cols)`` (preprocessed here)."""
        return self.fit_descriptors(names, [self.describe(f) for f in frames])

    def describe(self, frames: NDArray) -> NDArray:
        """Preprocess raw frames and describe the kept ones: (n_kept, sp, dn)."""
        kept, _ = preprocess(frames, self.preprocess_config)
        if len(kept) == 0:
            return np.zeros((0, self.descriptor.sp, self.descriptor.dn))
        return self.descriptor(kept)

    def _check(self) -> tuple[Dictionary, NDArray]:
        if self.dictionary is None or self.train_histograms is None:
            raise RuntimeError("the classifier is not fitted")
        return self.dictionary, self.train_histograms

    def scores_from_descriptors(self, descriptors: NDArray) -> NDArray:
        """Histogram intersection of the descriptors' histogram with every object (n_objects,)."""
        dictionary, H = self._check()
        return histogram_intersection(histogram(dictionary.encode(descriptors), self.k), H)

    def predict_descriptors(self, descriptors: NDArray) -> int:
        return int(np.argmax(self.scores_from_descriptors(descriptors)))

    def predict(self, frames: NDArray) -> str:
        """Name of the object the raw frames of one trial come from."""
        return self.names[self.predict_descriptors(self.describe(frames))]


class TouchRecognizer:
    """Online use of a fitted :class:`BowClassifier`: :meth:`add_frame` after each touch.

    ``probabilities`` is the tempered multinomial posterior of the module docstring (uniform
    prior, add-``alpha`` smoothing, weight ``1 / sp`` per descriptor); ``best`` is the paper's
    decision by histogram intersection. Frames failing :func:`preprocess` are ignored.
    """

    def __init__(self, classifier: BowClassifier, *, alpha: float = 1.0, weight: float | None = None) -> None:
        dictionary, _ = classifier._check()
        assert classifier.train_counts is not None
        self.classifier = classifier
        self.dictionary = dictionary
        smoothed = classifier.train_counts + float(alpha)
        self._log_pw = np.log(smoothed / smoothed.sum(axis=1, keepdims=True))  # (n_objects, k)
        self.weight = float(weight) if weight is not None else 1.0 / classifier.descriptor.sp
        self.reset()

    def reset(self) -> None:
        n = len(self.classifier.names)
        self.counts = np.zeros(self.classifier.k)
        self.touches = 0
        self._log_post = np.full(n, -math.log(n))

    def add_frame(self, frame: NDArray) -> bool:
        """Add one raw frame (rows, cols); returns whether it was used."""
        d = self.classifier.describe(np.asarray(frame)[None])
        if len(d) == 0:
            return False
        codes = self.dictionary.encode(d).ravel()
        self.counts += np.bincount(codes, minlength=self.classifier.k)
        self.touches += 1
        self._log_post = self._log_post + self.weight * self._log_pw[:, codes].sum(axis=1)
        self._log_post -= np.logaddexp.reduce(self._log_post)
        return True

    @property
    def probabilities(self) -> NDArray:
        return np.exp(self._log_post)

    def best(self) -> tuple[str, float]:
        """(object by histogram intersection, its probability); ('', 0) before any touch."""
        if self.touches == 0:
            return "", 0.0
        _, H = self.classifier._check()
        i = int(np.argmax(histogram_intersection(self.counts / self.counts.sum(), H)))
        return self.classifier.names[i], float(self.probabilities[i])

    def confident(self, threshold: float) -> bool:
        return self.touches > 0 and float(self.probabilities.max()) >= threshold
