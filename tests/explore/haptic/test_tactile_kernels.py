"""Tactile perception's numba kernels (explore.haptic._tactile_kernels): the same results as
the Python reference, to the bit, and the parameters that reach them.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pydantic import ValidationError

from explore.errors import SensorError
from explore.haptic.tactile import (
    ContactType,
    TactilePerception,
    TactilePerceptionParams,
    extract_features,
)
from explore.types import TactileFrame

from . import synth as S
from ._tactile_helpers import A16, SENSOFLEX, WTS

# --- numba kernels: the same results as the Python reference, to the bit ---------------------


def _bitwise_diff(a, b, path="f"):
    """Where ``a`` and ``b`` differ (types, array dtypes/shapes/bytes, float bit patterns,
    dataclass fields but the private ones), or ``None``."""
    import dataclasses
    import struct

    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        ok = (isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype
              and a.shape == b.shape and a.tobytes() == b.tobytes())
        return None if ok else f"{path}: {a!r} != {b!r}"
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} != {type(b).__name__}"
    if isinstance(a, float):
        return None if struct.pack("<d", a) == struct.pack("<d", b) else f"{path}: {a!r} != {b!r}"
    if isinstance(a, (list, tuple)):
        if len(a) != len(b):
            return f"{path}: {len(a)} != {len(b)} items"
        return next((d for i, (x, y) in enumerate(zip(a, b, strict=False)) if (d := _bitwise_diff(x, y, f"{path}[{i}]"))), None)
    if dataclasses.is_dataclass(a):
        for fl in dataclasses.fields(a):
            if not fl.name.startswith("_"):
                d = _bitwise_diff(getattr(a, fl.name), getattr(b, fl.name), f"{path}.{fl.name}")
                if d:
                    return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def _kernels_or_skip():
    """The kernel module in use, or skip (no numba, or EXPLORE_TACTILE_JIT=0)."""
    pytest.importorskip("numba")
    from explore.haptic.tactile import perception as T

    K = T._kernels()
    if K is None:
        pytest.skip("tactile kernels disabled")
    return K


def _kernel_frames(spec, n, seed):
    from bench.features import FAMILIES

    rng = np.random.default_rng(seed)
    frames = [f for make in FAMILIES.values() for f in make(spec, n)]
    lx, ly = spec.active_size_m
    for k in range(n):
        pt = (rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 3, ly / 3))
        a = rng.uniform(-math.pi, math.pi)
        shape = (S.line(a, pt, width_m=rng.uniform(5e-4, 4e-3)), S.half_plane(a, pt),
                 S.quadrant(pt, a, a + rng.uniform(0.6, 2.6)), S.disc(pt, rng.uniform(5e-4, 1.2e-2)))[k % 4]
        frames.append(S.frame(spec, shape, rng=rng, noise_counts=2.0))
        c = rng.integers(-10, spec.max_counts + 50, size=(spec.rows, spec.cols))
        c[rng.uniform(size=c.shape) < rng.uniform(0.0, 0.9)] = 0
        frames.append(TactileFrame(c.astype((np.int64, np.int32, np.uint16)[k % 3]), 0.5, spec, sequence=k))
    return frames


def _assert_same_results(fa, fb, tag):
    d = _bitwise_diff(fa, fb, tag) or _bitwise_diff(fa.boundary_edges, fb.boundary_edges, tag + ".edges")
    assert d is None, d
    ja = json.dumps(fa.as_dict(include_edges=True, include_image=True))
    assert ja == json.dumps(fb.as_dict(include_edges=True, include_image=True)), tag


@pytest.mark.parametrize("spec,kw", [(WTS, {}), (A16, {}), (SENSOFLEX, {}), (WTS, {"straight_tol_taxels": 1e9}),
                                     (A16, {"min_edge_taxels": 2, "normal_gap_deg": 20.0, "border_taxels": 1}),
                                     (A16, {"max_threshold_pa": 15_000.0, "sum_threshold_pa": 4e4,
                                            "straight_tol_taxels": 0.3, "corner_min_angle_deg": 35.0})],
                         ids=["6x14", "16x16", "sensoflex", "6x14-no-split", "16x16-tight", "16x16-thresholds"])
def test_kernels_match_the_python_reference_bit_for_bit(spec, kw, monkeypatch):
    """Every field of every result (floats by bit pattern, arrays by dtype, shape and bytes),
    the boundary edges and the JSON dict: the numba kernels (integer frames calibrated in the
    kernel, and through numpy's product) against the Python reference, on the bench's frame
    families, synthetic shapes, random raw frames of several dtypes, float frames, pressure
    images and bare masks."""
    from explore.haptic.tactile import perception as T

    K = _kernels_or_skip()
    tp = TactilePerception(spec, TactilePerceptionParams(**kw))
    frames = _kernel_frames(spec, 12, 17)

    def run(mode):
        monkeypatch.setattr(T, "_KERNELS", K if mode else False)
        tp.process(frames[0])  # parameters and tables built
        monkeypatch.setattr(tp.geometry, "_k_counts_ok", mode == "counts")
        out = [tp.process(f) for f in frames]
        out += [tp.process(TactileFrame(f.counts.astype(float) + 0.25, 0.0, spec)) for f in frames[::5]]
        out += [tp.features(tp.calibrate(f) * 1.01) for f in frames[::5]]
        edges = [tp.boundary_edges(f.counts > 100, 30_000.0) for f in frames[::3]]
        return out, edges

    ref, ref_edges = run(None)
    for mode in ("counts", "numpy-product"):
        got, got_edges = run(mode)
        for i, (a, b) in enumerate(zip(ref, got, strict=False)):
            _assert_same_results(a, b, f"{mode}/{i}")
        assert _bitwise_diff(ref_edges, got_edges, mode + ".masks") is None
    types = {f.contact_type for f in ref}
    assert len(types) >= 3 and ContactType.EDGE in types  # the set exercises the classifier


def test_counts_kernel_statistics_equal_numpy_product_here():
    """The counts kernel's statistics are numpy's ``V.T @ B`` to the bit on this machine's BLAS
    (else integer frames fall back to numpy's product, still bit-identical: see above)."""
    K = _kernels_or_skip()
    for spec in (WTS, A16):
        tp = TactilePerception(spec)
        prm = tp._kernel_params()
        g = tp.geometry
        assert g._k_counts_ok
        used = tuple(np.array(K.SA_USED).T)
        for f in _kernel_frames(spec, 4, 3):
            c = np.asarray(f.counts, dtype=np.int64).reshape(-1)
            V, Sa = K.counts_stats(c, g.kernel_tables(), prm)
            Vn = g.lut.take(c, axis=0, mode="clip")
            assert V.tobytes() == Vn.tobytes()
            assert (Vn.T @ g.B)[used].tobytes() == Sa[used].tobytes()


def test_split_axis_order_emulates_numpy_eigh_bit_for_bit():
    """The second split attempt orders a bent edge's taxels along its principal axis; the
    kernel reproduces ``np.linalg.eigh(d.T @ d)`` (syrk, LAPACK dsteqr/dlaev2) and ``d @ v``
    (gemv) to the bit, so ties between taxels break as in numpy."""
    pytest.importorskip("numba")
    from explore.haptic import _tactile_kernels as K

    rng = np.random.default_rng(23)
    for trial in range(3000):
        k = int(rng.integers(6, 50))
        if trial % 3 == 0:  # anywhere on a 16 x 16 grid
            uv = rng.integers(-8, 8, size=(k, 2)) + 0.5
        elif trial % 3 == 1:  # L shapes: exact ties along the axes
            t, s = rng.integers(0, 8, size=k), rng.integers(0, 2, size=k)
            uv = np.stack([np.where(s, t, 0), np.where(s, 0, t)], 1) + rng.integers(-3, 3, size=2) + 0.5
        else:  # digitised lines
            a, t = rng.uniform(0, np.pi), rng.uniform(-7, 7, size=k)
            uv = np.round(np.stack([t * np.cos(a), t * np.sin(a)], 1)) + 0.5
        mu, mv = uv[:, 0].sum() / k, uv[:, 1].sum() / k
        d = uv - (mu, mv)
        M = d.T @ d
        V = np.linalg.eigh(M)[1]
        key = d @ V[:, 1]
        perm, abc, kkey = K.split_axis_order(np.ascontiguousarray(uv), mu, mv)
        assert abc[:3].tobytes() == np.array([M[0, 0], M[0, 1], M[1, 1]]).tobytes()
        assert abc[3:].tobytes() == V[:, 1].tobytes()
        assert kkey.tobytes() == key.tobytes()
        assert perm.tolist() == np.argsort(key, kind="stable").tolist()


def test_kernel_leaves_close_decisions_to_the_reference(monkeypatch):
    """A circle-residual sum within 1e-12 of its bound is not decided in the kernel (numpy's
    summation order decides in the reference); a frame the kernel flags so is computed by the
    Python reference, with the same result."""
    pytest.importorskip("numba")
    from explore.haptic import _tactile_kernels as K
    from explore.haptic.tactile import perception as T

    rows = np.zeros((7, 12))
    rows[:, 1] = np.arange(7) - 3.0
    rows[:, 2] = 0.5 * (np.arange(7) % 3)
    r, uc, vc = 4.0, 0.3, -3.1
    d = np.hypot(rows[:, 1] - uc, rows[:, 2] - vc) - r
    sq = float(d @ d)
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq) == -1
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq * (1 + 1e-9)) == 1
    assert K._circle_le(rows, 0, 7, r, uc, vc, sq * (1 - 1e-9)) == 0

    tp = TactilePerception(WTS)
    fr = S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))
    monkeypatch.setattr(T, "_KERNELS", False)
    ref = tp.process(fr)
    monkeypatch.setattr(T, "_KERNELS", K)
    calls = []
    real = K.frame_features_counts

    def flagged(*args):
        out, rc = real(*args)
        out[K.F_STATUS] = K.FALLBACK
        return out, rc

    monkeypatch.setattr(K, "frame_features_counts", flagged)
    real_py = TactilePerception._features_py
    monkeypatch.setattr(TactilePerception, "_features_py", lambda self, *a: calls.append(1) or real_py(self, *a))
    got = tp.process(fr)
    assert calls and got.contact_type is ContactType.CORNER
    _assert_same_results(ref, got, "fallback")


