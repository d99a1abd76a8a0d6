"""Edge primitives: fit_edge ends at a corner the tactile image saw; step_along_edge rolls
a step the arm cannot reach about the edge; a scan touch on the pad's trailing border is the
face's border; imprint edges count where they stay put; zero_force_align stops where its
force loop has lost the arm. Depart is tested in ``test_edge_depart.py``, the scan, place and
configuration changes where the arm cannot reach or follow in ``test_edge_reach.py``."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from explore.haptic.fusion import Contact, ContactKind
from skills.primitives import FitEdge, FitEdgeParams, PrimitiveStatus

from ._edge_helpers import _contact, _run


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
    step takes that pose and later steps approach along its normal. At 1 m no roll
    reaches: the error names the rolls tried."""
    import math

    from explore.errors import UnreachablePoseError
    from explore.haptic.motion import ArmModel
    from explore.testing import padded_urdf
    from skills.geometry import pad_pose_touching
    from skills.primitives import StepAlongEdge, StepParams

    model = ArmModel(padded_urdf("iiwa")[0], "pad_surface")
    q0 = np.deg2rad([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
    d = np.array([0.0, 1.0, 0.0])
    R = np.column_stack([d, np.cross([0.0, 0.0, -1.0], d), [0.0, 0.0, -1.0]])
    ctx = SimpleNamespace(model=model, robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=q0)),
                          controller=SimpleNamespace(commanded_pose=model.fk(q0)))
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
        prim._reachable(ctx, run, R, np.zeros(2), np.array([1.0, 0.0, 0.25]), d)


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


def _imprint(edge_y: float):
    """Tactile features of a pressed surface on the pad's +y side bounded by a straight edge
    along x at ``edge_y`` (pad frame)."""
    from explore.haptic.tactile import ContactType, TactileFeatures

    class Imprint(TactileFeatures):
        boundary_edges = ()      # one straight edge, as the fields say

    f = object.__new__(Imprint)
    for k, v in dict(in_contact=True, contact_type=ContactType.EDGE, edge_direction=np.array([1.0, 0.0]),
                     edge_surface_normal=np.array([0.0, 1.0]), edge_point_m=np.array([0.0, edge_y]),
                     sides=np.ones(4, dtype=bool), corner_m=None).items():
        setattr(f, k, v)
    return f


@pytest.mark.parametrize("stays", [True, False])
def test_an_imprint_edge_counts_only_where_it_stays_put_in_the_world(stays: bool) -> None:
    """After a face touch the pad (normal down, over a face at z = 0.2) sees a boundary 4 mm
    to its −y side; it moves 6 mm towards it for a second look: a border of the world is then
    seen 6 mm further along the pad's y, on the same world line (edge_seen); a boundary that
    moved with the pad (a pad not flush on the face) is dropped, and the second look becomes
    the next candidate."""
    from explore.types import Pose
    from skills.edge_search import _SCAN, CONFIRM_SHIFT_M, ScanUpdate, ScanUpdateParams

    run, _ = _run([])
    n = np.array([0.0, 0.0, 1.0])
    R_down = np.array([1.0, 0.0, 0.0, 0.0])              # pad x = world x, pad y = −world y
    pad = Pose(np.array([0.3, 0.05, 0.2]), R_down)
    run.scratch[_SCAN] = {"normal": n, "direction": np.array([0.0, -1.0, 0.0]), "face_point": pad.position + 0.01 * n,
                          "face_contacts": [np.array([0.3, 0.05, 0.2])], "start": pad.position.copy()}
    ctx = SimpleNamespace(controller=SimpleNamespace(commanded_pose=pad))

    def touch(pose: Pose, edge_y: float) -> list[str]:
        run.events.clear()
        run.last_found = True
        run.contact = Contact(0.0, ContactKind.TS, pose.position.copy(), -n, 3.0, np.zeros(2), 0.001, True, {})
        run.last_tactile, run.last_tool_pose = _imprint(edge_y), pose
        ctx.controller.commanded_pose = pose
        assert ScanUpdate(ScanUpdateParams()).tick(ctx, run) is PrimitiveStatus.DONE
        return list(run.events)

    assert touch(pad, -0.004) == ["confirm"]               # the boundary 4 mm to the pad's −y
    shift = run.scratch[_SCAN]["confirm"]["shift"]
    np.testing.assert_allclose(shift, [0.0, CONFIRM_SHIFT_M, 0.0], atol=1e-12)   # towards it (world +y)
    moved = Pose(pad.position + shift, R_down)
    second = -0.004 + CONFIRM_SHIFT_M if stays else -0.004
    events = touch(moved, second)
    if stays:
        assert events == ["edge_seen"]
        edge = run.scratch[_SCAN]["edge"]
        assert edge["source"] == "imprint"
        assert edge["point"][1] == pytest.approx(0.054, abs=1e-9)   # the world line y = 0.054
    else:
        assert events == ["confirm"] and run.values["scan_rejected_imprints"] == 1


