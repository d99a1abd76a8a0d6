"""Tactile perception's boundary-edge internals (explore.haptic.tactile): the look-up tables,
the split search and the circle test against the model written out taxel by taxel.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.haptic.tactile import (
    ContactType,
    TactilePerception,
    TactilePerceptionParams,
)

from . import synth as S
from ._tactile_helpers import A16, WTS

# --- boundary-edge internals (look-up tables, split search, circle test) ---------------------


def _reference_boundary_groups(mask: np.ndarray, gap_rad: float):
    """The documented boundary-edge model written out taxel by taxel (no tables): boundary
    taxels are contact taxels with a free 4-neighbour inside the image; the outward normal is
    the Sobel-weighted sum of the free 8-neighbour offsets (beyond the image: the taxel
    itself, never free); sorted by normal angle (then flat index), a gap above ``gap_rad``
    starts a new group, the sequence starting after the largest gap. (groups of flat taxel
    indices, summed normals per group, closed)."""
    R, C = mask.shape
    offsets = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))  # (dj, di)
    taxels = []
    for i in range(R):
        for j in range(C):
            if not mask[i, j]:
                continue
            free = [not mask[min(max(i + di, 0), R - 1), min(max(j + dj, 0), C - 1)] for dj, di in offsets]
            if not any(free[:4]):
                continue
            nu = sum((2.0 if k < 4 else 1.0) * dj for k, ((dj, di), f) in enumerate(zip(offsets, free, strict=False)) if f)
            nv = sum((2.0 if k < 4 else 1.0) * di for k, ((dj, di), f) in enumerate(zip(offsets, free, strict=False)) if f)
            if abs(nu) + abs(nv) > 0.5:
                taxels.append([0.0, i * C + j, nu, nv])
    if not taxels:
        return [], [], False
    # numpy's arctan2, as the code: math.atan2 differs in the last bit for some normals, which
    # would reorder equal angles and move ties for the largest gap
    for t, a in zip(taxels, np.arctan2([t[3] for t in taxels], [t[2] for t in taxels]).tolist(), strict=False):
        t[0] = a
    taxels.sort(key=lambda t: (t[0], t[1]))
    k = len(taxels)
    gaps = [taxels[t + 1][0] - taxels[t][0] for t in range(k - 1)] + [taxels[0][0] + 2 * math.pi - taxels[-1][0]]
    big = gaps.index(max(gaps))
    closed = gaps[big] <= gap_rad
    start = (big + 1) % k
    taxels, gaps = taxels[start:] + taxels[:start], gaps[start:] + gaps[:start]
    groups, normals = [[taxels[0][1]]], [[taxels[0][2], taxels[0][3]]]
    for t in range(1, k):
        if gaps[t - 1] > gap_rad:
            groups.append([])
            normals.append([0.0, 0.0])
        groups[-1].append(taxels[t][1])
        normals[-1][0] += taxels[t][2]
        normals[-1][1] += taxels[t][3]
    return groups, normals, closed


@pytest.mark.parametrize("spec", [WTS, A16], ids=["6x14", "16x16"])
def test_boundary_taxels_normals_and_groups_match_the_model_taxel_by_taxel(spec):
    """The per-neighbourhood tables reproduce the boundary model exactly: same taxels in the
    same order per edge, same side of the surface, lines through the taxels (PCA); with an
    infinite straightness tolerance no edge is split, so the groups are the model's."""
    tp = TactilePerception(spec, TactilePerceptionParams(straight_tol_taxels=1e9))
    rng = np.random.default_rng(11)
    shapes = [S.half_plane(rng.uniform(-math.pi, math.pi), (rng.uniform(-3e-3, 3e-3), 0.0)) for _ in range(8)]
    shapes += [S.quadrant((rng.uniform(-3e-3, 3e-3), 0.0), a, a + math.pi / 2) for a in rng.uniform(-3, 3, 8)]
    shapes += [S.disc((rng.uniform(-5e-3, 5e-3), rng.uniform(-3e-3, 3e-3)), rng.uniform(2e-3, 9e-3)) for _ in range(8)]
    masks = [S.render_pressure(spec, f) > 1_000.0 for f in shapes]
    masks += [rng.uniform(size=(spec.rows, spec.cols)) < q for q in (0.3, 0.6, 0.9) for _ in range(4)]
    checked = 0
    for mask in masks:
        groups, normals, closed = _reference_boundary_groups(mask, tp.edges.normal_gap_rad)
        edges = tp.boundary_edges(mask)
        kept = [(gr, nr) for gr, nr in zip(groups, normals, strict=False) if len(gr) >= tp.params.min_edge_taxels]
        if len(groups) == 0 or sum(len(gr) for gr in groups) < tp.params.min_edge_taxels:
            assert edges == []
            continue
        assert len(edges) == len(kept)
        for e, (gr, (nu, nv)) in zip(edges, kept, strict=False):
            assert [r * spec.cols + c for r, c in e.taxels.tolist()] == gr
            assert e.closed == closed and e.n_taxels == len(gr)
            # the surface lies opposite the taxels' summed outward normal
            assert e.surface_normal @ np.array([nu, nv]) < 0.0 or nu * e.direction[1] - nv * e.direction[0] == 0.0
            xy = spec.taxel_centres_m().reshape(-1, 2)[gr]
            if len(gr) >= 2 and np.ptp(xy, axis=0).max() > 0:
                d = xy - xy.mean(axis=0)
                major = np.linalg.eigh(d.T @ d)[1][:, 1]
                assert abs(float(major @ e.direction)) == pytest.approx(1.0, abs=1e-9)
            checked += 1
    assert checked > 30


