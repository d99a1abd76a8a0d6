"""Boundary edges of a contact region (seed 000, IV-A, Fig. 3/4, Table I), the Python
reference of the kernels' edge analysis: boundary taxels grouped by outward normal into
edges, each fitted with a line (and a circle, for Table III's curvature class); bent edges
split at a corner; the outline tests the contact classifier asks (round? a corner? an edge?).

:class:`EdgeFitter` holds one spec's geometry and one parameter set's thresholds; the
helpers below it work on power sums ``[n, Σu, Σv, Σuu, Σuv, Σvv, Σuuu, Σuuv, Σuvv, Σvvv, …]``
of taxel coordinates (taxel units, centred on the array).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from explore.haptic.tactile.features import BoundaryEdge, curvature_classes
from explore.haptic.tactile.geometry import SensorGeometry
from explore.specs import TactilePerceptionParams

__all__ = ["EdgeFitter", "edges_from_packed"]

TWO_PI = 2.0 * math.pi


class EdgeFitter:
    """Seed 000's boundary-edge analysis for one geometry and one parameter set.

    Holds the parameters it reads (``min_edge_taxels``, ``straight_tol_taxels``,
    ``normal_gap_deg`` as radians, ``corner_min_angle_deg`` as radians, ``arc_ratio``,
    ``round_tol_taxels``, ``point_max_radius_m``, ``min_edge_length_taxels``,
    ``curvature_unit_m``) and a per-size cache of split weights; a new parameter set gets a
    new fitter (:attr:`TactilePerception.params <explore.haptic.tactile.TactilePerception.params>`).
    """

    def __init__(self, geometry: SensorGeometry, params: TactilePerceptionParams) -> None:
        self.geometry = geometry
        self.min_edge_taxels = int(params.min_edge_taxels)
        self.straight_tol_taxels = float(params.straight_tol_taxels)
        self.normal_gap_rad = math.radians(params.normal_gap_deg)
        self.corner_min_angle_rad = math.radians(params.corner_min_angle_deg)
        self.arc_ratio = float(params.arc_ratio)
        self.round_tol_taxels = float(params.round_tol_taxels)
        self.point_max_radius_m = float(params.point_max_radius_m)
        self.min_edge_length_taxels = float(params.min_edge_length_taxels)
        self.curvature_unit_m = float(params.curvature_unit_m)
        self._split_w: dict[int, NDArray] = {}  # _split_weights, per edge size

    def _split_bent(self, idx_o: NDArray, rows: NDArray, starts: list[int], sizes: list[int],
                    Pl: list[list[float]], fits: list[tuple[float, ...]]
                    ) -> tuple[list[int], list[int], list[list[float]], list[tuple[float, ...]]] | None:
        """Split bent edges that are two straight edges meeting at a corner whose corner
        taxels bridged the normal-angle gap.

        An edge is bent when it has at least ``2 · min_edge_taxels`` taxels and is not
        straight. Along a convex outline the taxels' normal-angle order is the contour order,
        up to staircase noise; their order of projection on the edge's principal axis is too,
        for a bend below 90°. In either order (the first that works; ``idx_o`` and ``rows``,
        the taxels and their power-sum rows, are reordered in place) a corner is a split point
        of the sequence: the split minimising the summed squared line residuals (all split
        points at once) is taken when both parts are straight, at least
        ``corner_min_angle_deg`` apart, and a circle does not fit the taxels about as well: an
        arc's two halves are straight too at this resolution, so the split needs the circle's
        rms residual to exceed ``arc_ratio`` × the two lines' rms residual. One split per
        edge: an edge bent twice stays one (curved) edge.

        Returns the new (starts, sizes, power sums, line fits) of the edges, or ``None`` when
        no edge was split. The power sums are exact (taxel coordinates are multiples of ½,
        normals small integers), so the sums of all split parts at once, one product with a
        0/1 matrix (:meth:`_split_weights`), equal direct sums.

        Long because it is the reference ``_tactile_kernels._split_bent`` ports line by
        line, kept in one piece so the two read side by side.
        """
        g = self.geometry
        tol2 = self.straight_tol_taxels ** 2
        mn = self.min_edge_taxels
        cos_max = math.cos(self.corner_min_angle_rad)
        arc2 = self.arc_ratio ** 2
        out_st: list[int] = []
        out_sz: list[int] = []
        out_P: list[list[float]] = []
        out_f: list[tuple[float, ...]] = []
        split_any = False
        for s0, sz, P, f in zip(starts, sizes, Pl, fits, strict=True):
            if sz < 2 * mn or not f[8] > tol2:
                out_st.append(s0)
                out_sz.append(sz)
                out_P.append(P)
                out_f.append(f)
                continue
            seg0 = idx_o[s0:s0 + sz]
            found = None
            for attempt in range(2):
                if attempt == 0:
                    perm = None
                    R = rows[s0:s0 + sz]
                else:
                    d = g.uv.take(seg0, axis=0) - (P[1] / sz, P[2] / sz)  # about the mean
                    _, V = np.linalg.eigh(d.T @ d)
                    perm = np.argsort(d @ V[:, 1], kind="stable")
                    R = rows[s0:s0 + sz].take(perm, axis=0)
                Z = self._split_weights(sz) @ R  # power sums of the first t taxels, then the rest
                j, la, lb, cost = _best_split(Z, sz - 2 * mn + 1)
                if la <= tol2 and lb <= tol2:
                    PA, PB = Z[j].tolist(), Z[sz - 2 * mn + 1 + j].tolist()
                    if _directions_cos(PA, PB, cos_max) <= cos_max:
                        found = (j + mn, perm, cost, PA, PB)
                        break
            if found is not None:
                fit_c = _line_fit(P)
                circle = _kasa(P, fit_c[1], fit_c[2], fit_c[3], fit_c[4], fit_c[5])
                # no split when a circle fits about as well (an arc); never for r = inf
                if math.isfinite(circle[0]) and self._circle_sq_le(seg0, circle, arc2 * found[2], True):
                    found = None
            if found is None:
                out_st.append(s0)
                out_sz.append(sz)
                out_P.append(P)
                out_f.append(f)
                continue
            tj, perm, _, PA, PB = found
            if perm is not None:
                idx_o[s0:s0 + sz] = seg0.take(perm)
                rows[s0:s0 + sz] = rows[s0:s0 + sz].take(perm, axis=0)
            out_st.extend((s0, s0 + tj))  # both parts are straight
            out_sz.extend((tj, sz - tj))
            out_P.extend((PA, PB))
            out_f.extend((_line_fit(PA), _line_fit(PB)))
            split_any = True
        if not split_any:
            return None
        return out_st, out_sz, out_P, out_f

    def _split_weights(self, sz: int) -> NDArray:
        """(2m, sz) 0/1 matrix for an edge of ``sz`` taxels and its m = sz − 2·min_edge_taxels
        + 1 split points t: row i selects the first t = min_edge_taxels + i taxels, row m + i
        the rest (cached per size)."""
        W = self._split_w.get(sz)
        if W is None:
            mn = self.min_edge_taxels
            t = np.arange(mn, sz - mn + 1)[:, None]
            first = (np.arange(sz)[None, :] < t).astype(float)
            W = np.ascontiguousarray(np.vstack([first, 1.0 - first]))
            self._split_w[sz] = W
        return W

    def _circle_sq_le(self, pix: NDArray, circle: tuple[float, float, float], bound: float,
                      mean_form: bool = False) -> bool:
        """Σ (|taxel − centre| − r)² over the taxels ``pix`` of the circle (r, centre u, v)
        (finite r) is at most ``bound``; with ``mean_form`` the sum is read as (Σ/k)·k.

        Up to 24 taxels the sum is taken in Python scalars (numpy's per-call overhead
        dominates there); within a bound of that sum's possible difference from numpy's
        (hypot and summation order: a few ulp of the coordinates per taxel) the decision is
        left to the vectorised sum, so the answer is always numpy's."""
        r, uc, vc = circle
        k = pix.size
        if k <= 24:
            g = self.geometry
            ul, vl = g.u_list, g.v_list
            acc = 0.0
            for i in pix.tolist():
                d = math.hypot(ul[i] - uc, vl[i] - vc) - r
                acc += d * d
            delta = 1e-15 * (r + abs(uc) + abs(vc) + g.n)  # per-taxel error of d, generous
            margin = 2.0 * delta * math.sqrt(k * acc) + k * delta * delta + 1e-9 * max(acc, abs(bound))
            if abs(acc - bound) > margin:
                return acc <= bound
        d = np.hypot.reduce(self.geometry.uv.take(pix, axis=0) - (uc, vc), axis=1) - r
        sq = float(d @ d)
        return (sq / k) * k <= bound if mean_form else sq <= bound

    def _on_circle(self, pix: NDArray, s: list[float] | None = None) -> bool:
        """The taxels lie on a circle no larger than ``2 · point_max_radius_m`` (rms within
        ``round_tol_taxels``); ``s`` their power sums if known."""
        g = self.geometry
        if s is None:
            s = g.poly.take(pix, axis=0).sum(axis=0).tolist()
        fit = _line_fit(s)
        circle = _kasa(s, fit[1], fit[2], fit[3], fit[4], fit[5])
        if not (circle[0] * g.pitch <= 2.0 * self.point_max_radius_m):  # also inf: a straight line
            return False
        return self._circle_sq_le(pix, circle, self.round_tol_taxels ** 2 * pix.size)

    def boundary_edges(self, m: NDArray, overshoot_m: float,
                       geo: list[tuple] | None = None) -> list[BoundaryEdge]:
        """Seed 000's boundary edges of a flat bool mask (n,), the overshoot known; ``geo``, if
        given, receives per edge the plain floats (start, direction, point, surface normal),
        its power sums and its taxels' flat indices.

        Each taxel's 3×3 neighbourhood is coded in 9 bits (one gather, one small integer
        product); per-code tables tell whether it is a boundary taxel with an outward normal,
        and give the normal (Sobel weights) and its angle, so no neighbour arithmetic is left
        per frame. The k boundary taxels get one row each of power sums (1, u, v, …, v³, and
        the normal), summed per edge in one call; fits and extents use Python scalars, where a
        handful of values does not pay numpy's per-call overhead.
        """
        g = self.geometry
        e_t = overshoot_m / g.pitch
        shift = min(max(0.5 - e_t, -1.0), 0.5)  # taxels, along the outward normal
        code = g.code_w @ m.view(np.uint8).take(g.nb9)  # (n,) 3x3 neighbourhood codes
        idx = g.code_sel.take(code).nonzero()[0]  # boundary taxels with an outward normal
        k = idx.size
        if k < self.min_edge_taxels:
            return []
        c = code.take(idx)
        ang = g.code_ang.take(c)
        order = ang.argsort(kind="stable")
        al = ang.take(order).tolist()
        gaps = [y - x for x, y in zip(al, al[1:], strict=False)]  # gap t: sorted taxel t → t + 1 (Python:
        gaps.append(al[0] + TWO_PI - al[-1])  # k is tens; the last: round to the first)
        gmax = max(gaps)
        big = gaps.index(gmax)  # the largest gap (first of equals)
        thr = self.normal_gap_rad
        closed = gmax <= thr
        start = (big + 1) % k  # begin after the largest gap so no edge wraps round ±π
        if closed:
            starts = [0]
        else:  # a gap above the threshold starts an edge, counted from ``start``
            starts = sorted([(t + 1 - start) % k for t, gap in enumerate(gaps) if gap > thr])
        if start:
            order = np.concatenate((order[start:], order[:start]))
        idx_o = idx.take(order)
        # per taxel: [1, u, v, uu, uv, vv, uuu, uuv, uvv, vvv, normal u, normal v]
        rows = g.poly12.take(idx_o, axis=0)
        rows += g.code_N12.take(c.take(order), axis=0)
        sizes = [b - s for s, b in zip(starts, starts[1:] + [k], strict=True)]
        Pl = np.add.reduceat(rows, starts, axis=0).tolist()  # power sums per edge
        fits = [_line_fit(s) for s in Pl]  # closed form, scalars; canonical direction
        mn = self.min_edge_taxels
        if not closed:
            mn2, tol2 = 2 * mn, self.straight_tol_taxels ** 2
            for sz, f in zip(sizes, fits, strict=True):
                if sz >= mn2 and f[8] > tol2:  # a bent edge: maybe two meeting at a corner
                    split = self._split_bent(idx_o, rows, starts, sizes, Pl, fits)
                    if split is not None:
                        starts, sizes, Pl, fits = split
                    break
        if max(sizes) < mn:
            return []
        io = idx_o.tolist()
        return [self._edge(idx_o, io[s0:s0 + sz], s0, P, fit, shift, closed, geo)
                for s0, sz, P, fit in zip(starts, sizes, Pl, fits, strict=True) if sz >= mn]

    def _edge(self, idx_o: NDArray, seg: list[int], s0: int, P: list[float], fit: tuple[float, ...],
              shift: float, closed: bool, geo: list[tuple] | None) -> BoundaryEdge:
        """One :class:`BoundaryEdge` of :meth:`boundary_edges`: the taxels ``seg`` (flat
        indices; ``idx_o[s0:]`` as an array), their power sums ``P`` and line fit, the line
        moved ``shift`` taxels along the outward normal; its entry appended to ``geo``."""
        g = self.geometry
        ul, vl = g.u_list, g.v_list
        x0, y0 = g.offset
        pitch = g.pitch
        sz = len(seg)
        n, cu, cv, suu, suv, svv, du, dv, lmin = fit
        ts = [(ul[i] - cu) * du + (vl[i] - cv) * dv for i in seg]
        t0, t1 = min(ts), max(ts)
        pu, pv = -dv, du  # left of the direction
        s_left = P[10] * pu + P[11] * pv  # the summed outward normal of the taxels
        out_u, out_v = (pu, pv) if s_left > 0 else (-pu, -pv)  # outward, ⟂ to the edge
        # the true edge: pitch/2 − e beyond the boundary taxel centres (see BoundaryEdge)
        ou, ov = cu + shift * out_u, cv + shift * out_v
        rms = math.sqrt(lmin)
        straight = (rms <= self.straight_tol_taxels) and not closed
        radius = math.inf
        curv = 0.0
        if not straight:
            r_t, ccu, ccv = _kasa(P, cu, cv, suu, suv, svv)
            if math.isfinite(r_t) and r_t > 0.0:
                radius = r_t * pitch
                # convex when the circle centre lies on the surface side of the edge
                side = (ccu - cu) * (-out_u) + (ccv - cv) * (-out_v)
                curv = (1.0 if side > 0 or closed else -1.0) / radius
            elif not closed:
                straight = True
        px, py = x0 + ou * pitch, y0 + ov * pitch
        sx, sy = x0 + (ou + t0 * du) * pitch, y0 + (ov + t0 * dv) * pitch
        if geo is not None:
            geo.append((sx, sy, du, dv, px, py, -out_u, -out_v, P, idx_o[s0:s0 + sz]))
        return BoundaryEdge(
            np.array((px, py)),  # point_m
            np.array((du, dv)),  # direction
            math.atan2(dv, du),  # angle_rad
            np.array((sx, sy)),  # start_m
            np.array((x0 + (ou + t1 * du) * pitch, y0 + (ov + t1 * dv) * pitch)),  # end_m
            (t1 - t0) * pitch,  # length_m
            np.array((-out_u, -out_v)),  # surface_normal
            "right" if s_left > 0 else "left",  # surface_side
            straight,
            radius,
            curv,
            (0,) if straight else curvature_classes(radius, self.curvature_unit_m),
            rms * pitch,  # rms_residual_m
            int(n),  # n_taxels
            closed,
            g.rc.take(idx_o[s0:s0 + sz], axis=0),  # taxels
        )

    def round_outline(self, edges: list[BoundaryEdge], geo: list[tuple] | None = None) -> bool:
        """Three or more boundary edges whose taxels (image borders excluded) lie on one
        circle of a radius below ``2 · point_max_radius_m``: the facets of a round contact's
        digitised outline (maybe cut by the pad border), not a polygon's edges. ``geo``: the
        edges' entries from :meth:`boundary_edges` (taxel indices, power sums), if known."""
        if len(edges) < 3 and not (len(edges) == 1 and edges[0].closed):
            return False
        if geo is not None:
            if sum(e.n_taxels for e in edges) < 5:
                return False
            # the power sums are exact, so summing the edges' equals summing their taxels'
            return self._on_circle(np.concatenate([x[9] for x in geo]), list(map(sum, zip(*[x[8] for x in geo], strict=False))))
        g = self.geometry
        rc = np.concatenate([e.taxels for e in edges])
        if rc.shape[0] < 5:
            return False
        return self._on_circle(rc[:, 0] * g.shape[1] + rc[:, 1])

    def edge_of(self, edges: list[BoundaryEdge]) -> BoundaryEdge | None:
        """The boundary edge that makes an EDGE contact: straight and at least
        ``min_edge_length_taxels`` long, or curved with a radius above
        ``2 · point_max_radius_m``; the longest (straight first)."""
        g = self.geometry
        lmin = (self.min_edge_length_taxels - 1.0) * g.pitch - 1e-9  # cells span one pitch more
        cands = [e for e in edges if not e.closed and e.length_m >= lmin
                 and (e.straight or e.radius_m > 2.0 * self.point_max_radius_m)]
        if not cands:
            return None
        return max(cands, key=lambda e: (e.straight, e.length_m, e.n_taxels))

    def find_corner(self, edges: list[BoundaryEdge], geo: list[tuple[float, ...]] | None = None
                     ) -> tuple[tuple[float, float], BoundaryEdge] | None:
        """Vertex of two straight, non-parallel boundary edges meeting on the pad (seed 000).

        The two edges must intersect within ``tol`` taxels of the active area and of both
        edges' extents, and the corner must be convex (each edge lies on the surface side of
        the other): "concave corners will not produce corner features because of the planar
        surface of the sensor" (seed 000). Of several candidates, the pair with the most
        boundary taxels wins; the returned edge is the longer of the pair. ``geo``: the
        edges' (start, direction, point, surface normal) as plain floats, if known.
        """
        g = self.geometry
        lmin = (self.min_edge_length_taxels - 1.0) * g.pitch - 1e-9  # cells span one pitch more
        sel = [i for i, e in enumerate(edges) if e.straight and not e.closed and e.length_m >= lmin]
        if len(sel) < 2:
            return None
        straight = [edges[i] for i in sel]
        R, C = g.shape
        tol = 1.5 * g.pitch
        sin_min = math.sin(self.corner_min_angle_rad)
        best = None
        # plain floats: (start, direction, point, surface normal) per edge
        if geo is None:
            geo = [(*e.start_m.tolist(), *e.direction.tolist(), *e.point_m.tolist(), *e.surface_normal.tolist())
                   for e in straight]
        else:
            geo = [geo[i][:8] for i in sel]
        hx, hy = C * g.pitch / 2.0 + tol, R * g.pitch / 2.0 + tol
        for ia in range(len(straight)):
            ea = straight[ia]
            sax, say, dax, day, pax, pay, nax, nay = geo[ia]
            for ib in range(ia + 1, len(straight)):
                eb = straight[ib]
                sbx, sby, dbx, dby, pbx, pby, nbx, nby = geo[ib]
                cross = dax * dby - day * dbx
                if abs(cross) < sin_min:
                    continue
                wx, wy = sbx - sax, sby - say  # ea.start + s·da = eb.start + r·db
                s = (wx * dby - wy * dbx) / cross
                r = (wx * day - wy * dax) / cross
                # near the vertex of a wedge of angle α the region is too thin to show both
                # edges for about 1/tan(α/2) taxels: allow for that beyond the edges' extents
                alpha = math.asin(min(abs(cross), 1.0))
                reach = tol + g.pitch / math.tan(alpha / 2.0)
                if not (-reach <= s <= ea.length_m + reach and -reach <= r <= eb.length_m + reach):
                    continue
                vx, vy = sax + s * dax, say + s * day
                if abs(vx - g.offset[0]) > hx or abs(vy - g.offset[1]) > hy:
                    continue
                if (pbx - vx) * nax + (pby - vy) * nay <= 0.0:
                    continue
                if (pax - vx) * nbx + (pay - vy) * nby <= 0.0:
                    continue
                score = ea.n_taxels + eb.n_taxels
                if best is None or score > best[0]:
                    main = ea if ea.length_m >= eb.length_m else eb
                    best = (score, (vx, vy), main)
        if best is None:
            return None
        return best[1], best[2]


