"""The haptic layer's fast paths against their reference paths, in the same process.

Same seed → same contact trace, bit for bit: ``fuse`` builds a contact's features only when
it returns a contact, reuses a frame's tactile dict across ticks and copies it flat instead
of through ``_json_safe``; the kinesthetic filter sorts instead of calling ``np.median``.
Each must give exactly what the plain path gives.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from explore.haptic import fusion
from explore.haptic.fusion import Contact, ContactKind, fuse
from explore.haptic.kinesthetic import KinestheticPerception, WrenchFilter, _cross3
from explore.haptic.tactile import TactilePerception
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from explore.types import PadGeometry, Pose, Wrench

from . import synth as S

G = np.array([0.0, 0.0, -9.81])
SPEC = TactileSensorSpec()
PAD = PadGeometry(size_m=(0.0536, 0.0264), surface_in_ft=Pose([0.0, 0.0, 0.005]), mass_kg=0.2)


def _reference_fused(features, tactile_key, **values):
    return Contact(**values, features=features)


def _cases(n: int, seed: int):
    """(tactile features, kinesthetic estimate, tool pose): TS, FTS, blind and faulty mixes."""
    rng = np.random.default_rng(seed)
    tp = TactilePerception(SPEC)
    lx, ly = SPEC.active_size_m
    for k in range(n):
        pt = (rng.uniform(-lx / 3, lx / 3), rng.uniform(-ly / 3, ly / 3))
        a = rng.uniform(-math.pi, math.pi)
        shape = (S.line(a, pt), S.half_plane(a, pt), S.disc(pt, rng.uniform(1e-3, 8e-3)), S.uniform(0.0))[k % 4]
        tac = tp.process(S.frame(SPEC, shape, rng=rng, noise_counts=2.0))
        tool = Pose(rng.normal(size=3), rng.normal(size=4))
        ft = tool @ PAD.surface_in_ft.inverse()
        f = (rng.normal(size=3) * [1.0, 1.0, 4.0] - [0.0, 0.0, 6.0]) * (k % 5 != 4)  # some free
        r = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.015, 0.015), 0.0])
        w = Wrench(f + PAD.mass_kg * ft.R.T @ G, np.cross(r, f) + rng.normal(scale=1e-3, size=3), k * 1e-3)
        kp = KinestheticPerception(PAD, ForceTorqueSensorSpec(), G)  # no filter history
        yield tac, kp.process(w, ft, tool), tool


def test_fuse_equals_the_plain_contact_constructor(monkeypatch: pytest.MonkeyPatch) -> None:
    cases = list(_cases(80, 0))
    # each case twice in a row, as ticks between two tactile frames: the second reuses the dict
    fast = [fuse(t, kin, tool) for t, kin, tool in cases for _ in range(2)]
    monkeypatch.setattr(Contact, "_fused", staticmethod(_reference_fused))
    monkeypatch.setattr(fusion, "_tactile_dict", lambda t: t.as_dict())
    ref = [fuse(t, kin, tool) for t, kin, tool in cases for _ in range(2)]
    kinds = {c.kind if c is not None else None for c in ref}
    assert kinds == {ContactKind.TS, ContactKind.FTS, None}  # every branch exercised
    for a, b in zip(fast, ref, strict=False):
        assert (a is None) == (b is None)
        if a is not None:
            assert a == b
            assert json.dumps(a.to_dict()) == json.dumps(b.to_dict())
    # the features belong to each contact: no list or dict shared between two of them
    first, second = fast[0], fast[1]  # one frame, two ticks
    assert first is not None and second is not None and first == second
    first.features["tactile"]["cop_m"][0] = 123.0
    first.features["tactile"]["sequence"] = -1
    assert second.features["tactile"]["cop_m"][0] != 123.0 and second.features["tactile"]["sequence"] != -1
    assert fuse(*cases[0]) == second  # nor with the cached dict


def test_kinesthetic_fast_paths_equal_numpy() -> None:
    rng = np.random.default_rng(4)
    for _ in range(500):
        a, b = rng.normal(size=3) * 10.0 ** rng.integers(-6, 3), rng.normal(size=3)
        assert np.array_equal(_cross3(a, b), np.cross(a, b))
    filt = WrenchFilter(7)
    buf: list[np.ndarray] = []
    for k in range(40):
        w = rng.normal(size=6)
        if k % 9 == 3:
            w[k % 6] = 1e3  # a spike
        buf.append(w)
        out = filt.push(Wrench(w[:3], w[3:], k * 1e-3, "ft"))
        ref = np.median(np.array(buf[-7:]), axis=0)  # even counts during the first 6 samples
        assert np.array_equal(out.as_array(), ref) and out.time_s == k * 1e-3
    with pytest.raises(Exception, match="non-finite"):
        filt.push(Wrench([np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]))


def test_ray_to_border_lands_where_np_clip_puts_it() -> None:
    from explore.haptic.kinesthetic import ray_to_border

    size = (0.0536, 0.0264)
    a, b = size[0] / 2, size[1] / 2
    for alpha in np.linspace(-math.pi, math.pi, 2001):
        point, _ = ray_to_border(float(alpha), size)
        c, s = math.cos(alpha), math.sin(alpha)
        t = min(a / abs(c) if abs(c) > 1e-15 else math.inf, b / abs(s) if abs(s) > 1e-15 else math.inf)
        ref = np.array([t * c, t * s])
        ref[0], ref[1] = float(np.clip(ref[0], -a, a)), float(np.clip(ref[1], -b, b))
        assert point.tobytes() == ref.tobytes(), alpha
