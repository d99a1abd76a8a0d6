"""The run's picture (``explore.app.summary_png``) and its time series (``explore.app.trace``):
the figure's artists against the data drawn, the shipped scenes' outlines, and real short
runs (``explore run --png``; a drawing failure; a batch episode writes none)."""
from __future__ import annotations

import json
import math
import struct
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from explore.app import summary_png
from explore.app.summary_png import (
    FIGURE_SIZE_PX,
    SUMMARY_PNG,
    build_summary_figure,
    contact_kind,
    render_png,
    scene_outlines,
)
from explore.app.trace import Activity, RunTrace

TAP_PLAN = Path(__file__).resolve().parents[2] / "examples" / "plans" / "tap_the_box.yaml"


# ------------------------------------------------------------------------------ helpers
def _contact(t: float, p: tuple[float, float, float], kind: str = "TS", bound: str | None = None,
             safe: bool = True, force_n: float = 8.0) -> dict[str, Any]:
    return {"time_s": t, "kind": kind, "position_w": list(p), "normal_w": [0.0, 0.0, 1.0],
            "force_n": force_n, "position_pad_m": [0.0, 0.0], "sigma_m": 0.001, "safe": safe,
            "features": {"border_bound": bound} if bound else {}, "tool_pose": {}}


def _axes(fig: Any) -> dict[str, Any]:
    return {ax.get_gid(): ax for ax in fig.axes}


def _offsets(ax: Any, gid: str) -> np.ndarray:
    pts = [np.asarray(c.get_offsets()) for c in ax.collections if c.get_gid() == gid]
    return np.vstack(pts) if pts else np.zeros((0, 2))


def _lines(ax: Any, gid: str) -> list[Any]:
    return [ln for ln in ax.lines if ln.get_gid() == gid]


def _png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


SYNTHETIC = {
    "status": "degraded", "plan": "synthetic", "seed": 4, "reason": None,
    "degraded_reasons": ["safety trip in find_edge (state press) at 3.000 s: F/T force 25 N over the 20 N "
                         "limit; the pad was pressed onto the box's face for too long"] * 2,
    "contacts": [_contact(1.0, (0.49, -0.10, 0.25)), _contact(1.5, (0.49, -0.05, 0.25), safe=False),
                 _contact(2.0, (0.49, 0.00, 0.25)), _contact(2.5, (0.49, 0.05, 0.24), bound="left"),
                 _contact(3.0, (0.49, 0.08, 0.24), bound="right"), _contact(3.5, (0.50, 0.10, 0.23), kind="FTS")],
    "estimates": {"edges": [{"start": [0.49, -0.15, 0.25], "end": [0.49, 0.15, 0.25], "source": "a"},
                            {"points": [[0.5, 0.0, 0.2], [0.51, 0.01, 0.2], [0.52, 0.03, 0.2]], "source": "b"}],
                  "corners": [[0.49, 0.15, 0.25], [0.49, -0.15, 0.25]], "values": {}},
    "alignment": {"xy_local": 7.0, "z_local": None},
    "timings": {"sim_time_s": 2.0, "wall_time_s": 3.0}, "max_force_n": 9.0,
    "safety_trips": [{"time_s": 1.2}], "extra": {"force_limit_n": 20.0},
}


# --------------------------------------------------------------------------- the trace
class _Leaf:
    """A tree tip as the trace reads it: a skill leaf holds a runner (the monitor's
    wrapper, ``inner`` the engine's, ``run.state_name``); a plain behaviour has none."""

    def __init__(self, name: str, state: str | None = None) -> None:
        self.name = name
        self.runner = (SimpleNamespace(inner=SimpleNamespace(run=SimpleNamespace(state_name=state)))
                       if state is not None else None)


def _state(t: float) -> SimpleNamespace:
    return SimpleNamespace(time_s=t, kinesthetic=SimpleNamespace(force_n=3.0 * t), normal_force_n=t,
                           tool_pose=SimpleNamespace(position=np.array([0.5 + 0.01 * t, 0.0, 0.3])))