def edges_from_packed(out: NDArray, o: list[float], rc: NDArray, unit_m: float) -> list[BoundaryEdge]:
    """The :class:`BoundaryEdge` objects of a kernel's output (``o`` = ``out.tolist()``):
    array fields are views of ``out`` (each its own slice), ``taxels`` of ``rc``."""
    b = 57  # _tactile_kernels.F_EDGES; EW = 21 values per edge
    edges = []
    for _ in range(int(o[46])):
        straight = o[b + 13] != 0.0
        radius = o[b + 14]
        s0 = int(o[b + 19])
        edges.append(BoundaryEdge(
            out[b:b + 2], out[b + 2:b + 4], o[b + 10], out[b + 4:b + 6], out[b + 6:b + 8], o[b + 11],
            out[b + 8:b + 10], "right" if o[b + 12] != 0.0 else "left", straight, radius, o[b + 15],
            (0,) if straight else curvature_classes(radius, unit_m), o[b + 16], int(o[b + 17]),
            o[b + 18] != 0.0, rc[s0:s0 + int(o[b + 20])]))
        b += 21
    return edges


def _canonical(du: float, dv: float) -> tuple[float, float]:
    """Direction with angle in (−π/2, π/2]."""
    if du < 0.0 or (du == 0.0 and dv < 0.0):
        return (-du, -dv)
    return (du, dv)


