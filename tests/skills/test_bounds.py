"""Edge estimate and correction around bounds: TS-contacts cut off by the taxel array's side."""
from __future__ import annotations

import math

import numpy as np
import pytest

from explore.haptic.fusion import AlignmentTracker, Contact, ContactKind, as_border_bound
from explore.types import Pose
from skills.base import SkillOutputs
from skills.primitives import SkillRun, StepAlongEdge, StepParams

PAD = (0.0536, 0.0264)
HALF = PAD[1] / 2
# pad pressing down on an edge that runs along world x at y = 0.1: pad x = world x,
# pad y = world -y (a rotation of pi about x)
DOWN = (math.pi, 0.0, 0.0)


def pad_at(x: float, y: float) -> Pose:
    return Pose.from_xyz_rpy((x, y, 0.2), DOWN)


def contact(x_w: float, y_w: float, pose: Pose, tactile: dict | None = None) -> Contact:
    pad = pose.inverse().transform_point([x_w, y_w, 0.2])
    return Contact(time_s=0.0, kind=ContactKind.TS, position_w=[x_w, y_w, 0.2], normal_w=[0, 0, 1],
                   force_n=8.0, position_pad_m=pad[:2], sigma_m=0.0003, safe=True,
                   features={"tactile": tactile or {}}, tool_pose=pose)


def bound(x_w: float, pose: Pose, side: str = "+y") -> Contact:
    """A bound: the CoP clamped on the outermost row (8.3 mm) on ``side``."""
    s = 1.0 if side == "+y" else -1.0
    p = pose.transform_point([0.0, s * 0.0083, 0.0])
    return as_border_bound(contact(x_w, float(p[1]), pose), side, HALF, 0.0034)


def run_with(contacts: list[Contact]) -> SkillRun:
    run = SkillRun(name="t", params={}, outputs=SkillOutputs(), tracker=AlignmentTracker(PAD), pad_size_m=PAD,
                   start_time_s=0.0)
    run.edge_contacts = list(contacts)
    run.last_tool_pose = contacts[-1].tool_pose
    return run


def test_two_located_contacts_make_the_line_bounds_only_stand_in():
    # the pads stood 20 mm beside the edge (y = 0.12): their bounds lie 8.3 mm towards it
    bs = [bound(0.50, pad_at(0.50, 0.12)), bound(0.52, pad_at(0.52, 0.125))]
    located = [contact(0.55, 0.1, pad_at(0.55, 0.1)), contact(0.57, 0.1, pad_at(0.57, 0.1))]
    c, d = run_with(bs + located).edge_line()
    assert abs(c[1] - 0.1) < 1e-9 and abs(d[1]) < 1e-9 and abs(d[0]) == pytest.approx(1.0)
    # without bounds nothing changes: the weighted line through all contacts
    c2, d2 = run_with(located).edge_line()
    assert np.allclose(c, c2) and np.allclose(np.abs(d), np.abs(d2))


def test_one_located_contact_gives_the_line_along_its_imprint():
    bs = [bound(0.50, pad_at(0.50, 0.12)), bound(0.52, pad_at(0.52, 0.125))]
    # the imprint runs at 10 deg to the pad's x axis
    a = math.radians(10.0)
    one = contact(0.55, 0.1, pad_at(0.55, 0.1),
                  {"contact_type": "edge", "edge_direction": [math.cos(a), math.sin(a)]})
    c, d = run_with(bs + [one]).edge_line()
    assert np.allclose(c, one.position_w)
    assert math.degrees(math.acos(abs(float(d @ [1.0, 0.0, 0.0])))) == pytest.approx(10.0, abs=1e-6)
    # a located contact without an edge imprint: the weighted fit through all of them
    point = contact(0.55, 0.1, pad_at(0.55, 0.1), {"contact_type": "point", "edge_direction": None})
    c3, _ = run_with(bs + [point]).edge_line()
    assert abs(c3[1] - 0.1) < 1e-3  # dominated by the located contact's small sigma


@pytest.mark.parametrize("side", ["+y", "-y"])
def test_the_correction_after_a_bound_reaches_the_old_border_line(side):
    old = pad_at(0.50, 0.12)
    b = bound(0.50, old, side)
    run = run_with([b])
    step = StepAlongEdge(StepParams())
    s = 1.0 if side == "+y" else -1.0
    border = old.transform_point([0.0, s * HALF, 0.0])
    # a target centred on the bound's CoP (what the line through it would give) is short by
    # the distance from the outermost row to the pad border
    centre = b.position_w + np.array([0.01, 0.0, 0.0])
    shift = step._bound_shift(run, old.R, centre)
    assert shift is not None
    moved = centre + shift
    assert abs(moved[1] - border[1]) < 1e-9 and abs(moved[0] - centre[0]) < 1e-9
    assert float(np.linalg.norm(shift)) == pytest.approx(HALF - 0.0083)
    # a target already at or beyond that line is left alone; a located contact moves nothing
    assert step._bound_shift(run, old.R, moved + 0.002 * (moved - old.position) / np.linalg.norm(moved - old.position)) is None
    assert step._bound_shift(run_with([contact(0.5, 0.1, old)]), old.R, centre) is None
    # the margin goes beyond the line
    far = StepAlongEdge(StepParams(bound_margin_m=0.002))._bound_shift(run, old.R, centre)
    assert float(np.linalg.norm(far)) == pytest.approx(HALF - 0.0083 + 0.002)