def _scripted_trace() -> RunTrace:
    """2 s at 1 kHz: leaf L1 in state a (0-0.5 s) then b (0.5-1 s), then L2 (a behaviour,
    no state); scores from 1 s on (xy_local 5, z_local not yet known)."""
    trace = RunTrace(rate_hz=30.0)
    l1 = _Leaf("L1", "a")
    l2 = _Leaf("L2")
    for k in range(2000):
        t = k / 1000.0
        leaf = l1 if t < 1.0 else l2
        if l1.runner is not None and t >= 0.5:
            l1.runner.inner.run.state_name = "b"
        trace.note_leaf(t, leaf)
        trace.observe(_state(t), {"xy_local": 5.0, "z_local": None} if t >= 1.0 else {})
    trace.finish(2.0)
    return trace


def test_trace_samples_at_its_rate_and_follows_leaves_and_states_every_tick() -> None:
    trace = _scripted_trace()
    assert len(trace.t_s) == 60  # 30 Hz over 2 s of 1 kHz ticks
    assert all(b - a == pytest.approx(1 / 30, abs=1.1e-3) for a, b in zip(trace.t_s, trace.t_s[1:], strict=False))
    assert trace.force_n == [3.0 * t for t in trace.t_s]
    assert trace.pad_xyz_m[-1] == pytest.approx((0.5 + 0.01 * trace.t_s[-1], 0.0, 0.3))
    first = next(i for i, t in enumerate(trace.t_s) if t >= 1.0)
    xy = trace.scores["xy_local"]
    assert len(xy) == len(trace.t_s) and all(math.isnan(v) for v in xy[:first]) and set(xy[first:]) == {5.0}
    assert all(math.isnan(v) for v in trace.scores["z_local"])
    assert trace.activities == [Activity(0.0, 0.5, "L1", "a"), Activity(0.5, 1.0, "L1", "b"),
                                Activity(1.0, 2.0, "L2", None)]
    assert trace.leaf_spans() == [Activity(0.0, 1.0, "L1", None), Activity(1.0, 2.0, "L2", None)]


# -------------------------------------------------------------------------- the figure
def test_views_draw_a_marker_per_contact_by_kind_an_edge_line_per_edge_and_the_corners() -> None:
    fig = build_summary_figure(SYNTHETIC, _scripted_trace(), scene_outlines(_load_scene("default")))
    axes = _axes(fig)
    kinds = [contact_kind(c) for c in SYNTHETIC["contacts"]]
    assert kinds.count("TS") == 3 and kinds.count("bound") == 2 and kinds.count("FTS") == 1
    for name in ("view:top", "view:side"):
        ax = axes[name]
        for kind in ("TS", "bound", "FTS"):
            assert len(_offsets(ax, f"contacts:{kind}")) == kinds.count(kind), (name, kind)
        assert len(_offsets(ax, "contacts:unsafe")) == 1
        assert len(_lines(ax, "edge")) == 2
        assert len(_offsets(ax, "corners")) == 2
        assert any(p.get_gid() == "object:box_edge" for p in ax.patches)
    # the top view is x-y; the first edge runs along +y, so the side view looks along it: u = +x, z up
    ts = [c["position_w"] for c in SYNTHETIC["contacts"] if contact_kind(c) == "TS"]
    assert _offsets(axes["view:top"], "contacts:TS") == pytest.approx(np.array(ts)[:, :2])
    assert _offsets(axes["view:side"], "contacts:TS") == pytest.approx(np.array(ts)[:, [0, 2]])
    curve = _lines(axes["view:top"], "edge")[1]
    assert len(curve.get_xdata()) == 3  # a curve is drawn through its points
    title = fig._suptitle.get_text()
    assert title.startswith("plan synthetic  ·  status degraded  ·  seed 4")
    assert "reason: safety trip in find_edge" in title and max(len(s) for s in title.splitlines()) <= 120
    assert "contacts 6 (TS 3, bound 2, FTS 1)" in title and "edges 2" in title