def _line_fit(s: list[float]) -> tuple[float, ...]:
    """(n, mean u, mean v, var u, cov uv, var v, direction u, direction v, residual
    variance) of power sums [n, Σu, Σv, Σuu, Σuv, Σvv, ...]; direction canonical."""
    n = s[0]
    cu, cv = s[1] / n, s[2] / n
    suu = s[3] / n - cu * cu
    suv = s[4] / n - cu * cv
    svv = s[5] / n - cv * cv
    phi = 0.5 * math.atan2(2.0 * suv, suu - svv)
    du, dv = _canonical(math.cos(phi), math.sin(phi))
    rad = math.sqrt(0.25 * (suu - svv) ** 2 + suv * suv)
    lmin = max(0.5 * (suu + svv) - rad, 0.0)
    return (n, cu, cv, suu, suv, svv, du, dv, lmin)


# _best_split, vectorised: the second moments (a, b, c) = (Σuu/n − ū², Σuv/n − ū·v̄, Σvv/n − v̄²)
# from the means (ū, v̄, Σuu/n, Σuv/n, Σvv/n), then (h, b, t) = ((a − c)/2, b, (a + c)/2) in one
# product: its weights are 0 and ±½, so each entry takes one rounding, as the scalar expressions.
_MEAN_I0 = np.array([0, 0, 1])
_MEAN_I1 = np.array([0, 1, 1])
_HBT = np.array([[0.5, 0.0, 0.5], [0.0, 1.0, 0.0], [-0.5, 0.0, 0.5]])