@pytest.mark.parametrize("fresh", [False, True])
def test_a_levelled_touch_counts_its_imprint_edges_afresh(fresh: bool) -> None:
    """No face touch yet and the imprint-edge candidates used up (every boundary moved with a
    pad not flush on the face): the touch is ``unconfirmed``. Levelled on the face
    (find_edge's state ``level``), ``fresh_candidates`` looks at its boundary as a new
    candidate (``confirm``), since the ones before said nothing about a flush pad."""
    from explore.types import Pose
    from skills.edge_search import _SCAN, MAX_CANDIDATES, ScanUpdate, ScanUpdateParams

    run, _ = _run([])
    pad = Pose(np.array([0.3, 0.05, 0.2]), np.array([1.0, 0.0, 0.0, 0.0]))
    run.scratch[_SCAN] = {"candidates": MAX_CANDIDATES, "recentred": True}   # re-centred on it before
    ctx = SimpleNamespace(controller=SimpleNamespace(commanded_pose=pad))
    run.last_found = True
    run.contact = Contact(0.0, ContactKind.TS, pad.position.copy(), np.array([0.0, 0.0, 1.0]), 3.0, np.zeros(2),
                          0.001, True, {})
    run.last_tactile, run.last_tool_pose = _imprint(-0.004), pad
    assert ScanUpdate(ScanUpdateParams(fresh_candidates=fresh)).tick(ctx, run) is PrimitiveStatus.DONE
    assert run.events == (["confirm"] if fresh else ["unconfirmed"])


# two tactile images traced on a drawn pose (bench edge_anywhere, seed 0, pose 13, iiwa; kPa,
# rows along y, columns along x, travel towards +x): a line whose load tapers towards the
# leading side (the pad pressing its trailing half harder, the imprint crossing from row 3 to
# row 4) and a line that ends on the pad (the box's corner: nothing past column 8)
_TAPERED_KPA = [
    [0.0] * 14,
    [0.0] * 14,
    [3.8, 3.4, 2.9, 2.2, 1.5, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [48.9, 44.2, 37.6, 30.5, 21.3, 10.5, 3.2, 2.9, 3.0, 2.9, 2.7, 2.4, 2.0, 1.5],
    [3.7, 3.4, 3.9, 18.3, 25.9, 31.2, 34.9, 37.6, 38.6, 37.8, 35.3, 31.3, 25.6, 19.0],
    [0.0, 0.0, 0.0, 1.2, 1.9, 2.3, 2.7, 2.9, 2.9, 2.9, 2.8, 2.4, 1.9, 1.4],
]
_ENDING_KPA = [row[::-1] for row in [
    [0.0] * 14,
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.3, 4.3, 4.0, 3.7, 3.3],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 4.3, 60.1, 60.5, 56.2, 51.8, 47.6],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.4, 48.8, 53.0, 53.9, 54.5, 55.2],
    [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.4, 3.7, 3.8, 3.9, 4.0],
    [0.0] * 14,
]]


@pytest.mark.parametrize("image,is_corner", [(_TAPERED_KPA, False), (_ENDING_KPA, True)])
def test_a_corner_needs_the_line_to_end_on_the_pad_not_to_taper(image, is_corner) -> None:
    """A line whose load falls towards the leading side to 40 % of the trailing side's is
    no corner (it runs on past the pad: the false corner of a reported edge 48 mm long on a
    319 mm edge); one that drops to nothing inside the pad is."""
    from explore.haptic.tactile import features_from_pressure
    from explore.types import Pose
    from sim.sensor_files import load_sensor_file
    from skills.primitives import tactile_corner

    spec = load_sensor_file("wts0614").tactile
    f = features_from_pressure(1e3 * np.asarray(image), spec)
    pt = tactile_corner(f, Pose(np.zeros(3)), spec, 1.0, min_columns=3, margin_taxels=1.0, zmp_tol_m=0.0025)
    assert (pt is not None) is is_corner
    if is_corner:  # five covered columns from the trailing side: the end 7 mm before the centre
        assert float(pt[0]) == pytest.approx(-0.5 * spec.cols * spec.pitch_m + 5 * spec.pitch_m, abs=0.002)


