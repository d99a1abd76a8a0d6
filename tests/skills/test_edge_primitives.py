"""Edge primitives: fit_edge ends at a corner the tactile image saw; step_along_edge rolls
a step the arm cannot reach about the edge; a scan touch on the pad's trailing border is the
face's border; depart tilts where the arm does not reach straight back."""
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


def _depart_ctx(reach_x_max: float):
    """A controller at a pad pose pressing along +x (the pad's z), and an arm model that
    never reaches the straight line back from it and nothing farther than ``reach_x_max``
    from the origin."""
    from explore.errors import UnreachablePoseError
    from explore.types import Pose

    pad = Pose(np.array([0.8, 0.0, 0.3]), np.array([0.0, 0.7071068, 0.0, 0.7071068]))  # z along +x
    set_to: list = []

    class Model:
        calls = 0

        def ik(self, pose, q0=None, **kw):
            Model.calls += 1
            r = float(np.linalg.norm(pose.position))
            if abs(pose.position[1]) < 1e-6 and abs(pose.position[2] - 0.3) < 1e-6 and pose.position[0] < 0.8:
                raise UnreachablePoseError("straight back: out of reach")
            if r > reach_x_max:
                raise UnreachablePoseError("too far")
            return np.zeros(7)

        ik_lower, ik_upper = np.full(7, -3.0), np.full(7, 3.0)

    controller = SimpleNamespace(commanded_pose=pad, ik_residual=lambda: (0.0, 0.0), max_linear_speed_m_s=0.1,
                                 max_angular_speed_rad_s=1.0, set_target_pose=set_to.append,
                                 singular_value_threshold=0.0)
    ctx = SimpleNamespace(controller=controller, model=Model(), robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7))),
                          time_s=lambda: 0.0)
    return ctx, pad, set_to


def test_depart_tilts_where_the_arm_does_not_reach_straight_back() -> None:
    """Straight back along the pad normal is out of reach: the departure tilts 30 deg from
    it (towards the origin first), still leaving the surface by cos 30 of the distance."""
    from skills.primitives import Depart, DepartParams

    ctx, pad, set_to = _depart_ctx(reach_x_max=10.0)
    run, _ = _run([])
    Depart(DepartParams(distance_m=0.01)).start(ctx, run)
    target = set_to[-1]
    step = target.position - pad.position
    assert np.linalg.norm(step) == pytest.approx(0.01)
    assert float(step @ -pad.R[:, 2]) == pytest.approx(0.01 * np.cos(np.radians(30.0)))
    assert run.values["depart_tilted_deg"] == 30.0
    assert np.allclose(target.quat_xyzw, pad.quat_xyzw)


def test_depart_turns_the_pad_about_its_normal_where_no_way_back_as_it_is_is_followed(monkeypatch) -> None:
    """The wrist's last joint at its limit (bench Panda pose 3): the arm follows no departure
    with the pad as it is — straight or tilted — but one with the pad turned about its
    normal: straight back, parallel to the face, the smallest turn first."""
    from scipy.spatial.transform import Rotation

    import skills.primitives as sp
    from skills.primitives import Depart, DepartParams

    ctx, pad, set_to = _depart_ctx(reach_x_max=10.0)
    ctx.model.ik = lambda pose, q0=None, **kw: np.zeros(7)
    as_is = lambda pose: abs(abs(float(np.dot(pose.quat_xyzw, pad.quat_xyzw))) - 1.0) < 1e-9
    for mod in (sp.registry, sp.movement):   # the pose moves and departure call it
        monkeypatch.setattr(mod, "followable", lambda model, q, start, poses, **kw: not as_is(poses[-1]))
    run, _ = _run([])
    Depart(DepartParams(distance_m=0.01)).start(ctx, run)
    target = set_to[-1]
    assert target.position == pytest.approx(pad.position - 0.01 * pad.R[:, 2])
    turn = Rotation.from_matrix(pad.R.T @ target.R).as_rotvec(degrees=True)
    assert turn == pytest.approx([0.0, 0.0, 10.0], abs=1e-6)
    assert "depart_tilted_deg" not in run.values


