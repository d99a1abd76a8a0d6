"""``explore bench features``: speed of the tactile feature extraction (explore.haptic.tactile).

Frames are synthetic but realistic *edge images*: the imprint of an edge pressed into the
foam (a band 1-3 mm wide at a random angle and offset, 20-60 kPa, some partial and unevenly
loaded), area-averaged per taxel, blurred with the spec's Gaussian point spread, mapped
through the characteristic curve, given the spec's count noise, rounded and clipped — the
same read-out as ``sim.tactile_array``, without PyBullet. Each frame goes through
:meth:`TactilePerception.process` (calibration + the full feature set and contact type).

- ``us_per_frame_6x14`` / ``us_per_frame_16x16``: mean µs per frame of the best of
  ``repeats`` passes over ``frames`` edge images (the best pass is the one least disturbed by
  other processes; ``*_median`` gives the median pass), for the WTS 0614 (6×14) and a 16×16
  array (seed 000's Sensoflex: 16×16 over about one inch);
- ``sensor_rate_hz``: the default spec's ``frame_rate_hz``; ``speed_over_rate_*`` = frames/s
  over that rate, ``speed_over_max_rate_6x14`` over the WTS 0614's maximum of 270 frames/s
  (target: ≥ 100);
- ``*_boundary_frames``: the same on surface-edge and corner images (half-planes and wedges:
  the pad flush on a face overhanging its edge or corner), whose contact type needs the
  seed-000 boundary-edge analysis;
- ``*_with_boundary_edges``: edge images with the boundary edges also computed (what a caller
  reading :attr:`TactileFeatures.boundary_edges` on every frame pays);
- ``contact_types_*``: how the edge images were classified (a sanity check of the set).

The figure that matters is the worst case: the full feature set, boundary edges included
(:attr:`TactileFeatures.boundary_edges` read on every frame), on each of the realistic frame
families a pad meets while exploring:

- ``edge``: the edge images above (line imprints);
- ``half_plane``: the pad flush on a face overhanging its straight edge (:func:`half_plane_frames`);
- ``corner``: the pad on an object vertex, wedges of 60-120° (:func:`corner_frames`);
- ``blob``: round and oval dome imprints 1-7 mm across the semi-axes, some cut by the pad border
  (:func:`blob_frames`: a fingertip, a rounded vertex, a sphere).

``us_per_frame_<sensor>_full_<family>`` is the best of ``repeats`` passes over ``frames // 3``
images of the family; ``us_per_frame_<sensor>_worst`` the largest of them,
``worst_family_<sensor>`` which family it is, and ``speed_over_rate_<sensor>_worst`` = frames/s
of that worst case over the sensor's frame rate (target: ≥ 100, i.e. ≤ 40 µs at 250 Hz).

Every figure is measured when the function runs (``time.perf_counter``).

The features run in numba kernels (:mod:`explore.haptic._tactile_kernels`), compiled on the
first call and cached. Each timing warms up on up to 50 of its frames first, so the one-off
compile (or cache load) is not in the per-frame figures, but it is measured and reported:
``jit_first_call_s`` (the first frame's seconds, including compile or cache load),
``jit`` (``"numba"``, or ``"python"`` when the reference path runs) and ``jit_counts_kernel``
(integer frames calibrated in the kernel, i.e. the kernel's statistics matched numpy's BLAS
here). Nothing else is deferred: a result's array fields are built with it, and its boundary
edges, computed in the kernel, become objects when ``boundary_edges`` is read, which the
``full`` figures do on every frame.
"""
from __future__ import annotations

import math
import time
from collections import Counter
from statistics import median
from typing import Any, Callable

import numpy as np
from scipy.ndimage import gaussian_filter

from explore.app.progress import Stages
from explore.haptic.tactile import TactilePerception
from explore.haptic.tactile import perception as tactile
from explore.specs import TactileSensorSpec
from explore.types import TactileFrame

__all__ = ["bench_features", "edge_frames", "boundary_frames", "half_plane_frames", "corner_frames",
           "blob_frames", "FAMILIES", "SPEC_16X16"]

