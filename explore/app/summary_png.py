"""A picture of one run: ``OUT/summary.png`` (and ``explore run --png FILE``), for a user
without a viewer (CI, a cluster, a paper).

One matplotlib figure (drawn on the Agg canvas, no display and no pyplot: the process's
backend is left alone) of :data:`FIGURE_SIZE_PX`:

- **two views** of the scene, a top view (x–y) and a side view (looking along the first
  estimated edge: across it ``u`` and up ``z``; x–z when the run found no edge): the objects
  as the scene file places them (filled silhouettes and their outlines: boxes, cylinders,
  spheres, extruded profiles, bars, a mesh's convex hull; the table), the pad's path, the
  contacts by kind (**TS**, **bound** — a TS-contact whose imprint is cut off by the taxel
  array, ``features.border_bound`` —, **FTS**; a red ring around an unsafe one), the
  estimated edges and corners;
- **the force over time** (the contact force magnitude and the pressing force, sampled at
  30 Hz of simulation time; the contacts at their force; the force limit; safety trips);
- **the alignment scores over time** (0–10; the final ones when none was sampled);
- **the timeline**: which leaf of the plan's tree ran when, and the running skill's state
  (discrete) or phase (continuous);
- a title: plan, status, reason (wrapped), seed, sim and wall time, counts.

The data are ``result.json``'s content, the run's :class:`~explore.app.trace.RunTrace` and
the scene's objects (:func:`scene_outlines`). :func:`write_run_summary` is what
:func:`explore.app.run.run_plan` calls after ``result.json`` is written: the PNG is written
atomically, and a drawing error becomes a warning (in the log and in ``result.json``'s
``extra.summary_png_warning``), never a lost run. Artists carry a ``gid`` (``contacts:TS``,
``edge``, ``corners``, ``force:magnitude``, ``score:NAME``, ``timeline:leaf``, ...) so that
tests and tools can find them.
"""
from __future__ import annotations

import io
import logging
import math
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Mapping, Sequence, cast

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from explore.app.results import RunResult, write_result_json
from explore.app.trace import RunTrace
from explore.io import write_bytes
from explore.profile import BarShape, BoxShape, CylinderShape, MeshShape, ProfileShape, SphereShape

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from sim.scene import SceneFile

__all__ = [
    "FIGURE_SIZE_IN",
    "FIGURE_DPI",
    "FIGURE_SIZE_PX",
    "CONTACT_STYLES",
    "ObjectOutline",
    "scene_outlines",
    "contact_kind",
    "build_summary_figure",
    "render_png",
    "write_run_summary",
    "SUMMARY_PNG",
]

log = logging.getLogger(__name__)

#: the file every ``explore run`` writes into its output folder
SUMMARY_PNG = "summary.png"
FIGURE_SIZE_IN = (12.0, 11.0)
FIGURE_DPI = 100
#: (width, height) of the PNG in pixels
FIGURE_SIZE_PX = (int(FIGURE_SIZE_IN[0] * FIGURE_DPI), int(FIGURE_SIZE_IN[1] * FIGURE_DPI))

#: marker style per contact kind (colours as the recorder's: TS green, FTS orange)
CONTACT_STYLES: dict[str, dict[str, Any]] = {
    "TS": {"marker": "o", "color": "#28c828", "label": "TS contact"},
    "bound": {"marker": "s", "color": "#8e44ad", "label": "TS bound (imprint cut off)"},
    "FTS": {"marker": "^", "color": "#ff8c00", "label": "FTS contact"},
}
EDGE_COLOR = "#1e78ff"
CORNER_COLOR = "#ff00ff"
UNSAFE_COLOR = "#e61e1e"
PAD_PATH_COLOR = "#7f7f7f"
_CIRCLE_N = 48