def test_depart_rocks_the_pad_where_no_turn_about_its_normal_is_followed(monkeypatch) -> None:
    """A wrist joint at its limit after levelling (bench iiwa pose 17): no departure with the
    pad as it is or turned about its normal is followed; one with the pad rocked about its
    long side is, backed off so much farther that its sides stay as far off the face."""
    from scipy.spatial.transform import Rotation

    import skills.primitives as sp
    from skills.primitives import Depart, DepartParams

    ctx, pad, set_to = _depart_ctx(reach_x_max=10.0)
    ctx.model.ik = lambda pose, q0=None, **kw: np.zeros(7)

    def rocked(pose) -> bool:
        turn = Rotation.from_matrix(pad.R.T @ pose.R).as_rotvec()
        return abs(turn[0]) > 1e-6 or abs(turn[1]) > 1e-6

    for mod in (sp.registry, sp.movement):   # the pose moves and departure call it
        monkeypatch.setattr(mod, "followable", lambda model, q, start, poses, **kw: rocked(poses[-1]))
    run, _ = _run([])
    Depart(DepartParams(distance_m=0.01)).start(ctx, run)
    target = set_to[-1]
    turn = Rotation.from_matrix(pad.R.T @ target.R).as_rotvec(degrees=True)
    assert turn == pytest.approx([8.0, 0.0, 0.0], abs=1e-6)
    back = 0.01 + 0.5 * PAD[1] * np.sin(np.radians(8.0))
    assert target.position == pytest.approx(pad.position - back * pad.R[:, 2])
    # its sides (half the pad's width from the centre) are 1 cm off the face's plane
    side = target.position + target.R @ np.array([0.0, 0.5 * PAD[1], 0.0])
    assert float((side - pad.position) @ -pad.R[:, 2]) == pytest.approx(0.01, abs=1e-9)


def test_depart_fails_with_the_straight_error_where_no_way_back_is_reached() -> None:
    from explore.errors import UnreachablePoseError
    from skills.primitives import Depart, DepartParams

    ctx, _, _ = _depart_ctx(reach_x_max=0.0)
    run, _ = _run([])
    with pytest.raises(UnreachablePoseError, match="straight back"):
        Depart(DepartParams(distance_m=0.01)).start(ctx, run)


def test_depart_tilts_where_the_arm_reaches_straight_back_but_cannot_follow_there() -> None:
    """The straight target has a solution in another configuration (the IK with restarts
    finds it) but not from the joints now (the local IK the controller follows: a wrist
    joint at its limit): the departure tilts, one the arm follows."""
    from explore.errors import UnreachablePoseError
    from skills.primitives import Depart, DepartParams

    ctx, pad, set_to = _depart_ctx(reach_x_max=10.0)
    global_ik = ctx.model.ik

    def ik(pose, q0=None, restarts=20, **kw):
        p = pose.position
        if abs(p[1]) < 1e-6 and abs(p[2] - 0.3) < 1e-6 and p[0] < 0.8:  # on the straight line back
            if restarts == 0:
                raise UnreachablePoseError("not from here")
            return np.ones(7)
        return global_ik(pose, q0=q0, restarts=restarts, **kw)

    ctx.model.ik = ik
    run, _ = _run([])
    Depart(DepartParams(distance_m=0.01)).start(ctx, run)
    step = set_to[-1].position - pad.position
    assert run.values["depart_tilted_deg"] == 30.0
    assert float(step @ -pad.R[:, 2]) == pytest.approx(0.01 * np.cos(np.radians(30.0)))