def test_changed_parameters_reach_the_kernels():
    """A new parameter object handed to a perception takes effect (the kernels' packed
    parameters are rebuilt), as on a perception constructed with it; the old habit of setting
    an attribute is an error, not a silent no-op."""
    fr = S.frame(WTS, S.half_plane(0.3, (0.002, 0.0)))
    tp = TactilePerception(WTS)
    assert tp.params == WTS.perception
    assert tp.process(fr).contact_type is ContactType.EDGE
    tp.params = tp.params.replace(surface_fraction=0.3, min_edge_taxels=4)
    fresh = TactilePerception(WTS, TactilePerceptionParams(surface_fraction=0.3, min_edge_taxels=4))
    _assert_same_results(fresh.process(fr), tp.process(fr), "changed")
    assert tp.process(fr).contact_type is ContactType.SURFACE
    with pytest.raises(AttributeError):
        tp.surface_fraction = 0.5
    with pytest.raises(ValidationError):
        tp.params.surface_fraction = 0.5  # frozen
    with pytest.raises(ValidationError):
        tp.params.replace(min_edge_taxels=1)  # validated like a file
    with pytest.raises(SensorError):
        tp.params = {"surface_fraction": 0.3}


def test_perception_parameters_come_from_the_sensor_file(tmp_path):
    """A sensor file's ``tactile.perception`` section is the default perception's parameters;
    unknown keys are errors naming the key."""
    from explore.errors import ConfigError
    from sim.sensor_files import load_sensor_file

    f = tmp_path / "s.yaml"
    f.write_text("kind: sensor\ntactile:\n  name: t\n  perception:\n    surface_fraction: 0.3\n"
                 "    border_taxels: 1\n")
    spec = load_sensor_file(f).tactile
    tp = TactilePerception(spec)
    assert tp.params.surface_fraction == 0.3 and tp.geometry.border_taxels == 1
    fr = S.frame(spec, S.half_plane(0.3, (0.002, 0.0)))
    assert tp.process(fr).contact_type is ContactType.SURFACE
    f.write_text("kind: sensor\ntactile:\n  perception:\n    surface_fractoin: 0.3\n")
    with pytest.raises(ConfigError, match="surface_fractoin"):
        load_sensor_file(f)