# ------------------------------------------------------------------------------ geometry
@dataclass
class ObjectOutline:
    """What a view draws of one scene object, in world coordinates (m): ``solids``, convex
    point sets (k, 3) each filled as the hull of its projection (their union is the
    silhouette), and ``lines``, polylines (m, 3) drawn over them (edges, loops)."""

    name: str
    solids: list[np.ndarray] = field(default_factory=list)
    lines: list[np.ndarray] = field(default_factory=list)
    color: tuple[float, ...] = (0.7, 0.7, 0.75, 1.0)  # RGBA
    table: bool = False


def _box_corners(half: np.ndarray) -> np.ndarray:
    s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    return s * half


def _box_lines(c: np.ndarray) -> list[np.ndarray]:
    """The 12 edges of a box from :func:`_box_corners` (index bits: x, y, z)."""
    pairs = [(i, i ^ b) for i in range(8) for b in (4, 2, 1) if i < i ^ b]
    return [c[[i, j]] for i, j in pairs]


def _prism(loop_xy: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """(bottom loop, top loop) of a 2-D loop extruded over z ∈ [−h/2, h/2]."""
    n = len(loop_xy)
    bot = np.column_stack([loop_xy, np.full(n, -0.5 * h)])
    top = np.column_stack([loop_xy, np.full(n, 0.5 * h)])
    return bot, top


def _closed(a: np.ndarray) -> np.ndarray:
    return np.vstack([a, a[:1]])


def _shape_local(model: Any) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Solids and lines of an object model (``explore.profile.ObjectModel``) in its frame."""
    shape = model.shape
    if isinstance(shape, BoxShape):
        c = _box_corners(np.asarray(shape.size, dtype=float) / 2)
        return [c], _box_lines(c)
    if isinstance(shape, CylinderShape):
        a = np.linspace(0.0, 2 * math.pi, _CIRCLE_N, endpoint=False)
        bot, top = _prism(shape.radius * np.column_stack([np.cos(a), np.sin(a)]), shape.height)
        return [np.vstack([bot, top])], [_closed(bot), _closed(top)]
    if isinstance(shape, SphereShape):  # a Fibonacci sphere: its hull is the disc in any view
        k = np.arange(200) + 0.5
        phi, theta = np.arccos(1 - 2 * k / 200), math.pi * (1 + 5 ** 0.5) * k
        pts = shape.radius * np.column_stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi),
                                              np.cos(phi)])
        a = np.linspace(0.0, 2 * math.pi, _CIRCLE_N + 1)
        return [pts], [shape.radius * np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])]
    if isinstance(shape, ProfileShape):
        prof = shape.profile()
        h = float(shape.height)
        solids = []
        for piece in prof.convex_pieces(shape.chord_tol_m):
            bot, top = _prism(np.asarray(piece, dtype=float), h)
            solids.append(np.vstack([bot, top]))
        bot, top = _prism(prof.outline(shape.chord_tol_m), h)
        lines = [_closed(bot), _closed(top)]
        for corner in prof.corners():
            x, y = (float(v) for v in corner.point)
            lines.append(np.array([[x, y, -0.5 * h], [x, y, 0.5 * h]]))
        return solids, lines
    if isinstance(shape, BarShape):
        solids, lines = [], []
        for b in shape.boxes():
            solids.append(b.centre + _box_corners(b.half_extents) @ b.R.T)
        centre, _ = shape.centreline()
        lines.append(np.asarray(centre, dtype=float))
        return solids, lines
    if isinstance(shape, MeshShape):  # the convex hull of its vertices (an OBJ's; none else)
        v = shape.vertices()
        return ([v] if len(v) >= 4 else []), []
    return [], []  # pragma: no cover - the shape union is closed


def scene_outlines(scene: "SceneFile") -> list[ObjectOutline]:
    """The table and every object of a scene (``sim.scene.SceneFile``) where the scene file
    places them (:func:`sim.scene.placed_objects`, as :func:`sim.scene.build_scene` builds
    them): a free object that moved during the run is drawn where it started."""
    # deferred: sim.scene loads PyBullet; drawing a summary needs none
    from sim.scene import placed_objects

    out: list[ObjectOutline] = []
    table = scene.table
    if table is not None:
        half = np.array([table.size[0] / 2, table.size[1] / 2, table.thickness / 2])
        yaw = math.radians(table.yaw_deg)
        R = np.array([[math.cos(yaw), -math.sin(yaw), 0.0], [math.sin(yaw), math.cos(yaw), 0.0],
                      [0.0, 0.0, 1.0]])
        c = _box_corners(half) @ R.T + np.array([table.xy[0], table.xy[1], table.top_z - half[2]])
        out.append(ObjectOutline("table", [c], _box_lines(c), tuple(table.color), table=True))
    for name, model, pose in placed_objects(scene):
        solids, lines = _shape_local(model)
        out.append(ObjectOutline(
            name, [pose.transform_point(s) for s in solids], [pose.transform_point(ln) for ln in lines],
            tuple(float(v) for v in model.color)))
    return out


# ------------------------------------------------------------------------------ contacts
def contact_kind(contact: Mapping[str, Any]) -> str:
    """``"TS"``, ``"bound"`` (a TS-contact with ``features.border_bound``) or ``"FTS"``."""
    kind = str(contact.get("kind", "")).upper()
    if kind == "TS" and (contact.get("features") or {}).get("border_bound"):
        return "bound"
    return kind


class _View:
    """A projection of world points to a view's 2-D coordinates."""

    def __init__(self, name: str, u: np.ndarray, v: np.ndarray, xlabel: str, ylabel: str) -> None:
        self.name, self.u, self.v, self.xlabel, self.ylabel = name, u, v, xlabel, ylabel

    def __call__(self, pts: Any) -> np.ndarray:
        p = np.asarray(pts, dtype=float).reshape(-1, 3)
        return np.column_stack([p @ self.u, p @ self.v])


def _edge_points(edge: Mapping[str, Any]) -> np.ndarray | None:
    pts = edge.get("points")
    if pts is not None and len(pts) >= 2:
        return np.asarray(pts, dtype=float).reshape(-1, 3)
    if edge.get("start") is not None and edge.get("end") is not None:
        return np.array([edge["start"], edge["end"]], dtype=float)
    return None


def _side_view(edges: Sequence[Mapping[str, Any]]) -> _View:
    """Looking along the first edge (its horizontal direction): ``u`` across it, ``z`` up;
    x–z (looking along +y) without an edge or for a near-vertical one."""
    z = np.array([0.0, 0.0, 1.0])
    for e in edges:
        pts = _edge_points(e)
        if pts is None:
            continue
        d = pts[-1] - pts[0]
        dh = np.array([d[0], d[1], 0.0])
        n = float(np.linalg.norm(dh))
        if n > 0.2 * float(np.linalg.norm(d)) and n > 1e-6:
            dh /= n
            u = np.array([dh[1], -dh[0], 0.0])  # right of the edge direction, seen from behind
            return _View("side", u, z, f"across the edge, u = ({u[0]:.2f}, {u[1]:.2f}, 0) [m]", "z [m]")
        break
    return _View("side", np.array([1.0, 0.0, 0.0]), z, "x [m]", "z [m]")


# ------------------------------------------------------------------------------ drawing
def _hull(points2: np.ndarray) -> np.ndarray | None:
    if len(points2) < 3:
        return None
    try:
        h = ConvexHull(points2)
    except (QhullError, ValueError):  # flat in this view: a line
        return None
    return points2[h.vertices]


def _lighter(color: Sequence[float], k: float = 0.35) -> tuple[float, float, float]:
    r, g, b = (float(c) for c in color[:3])
    return (r + (1 - r) * k, g + (1 - g) * k, b + (1 - b) * k)


def _draw_view(ax: "Axes", view: _View, result: Mapping[str, Any], trace: RunTrace | None,
               objects: Sequence[ObjectOutline]) -> None:
    """Draw one view of the run's picture on ``ax``: the objects' outlines, the pad's path, the
    contacts by kind (unsafe ones ringed), the estimated edges and corners, and equal axis
    scales about what was drawn.

    Long because it draws the layers in their z-order top to bottom, a few matplotlib calls
    each on the same axes, every layer adding to the focus points the limits are fitted to."""
    from matplotlib.patches import Polygon  # deferred: matplotlib: heavy, loaded only when a PNG is drawn

    ax.set_gid(f"view:{view.name}")
    focus: list[np.ndarray] = []
    for obj in objects:
        fill = _lighter(obj.color, 0.75 if obj.table else 0.3)
        z = 0.5 if obj.table else 1.0
        for s in obj.solids:
            p2 = view(s)
            hull = _hull(p2)
            if hull is not None:
                ax.add_patch(Polygon(hull, closed=True, facecolor=fill, edgecolor="none",
                                     zorder=z, gid=f"object:{obj.name}"))
            if not obj.table:
                focus.append(p2)
        for ln in obj.lines:
            p2 = view(ln)
            ax.plot(p2[:, 0], p2[:, 1], color="#3c3c3c" if not obj.table else "#9a8a7a",
                    lw=0.6, zorder=z + 0.1)
    if objects:
        ax.plot([], [], color=_lighter(next((o.color for o in objects if not o.table), objects[0].color), 0.3),
                lw=6, label="object (as placed)")

    if trace is not None and trace.pad_xyz_m:
        p2 = view(trace.pad_xyz_m)
        ax.plot(p2[:, 0], p2[:, 1], color=PAD_PATH_COLOR, lw=0.7, ls=":", zorder=2, gid="pad_path",
                label="pad path")

    contacts = list(result.get("contacts") or [])
    by_kind: dict[str, list[Mapping[str, Any]]] = {}
    for c in contacts:
        p = c.get("position_w")
        if p is None or not np.all(np.isfinite(np.asarray(p, dtype=float))):
            continue
        by_kind.setdefault(contact_kind(c), []).append(c)
    for kind, style in CONTACT_STYLES.items():
        cs = by_kind.get(kind)
        if not cs:
            continue
        p2 = view([c["position_w"] for c in cs])
        ax.scatter(p2[:, 0], p2[:, 1], s=32, marker=style["marker"], color=style["color"],
                   edgecolors="black", linewidths=0.4, zorder=5, gid=f"contacts:{kind}",
                   label=f"{style['label']} ({len(cs)})")
        focus.append(p2)
    unsafe = [c for cs in by_kind.values() for c in cs if c.get("safe") is False]
    if unsafe:
        p2 = view([c["position_w"] for c in unsafe])
        ax.scatter(p2[:, 0], p2[:, 1], s=90, marker="o", facecolors="none", edgecolors=UNSAFE_COLOR,
                   linewidths=1.2, zorder=6, gid="contacts:unsafe", label=f"unsafe ({len(unsafe)})")

    estimates = result.get("estimates") or {}
    first = True
    for e in estimates.get("edges") or []:
        pts = _edge_points(e)
        if pts is None:
            continue
        p2 = view(pts)
        ax.plot(p2[:, 0], p2[:, 1], color=EDGE_COLOR, lw=2.0, zorder=7, gid="edge",
                marker="|" if len(p2) == 2 else None, ms=8,
                label="estimated edge" if first else None)
        first = False
        focus.append(p2)
    corners = estimates.get("corners") or []
    if corners:
        p2 = view(corners)
        ax.scatter(p2[:, 0], p2[:, 1], s=110, marker="*", color=CORNER_COLOR, edgecolors="black",
                   linewidths=0.5, zorder=8, gid="corners", label=f"corner ({len(corners)})")
        focus.append(p2)

    if not contacts:
        ax.text(0.5, 0.97, "no contacts", transform=ax.transAxes, ha="center", va="top",
                fontsize=9, color="#555555")
    pts = np.vstack(focus) if focus else (view(trace.pad_xyz_m) if trace is not None and trace.pad_xyz_m
                                          else np.zeros((1, 2)))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo, hi = lo - np.maximum(0.1 * (hi - lo), 0.02), hi + np.maximum(0.1 * (hi - lo), 0.02)
    # equal scales that fill the axes box: widen the short side about the centre
    pos, (fw, fh) = ax.get_position(), cast("Figure", ax.figure).get_size_inches()  # a subplot's: a Figure
    box = (pos.width * fw) / (pos.height * fh)
    span, mid = hi - lo, 0.5 * (hi + lo)
    if span[0] / span[1] < box:
        span[0] = span[1] * box
    else:
        span[1] = span[0] / box
    ax.set_xlim(mid[0] - 0.5 * span[0], mid[0] + 0.5 * span[0])
    ax.set_ylim(mid[1] - 0.5 * span[1], mid[1] + 0.5 * span[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(view.xlabel)
    ax.set_ylabel(view.ylabel)
    ax.grid(True, alpha=0.25)


def _end_time(result: Mapping[str, Any], trace: RunTrace | None) -> float:
    t = float((result.get("timings") or {}).get("sim_time_s") or 0.0)
    if trace is not None and trace.t_s:
        t = max(t, trace.t_s[-1])
    return t if t > 0 else 1.0


def _draw_force(ax: "Axes", result: Mapping[str, Any], trace: RunTrace | None) -> None:
    ax.set_gid("force")
    if trace is not None and trace.t_s:
        ax.plot(trace.t_s, trace.force_n, color="#333333", lw=0.9, gid="force:magnitude",
                label="|F| contact force")
        ax.plot(trace.t_s, trace.normal_force_n, color="#1f77b4", lw=0.9, alpha=0.8,
                gid="force:normal", label="pressing (normal) force")
    else:
        ax.text(0.5, 0.5, "no force samples", transform=ax.transAxes, ha="center", va="center",
                color="#555555")
    limit = (result.get("extra") or {}).get("force_limit_n")
    if isinstance(limit, (int, float)) and math.isfinite(limit):
        ax.axhline(float(limit), color=UNSAFE_COLOR, ls="--", lw=0.8, gid="force:limit",
                   label=f"force limit {float(limit):g} N")
    by_kind: dict[str, list[tuple[float, float]]] = {}
    for c in result.get("contacts") or []:
        t, f = c.get("time_s"), c.get("force_n")
        if isinstance(t, (int, float)) and isinstance(f, (int, float)):
            by_kind.setdefault(contact_kind(c), []).append((float(t), float(f)))
    for kind, style in CONTACT_STYLES.items():
        tf = by_kind.get(kind)
        if tf:
            a = np.asarray(tf)
            ax.scatter(a[:, 0], a[:, 1], s=14, marker=style["marker"], color=style["color"],
                       edgecolors="black", linewidths=0.3, zorder=5, gid=f"force:contacts:{kind}")
    for k, trip in enumerate(result.get("safety_trips") or []):
        t = trip.get("time_s")
        if isinstance(t, (int, float)):
            ax.axvline(float(t), color=UNSAFE_COLOR, lw=1.0, alpha=0.8, gid="trip",
                       label="safety trip" if k == 0 else None)
    ax.set_ylabel("force [N]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.25)
    ax.legend(loc="upper left", fontsize=8, ncol=4, framealpha=0.8)
    ax.set_title("force over time (contacts at their force, by kind)", fontsize=10, loc="left")


def _draw_scores(ax: "Axes", result: Mapping[str, Any], trace: RunTrace | None, t_end: float) -> None:
    ax.set_gid("scores")
    drawn = False
    if trace is not None and trace.scores:
        t = np.asarray(trace.t_s)
        for name, col in trace.scores.items():
            v = np.asarray(col, dtype=float)
            if np.all(np.isnan(v)):
                continue
            ax.step(t, v, where="post", lw=1.1, gid=f"score:{name}", label=name)
            drawn = True
    if not drawn:
        final = {k: v for k, v in (result.get("alignment") or {}).items() if isinstance(v, (int, float))}
        for name, val in final.items():
            ax.plot([t_end], [val], "o", gid=f"score:{name}", label=f"{name} (final)")
            drawn = True
    if drawn:
        ax.legend(loc="upper left", fontsize=8, ncol=6, framealpha=0.8)
    else:
        ax.text(0.5, 0.5, "no alignment scores in this run", transform=ax.transAxes, ha="center",
                va="center", color="#555555")
    ax.set_ylim(-0.5, 10.5)
    ax.set_ylabel("score (0–10)")
    ax.grid(True, alpha=0.25)
    ax.set_title("alignment scores (10 = pad centred on / aligned with the edge)", fontsize=10, loc="left")


def _palette(names: Sequence[str | None], cmap_name: str) -> dict[str | None, Any]:
    from matplotlib import colormaps  # deferred: matplotlib: heavy, loaded only when a PNG is drawn

    cmap = colormaps[cmap_name]
    out: dict[str | None, Any] = {}
    for n in names:
        if n not in out:
            out[n] = cmap(len(out) % cmap.N)
    return out


def _draw_timeline(ax: "Axes", trace: RunTrace | None, t_end: float) -> None:
    ax.set_gid("timeline")
    rows = (("leaf", 1.0, trace.leaf_spans() if trace is not None else [], "tab10"),
            ("state", 0.0, [a for a in trace.activities if a.state] if trace is not None else [], "Pastel1"))
    for row, y, spans, cmap in rows:
        if not spans:
            continue
        key = [(a.leaf if row == "leaf" else a.state) for a in spans]
        colors = _palette(key, cmap)
        ax.broken_barh([(a.start_s, a.end_s - a.start_s) for a in spans], (y + 0.1, 0.8),
                       facecolors=[colors[k] for k in key], edgecolors="white", linewidth=0.5,
                       gid=f"timeline:{row}")
        for a, k in zip(spans, key, strict=False):
            if (a.end_s - a.start_s) >= 0.035 * t_end:
                ax.text(0.5 * (a.start_s + a.end_s), y + 0.5, str(k), ha="center", va="center",
                        fontsize=7, clip_on=True)
    if trace is None or not trace.activities:
        ax.text(0.5, 0.5, "no timeline", transform=ax.transAxes, ha="center", va="center", color="#555555")
    ax.set_ylim(0.0, 2.0)
    ax.set_yticks([0.5, 1.5], ["skill state", "tree leaf"])
    ax.set_xlim(0.0, t_end)
    ax.set_xlabel("simulation time [s]")
    ax.set_title("what ran when", fontsize=10, loc="left")


def _title(result: Mapping[str, Any]) -> str:
    counts: dict[str, int] = {}
    for c in result.get("contacts") or []:
        k = contact_kind(c)
        counts[k] = counts.get(k, 0) + 1
    timings = result.get("timings") or {}
    est = result.get("estimates") or {}
    status = result.get("status")
    reason = result.get("reason")
    if not reason and result.get("degraded_reasons"):
        reason = "; ".join(result["degraded_reasons"])
    seed = result.get("seed")
    head = f"plan {result.get('plan')}  ·  status {status}" + (f"  ·  seed {seed}" if seed is not None else "")
    lines = [head]
    if reason:
        lines.extend(textwrap.wrap(f"reason: {reason}", width=120, max_lines=3, placeholder=" …"))
    mf = result.get("max_force_n")
    lines.append(
        f"sim time {float(timings.get('sim_time_s') or 0.0):.2f} s  ·  wall {float(timings.get('wall_time_s') or 0.0):.1f} s"
        f"  ·  contacts {len(result.get('contacts') or [])} (TS {counts.get('TS', 0)}, bound {counts.get('bound', 0)},"
        f" FTS {counts.get('FTS', 0)})  ·  edges {len(est.get('edges') or [])}  ·  corners {len(est.get('corners') or [])}"
        + (f"  ·  max force {float(mf):.1f} N" if isinstance(mf, (int, float)) else ""))
    return "\n".join(lines)


def build_summary_figure(result: Mapping[str, Any], trace: RunTrace | None = None,
                         objects: Sequence[ObjectOutline] = ()) -> "Figure":
    """The summary figure of a run from ``result.json``'s content, its trace and its scene's
    objects (see the module docstring). Not attached to pyplot: nothing global changes."""
    from matplotlib.figure import Figure  # deferred: matplotlib: heavy, loaded only when a PNG is drawn

    # a fixed layout: matplotlib's constrained layout measures every text twice (≈ 3x the cost)
    fig = Figure(figsize=FIGURE_SIZE_IN, dpi=FIGURE_DPI)
    gs = fig.add_gridspec(4, 2, height_ratios=[3.4, 1.5, 1.1, 0.75], left=0.065, right=0.985,
                          top=0.885, bottom=0.05, hspace=0.42, wspace=0.16)
    ax_top = fig.add_subplot(gs[0, 0])
    ax_side = fig.add_subplot(gs[0, 1])
    ax_force = fig.add_subplot(gs[1, :])
    ax_scores = fig.add_subplot(gs[2, :], sharex=ax_force)
    ax_tl = fig.add_subplot(gs[3, :], sharex=ax_force)
    edges = list((result.get("estimates") or {}).get("edges") or [])
    top = _View("top", np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), "x [m]", "y [m]")
    side = _side_view(edges)
    _draw_view(ax_top, top, result, trace, objects)
    ax_top.set_title("top view (x–y)", fontsize=10, loc="left")
    _draw_view(ax_side, side, result, trace, objects)
    ax_side.set_title("side view (z up, looking along the first edge's heading)" if side.xlabel.startswith("across")
                      else "side view (x–z, looking along +y)", fontsize=10, loc="left")
    ax_top.legend(loc="best", fontsize=8, framealpha=0.85)
    t_end = _end_time(result, trace)
    _draw_force(ax_force, result, trace)
    _draw_scores(ax_scores, result, trace, t_end)
    _draw_timeline(ax_tl, trace, t_end)
    for ax in (ax_force, ax_scores):
        ax.tick_params(labelbottom=False)
    fig.suptitle(_title(result), fontsize=10.5, x=0.01, y=0.995, ha="left", va="top")
    return fig


def render_png(fig: "Figure") -> bytes:
    """The figure as PNG bytes, on the Agg canvas (no display)."""
    # deferred: matplotlib: heavy, loaded only when a PNG is drawn
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=FIGURE_DPI)
    return buf.getvalue()


def write_run_summary(result: RunResult, result_path: Path, paths: Sequence[Path],
                      trace: RunTrace | None, scene: "SceneFile | None") -> RunResult:
    """Draw the run's summary and write it to every one of ``paths``, atomically
    (:func:`explore.io.write_bytes`). ``result.json`` (at ``result_path``) is already
    written and names ``paths`` in ``extra.summary_png``; a drawing or writing error is
    logged as a warning, and ``result.json`` is written again with ``extra.summary_png``
    (the files that were written) and ``extra.summary_png_warning``. Returns ``result``."""
    t0 = time.perf_counter()
    written: list[str] = []
    try:
        objects = scene_outlines(scene) if scene is not None else []
        fig = build_summary_figure(result.to_dict(), trace, objects)
        data = render_png(fig)
        for p in paths:
            write_bytes(Path(p), data)
            written.append(str(p))
    except Exception as exc:  # a picture that fails must not cost the run its result
        msg = f"{SUMMARY_PNG} not drawn: {type(exc).__name__}: {exc}"
        log.warning("%s", msg, exc_info=log.isEnabledFor(logging.DEBUG))
        result.extra["summary_png"] = written
        result.extra["summary_png_warning"] = msg
        try:
            write_result_json(result_path, result.to_dict())
        except Exception:  # the first result.json stays (it names the picture that failed)
            log.exception("writing %s again with the warning failed", result_path)
        return result
    log.info("%s drawn in %.2f s", ", ".join(written), time.perf_counter() - t0)
    return result