def _lmin_1(s: list[float]) -> float:
    """Residual variance about the best line (the smaller covariance eigenvalue) of power sums
    [n, Σu, Σv, Σuu, Σuv, Σvv, ...], in Python scalars; the same operations, so the same
    value to the bit, as the vectorised branch of :func:`_best_split`."""
    n = s[0]
    mu, mv = s[1] / n, s[2] / n
    a = s[3] / n - mu * mu
    b = s[4] / n - mu * mv
    c = s[5] / n - mv * mv
    h = 0.5 * (a - c)
    return max(0.5 * (a + c) - math.sqrt(h * h + b * b), 0.0)


def _best_split(Z: NDArray, nsp: int) -> tuple[int, float, float, float]:
    """The split point j minimising ``t·l_a + (n − t)·l_b`` over rows j (the first t taxels)
    and nsp + j (the rest) of the power sums Z, first of equals: (j, l_a, l_b, cost), with l
    the residual variance about the best line. A few split points take Python scalars (numpy's
    per-call overhead dominates there), more are vectorised; both give the same values."""
    if nsp <= 4:
        Zl = Z.tolist()
        best = None
        for j in range(nsp):
            za, zb = Zl[j], Zl[nsp + j]
            la, lb = _lmin_1(za), _lmin_1(zb)
            cost = za[0] * la + zb[0] * lb
            if best is None or cost < best[3]:
                best = (j, la, lb, cost)
        assert best is not None  # nsp >= 1 split points
        return best
    cnt = Z[:, :1]  # the taxel counts t and n − t
    M = Z[:, 1:6] / cnt  # means of u, v, uu, uv, vv
    H = (M[:, 2:] - M.take(_MEAN_I0, axis=1) * M.take(_MEAN_I1, axis=1)) @ _HBT
    hb = H[:, :2]
    lab = np.maximum(H[:, 2] - np.sqrt((hb * hb).sum(axis=1)), 0.0)
    cost = (cnt[:, 0] * lab).reshape(2, nsp).sum(axis=0)  # t·l_a + (n − t)·l_b, one rounding each
    j = int(cost.argmin())
    return j, float(lab[j]), float(lab[nsp + j]), float(cost[j])