def test_a_scan_step_keeps_the_smaller_turn_and_a_local_solution() -> None:
    """The scan's pad orientation may be either way round its normal: the one nearer the
    pad's orientation now comes first, and one the arm reaches from its joints now (no IK
    restarts: the path the controller follows) beats one reached only in another
    configuration (on a drawn box pose: joint 7 wound onto its limit, the arm went through
    a singularity and pushed the pad into the face)."""
    from explore.errors import UnreachablePoseError
    from explore.types import Pose
    from skills.edge_search import ScanStep

    now = Pose(np.array([0.5, 0.0, 0.3]), np.array([1.0, 0.0, 0.0, 0.0]))   # normal down
    flipped = now.R @ np.diag([-1.0, -1.0, 1.0])
    seen: list = []

    def ctx_with(local_ok):
        def ik(pose, q0=None, restarts=20):
            seen.append(restarts)
            near = float(np.trace(pose.R.T @ now.R)) > 0
            if restarts == 0 and not local_ok(near):
                raise UnreachablePoseError("not from here")
            return np.zeros(7)
        return SimpleNamespace(controller=SimpleNamespace(commanded_pose=now), model=SimpleNamespace(ik=ik),
                               robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7))))

    q = np.array([0.52, 0.0, 0.3])
    # asked for the half-turned orientation: the one as the pad is now comes first
    R = ScanStep._reachable_R(ctx_with(lambda near: True), q, flipped)
    np.testing.assert_allclose(R, now.R, atol=1e-12)
    # the nearer one is reached only with restarts, the other from here: the local one
    seen.clear()
    R = ScanStep._reachable_R(ctx_with(lambda near: not near), q, flipped)
    np.testing.assert_allclose(R, flipped, atol=1e-12)
    assert seen == [0, 0]


def test_a_retouch_the_arm_does_not_reach_goes_the_other_way_round_the_touch() -> None:
    """A first touch on no face plans a touch beside it, 0.6 pad lengths away from the robot,
    backed off 3 clearances along the approach; where the arm does not reach there it
    touches the other way round the first touch instead (the second retouch, used up), and
    where it does not reach that far back (bench iiwa pose 1: the pad high beside the
    robot's shoulder, IK residual 0.73 mm), from 1 clearance back — rather than failing with
    the IK error."""
    from explore.errors import UnreachablePoseError
    from explore.types import Pose
    from skills.edge_search import _SCAN, RETOUCHES, ScanStep, ScanStepParams, _retouch

    now = Pose(np.array([0.5, 0.0, 0.3]), np.array([1.0, 0.0, 0.0, 0.0]))   # normal down
    told: list = []

    def ctx_with(reach):
        def ik(pose, q0=None, **kw):
            if not reach(pose.position):
                raise UnreachablePoseError(f"not at {pose.position}")
            return np.zeros(7)
        controller = SimpleNamespace(commanded_pose=now, max_linear_speed_m_s=0.1, max_angular_speed_rad_s=1.0,
                                     set_target_pose=told.append)
        return SimpleNamespace(controller=controller, model=SimpleNamespace(ik=ik), time_s=lambda: 0.0,
                               robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7))))

    def first_touch():
        run, _ = _run([])
        run.params = {"toward": (0.0, 0.0, 0.0), "clearance_m": 0.01}
        scan = run.scratch.setdefault(_SCAN, {})
        scan.update(approach=np.array([0.0, 0.0, -1.0]), entry_R=now.R.copy())
        assert _retouch(run, scan, np.array([0.5, 0.0, 0.25]))
        return run

    # the robot at the origin: the first retouch lies at +x (away), the other at -x
    run, step = first_touch(), ScanStep(ScanStepParams())
    step.start(ctx_with(lambda p: p[0] < 0.51), run)
    assert step.waypoints[-1].position[0] == pytest.approx(0.5 - 0.6 * PAD[0])
    assert run.values["retouch_other_side"] and run.scratch[_SCAN]["retouches"] == RETOUCHES
    assert "stepped" in run.events
    # where the arm reaches the first, nothing changes
    run, step = first_touch(), ScanStep(ScanStepParams())
    step.start(ctx_with(lambda p: True), run)
    assert step.waypoints[-1].position[0] == pytest.approx(0.5 + 0.6 * PAD[0])
    assert "retouch_other_side" not in run.values and run.scratch[_SCAN]["retouches"] == 1
    # the pad backed off 3 cm is out of reach, 1 cm is not: from 1 cm, this side
    run, step = first_touch(), ScanStep(ScanStepParams())
    step.start(ctx_with(lambda p: p[2] < 0.32), run)
    assert told[-1].position[2] == pytest.approx(0.31) and step.waypoints[-1].position[0] == pytest.approx(0.5 + 0.6 * PAD[0])
    # neither side: the IK error
    run = first_touch()
    with pytest.raises(UnreachablePoseError):
        ScanStep(ScanStepParams()).start(ctx_with(lambda p: abs(p[0] - 0.5) < 0.01), run)