def test_time_axes_draw_the_trace_force_scores_and_timeline() -> None:
    trace = _scripted_trace()
    axes = _axes(build_summary_figure(SYNTHETIC, trace, []))
    force = axes["force"]
    (mag,) = _lines(force, "force:magnitude")
    assert list(mag.get_ydata()) == trace.force_n and list(mag.get_xdata()) == trace.t_s
    assert _lines(force, "force:limit")[0].get_ydata()[0] == 20.0
    assert len(_lines(force, "trip")) == 1
    assert len(_offsets(force, "force:contacts:bound")) == 2
    scores = axes["scores"]
    assert [ln.get_gid() for ln in scores.lines] == ["score:xy_local"]  # z_local never had a value
    bars = {c.get_gid(): len(c.get_paths()) for c in axes["timeline"].collections}
    assert bars == {"timeline:leaf": 2, "timeline:state": 2}
    labels = {t.get_text() for t in axes["timeline"].texts}
    assert {"L1", "L2", "a", "b"} <= labels


def test_without_sampled_scores_the_final_alignment_is_drawn() -> None:
    axes = _axes(build_summary_figure(SYNTHETIC, None, []))
    (xy,) = axes["scores"].lines
    assert xy.get_gid() == "score:xy_local" and list(xy.get_ydata()) == [7.0]
    assert not _lines(axes["force"], "force:magnitude")  # no trace, no force series


def test_png_has_the_declared_size() -> None:
    data = render_png(build_summary_figure(SYNTHETIC, _scripted_trace(), []))
    assert _png_size(data) == FIGURE_SIZE_PX


def _load_scene(name: str) -> Any:
    from sim.scene import load_scene

    return load_scene(name)


def _hull_area(points2: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(points2).volume)


def test_scene_outlines_place_the_shapes_as_the_scene_file_does() -> None:
    table, box = scene_outlines(_load_scene("default"))
    assert table.table and table.name == "table" and box.name == "box_edge"
    (solid,) = box.solids
    # box_edge 0.12 x 0.30 x 0.15 on the table top (z 0.10) at (0.55, 0)
    assert solid.min(axis=0) == pytest.approx([0.49, -0.15, 0.1], abs=2e-4)
    assert solid.max(axis=0) == pytest.approx([0.61, 0.15, 0.25], abs=2e-4)
    assert len(box.lines) == 12
    from sim.scene import placed_objects

    scene = _load_scene("table_profiles")
    outlines = {o.name: o for o in scene_outlines(scene)}
    for name, model, _pose in placed_objects(scene):
        prof = model.profile()
        # the top view of an upright prism: its convex pieces tile the profile
        area = sum(_hull_area(s[:, :2]) for s in outlines[name].solids)
        assert area == pytest.approx(prof.area, rel=0.02), name