MAX_RATE_HZ = 270.0  # WTS 0614: "the maximum scanning rate is 270 frame/s" (seed 004)
SPEC_16X16 = TactileSensorSpec(name="array16x16", rows=16, cols=16, pitch_m=0.0254 / 16)
_SUB = 4  # sub-samples per taxel and axis


def _render(spec: TactileSensorSpec, field: Callable[[np.ndarray, np.ndarray], np.ndarray],
            rng: np.random.Generator) -> TactileFrame:
    k = (np.arange(_SUB) + 0.5) / _SUB - 0.5
    c = spec.taxel_centres_m()
    X = c[:, :, 0][:, :, None, None] + k[None, None, None, :] * spec.pitch_m
    Y = c[:, :, 1][:, :, None, None] + k[None, None, :, None] * spec.pitch_m
    X, Y = np.broadcast_arrays(X, Y)
    p = field(X, Y).mean(axis=(2, 3))
    if spec.psf_sigma_m > 0:
        p = gaussian_filter(p, spec.psf_sigma_m / spec.pitch_m, mode="reflect")
    counts = spec.pressure_to_counts(p) + rng.normal(0.0, spec.noise_counts, size=p.shape)
    return TactileFrame(np.clip(np.rint(counts), 0, spec.max_counts).astype(np.int64), 0.0, spec)


def edge_frames(spec: TactileSensorSpec, n: int, seed: int = 0) -> list[TactileFrame]:
    """``n`` edge images: bands at random angles/offsets, a third partial and unevenly loaded."""
    rng = np.random.default_rng(seed)
    lx, ly = spec.active_size_m
    frames = []
    for k in range(n):
        # mostly near the pad's x axis (edge tracking aligns it), some anywhere
        a = rng.normal(0.0, math.radians(15.0)) if k % 4 else rng.uniform(-math.pi / 2, math.pi / 2)
        px, py = rng.uniform(-lx / 4, lx / 4), rng.uniform(-ly / 4, ly / 4)
        w = rng.uniform(0.001, 0.003)
        p0 = rng.uniform(20_000.0, 60_000.0)
        partial = k % 3 == 0
        t_end = rng.uniform(0.0, lx / 3) if partial else math.inf
        slope = rng.uniform(-2e6, 0.0) if partial else 0.0
        d = (math.cos(a), math.sin(a))

        def field(X, Y, d=d, px=px, py=py, w=w, p0=p0, t_end=t_end, slope=slope):
            u, v = X - px, Y - py
            t = u * d[0] + v * d[1]
            s = -u * d[1] + v * d[0]
            inside = (np.abs(s) <= w / 2) & (t <= t_end)
            return np.where(inside, np.maximum(p0 + slope * t, 0.0), 0.0)

        frames.append(_render(spec, field, rng))
    return frames


def boundary_frames(spec: TactileSensorSpec, n: int, seed: int = 1) -> list[TactileFrame]:
    """``n`` surface images with a boundary: half-planes (odd k) and right-angle wedges (even k)."""
    rng = np.random.default_rng(seed)
    lx, ly = spec.active_size_m
    frames = []
    for k in range(n):
        a = rng.uniform(-math.pi, math.pi)
        px, py = rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 4, ly / 4)
        p0 = rng.uniform(20_000.0, 60_000.0)
        na = (math.cos(a), math.sin(a))
        nb = (math.cos(a + math.pi / 2), math.sin(a + math.pi / 2)) if k % 2 == 0 else None

        def field(X, Y, na=na, nb=nb, px=px, py=py, p0=p0):
            inside = (X - px) * na[0] + (Y - py) * na[1] >= 0
            if nb is not None:
                inside &= (X - px) * nb[0] + (Y - py) * nb[1] >= 0
            return np.where(inside, p0, 0.0)

        frames.append(_render(spec, field, rng))
    return frames