def test_split_search_scalar_and_vectorised_paths_agree_bit_for_bit():
    """The split search takes Python scalars for a few split points and numpy for more; the
    two are the same operations, so they must give the same split, residuals and cost to the
    bit, and both must match an eigenvalue reference."""
    from explore.haptic.tactile.edges import _best_split, _lmin_1

    tp = TactilePerception(A16)
    g = tp.geometry
    rng = np.random.default_rng(5)
    mn = tp.params.min_edge_taxels
    for _ in range(300):
        sz = int(rng.integers(2 * mn, 40))
        seg = rng.choice(g.n, sz, replace=False)
        Z = tp.edges._split_weights(sz) @ g.poly12[seg]
        nsp = sz - 2 * mn + 1
        j, la, lb, cost = _best_split(Z, nsp)
        rows = Z.tolist()
        l_rows = [_lmin_1(r) for r in rows]
        costs = [rows[i][0] * l_rows[i] + rows[nsp + i][0] * l_rows[nsp + i] for i in range(nsp)]
        assert j == costs.index(min(costs))
        assert (la, lb, cost) == (l_rows[j], l_rows[nsp + j], costs[j])
        # reference: the smaller eigenvalue of the covariance of the first t and the other taxels
        uv = g.uv[seg]
        for part, lam in ((uv[:j + mn], la), (uv[j + mn:], lb)):
            ref = np.linalg.eigvalsh(np.cov(part.T, bias=True))[0]
            assert lam == pytest.approx(max(ref, 0.0), abs=1e-9)


def test_circle_decision_shortcut_always_matches_the_vectorised_sum():
    """Short edges decide "within the circle tolerance" from a Python sum; bounds placed at,
    just below and just above numpy's own sum must get numpy's answer."""
    tp = TactilePerception(A16)
    g = tp.geometry
    rng = np.random.default_rng(8)
    for _ in range(300):
        k = int(rng.integers(3, 30))
        pix = rng.choice(g.n, k, replace=False)
        circle = (float(rng.uniform(0.5, 50.0)), float(rng.uniform(-20, 20)), float(rng.uniform(-20, 20)))
        uv = g.uv[pix]
        d = np.hypot.reduce(uv - circle[1:], axis=1) - circle[0]
        sq = float(d @ d)
        for mean_form in (False, True):
            exact = (sq / k) * k if mean_form else sq
            for bound in (exact, np.nextafter(exact, -np.inf), np.nextafter(exact, np.inf), 0.5 * exact, 2 * exact):
                assert tp.edges._circle_sq_le(pix, circle, float(bound), mean_form) == (exact <= bound)


def test_lazy_and_explicit_boundary_edges_agree():
    """Edges computed for the contact type, on first access of the property, and by the
    public method with the frame's plateau pressure are the same."""
    tp = TactilePerception(WTS)
    for fr in (S.frame(WTS, S.line(0.2)), S.frame(WTS, S.half_plane(0.3, (0.002, 0.0))),
               S.frame(WTS, S.quadrant((0.003, -0.001), 0.2, 0.2 + math.pi / 2))):
        f = tp.process(fr)
        lazy = [e.as_dict() for e in f.boundary_edges]
        explicit = [e.as_dict() for e in tp.boundary_edges(f.pressure_pa > 0.0, f.max_pressure_pa)]
        assert lazy == explicit and lazy


def test_bench_reports_the_worst_realistic_family():
    """``explore bench features`` reports, per sensor, the worst of the frame families with
    the boundary edges computed, and its speed over the sensor's frame rate."""
    from bench.features import FAMILIES, bench_features, blob_frames, corner_frames, half_plane_frames

    out = bench_features(frames=12, repeats=1)
    for tag in ("6x14", "16x16"):
        fam = {f: out[f"us_per_frame_{tag}_full_{f}"] for f in FAMILIES}
        assert out[f"us_per_frame_{tag}_worst"] == max(fam.values())
        assert out[f"worst_family_{tag}"] in FAMILIES
        assert fam[out[f"worst_family_{tag}"]] == out[f"us_per_frame_{tag}_worst"]
        rate = out["sensor_rate_hz"]
        # reported to 0.1 (on a loaded machine the worst case reads ~3, where 1 % is below that)
        assert out[f"speed_over_rate_{tag}_worst"] == pytest.approx(1e6 / out[f"us_per_frame_{tag}_worst"] / rate,
                                                                    rel=0.01, abs=0.051)
        for key in ("us_per_frame_{t}", "us_per_frame_{t}_boundary_frames", "us_per_frame_{t}_with_boundary_edges",
                    "speed_over_rate_{t}", "contact_types_{t}"):
            assert key.format(t=tag) in out  # the earlier keys stay
    # the families are what they say: surfaces with one edge, vertices, round imprints
    tp = TactilePerception(A16)
    kinds = {name: [tp.process(f).contact_type for f in make(A16, 20)]
             for name, make in (("half_plane", half_plane_frames), ("corner", corner_frames), ("blob", blob_frames))}
    assert kinds["half_plane"].count(ContactType.EDGE) >= 14
    assert kinds["corner"].count(ContactType.CORNER) >= 10
    assert kinds["blob"].count(ContactType.POINT) >= 10