def _pad_down_ctx():
    """The pad 31 cm up, its normal down; an arm that reaches every pose (IK always solves);
    a controller stub that records the pose targets it is told."""
    from explore.types import Pose

    now = Pose(np.array([0.5, 0.0, 0.31]), np.array([1.0, 0.0, 0.0, 0.0]))   # normal down
    told: list = []
    controller = SimpleNamespace(commanded_pose=now, max_linear_speed_m_s=0.1, max_angular_speed_rad_s=1.0,
                                 singular_value_threshold=0.0, set_target_pose=told.append)
    ctx = SimpleNamespace(controller=controller, model=SimpleNamespace(ik=lambda pose, q0=None, **kw: np.zeros(7)),
                          time_s=lambda: 0.0, estimate=ShapeEstimate(),
                          robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7))))
    return now, ctx, told


def test_a_scan_the_arm_cannot_follow_on_turns_back_before_it_moves(monkeypatch) -> None:
    """The next scan point is reached (IK), but the straight way there is one the arm does
    not follow from its configuration and no lifted way round it is found (bench Panda pose
    6: the scan towards the robot, then 'the arm cannot follow (IK residual 5.4 mm)'): the
    scan turns to the face's opposite border from its first touch instead of failing; once
    turned, the way is tried as it is (the arm fails to follow, with the residual)."""
    import skills.primitives as sp
    from skills.edge_search import _SCAN, ScanStep, ScanStepParams

    now, ctx, told = _pad_down_ctx()
    # the arm follows only ways towards +y
    monkeypatch.setattr(sp.registry, "followable",   # the pose moves' way (_MoveTo.go_through)
                        lambda model, q, start, poses, **kw: poses[-1].position[1] > start.position[1])
    monkeypatch.setattr(sp.registry, "lifted_way", lambda *a, **kw: None)

    def scan_run():
        run, _ = _run([])
        run.params = {"clearance_m": 0.01, "region_center": [0.5, 0.0, 0.2], "region_size": [0.9, 0.9, 0.9]}
        face = np.array([0.5, 0.0, 0.3])
        run.scratch[_SCAN] = {"normal": np.array([0.0, 0.0, 1.0]), "start": face.copy(), "face_point": face.copy(),
                              "direction": np.array([0.0, -1.0, 0.0]), "pad_R": now.R.copy(),
                              "centre": face.copy(), "half": np.array([0.3, 0.3, 0.3]),
                              "face_contacts": [face.copy()], "box": (face - 0.2, face + 0.2)}
        return run

    run, step = scan_run(), ScanStep(ScanStepParams(step_m=0.02))
    step.start(ctx, run)
    assert run.values["scan_reversed"] and run.scratch[_SCAN]["direction"][1] == pytest.approx(1.0)
    assert told[-1].position[:2] == pytest.approx([0.5, 0.02])
    # reversed already: the way is tried as it is
    run = scan_run()
    run.scratch[_SCAN]["reversed"] = True
    told.clear()
    ScanStep(ScanStepParams(step_m=0.02)).start(ctx, run)
    assert told[-1].position[:2] == pytest.approx([0.5, -0.02])