def test_zero_force_align_stops_where_its_force_loop_has_lost_the_arm() -> None:
    """The force past twice the set force while the arm does not follow its command (the IK's
    residual above 0.5 mm, or the Jacobian's smallest singular value below the controller's
    threshold: a joint at its limit, a singularity on the way to level): the alignment holds
    at once, raises not_aligned and align_blocked and says where and which way it was
    turning. A lag alone (a singularity passed at the set force) or the force alone (the arm
    following, the loop backing off) does not stop it."""
    from skills.primitives import ZeroForceAlign, ZeroForceAlignParams

    def align(residual, force, sigma=0.1, ticks=50):
        clock = {"t": 0.0}
        calls: list[str] = []
        kin = SimpleNamespace(force_n=force(0.0), contact_wrench=SimpleNamespace(torque=np.array([0.02, 0.0, 0.0])),
                              cop_m=np.array([0.0, 0.004]), in_contact=True)
        state = SimpleNamespace(normal_force_n=force(0.0), kinesthetic=kin)
        controller = SimpleNamespace(
            mode="position", ik_residual=lambda: residual(clock["t"]), singular_value=sigma,
            singular_value_threshold=0.06, commanded_twist=np.array([0, 0, 0, 0.1, 0, 0.0]),
            reset=lambda: calls.append("reset"), hold=lambda: calls.append("hold"),
            set_twist=lambda *a, **k: calls.append("twist"))
        ctx = SimpleNamespace(controller=controller, time_s=lambda: clock["t"], force_limit_n=20.0,
                              haptic=SimpleNamespace(state=state),
                              robot=SimpleNamespace(tool_pose=lambda: SimpleNamespace(position=np.array([0.5, 0.0, 0.2]))))
        run, _ = _run([])
        prim = ZeroForceAlign(ZeroForceAlignParams(force_n=3.0, max_time_s=5.0))
        prim.start(ctx, run)
        for _ in range(ticks):
            state.normal_force_n = kin.force_n = force(clock["t"])
            if prim.tick(ctx, run) is PrimitiveStatus.DONE:
                break
            clock["t"] += 0.001
        return run, clock["t"], calls

    rising = lambda t: 3.0 + 400.0 * t  # noqa: E731  (3 N, then 0.4 N per ms)
    for residual, sigma in ((lambda t: (1e-3, 0.0), 0.1), (lambda t: (0.0, 0.0), 0.01)):
        run, t, calls = align(residual, rising, sigma)
        assert "align_blocked" in run.events and "not_aligned" in run.events
        assert t == pytest.approx(0.0075, abs=1.1e-3) and calls[-1] == "hold"  # the first tick above 6 N
        blocked = run.values["align_blocked"]
        assert blocked["force_n"] > 6.0 and blocked["turning"] == pytest.approx([0.1, 0.0, 0.0])
    assert run.values["align_blocked"]["singular_value"] == pytest.approx(0.01)
    for residual, force in ((lambda t: (2e-3, 0.0), lambda t: 3.0), (lambda t: (0.0, 0.0), rising)):
        run, t, calls = align(residual, force)
        assert "align_blocked" not in run.events and "hold" not in calls and t > 0.045


# a line along the pad across every column (rows 2-3 of the 6): the edge runs on past both ends
_RUNNING_KPA = [[0.0] * 14, [0.0] * 14, [40.0] * 14, [38.0] * 14, [0.0] * 14, [0.0] * 14]


@pytest.mark.parametrize("image,under", [(_RUNNING_KPA, True), (_ENDING_KPA, False), (None, False)])
def test_a_sideways_press_ends_the_edge_only_where_the_tactile_image_does_not_run_on(image, under) -> None:
    """Panda, box edge tilted 20° (bench edge_anywhere seed 0, pose 12): the pad, rolled to
    24° off the side face, met that face with its side mid-edge — 7 N across the pad at 3 N
    along it, an ``oblique`` press — and the track took it for the edge's end: a reported
    edge of 140 mm on a 353 mm edge (a false success). ``edge_under_pad`` tells that press
    from one at the end: with the edge's line imprint running on past the pad's leading
    side it raises ``edge_under_pad`` (the press's contact is recorded, the track goes on);
    a line that ends on the pad (the corner) or no imprint is an end."""
    from explore.haptic.tactile import features_from_pressure
    from explore.types import Pose
    from sim.sensor_files import load_sensor_file
    from skills.primitives import EdgeUnderPad, EdgeUnderPadParams

    spec = load_sensor_file("wts0614").tactile
    pose = Pose(np.array([0.07, 0.0, 0.2]))
    f, c = None, None
    if image is not None:
        f = features_from_pressure(1e3 * np.asarray(image), spec)
        feats = {"tactile": f.as_dict()}
        c = Contact(0.0, ContactKind.TS, np.array([0.07, 0.0, 0.2]), np.array([0.0, 0.0, 1.0]), 3.0,
                    np.zeros(2), 0.001, True, feats)
    state = SimpleNamespace(contact=c, tactile=f, tool_pose=pose)
    ctx = SimpleNamespace(haptic=SimpleNamespace(state=state), robot=SimpleNamespace(tactile_spec=spec))
    run, _ = _run([_contact(x, ContactKind.TS) for x in (0.03, 0.05)])   # travel towards +x
    assert EdgeUnderPad(EdgeUnderPadParams()).tick(ctx, run) is PrimitiveStatus.DONE
    assert ("edge_under_pad" in run.events) is under
    assert run.values.get("oblique_edge_contacts", 0) == int(under)