def half_plane_frames(spec: TactileSensorSpec, n: int, seed: int = 3) -> list[TactileFrame]:
    """``n`` images of the pad flush on a face overhanging its straight edge: the edge at a
    random angle crossing the active area, 20-60 kPa, a third loaded unevenly (the pad
    slightly tilted about the edge)."""
    rng = np.random.default_rng(seed)
    lx, ly = spec.active_size_m
    frames = []
    for k in range(n):
        a = rng.uniform(-math.pi, math.pi)
        px, py = rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 4, ly / 4)
        p0 = rng.uniform(20_000.0, 60_000.0)
        slope = rng.uniform(0.0, 1e6) if k % 3 == 0 else 0.0  # Pa/m away from the edge
        na = (math.cos(a), math.sin(a))

        def field(X, Y, na=na, px=px, py=py, p0=p0, slope=slope):
            s = (X - px) * na[0] + (Y - py) * na[1]
            return np.where(s >= 0, p0 + slope * s, 0.0)

        frames.append(_render(spec, field, rng))
    return frames


def corner_frames(spec: TactileSensorSpec, n: int, seed: int = 4) -> list[TactileFrame]:
    """``n`` images of the pad on an object vertex: wedges of 60-120° at a random
    orientation with the vertex on the active area, 20-60 kPa."""
    rng = np.random.default_rng(seed)
    lx, ly = spec.active_size_m
    frames = []
    for _ in range(n):
        a = rng.uniform(-math.pi, math.pi)
        opening = math.radians(rng.uniform(60.0, 120.0))
        px, py = rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 4, ly / 4)
        p0 = rng.uniform(20_000.0, 60_000.0)
        # inward normals of the two faces' edges: the wedge is {s_a >= 0} ∩ {s_b >= 0}
        b = a + math.pi - opening
        na, nb = (math.cos(a), math.sin(a)), (math.cos(b), math.sin(b))

        def field(X, Y, na=na, nb=nb, px=px, py=py, p0=p0):
            inside = ((X - px) * na[0] + (Y - py) * na[1] >= 0) & ((X - px) * nb[0] + (Y - py) * nb[1] >= 0)
            return np.where(inside, p0, 0.0)

        frames.append(_render(spec, field, rng))
    return frames


def blob_frames(spec: TactileSensorSpec, n: int, seed: int = 5) -> list[TactileFrame]:
    """``n`` dome-shaped imprints (a fingertip, a rounded vertex, a sphere): ellipses with
    semi-axes of 1-7 mm at a random orientation, centred anywhere on the active area (so some
    are cut by its border), peak 20-60 kPa with the profile ``p0·sqrt(1 − r²)``."""
    rng = np.random.default_rng(seed)
    lx, ly = spec.active_size_m
    frames = []
    for _ in range(n):
        cx, cy = rng.uniform(-lx / 2, lx / 2), rng.uniform(-ly / 2, ly / 2)
        ra = rng.uniform(0.001, 0.007)
        rb = ra * rng.uniform(0.6, 1.0)
        a = rng.uniform(0.0, math.pi)
        p0 = rng.uniform(20_000.0, 60_000.0)
        c, s = math.cos(a), math.sin(a)

        def field(X, Y, cx=cx, cy=cy, ra=ra, rb=rb, c=c, s=s, p0=p0):
            u, v = X - cx, Y - cy
            r2 = ((u * c + v * s) / ra) ** 2 + ((-u * s + v * c) / rb) ** 2
            return p0 * np.sqrt(np.maximum(1.0 - r2, 0.0))

        frames.append(_render(spec, field, rng))
    return frames


# The realistic frame families of the worst-case figure (see the module docstring).
FAMILIES: dict[str, Callable[[TactileSensorSpec, int], list[TactileFrame]]] = {
    "edge": edge_frames,
    "half_plane": half_plane_frames,
    "corner": corner_frames,
    "blob": blob_frames,
}


def _time_us(fn: Callable[[TactileFrame], object], frames: list[TactileFrame], repeats: int) -> tuple[float, float]:
    """(best, median) mean µs per frame over ``repeats`` passes."""
    for f in frames[: min(50, len(frames))]:  # warm caches
        fn(f)
    passes = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for f in frames:
            fn(f)
        passes.append((time.perf_counter() - t0) / len(frames) * 1e6)
    return min(passes), median(passes)