def _directions_cos(sa: list[float], sb: list[float], near: float) -> float:
    """|cos| of the angle between the best lines through two sets of power sums
    [n, Σu, Σv, Σuu, Σuv, Σvv, ...]. In Python scalars; within 1e-12 of ``near`` (the
    threshold it is compared with) numpy's vectorised formula decides, whose last bit may
    differ (its arctan2 is not libm's)."""
    out = []
    for s in (sa, sb):
        n = s[0]
        mu, mv = s[1] / n, s[2] / n
        a = s[3] / n - mu * mu
        b = s[4] / n - mu * mv
        c = s[5] / n - mv * mv
        phi = 0.5 * math.atan2(b, 0.5 * (a - c))
        out.append((math.cos(phi), math.sin(phi)))
    (xa, ya), (xb, yb) = out
    cos_ab = abs(xa * xb + ya * yb)
    if abs(cos_ab - near) > 1e-12:
        return cos_ab
    S = np.array([sa[:6], sb[:6]])
    M = S[:, 1:6] / S[:, :1]
    a = M[:, 2] - M[:, 0] * M[:, 0]
    b = M[:, 3] - M[:, 0] * M[:, 1]
    c = M[:, 4] - M[:, 1] * M[:, 1]
    phi = 0.5 * np.arctan2(b, 0.5 * (a - c))
    D = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    return abs(float(D[0] @ D[1]))