# ------------------------------------------------------------------------- real runs
def test_explore_run_writes_summary_png_and_the_png_copy(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    from explore.app.cli import main

    figures: list[Any] = []
    build = summary_png.build_summary_figure

    def keep(*args: Any, **kwargs: Any) -> Any:
        figures.append(fig := build(*args, **kwargs))
        return fig

    monkeypatch.setattr(summary_png, "build_summary_figure", keep)
    out, copy = tmp_path / "run", tmp_path / "pictures" / "tap.png"
    code = main(["run", str(TAP_PLAN), "--max-sim-time", "5", "--no-record", "-q", "--out", str(out),
                 "--png", str(copy)])
    assert code == 0, capsys.readouterr()
    assert f"{out / SUMMARY_PNG}, {copy}" in capsys.readouterr().out
    result = json.loads((out / "result.json").read_text())
    assert result["extra"]["summary_png"] == [str(out / SUMMARY_PNG), str(copy)]
    assert "summary_png_warning" not in result["extra"]
    data = (out / SUMMARY_PNG).read_bytes()
    assert _png_size(data) == FIGURE_SIZE_PX and copy.read_bytes() == data
    from matplotlib.image import imread

    assert imread(out / SUMMARY_PNG).shape[:2] == (FIGURE_SIZE_PX[1], FIGURE_SIZE_PX[0])
    (fig,) = figures
    axes = _axes(fig)
    assert result["counts"]["ts"] >= 1
    for name in ("view:top", "view:side"):
        n = {k: len(_offsets(axes[name], f"contacts:{k}")) for k in ("TS", "bound", "FTS")}
        assert n["TS"] + n["bound"] == result["counts"]["ts"] and n["FTS"] == result["counts"]["fts"]
        assert len(_lines(axes[name], "edge")) == len(result["estimates"]["edges"])
    (mag,) = _lines(axes["force"], "force:magnitude")
    sim_s = result["timings"]["sim_time_s"]
    assert len(mag.get_xdata()) == pytest.approx(30 * sim_s, abs=2)  # sampled at 30 Hz
    assert max(mag.get_ydata()) == pytest.approx(result["max_force_n"], rel=0.25)
    assert {"tap_twice", "approach", "press"} <= {t.get_text() for t in axes["timeline"].texts}
    assert not list(out.glob(".*.tmp")) and not list(copy.parent.glob(".*.tmp"))


def test_no_png_writes_only_the_png_file(tmp_path: Path) -> None:
    """``explore run default --png FILE`` (the README's), short, and with ``--no-png``."""
    from explore.app.cli import main

    out, fig = tmp_path / "run", tmp_path / "fig" / "run.png"
    assert main(["run", "default", "--png", str(fig), "--no-png", "--max-sim-time", "0.2", "--no-record",
                 "-q", "--out", str(out)]) == 1  # a timeout
    assert _png_size(fig.read_bytes()) == FIGURE_SIZE_PX
    assert not (out / SUMMARY_PNG).exists()
    assert json.loads((out / "result.json").read_text())["extra"]["summary_png"] == [str(fig)]


def test_a_drawing_failure_keeps_result_json_and_reports_the_warning(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture) -> None:
    from explore.app.run import RunOptions, run_plan

    def broken(*args: Any, **kwargs: Any) -> Any:
        raise ValueError("no ink")

    monkeypatch.setattr(summary_png, "build_summary_figure", broken)
    with caplog.at_level("WARNING", logger="explore.app.summary_png"):
        result = run_plan(TAP_PLAN, RunOptions(out_dir=tmp_path, record=False, max_sim_time_s=0.5,
                                               summary_png=True))
    on_disk = json.loads((tmp_path / "result.json").read_text())
    assert on_disk == result.to_dict()
    assert on_disk["status"] == "timeout" and on_disk["reason"] == "sim-time limit of 0.5 s reached"
    assert on_disk["timings"]["sim_time_s"] == pytest.approx(0.5, abs=0.01)
    warning = "summary.png not drawn: ValueError: no ink"
    assert on_disk["extra"]["summary_png_warning"] == warning and on_disk["extra"]["summary_png"] == []
    assert warning in caplog.text
    assert not (tmp_path / SUMMARY_PNG).exists() and not list(tmp_path.glob(".*.tmp"))


def test_a_batch_episode_writes_no_picture(tmp_path: Path) -> None:
    from explore.app.batch.sweep import plan_episode

    plan_episode(str(TAP_PLAN), str(tmp_path), max_sim_time_s=0.2)
    result = json.loads((tmp_path / "result.json").read_text())
    assert result["extra"]["summary_png"] == [] and not (tmp_path / SUMMARY_PNG).exists()


@pytest.mark.parametrize("args, words", [
    (["--png", ""], "argument --png: expected a non-empty path, got ''"),
    (["--png", "{dir}"], "--png: '{dir}' is a folder, expected a file name"),
    (["--png", "{file}/x.png"], "--png: '{file}' is a file, expected a folder"),
])
def test_bad_png_option_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str],
                                    words: str) -> None:
    from explore.app.cli import main

    f = tmp_path / "f.txt"
    f.write_text("x")
    sub = {"{dir}": str(tmp_path), "{file}": str(f)}

    def fill(s: str) -> str:
        for k, v in sub.items():
            s = s.replace(k, v)
        return s

    assert main(["run", "default", "--out", str(tmp_path / "o"), *[fill(a) for a in args]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and fill(words) in err[0]
