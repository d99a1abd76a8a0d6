"""Edge primitives: fit_edge ends at a corner the tactile image saw; step_along_edge rolls
a step the arm cannot reach about the edge."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from explore.haptic.fusion import AlignmentTracker, Contact, ContactKind
from skills.base import ShapeEstimate, SkillOutputs
from skills.primitives import FitEdge, FitEdgeParams, PrimitiveStatus, SkillRun

PAD = (0.0536, 0.0264)


def _contact(x: float, kind: ContactKind, y: float = 0.0) -> Contact:
    feats = {} if kind is ContactKind.FTS else {"tactile": {"contact_type": "edge", "edge_direction": [1.0, 0.0]}}
    return Contact(0.0, kind, np.array([x, y, 0.2]), np.array([0.0, 0.0, 1.0]), 5.0, np.zeros(2), 0.001,
                   True, feats)


def _run(contacts: list[Contact]) -> tuple[SkillRun, SimpleNamespace]:
    out = SkillOutputs()
    run = SkillRun("t", {}, out, AlignmentTracker(PAD, accept_unsafe=False), PAD, 0.0)
    ctx = SimpleNamespace(estimate=ShapeEstimate())
    for c in contacts:
        out.contacts.append(c)
        run.edge_contacts.append(c)
    return run, ctx


@pytest.mark.parametrize("use_corners", [True, False])
def test_contacts_past_a_tactile_corner_are_not_this_edge(use_corners: bool) -> None:
    """An edge from x = 0 to 0.15 m, both ends seen by the tactile sensor; two FTS-contacts
    in line with it 8 and 15 mm past its far end (the pad's border on the next edge at the
    box's corner). With the corners they are dropped and the segment ends at the corner;
    a corner that is no tactile observation (the contact was lost) does not cut."""
    cs = [_contact(x, ContactKind.TS, y=0.0005 * (-1) ** i) for i, x in enumerate(np.arange(0.01, 0.15, 0.02))]
    cs += [_contact(0.158, ContactKind.FTS), _contact(0.165, ContactKind.FTS)]
    run, ctx = _run(cs)
    run.add_corner(ctx, np.array([0.0, 0.0, 0.2]), "ts")
    run.add_corner(ctx, np.array([0.15, 0.0, 0.2]), "ts")
    prim = FitEdge(FitEdgeParams(use_corners=use_corners))
    assert prim.tick(ctx, run) is PrimitiveStatus.DONE
    e = run.outputs.edges[-1]
    ends = sorted([e["start"][0], e["end"][0]])
    if use_corners:
        assert ends == pytest.approx([0.0, 0.15], abs=1e-3)
        assert e["n_contacts"] == len(cs) - 2 and e["evidence"]["beyond_corners"] == 2
    else:
        assert ends[1] == pytest.approx(0.165, abs=1e-3)
        assert e["evidence"]["beyond_corners"] == 0
    # the same far end marked where the contact was lost is no observation of the end
    run2, ctx2 = _run(cs)
    run2.add_corner(ctx2, np.array([0.15, 0.0, 0.2]), "no_contact")
    assert FitEdge(FitEdgeParams()).tick(ctx2, run2) is PrimitiveStatus.DONE
    assert max(run2.outputs.edges[-1]["start"][0], run2.outputs.edges[-1]["end"][0]) == pytest.approx(0.165, abs=1e-3)


def test_a_step_out_of_reach_is_taken_rolled_about_the_edge_and_the_roll_is_kept() -> None:
    """An edge along y at x = 0.83 m, pad face down: the iiwa cannot put the pad there
    level, but rolled 10° about the edge (the normal tipped towards the robot) it can; the
    step takes that pose and later steps approach along its normal. At 0.9 m no roll
    reaches: the error names the rolls tried."""
    import math

    from explore.errors import UnreachablePoseError
    from explore.haptic.motion import ArmModel
    from explore.testing import padded_urdf
    from skills.geometry import pad_pose_touching
    from skills.primitives import StepAlongEdge, StepParams

    model = ArmModel(padded_urdf("iiwa")[0], "pad_surface")
    q0 = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
    ctx = SimpleNamespace(model=model, robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=q0)))
    d = np.array([0.0, 1.0, 0.0])
    R = np.column_stack([d, np.cross([0.0, 0.0, -1.0], d), [0.0, 0.0, -1.0]])
    prim = StepAlongEdge(StepParams())
    run, _ = _run([])
    with pytest.raises(UnreachablePoseError):  # the level pose itself is out of reach
        model.ik(pad_pose_touching(R, np.zeros(2), [0.83, 0.0, 0.25], prim.p.clearance_m), q0=q0)
    pose = prim._reachable(ctx, run, R, np.zeros(2), np.array([0.83, 0.0, 0.25]), d)
    tilt = math.degrees(math.acos(float(np.clip(-pose.R[2, 2], -1.0, 1.0))))
    assert tilt == pytest.approx(10.0, abs=1e-6)
    assert run.approach_w is not None and np.allclose(run.approach_w, pose.R[:, 2])
    assert run.values["step_rolls_deg"] and abs(run.values["step_rolls_deg"][0]) == 10.0
    with pytest.raises(UnreachablePoseError, match="also rolled"):
        prim._reachable(ctx, run, R, np.zeros(2), np.array([0.9, 0.0, 0.25]), d)


@pytest.mark.parametrize("offset_y,expected", [(-0.013, "edge_seen"), (0.013, "not_face")])
def test_a_scan_touch_on_the_pads_trailing_border_is_the_faces_border(offset_y: float, expected: str) -> None:
    """The scan runs along +y over a face at z = 0.2 (normal +z); after a face touch the pad
    moves on past the border and only its blind border meets something: on the trailing
    border (towards the face) that is the face's border, the edge there, across the scan;
    on the leading border it is no face and no miss."""
    from explore.types import Pose
    from skills.edge_search import _SCAN, ScanUpdate, ScanUpdateParams

    run, _ = _run([])
    d, n = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])
    pad = Pose(np.array([0.3, 0.05, 0.2]), np.array([1.0, 0.0, 0.0, 0.0]))   # normal down
    run.scratch[_SCAN] = {"normal": n, "direction": d, "face_point": np.array([0.3, 0.03, 0.21]),
                          "face_contacts": [np.array([0.3, 0.03, 0.2])], "start": np.array([0.3, 0.0, 0.21])}
    run.last_found = True
    run.contact = Contact(0.0, ContactKind.FTS, np.array([0.3, 0.05 + offset_y, 0.2005]), -n, 2.0,
                          np.array([0.0, offset_y]), 0.002, True, {"side": "+y"})
    run.last_tool_pose = pad
    ctx = SimpleNamespace(controller=SimpleNamespace(commanded_pose=pad))
    assert ScanUpdate(ScanUpdateParams()).tick(ctx, run) is PrimitiveStatus.DONE
    assert expected in run.events
    if expected == "edge_seen":
        edge = run.scratch[_SCAN]["edge"]
        assert edge["source"] == "border"
        assert edge["point"] == pytest.approx([0.3, 0.037, 0.2], abs=1e-9)   # on the face's plane
        assert abs(float(edge["direction"] @ d)) < 1e-9 and edge["outward"] @ d == pytest.approx(1.0)