def test_result_arrays_are_independent():
    """Array fields built from one kernel buffer are separate slices: writing into one leaves
    the others (and the edges) unchanged."""
    f = extract_features(S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2)))
    assert f.contact_type is ContactType.CORNER
    e0 = f.boundary_edges[0]
    before = {k: np.array(getattr(f, k)) for k in ("contact_position_m", "coc_m", "zmp", "eigenvalues",
                                                   "edge_point_m", "edge_direction", "corner_m")}
    pt, sn = e0.point_m.copy(), e0.surface_normal.copy()
    f.cop_m[:] = 99.0
    f.edge_surface_normal[:] = 99.0
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(f, k), v)
    np.testing.assert_array_equal(e0.point_m, pt)
    np.testing.assert_array_equal(e0.surface_normal, sn)
    assert f.boundary_edges is f.boundary_edges  # built once


def test_overshoot_table_matches_the_formula():
    """An integer frame's edge overshoot is looked up per table pressure: the same value as
    :meth:`TactilePerception.edge_overshoot_m`."""
    K = _kernels_or_skip()
    for spec in (WTS, SENSOFLEX):
        tp = TactilePerception(spec)
        prm = tp._kernel_params()
        tabs = tp.geometry.kernel_tables()
        for p in np.unique(tp.geometry.lut[:, 0]).tolist()[::37]:
            assert K._overshoot_of(p, tabs, prm) == tp.edge_overshoot_m(p)
        assert math.isnan(K._overshoot_of(12_345.678, tabs, prm))  # not a table pressure


def test_read_only_and_strided_inputs_take_the_same_kernel():
    """Read-only or non-contiguous counts and masks give the same results (and are copied, so
    the kernels keep one compiled specialisation)."""
    tp = TactilePerception(WTS)
    fr = S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))
    ro = fr.counts.copy()
    ro.flags.writeable = False
    strided = np.zeros((6, 28), dtype=np.int64)
    strided[:, ::2] = fr.counts
    ref = tp.process(fr)
    for c in (ro, strided[:, ::2]):
        _assert_same_results(ref, tp.process(TactileFrame(c, 0.0, WTS)), "input")
    mask = fr.counts > 100
    mask.flags.writeable = False
    assert _bitwise_diff(tp.boundary_edges(fr.counts > 100), tp.boundary_edges(mask)) is None
    K = pytest.importorskip("explore.haptic._tactile_kernels")
    for kernel in (K.frame_features_counts, K.frame_features, K.mask_edges):
        assert len(kernel.signatures) <= 1  # at most one specialisation each (none if unused)
