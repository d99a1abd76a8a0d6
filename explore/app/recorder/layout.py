"""The recording's default viewer layout (blueprint): the 3-D scene over the tree panel | the
tactile image, the wrench plots and the text log."""
from __future__ import annotations

import rerun.blueprint as rrb

from explore.app.recorder.timeline import TIMELINE


def default_blueprint(robot_name: str = "robot") -> rrb.Blueprint:
    """Default layout: 3-D scene over the tree panel (the tree's status, its graph, the
    skills' state transitions) | tactile image, wrench plots, text log. ``robot_name``: the
    URDF's robot name (its collision geometries are hidden); the contacts are shown with the
    visible time range ``(-inf, cursor]``."""
    always = rrb.VisibleTimeRanges([rrb.VisibleTimeRange(
        TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
        end=rrb.TimeRangeBoundary.cursor_relative())])
    name = robot_name
    scene = rrb.Spatial3DView(
        name="scene",
        origin="/",
        contents=[
            "+ /world/**",
            "+ /tf_static",
            "- /world/pad/tactile",
            f"- /world/robot/{name}/collision_geometries/**",
        ],
        overrides={
            "/world/contacts": always,
            "/world/contacts/ts": always,
            "/world/contacts/fts": always,
            "/world/contacts/unsafe": always,
        },
    )
    side = rrb.Vertical(
        rrb.Spatial2DView(name="tactile (raw counts)", origin="/world/pad/tactile"),
        rrb.TimeSeriesView(name="force [N]", origin="/plots/force"),
        rrb.TimeSeriesView(name="torque [N·m]", origin="/plots/torque"),
        rrb.TimeSeriesView(name="normal force [N], scores",
                           contents=["/plots/normal_force", "/plots/scores/**"]),
        rrb.Tabs(
            rrb.TextLogView(name="log", origin="/log"),
            rrb.TextDocumentView(name="estimate", origin="/estimate"),
            rrb.TimeSeriesView(name="radius [m]", origin="/plots/estimate"),
        ),
        row_shares=[2, 2, 2, 2, 2],
    )
    tree = rrb.Tabs(
        rrb.TextDocumentView(name="tree", origin="/tree/status"),
        rrb.GraphView(name="tree graph", origin="/tree/graph"),
        rrb.TextLogView(name="skill transitions", origin="/tree"),
    )
    return rrb.Blueprint(rrb.Horizontal(rrb.Vertical(scene, tree, row_shares=[3, 2]), side,
                                        column_shares=[3, 2]),
                         collapse_panels=False)