def _kasa(s: Sequence[float] | NDArray, cu: float, cv: float, suu: float, suv: float, svv: float) -> tuple[float, float, float]:
    """Algebraic (Kasa) circle fit from raw power sums; (radius, centre u, centre v), taxels.

    Minimises Σ (u² + v² + D u + E v + F)² in coordinates centred on the taxels' mean, which
    needs the centred moments up to third order, derived from the raw sums.
    """
    n = s[0]
    ex3 = s[6] / n
    ex2y = s[7] / n
    exy2 = s[8] / n
    ey3 = s[9] / n
    exx, exy, eyy = s[3] / n, s[4] / n, s[5] / n
    a, b = cu, cv
    u3 = ex3 - 3 * a * exx + 2 * a ** 3
    v3 = ey3 - 3 * b * eyy + 2 * b ** 3
    u2v = ex2y - b * exx - 2 * a * exy + 2 * a * a * b
    uv2 = exy2 - a * eyy - 2 * b * exy + 2 * a * b * b
    tu = u3 + uv2
    tv = u2v + v3
    det = suu * svv - suv * suv
    if det <= 1e-12 * max(suu * svv, 1e-30):
        return math.inf, 0.0, 0.0
    D = -(svv * tu - suv * tv) / det
    E = -(suu * tv - suv * tu) / det
    F = -(suu + svv)
    uc, vc = -D / 2.0, -E / 2.0
    r2 = uc * uc + vc * vc - F
    if r2 <= 0.0:
        return math.inf, 0.0, 0.0
    return math.sqrt(r2), cu + uc, cv + vc


# --------------------------------------------------------------------------------------
# Module-level API (cached perception per spec)
# --------------------------------------------------------------------------------------