def test_place_across_edge_takes_a_way_the_arm_follows(monkeypatch) -> None:
    """Of the ways of lying across the edge whose links keep clear, the first the arm follows
    from its configuration (or lifted round it) is taken, not the first clear one (bench
    Panda pose 7: the asked way, clear of the object, not followed: 37 mm off); where the arm
    follows none, the clear one as before."""
    import skills.edge_search as es
    from explore.errors import UnreachablePoseError

    now, ctx, told = _pad_down_ctx()
    monkeypatch.setattr(es.place, "pose_path_gap", lambda *a, **kw: (1.0, 1.0))   # every way clear
    import skills.primitives as sp
    for mod in (es.place, sp.registry):   # place_across_edge's choice, the pose moves' way
        monkeypatch.setattr(mod, "lifted_way", lambda *a, **kw: None)

    def place(follows):
        for mod in (es.place, sp.registry):
            monkeypatch.setattr(mod, "followable", lambda model, q, start, poses, **kw: follows(poses[-1]))
        run, _ = _run([])
        run.params = {"region_center": [0.5, 0.0, 0.2], "region_size": [0.9, 0.9, 0.9]}
        run.scratch[es._SCAN] = {"normal": np.array([0.0, 0.0, 1.0]),
                                 "edge": {"point": np.array([0.5, 0.1, 0.3]), "direction": np.array([1.0, 0.0, 0.0]),
                                          "outward": np.array([0.0, 1.0, 0.0]), "source": "imprint"}}
        prim = es.PlaceAcrossEdge(es.PlaceParams(across_deg=25.0, tilt_deg=0.0))
        prim.start(ctx, run)
        return run, prim

    # the arm follows only the pad turned half round (its x along -x)
    run, prim = place(lambda pose: float(pose.R[0, 0]) < 0)
    assert float(prim.waypoints[-1].R[0, 0]) < 0 and run.values["across_deg"] == 25.0
    # the object's box from the region prior, for the skills after it (its middle third + 3 cm)
    box = ctx.estimate.values["object_box_w"]
    assert box["lo"] == pytest.approx([0.5 - 0.18, -0.18, 0.2 - 0.18]) and box["hi"] == pytest.approx([0.68, 0.18, 0.38])
    # it follows none: the first clear way, as asked
    run, prim = place(lambda pose: False)
    assert float(prim.waypoints[-1].R[0, 0]) > 0 and run.values["across_deg"] == 25.0
    # no way solves from the joints now (bench Panda pose 7): the first with a lifted way
    # round (a joint move) is taken
    def no_local(*a, **kw):
        raise UnreachablePoseError("not from here")

    monkeypatch.setattr(es.place, "pose_path_gap", no_local)
    monkeypatch.setattr(es.place, "lifted_way", lambda model, q, now, target, *a, **kw:
                        [target] if float(target.R[0, 0]) < 0 else None)
    run, prim = place(lambda pose: False)
    assert float(prim.waypoints[-1].R[0, 0]) < 0 and run.values["across_deg"] == 25.0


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

def _arm_ctx(q: np.ndarray):
    """A context with the kinematic iiwa model, the arm at ``q`` and a controller stub that
    records what it is told."""
    from explore.haptic.motion import ArmModel
    from explore.testing import padded_urdf

    urdf, _ = padded_urdf("iiwa")
    model = ArmModel(urdf, "pad_surface")
    told: list = []
    controller = SimpleNamespace(
        commanded_pose=model.fk(q), singular_value_threshold=0.0, max_linear_speed_m_s=0.1,
        max_angular_speed_rad_s=1.0, set_target_pose=lambda p: told.append(("pose", p)),
        set_joint_target=lambda q, **k: told.append(("joints", np.asarray(q))))
    ctx = SimpleNamespace(controller=controller, model=model, time_s=lambda: 0.0,
                          robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.asarray(q, dtype=float))))
    return ctx, model, told