def bench_features(frames: int = 3000, repeats: int = 5, progress: bool = True) -> dict:
    """Measured µs per frame of the tactile features (see the module docstring); ``progress``:
    a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    with Stages("bench features", enabled=progress) as bar:
        return _bench_features(frames, repeats, bar, tactile)


def _bench_features(frames: int, repeats: int, bar: Any, tactile: Any) -> dict:
    out: dict = {}
    rate = float(TactileSensorSpec().frame_rate_hz)
    sizes = (("6x14", TactileSensorSpec()), ("16x16", SPEC_16X16))
    # per size: edge images, boundary frames, with boundary edges, contact types, each family
    step = bar.stage("edge images", total=len(sizes) * (4 + len(FAMILIES)), unit="timings")
    for tag, spec in sizes:
        step.update(description=f"{tag}: edge images")
        tp = TactilePerception(spec)
        edges = edge_frames(spec, frames)
        if tag == "6x14":  # the one-off cost of the first frame: compile or cache load
            t0 = time.perf_counter()
            _ = tp.process(edges[0]).boundary_edges  # the property computes the edges (the kernels' first call)
            out["jit_first_call_s"] = round(time.perf_counter() - t0, 3)
            out["jit"] = "numba" if tactile._kernels() is not None else "python"
            out["jit_counts_kernel"] = bool(tactile._kernels() is not None and tp.geometry._k_counts_ok)
        best, med = _time_us(tp.process, edges, repeats)
        out[f"us_per_frame_{tag}"] = round(best, 2)
        out[f"us_per_frame_{tag}_median"] = round(med, 2)
        out[f"speed_over_rate_{tag}"] = round(1e6 / best / rate, 1)
        nb = max(frames // 3, 1)
        step.advance(description=f"{tag}: boundary frames")
        best_b, _ = _time_us(tp.process, boundary_frames(spec, nb), max(repeats // 2, 1))
        out[f"us_per_frame_{tag}_boundary_frames"] = round(best_b, 2)
        step.advance(description=f"{tag}: with boundary edges")
        # (the lambdas' defaults bind this loop's perception; mypy cannot infer such a lambda)
        best_e, _ = _time_us(lambda f, tp=tp: tp.process(f).boundary_edges,  # type: ignore[misc]
                             edges[:nb], max(repeats // 2, 1))
        out[f"us_per_frame_{tag}_with_boundary_edges"] = round(best_e, 2)
        step.advance(description=f"{tag}: contact types")
        out[f"contact_types_{tag}"] = dict(Counter(tp.process(f).contact_type.value for f in edges))
        step.advance()
        # the figure that matters: the full feature set with the boundary edges, worst family
        worst: tuple[str, float] | None = None
        for fam, make in FAMILIES.items():
            step.update(description=f"{tag}: full features, {fam} frames")
            fr = edges[:nb] if fam == "edge" else make(spec, nb)
            us, _ = _time_us(lambda f, tp=tp: tp.process(f).boundary_edges, fr, repeats)  # type: ignore[misc]
            step.advance()
            out[f"us_per_frame_{tag}_full_{fam}"] = round(us, 2)
            if worst is None or us > worst[1]:
                worst = (fam, us)
        assert worst is not None  # FAMILIES is not empty
        out[f"us_per_frame_{tag}_worst"] = round(worst[1], 2)
        out[f"worst_family_{tag}"] = worst[0]
        out[f"speed_over_rate_{tag}_worst"] = round(1e6 / worst[1] / rate, 1)
    out["sensor_rate_hz"] = rate
    out["speed_over_max_rate_6x14"] = round(1e6 / out["us_per_frame_6x14"] / MAX_RATE_HZ, 1)
    out["frames"] = frames
    out["repeats"] = repeats
    return out


if __name__ == "__main__":  # pragma: no cover
    import json

    print(json.dumps(bench_features(), indent=1))
