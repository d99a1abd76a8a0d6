"""Edge primitives where the arm cannot reach or follow: the scan step's and the retouch's
turn, place_across_edge's way, room along the edge, the sidestep, reconfigure, re-entry and a
joint move after a moving arm."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from skills.base import ShapeEstimate
from skills.primitives import PrimitiveStatus

from ._edge_helpers import PAD, _run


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