def test_room_along_edge_changes_to_a_configuration_that_follows_the_edge_farther() -> None:
    """The iiwa almost stretched, the pad's long side level: from the configuration it is
    in the arm follows the line along the pad 2 cm; in another (found among the IK solutions
    of the same pad pose, lifted off and back) much farther. The way: the lift, a joint move,
    back in; where the arm already follows the whole way, nothing moves."""
    from skills.edge_search import RoomAlongEdge, RoomAlongEdgeParams

    q = np.array([-0.918, 0.154, -1.061, -0.175, -0.633, 0.776, -0.608])
    ctx, model, told = _arm_ctx(q)
    run, _ = _run([])
    RoomAlongEdge(RoomAlongEdgeParams(along_m=0.3)).start(ctx, run)
    info = run.values["room_along_edge"]
    assert sum(info["reach_m"]) < 0.05
    assert info["moved"] and sum(info["reach_after_m"]) >= sum(info["reach_m"]) + 0.2
    assert "reconfigured" in run.events
    assert told[0][0] == "pose"  # the lift first (the joint move and the way back follow)
    lift = told[0][1].position - ctx.controller.commanded_pose.position
    assert float(lift @ -ctx.controller.commanded_pose.R[:, 2]) == pytest.approx(np.linalg.norm(lift))

    home = np.radians([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
    ctx, _, told = _arm_ctx(home)
    run, _ = _run([])
    RoomAlongEdge(RoomAlongEdgeParams(along_m=0.05)).start(ctx, run)
    assert run.values["room_along_edge"] == {"reach_m": [0.05, 0.05], "moved": False}
    assert not told and "reconfigured" not in run.events


def test_room_along_edge_keeps_the_links_off_the_faces_beside_the_edge(monkeypatch) -> None:
    """The pad lies across the edge: the faces beside it run across the pad, behind its
    plane. The box the links are kept off while the arm changes configuration covers them
    (Panda bench pose 1: a box only 3 cm wide across the pad let the links swing into the
    face, joint 0 at its 87 N m limit)."""
    import skills.edge_search as es

    q = np.array([-0.918, 0.154, -1.061, -0.175, -0.633, 0.776, -0.608])
    ctx, _, _ = _arm_ctx(q)
    now = ctx.controller.commanded_pose
    boxes: list = []
    real = es.configuration.lifted_way

    def spy(model, q_now, pose, target, surface, lo, hi, **kw):
        boxes.append((np.asarray(lo), np.asarray(hi)))
        return real(model, q_now, pose, target, surface, lo, hi, **kw)

    monkeypatch.setattr(es.configuration, "lifted_way", spy)   # room_along_edge's module
    run, _ = _run([])
    es.RoomAlongEdge(es.RoomAlongEdgeParams(along_m=0.3)).start(ctx, run)
    assert boxes
    x, y, z = now.R[:, 0], now.R[:, 1], now.R[:, 2]
    inside = [now.position + a * y + d * z + s * x for a in (-0.12, 0.12) for d in (0.0, 0.12) for s in (-0.25, 0.25)]
    for lo, hi in boxes:
        assert all(np.all(p >= lo) and np.all(p <= hi) for p in inside)
    # with the object's box from a skill before (find_edge's region prior), that box instead:
    # an object beside the arm's shoulder reaches farther from the edge (bench Panda pose 1)
    boxes.clear()
    far = {"lo": [-0.1, -0.3, 0.1], "hi": [0.1, -0.1, 0.4]}
    ctx.estimate = ShapeEstimate()
    ctx.estimate.values["object_box_w"] = far
    run, _ = _run([])
    es.RoomAlongEdge(es.RoomAlongEdgeParams(along_m=0.3)).start(ctx, run)
    assert boxes
    for lo, hi in boxes:
        assert lo == pytest.approx(far["lo"]) and hi == pytest.approx(far["hi"])


def test_a_sidestep_out_of_reach_at_the_touch_start_steps_across_lower() -> None:
    """The touch started 0.5 m above where the housing met the object, beyond the arm's
    reach for a step across there: the pad goes back 8 cm along the touch's line and across
    at that level; with nothing in reach, the first level's IK error."""
    from explore.errors import UnreachablePoseError
    from explore.types import Pose
    from skills.edge_search import Sidestep, SidestepParams

    at = np.array([0.5, 0.0, 0.4])
    pad = Pose(at, np.array([1.0, 0.0, 0.0, 0.0]))  # normal down
    told: list = []

    def ctx_with(top_m: float):
        def ik(pose, q0=None, **kw):
            if pose.position[2] > top_m or abs(pose.position[1]) > 1e-9 and pose.position[2] > top_m - 0.35:
                raise UnreachablePoseError(f"above {top_m}")
            return np.zeros(7)

        controller = SimpleNamespace(commanded_pose=pad, max_linear_speed_m_s=0.1, max_angular_speed_rad_s=1.0,
                                     set_target_pose=told.append)
        return SimpleNamespace(controller=controller, model=SimpleNamespace(ik=ik), time_s=lambda: 0.0,
                               robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7))))

    run, _ = _run([])
    run.values["blocked"] = {"from": [0.5, 0.0, 0.9], "position": list(at), "toward": [0.0, 1.0, 0.0]}
    # up to 0.9 m in reach straight up, a step across only below 0.55 m
    Sidestep(SidestepParams(distance_m=0.035)).start(ctx_with(0.9), run)
    assert told[-1].position == pytest.approx([0.5, 0.0, 0.48])  # back 8 cm, then across from there
    assert run.values["sidesteps"] == 1 and "sidestepped" in run.events
    with pytest.raises(UnreachablePoseError, match="above 0.3"):
        Sidestep(SidestepParams(distance_m=0.035)).start(ctx_with(0.3), run)


