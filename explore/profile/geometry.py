"""The 2-D profile: :class:`Profile`, a closed, simple, counter-clockwise outline of
:class:`~explore.profile.pieces.Segment` and :class:`~explore.profile.pieces.Arc` pieces
(queries, sampling, signed distance, convex decomposition). The conventions are in
:mod:`explore.profile`. This module imports no simulator.
"""
from __future__ import annotations

import math
from functools import cached_property
from typing import Any, Iterable, Sequence, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from explore.profile.pieces import (
    CORNER_TOL_RAD,
    DEFAULT_CHORD_TOL_M,
    GAP_TOL_M,
    MIN_LENGTH_M,
    TWO_PI,
    Arc,
    Corner,
    FloatArray,
    OutlineSample,
    Piece,
    ProfileError,
    Segment,
    Surface,
    _fmt,
    _polar,
    _pt,
    wrap_angle,
)

__all__ = ["Profile"]

# --------------------------------------------------------------------------------------
# the profile
# --------------------------------------------------------------------------------------


def _segments_intersect(P: FloatArray, Q: FloatArray, eps: float) -> tuple[FloatArray, FloatArray]:
    """Pairwise test of edges P[i] = (a, b) against Q[j]; returns (hit matrix, point matrix)."""
    a, b = P[:, None, 0, :], P[:, None, 1, :]
    c, d = Q[None, :, 0, :], Q[None, :, 1, :]
    r, s = b - a, d - c
    qp = c - a
    denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    cr = qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]
    cs = qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]
    lr = np.linalg.norm(r, axis=-1)
    ls = np.linalg.norm(s, axis=-1)
    parallel = np.abs(denom) <= 1e-12 * lr * ls + 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(parallel, 0.0, cs / np.where(parallel, 1.0, denom))
        u = np.where(parallel, 0.0, cr / np.where(parallel, 1.0, denom))
    tt, uu = eps / np.maximum(lr, 1e-300), eps / np.maximum(ls, 1e-300)
    proper = (~parallel) & (t >= -tt) & (t <= 1 + tt) & (u >= -uu) & (u <= 1 + uu)
    # collinear overlap
    dist_line = np.abs(cr) / np.maximum(lr, 1e-300)
    rr = np.maximum((r * r).sum(-1), 1e-300)
    t0 = (qp * r).sum(-1) / rr
    t1 = ((d - a) * r).sum(-1) / rr
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    overlap = parallel & (dist_line <= eps) & (hi >= -tt) & (lo <= 1 + tt)
    hit = proper | overlap
    pt = a + np.where(parallel, np.clip(lo, 0, 1), t)[..., None] * r
    return hit, pt