def test_reconfigure_not_required_stays_and_says_why(monkeypatch: pytest.MonkeyPatch) -> None:
    """No configuration with room: required (the default) fails with the reason; not
    required, nothing moves and no_configuration carries it (find_edge then enters the
    region again along its next approach)."""
    import skills.edge_search as es
    from explore.errors import UnreachablePoseError
    from skills.edge_search import Reconfigure, ReconfigureParams

    monkeypatch.setattr(es.configuration, "lifted_way", lambda *a, **k: None)   # reconfigure's module
    home = np.radians([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
    ctx, _, told = _arm_ctx(home)
    run, _ = _run([])
    run.params.update({"region_center": [0.6, 0.0, 0.2], "region_size": [0.3, 0.3, 0.3]})
    with pytest.raises(UnreachablePoseError, match="no other configuration"):
        Reconfigure(ReconfigureParams()).start(ctx, run)
    prim = Reconfigure(ReconfigureParams(required=False))
    prim.start(ctx, run)
    assert "no_configuration" in run.events and "no other configuration" in run.values["no_configuration"]
    assert prim.tick(ctx, run) is PrimitiveStatus.DONE and not told


def test_a_re_entry_past_the_last_approach_fails_with_the_approaches_tried() -> None:
    from explore.errors import UnreachablePoseError
    from skills.edge_search import EnterRegion, EnterRegionParams

    home = np.radians([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
    ctx, _, told = _arm_ctx(home)
    run, _ = _run([])
    run.params.update({"region_center": [0.6, 0.0, 0.2], "region_size": [0.3, 0.3, 0.3], "approach_auto": False})
    with pytest.raises(UnreachablePoseError, match="no approach left after 1"):
        EnterRegion(EnterRegionParams(skip_approaches=1)).start(ctx, run)
    assert not told


def test_a_joint_move_after_a_moving_arm_waits_for_it_to_come_to_rest() -> None:
    """A pose move arrives within tolerance with the servo still catching up; the primitive
    after it starting with a joint move (a lifted way: bench iiwa pose 33, a depart left
    joint 4 at 1.1 rad/s) would stop that motion in one tick from rest — both shoulder joints
    at the iiwa's 300 N m. The joint leg brakes the arm (hold) and starts once it is still."""
    from skills.primitives import _MoveTo

    speed = {"dq": np.full(7, 0.5)}
    told: list = []
    controller = SimpleNamespace(joint_move_active=False, hold=lambda: told.append("hold"),
                                 brake_posture=lambda: told.append("brake"),
                                 set_joint_target=lambda q, **kw: told.append(("joints", np.asarray(q))))
    t = {"now": 0.0}
    ctx = SimpleNamespace(controller=controller, time_s=lambda: t["now"],
                          robot=SimpleNamespace(joint_state=lambda: SimpleNamespace(q=np.zeros(7), dq=speed["dq"])))
    run, _ = _run([])

    class Leg(_MoveTo):
        def start(self, ctx, run):
            self._start_leg(ctx, np.ones(7))

    leg = Leg(None)
    leg.start(ctx, run)
    assert "hold" in told and not any(isinstance(x, tuple) for x in told)
    t["now"] = 0.1
    assert leg.tick(ctx, run) is PrimitiveStatus.RUNNING and not any(isinstance(x, tuple) for x in told)
    speed["dq"] = np.zeros(7)
    t["now"] = 0.2
    assert leg.tick(ctx, run) is PrimitiveStatus.RUNNING
    assert [x for x in told if isinstance(x, tuple)][0][1] == pytest.approx(np.ones(7))
    # an arm at rest starts at once
    told.clear()
    Leg(None).start(ctx, run)
    assert told and told[0][0] == "joints"