class Profile:
    """A closed, simple, counter-clockwise outline of :class:`Segment` and :class:`Arc`
    pieces, optionally with an extrusion ``height`` and a ``home`` pose ``(x, y, phi)``.

    Construction checks that consecutive pieces join, that the outline closes and does not
    cross itself, reverses a clockwise outline (``normalise=True``) and merges consecutive
    collinear lines and co-circular arcs (``merge=True``) so that each side is one piece.
    Raises :class:`ProfileError`.
    """

    def __init__(self, pieces: Iterable[Piece], height: float | None = None,
                 home: Sequence[float] = (0.0, 0.0, 0.0), *, name: str = "",
                 normalise: bool = True, merge: bool = True) -> None:
        ps = list(pieces)
        if not ps:
            raise ProfileError("a profile needs at least one piece")
        for i, pc in enumerate(ps):
            if not isinstance(pc, (Segment, Arc)):
                raise ProfileError(f"piece {i} is a {type(pc).__name__}, not a Segment or Arc")
            if pc.length < MIN_LENGTH_M:
                raise ProfileError(f"piece {i} ({pc.kind} from {_fmt(pc.start)}) has zero length")
        for i, pc in enumerate(ps):
            nxt = ps[(i + 1) % len(ps)]
            gap = float(np.linalg.norm(pc.end - nxt.start))
            if gap > GAP_TOL_M:
                if i == len(ps) - 1:
                    raise ProfileError(
                        f"the outline is not closed: the last piece ends at {_fmt(pc.end)}, "
                        f"{gap * 1e3:.4g} mm from the start {_fmt(nxt.start)}"
                    )
                raise ProfileError(
                    f"piece {i} ends at {_fmt(pc.end)} but piece {i + 1} starts at "
                    f"{_fmt(nxt.start)} ({gap * 1e3:.4g} mm apart)"
                )
        if height is not None and not (math.isfinite(height) and height > 0):
            raise ProfileError(f"extrusion height must be positive, got {height}")
        self.height = None if height is None else float(height)
        self.home = tuple(float(v) for v in home)
        if len(self.home) != 3:
            raise ProfileError(f"home must be (x, y, phi), got {home!r}")
        self.name = name
        self._pieces: tuple[Piece, ...] = tuple(ps)
        self._check_simple()
        if self._signed_area() < 0:
            if not normalise:
                raise ProfileError("the outline runs clockwise; profiles must be counter-clockwise")
            self._pieces = tuple(pc.reversed() for pc in reversed(self._pieces))
        if merge:
            self._pieces = _merge(self._pieces)
        self._clear_cache()

    def _clear_cache(self) -> None:
        for k in ("_surfaces", "_chords", "_scale", "_diag"):
            self.__dict__.pop(k, None)

    # -- constructors --------------------------------------------------------------
    @classmethod
    def polygon(cls, vertices: ArrayLike, fillets: float | Sequence[float] = 0.0,
                height: float | None = None, **kw: Any) -> "Profile":
        """A polygon, with an optional fillet radius at each vertex (scalar: all)."""
        v = np.asarray(vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise ProfileError(f"a polygon needs at least 3 vertices (x, y), got shape {v.shape}")
        n = len(v)
        f = np.broadcast_to(np.asarray(fillets, dtype=float), (n,)) if np.ndim(fillets) == 0 else np.asarray(fillets, dtype=float)
        if f.shape != (n,):
            raise ProfileError(f"{len(f)} fillet radii for {n} vertices")
        if np.any(f < 0):
            raise ProfileError("fillet radii must be ≥ 0")
        # tangent distance from each vertex
        cut = np.zeros(n)
        turns = np.zeros(n)
        for i in range(n):
            din = v[i] - v[i - 1]
            dout = v[(i + 1) % n] - v[i]
            if np.linalg.norm(din) < MIN_LENGTH_M or np.linalg.norm(dout) < MIN_LENGTH_M:
                raise ProfileError(f"vertex {i} {_fmt(v[i])} repeats its neighbour")
            turns[i] = wrap_angle(math.atan2(dout[1], dout[0]) - math.atan2(din[1], din[0]))
            if abs(abs(turns[i]) - math.pi) < 1e-9:
                raise ProfileError(f"the outline folds back on itself at vertex {i} {_fmt(v[i])}")
            cut[i] = f[i] * math.tan(abs(turns[i]) / 2)
        pieces: list[Piece] = []
        for i in range(n):
            j = (i + 1) % n
            d = v[j] - v[i]
            L = float(np.linalg.norm(d))
            u = d / L
            if cut[i] + cut[j] > L * (1 + 1e-9):
                raise ProfileError(
                    f"fillets at vertices {i} and {j} need {(cut[i] + cut[j]) * 1e3:.4g} mm of the "
                    f"{L * 1e3:.4g} mm side between them"
                )
            a = v[i] + u * cut[i]
            b = v[j] - u * cut[j]
            if np.linalg.norm(b - a) > MIN_LENGTH_M:
                pieces.append(Segment(a, b))
            if cut[j] > 0 and abs(turns[j]) > 1e-12:
                nxt = v[(j + 1) % n] - v[j]
                p2 = v[j] + nxt / np.linalg.norm(nxt) * cut[j]
                pieces.append(Arc.from_sweep(b, p2, turns[j]))
        # rotate so the outline starts at vertex 0's outgoing side
        return cls(pieces, height=height, **kw)

    @classmethod
    def rectangle(cls, width: float, depth: float, centre: ArrayLike = (0.0, 0.0),
                  height: float | None = None, **kw: Any) -> "Profile":
        cx, cy = _pt(centre)
        w, d = width / 2, depth / 2
        return cls.polygon([[cx - w, cy - d], [cx + w, cy - d], [cx + w, cy + d], [cx - w, cy + d]],
                           height=height, **kw)

    @classmethod
    def circle(cls, radius: float, centre: ArrayLike = (0.0, 0.0), height: float | None = None,
               **kw: object) -> "Profile":
        return cls([Arc.circle(centre, radius, -math.pi / 2)], height=height, **kw)  # type: ignore[arg-type]

    # -- basic properties ----------------------------------------------------------
    @property
    def pieces(self) -> tuple[Piece, ...]:
        return self._pieces

    def __len__(self) -> int:
        return len(self._pieces)

    def __repr__(self) -> str:
        kinds = "".join("L" if isinstance(p, Segment) else "A" for p in self._pieces)
        h = f", height={self.height:g}" if self.height is not None else ""
        nm = f"{self.name!r}, " if self.name else ""
        return f"Profile({nm}{kinds}, area={self.area:.6g}{h})"

    @property
    def perimeter(self) -> float:
        return float(sum(p.length for p in self._pieces))

    def _signed_area(self) -> float:
        return 0.5 * sum(p._green()[0] for p in self._pieces)

    @property
    def area(self) -> float:
        return abs(self._signed_area())

    @property
    def centroid(self) -> FloatArray:
        a2 = mx = my = 0.0
        for p in self._pieces:
            g = p._green()
            a2, mx, my = a2 + g[0], mx + g[1], my + g[2]
        A = 0.5 * a2
        return np.array([mx / A, my / A])

    def bbox(self) -> tuple[FloatArray, FloatArray]:
        """Exact axis-aligned bounds ``(min_xy, max_xy)``."""
        bs = [p.bbox() for p in self._pieces]
        return np.min([b[0] for b in bs], axis=0), np.max([b[1] for b in bs], axis=0)

    @cached_property
    def _diag(self) -> float:
        lo, hi = self.bbox()
        return float(np.linalg.norm(hi - lo))

    # -- transforms ----------------------------------------------------------------
    def transformed(self, x: float, y: float, phi: float) -> "Profile":
        """This profile moved by the planar pose (x, y, phi); ``home`` is kept."""
        return Profile([p.transformed(x, y, phi) for p in self._pieces], self.height, self.home,
                       name=self.name, merge=False)

    def at_home(self) -> "Profile":
        """The profile in table coordinates at its home placement (home becomes zero)."""
        q = self.transformed(*self.home)
        q.home = (0.0, 0.0, 0.0)
        return q

    def with_height(self, height: float | None) -> "Profile":
        return Profile(self._pieces, height, self.home, name=self.name, merge=False)

    # -- sampling ------------------------------------------------------------------
    def sample(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> OutlineSample:
        pts, nrm, idx, ss = [], [], [], []
        s0 = 0.0
        for i, pc in enumerate(self._pieces):
            t = pc.sample_t(chord_tol)
            pts.append(pc.point_at(t))
            h = pc.heading_at(t)
            nrm.append(np.stack([np.sin(h), -np.cos(h)], axis=-1))
            idx.append(np.full(len(t), i))
            ss.append(s0 + t * pc.length)
            s0 += pc.length
        return OutlineSample(np.concatenate(pts), np.concatenate(nrm), np.concatenate(idx), np.concatenate(ss))

    def outline(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> FloatArray:
        """Polyline (N, 2) of the outline, counter-clockwise, first point not repeated."""
        return self.sample(chord_tol).points

    def point_at(self, s: ArrayLike) -> FloatArray:
        """Point(s) at arc length ``s`` from the start (wraps around the perimeter)."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        out = np.empty(s.shape + (2,))
        cum = np.cumsum([0.0] + [p.length for p in self._pieces])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(self._pieces) - 1)
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                out[m] = pc.point_at((s[m] - cum[i]) / pc.length)
        return out

    def normal_at(self, s: ArrayLike) -> FloatArray:
        """Outward unit normal(s) at arc length ``s``."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        cum = np.cumsum([0.0] + [p.length for p in self._pieces])
        k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(self._pieces) - 1)
        h = np.empty(s.shape)
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                h[m] = pc.heading_at((s[m] - cum[i]) / pc.length)
        return np.stack([np.sin(h), -np.cos(h)], axis=-1)

    # -- point queries (vectorised) ------------------------------------------------
    def closest(self, points: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """For points (N, 2): (unsigned distance, closest outline point (N, 2), outward
        normal there (N, 2), piece index). At a vertex the normal is the corner bisector."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        best = np.full(len(P), np.inf)
        q = np.zeros((len(P), 2))
        tt = np.zeros(len(P))
        k = np.zeros(len(P), dtype=np.int64)
        for i, pc in enumerate(self._pieces):
            d, qi, ti = pc.closest(P)
            m = d < best
            best[m], q[m], tt[m], k[m] = d[m], qi[m], ti[m], i
        h = np.empty(len(P))
        for i, pc in enumerate(self._pieces):
            m = k == i
            if np.any(m):
                h[m] = pc.heading_at(tt[m])
        n = np.stack([np.sin(h), -np.cos(h)], axis=-1)
        # at a vertex: bisect the two sides' normals
        n_sides = len(self._pieces)
        at_end = tt >= 1.0
        at_start = tt <= 0.0
        for i, pc in enumerate(self._pieces):
            prv = self._pieces[i - 1]
            nxt = self._pieces[(i + 1) % n_sides]
            for m, ha, hb in (((k == i) & at_start, prv.heading_out, pc.heading_in),
                              ((k == i) & at_end, pc.heading_out, nxt.heading_in)):
                if np.any(m):
                    v = np.array([math.sin(ha) + math.sin(hb), -math.cos(ha) - math.cos(hb)])
                    nv = np.linalg.norm(v)
                    if nv > 1e-12:
                        n[m] = v / nv
        return best, q, n, k

    def distance(self, points: ArrayLike) -> FloatArray:
        """Unsigned distance from point(s) to the outline."""
        return self.closest(points)[0]

    @cached_property
    def _chords(self) -> tuple[FloatArray, list[tuple[FloatArray, float, FloatArray, FloatArray, float]]]:
        """Coarse chord polygon (arcs cut at ≤ 90°) and its circular segments."""
        verts: list[FloatArray] = []
        segs: list[tuple[FloatArray, float, FloatArray, FloatArray, float]] = []
        for pc in self._pieces:
            if isinstance(pc, Segment):
                verts.append(pc.start)
                continue
            n = pc.n_chords(math.inf)
            t = np.arange(n + 1) / n
            p = pc.point_at(t)
            verts.extend(p[:-1])
            for j in range(n):
                segs.append((pc.centre, pc.radius, p[j], p[j + 1], 1.0 if pc.sweep > 0 else -1.0))
        return np.array(verts), segs

    def winding(self, points: ArrayLike) -> FloatArray:
        """Winding number of the outline about point(s): 1 inside, 0 outside (exact)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        V, segs = self._chords
        a = V[None, :, :]
        b = np.roll(V, -1, axis=0)[None, :, :]
        x, y = P[:, None, 0], P[:, None, 1]
        is_left = (b[..., 0] - a[..., 0]) * (y - a[..., 1]) - (x - a[..., 0]) * (b[..., 1] - a[..., 1])
        up = (a[..., 1] <= y) & (b[..., 1] > y) & (is_left > 0)
        down = (a[..., 1] > y) & (b[..., 1] <= y) & (is_left < 0)
        w = up.sum(axis=1).astype(float) - down.sum(axis=1)
        for c, r, A, B, sgn in segs:
            inside_circle = np.linalg.norm(P - c, axis=1) < r
            ab = B - A
            side_p = ab[0] * (P[:, 1] - A[1]) - ab[1] * (P[:, 0] - A[0])
            side_c = ab[0] * (c[1] - A[1]) - ab[1] * (c[0] - A[0])
            w += sgn * (inside_circle & (side_p * side_c < 0))
        return w

    def ray_cast(self, origins: ArrayLike, directions: ArrayLike) -> tuple[FloatArray, NDArray[np.int64]]:
        """Exact first crossings of rays with the outline.

        ``origins`` and ``directions`` are (N, 2) (directions need not be unit). Returns the
        distance along each unit direction to the first hit at ``t > 1e-12`` (``inf`` if
        the ray misses) and the piece hit (−1 if none).
        """
        O = np.atleast_2d(np.asarray(origins, dtype=float))
        D = np.atleast_2d(np.asarray(directions, dtype=float))
        O, D = np.broadcast_arrays(O, D)
        D = D / np.linalg.norm(D, axis=1, keepdims=True)
        best = np.full(len(O), np.inf)
        k = np.full(len(O), -1, dtype=np.int64)
        eps = 1e-12
        for i, pc in enumerate(self._pieces):
            if isinstance(pc, Segment):
                a, ab = pc.start, pc.end - pc.start
                den = D[:, 0] * ab[1] - D[:, 1] * ab[0]
                ao = a - O
                with np.errstate(divide="ignore", invalid="ignore"):
                    t = (ao[:, 0] * ab[1] - ao[:, 1] * ab[0]) / den
                    u = (ao[:, 0] * D[:, 1] - ao[:, 1] * D[:, 0]) / den
                ok = (np.abs(den) > 1e-15) & (t > eps) & (u >= -1e-12) & (u <= 1 + 1e-12)
                cands = [np.where(ok, t, np.inf)]
            else:
                oc = O - pc.centre
                b = (oc * D).sum(1)
                cc = (oc * oc).sum(1) - pc.radius ** 2
                disc = b * b - cc
                sq = np.sqrt(np.maximum(disc, 0.0))
                cands = []
                for t in (-b - sq, -b + sq):
                    pts = O + t[:, None] * D
                    d = pts - pc.centre
                    inside, _ = pc._in_range(np.arctan2(d[:, 1], d[:, 0]))
                    cands.append(np.where((disc >= 0) & (t > eps) & inside, t, np.inf))
            for t in cands:
                m = t < best
                best[m], k[m] = t[m], i
        return best, k

    def contains(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True for points strictly inside (points on the outline may go either way)."""
        return self.winding(points) > 0.5

    def signed_distance(self, points: ArrayLike) -> FloatArray:
        """Distance to the outline, negative inside, positive outside (exact, vectorised)."""
        P = np.atleast_2d(np.asarray(points, dtype=float))
        d = self.distance(P)
        return np.where(self.contains(P), -d, d)

    # -- sides and corners ---------------------------------------------------------
    @cached_property
    def _surfaces(self) -> list[Surface]:
        out = []
        n = len(self._pieces)
        for i, pc in enumerate(self._pieces):
            prv, nxt = self._pieces[i - 1], self._pieces[(i + 1) % n]
            if n == 1:  # a full circle
                cin = cout = 0.0
            else:
                cin = float(wrap_angle(pc.heading_in - prv.heading_out))
                cout = float(wrap_angle(nxt.heading_in - pc.heading_out))
            a, b = pc.start, pc.end
            if isinstance(pc, Arc):
                orient = float(wrap_angle(pc.heading_in + pc.sweep / 2))
            else:
                orient = pc.heading
            out.append(Surface(
                index=i, piece=pc, kind="planar" if isinstance(pc, Segment) else "curved",
                length=pc.length, curvature=pc.curvature, radius=pc.radius, sweep=pc.sweep,
                start=a, end=b, start_polar=_polar(a), end_polar=_polar(b),
                entrance_angle=float(pc.heading_in), exit_angle=float(pc.heading_out),
                orientation=orient, normal_angle=float(wrap_angle(orient - math.pi / 2)),
                corner_in=cin, corner_out=cout,
            ))
        return out

    def surfaces(self) -> list[Surface]:
        """One :class:`Surface` per side, counter-clockwise from the first piece."""
        return list(self._surfaces)

    def corners(self, min_turn: float = CORNER_TOL_RAD, convex_only: bool = False) -> list[Corner]:
        """Vertices where the tangent turns by more than ``min_turn`` rad; ``Corner.index``
        is the side that starts there."""
        out = []
        for s in self._surfaces:
            if abs(s.corner_in) > min_turn and (s.corner_in > 0 or not convex_only):
                prv = self._surfaces[s.index - 1]
                out.append(Corner(s.index, s.start, _polar(s.start), s.corner_in,
                                  prv.exit_angle, s.entrance_angle))
        return out

    def convex_corners(self, min_turn: float = CORNER_TOL_RAD) -> list[Corner]:
        return self.corners(min_turn, convex_only=True)

    # -- decomposition -------------------------------------------------------------
    def convex_decomposition(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> tuple[FloatArray, list[list[int]]]:
        """The sampled outline (collinear vertices dropped) and convex polygons cut from it,
        as lists of indices into it, counter-clockwise: ear-clipping triangulation, then
        Hertel–Mehlhorn merging of triangles."""
        P = _drop_collinear(self.outline(chord_tol))
        return P, _merge_convex(P, _ear_clip(P))

    def convex_pieces(self, chord_tol: float = DEFAULT_CHORD_TOL_M) -> list[FloatArray]:
        """The sampled outline cut into convex polygons (each (M, 2), counter-clockwise)."""
        P, polys = self.convex_decomposition(chord_tol)
        return [P[idx] for idx in polys]

    # -- checks --------------------------------------------------------------------
    def _check_simple(self) -> None:
        diag = float(np.linalg.norm(np.ptp(np.concatenate([p.point_at(np.linspace(0, 1, 5)) for p in self._pieces]), axis=0)))
        tol = max(diag * 2e-3, 1e-6)
        smp = self.sample(tol)
        P = smp.points
        n = len(P)
        if n < 3:
            if n == 1 and isinstance(self._pieces[0], Arc):
                return
            if n < 2:
                raise ProfileError("the outline encloses no area")
        E = np.stack([P, np.roll(P, -1, axis=0)], axis=1)
        # fold-backs between consecutive edges
        d1 = E[:, 1] - E[:, 0]
        d2 = np.roll(d1, -1, axis=0)
        cosang = (d1 * d2).sum(1) / (np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1))
        bad = np.nonzero(cosang < -1 + 1e-9)[0]
        if len(bad):
            j = (bad[0] + 1) % n
            raise ProfileError(f"the outline folds back on itself at {_fmt(P[j])} (piece {smp.piece[j]})")
        hit, pt = _segments_intersect(E, E, eps=1e-9 * max(diag, 1.0))
        i_idx, j_idx = np.triu_indices(n, k=2)
        keep = ~((i_idx == 0) & (j_idx == n - 1))
        i_idx, j_idx = i_idx[keep], j_idx[keep]
        sel = hit[i_idx, j_idx]
        if np.any(sel):
            k = int(np.argmax(sel))
            i, j = int(i_idx[k]), int(j_idx[k])
            pi, pj = int(smp.piece[i]), int(smp.piece[j])
            where = _fmt(pt[i, j])
            if pi == pj:
                raise ProfileError(f"the outline crosses itself near {where} (within piece {pi})")
            raise ProfileError(f"the outline crosses itself: pieces {min(pi, pj)} and {max(pi, pj)} meet near {where}")
        if abs(self._signed_area()) < 1e-12:
            raise ProfileError("the outline encloses no area")


def _merge(pieces: tuple[Piece, ...]) -> tuple[Piece, ...]:
    """Merge consecutive collinear segments and co-circular same-direction arcs."""

    def joinable(a: Piece, b: Piece) -> Piece | None:
        if isinstance(a, Segment) and isinstance(b, Segment):
            if abs(wrap_angle(b.heading - a.heading)) < 1e-9:
                # Segment's __post_init__ turns the arrays into its (x, y) tuples
                return Segment(cast("tuple[float, float]", a.start), cast("tuple[float, float]", b.end))
        if isinstance(a, Arc) and isinstance(b, Arc):
            if (a.sweep > 0) == (b.sweep > 0) and abs(a.radius - b.radius) <= 1e-9 * max(a.radius, 1e-3) \
                    and np.linalg.norm(a.centre - b.centre) <= 1e-9 * max(a.radius, 1e-3):
                s = a.sweep + b.sweep
                if abs(s) <= TWO_PI + 1e-9:
                    return Arc(a.centre_xy, a.radius, a.start_angle, s)
        return None

    ps = list(pieces)
    changed = True
    while changed and len(ps) > 1:
        changed = False
        for i in range(len(ps)):
            j = (i + 1) % len(ps)
            m = joinable(ps[i], ps[j])
            if m is not None:
                if j == 0:
                    ps = [m] + ps[1:-1]
                else:
                    ps[i:j + 1] = [m]
                changed = True
                break
    return tuple(ps)


def _cross(o: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _drop_collinear(P: FloatArray, eps: float = 1e-12) -> FloatArray:
    keep = np.abs(_cross(np.roll(P, 1, axis=0), P, np.roll(P, -1, axis=0))) > eps
    return P[keep] if keep.sum() >= 3 else P


def _ear_clip(P: FloatArray) -> list[tuple[int, int, int]]:
    """Triangulate a simple counter-clockwise polygon by ear clipping (O(n²))."""
    idx = list(range(len(P)))
    tris: list[tuple[int, int, int]] = []
    scale = float(np.ptp(P, axis=0).max()) or 1.0
    eps = 1e-12 * scale * scale
    guard = 0
    while len(idx) > 3:
        n = len(idx)
        found = False
        Q = P[idx]
        prev, nxt = np.roll(Q, 1, axis=0), np.roll(Q, -1, axis=0)
        convex = _cross(prev, Q, nxt) > eps
        reflex_ids = np.nonzero(~convex)[0]
        for k in range(n):
            if not convex[k]:
                continue
            a, b, c = prev[k], Q[k], nxt[k]
            others = reflex_ids[(reflex_ids != (k - 1) % n) & (reflex_ids != k) & (reflex_ids != (k + 1) % n)]
            if len(others):
                R = Q[others]
                inside = (_cross(a, b, R) >= -eps) & (_cross(b, c, R) >= -eps) & (_cross(c, a, R) >= -eps)
                # points coinciding with the triangle's corners do not block it
                same = (np.linalg.norm(R - a, axis=1) < 1e-12) | (np.linalg.norm(R - c, axis=1) < 1e-12)
                if np.any(inside & ~same):
                    continue
            tris.append((idx[(k - 1) % n], idx[k], idx[(k + 1) % n]))
            del idx[k]
            found = True
            break
        if not found:  # numerically degenerate: clip the most convex vertex
            k = int(np.argmax(_cross(prev, Q, nxt)))
            tris.append((idx[(k - 1) % n], idx[k], idx[(k + 1) % n]))
            del idx[k]
        guard += 1
        if guard > 10 * len(P):
            raise ProfileError("triangulation failed")
    tris.append((idx[0], idx[1], idx[2]))
    return tris


def _is_convex(P: FloatArray, poly: list[int]) -> bool:
    Q = P[poly]
    c = _cross(np.roll(Q, 1, axis=0), Q, np.roll(Q, -1, axis=0))
    scale = float(np.ptp(P, axis=0).max()) or 1.0
    return bool(np.all(c >= -1e-12 * scale * scale))


def _merge_convex(P: FloatArray, tris: list[tuple[int, int, int]]) -> list[list[int]]:
    """Hertel–Mehlhorn: drop diagonals whose removal keeps both sides convex."""
    polys: list[list[int]] = [list(t) for t in tris]
    changed = True
    while changed:
        changed = False
        edge_owner: dict[tuple[int, int], int] = {}
        for pi, poly in enumerate(polys):
            for k in range(len(poly)):
                edge_owner[(poly[k], poly[(k + 1) % len(poly)])] = pi
        for (u, v), pi in edge_owner.items():
            pj = edge_owner.get((v, u))
            if pj is None or pj == pi:
                continue
            A, B = polys[pi], polys[pj]
            # A contains u→v, B contains v→u; splice B into A
            ia = A.index(u)
            A_rot = A[ia + 1:] + A[:ia + 1]  # starts at v, ends at u
            ib = B.index(v)
            B_rot = B[ib + 1:] + B[:ib + 1]  # starts at u, ends at v
            merged = A_rot + B_rot[1:-1]
            if _is_convex(P, merged):
                polys[pi] = merged
                del polys[pj]
                changed = True
                break
    return polys
