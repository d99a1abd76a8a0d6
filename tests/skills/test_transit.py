"""Joint-space transits (skills.transit): the IK solution chosen and the swept-link check,
on the kinematic iiwa model (no simulator)."""
from __future__ import annotations

import numpy as np
import pytest

from explore.haptic.motion import ArmModel
from explore.testing import padded_urdf
from explore.types import Pose
from skills.transit import choose_solution, followable, ik_choices, lifted_way, link_points, path_clear, plan_transit

HOME = np.radians([0.0, 45.0, 0.0, -75.0, 0.0, 60.0, 0.0])
DOWN = Pose.from_xyz_rpy([0, 0, 0], [np.pi, 0.0, 0.0]).quat_xyzw


@pytest.fixture(scope="module")
def arm() -> ArmModel:
    urdf, _ = padded_urdf("iiwa")
    return ArmModel(urdf, "pad_surface")


def test_a_box_on_the_joint_line_blocks_it_and_one_off_it_does_not(arm: ArmModel) -> None:
    q_b = HOME.copy()
    q_b[0] += np.pi  # the arm swung round behind the base
    mid = link_points(arm, 0.5 * (HOME + q_b))  # the links halfway: the elbow beside the base
    p = mid[len(mid) // 2]
    assert not path_clear(arm, HOME, q_b, p - 0.05, p + 0.05)
    far = np.array([0.0, 0.0, -2.0])
    assert path_clear(arm, HOME, q_b, far - 0.05, far + 0.05)


def test_a_pad_inside_the_box_at_both_ends_does_not_clear_the_arm_swinging_through_it(monkeypatch) -> None:
    """Two link points: the tool, in the box at both ends and all the way (a reconfiguration
    beside the object), and the elbow, far from it at both ends, through it halfway. Not
    clear: the check is point by point, the tool's zero gap is no licence for the elbow (with
    one limit for the whole arm, every path passed). Nothing coming nearer than it is: clear."""
    import skills.transit as tr

    monkeypatch.setattr(tr, "link_points", lambda model, q: np.array([[0.0, 0.0, 0.0], [float(q[0]), 0.0, 0.0]]))
    lo, hi = np.full(3, -0.1), np.full(3, 0.1)
    assert not path_clear(None, np.array([-1.0]), np.array([1.0]), lo, hi)
    assert path_clear(None, np.array([0.5]), np.array([1.0]), lo, hi)


def test_the_chosen_solution_reaches_the_target_within_the_margin(arm: ArmModel) -> None:
    target = Pose(np.array([-0.45, 0.2, 0.55]), DOWN)
    sols = ik_choices(arm, target, HOME)
    assert sols
    q = choose_solution(arm, sols, HOME)
    assert arm.fk(q).distance_to(target)[0] < 1e-3
    assert np.all(q >= arm.ik_lower - 1e-12) and np.all(q <= arm.ik_upper + 1e-12)


def test_a_blocked_transit_goes_round_the_box(arm: ArmModel) -> None:
    target = Pose(np.array([-0.45, 0.2, 0.45]), DOWN)
    # the object below the target, and a box on the direct joint line
    direct = plan_transit(arm, HOME, target, np.array([0.0, 0.0, -1.0]),
                          np.array([-0.5, 0.15, 0.0]), np.array([-0.4, 0.25, 0.35]))
    assert direct.clear and direct.direct
    assert arm.fk(direct.q_via).distance_to(target)[0] < 1e-3
    q_mid = 0.5 * (HOME + direct.q_via)
    p = link_points(arm, q_mid)[4]
    lo, hi = p - 0.04, p + 0.04
    assert not path_clear(arm, HOME, direct.q_via, lo, hi)
    way = plan_transit(arm, HOME, target, np.array([0.0, 0.0, -1.0]), lo, hi)
    # another IK solution (or a via pose backed off along the approach) whose joint line
    # keeps off the box
    assert way.clear
    assert float(np.max(np.abs(way.q_via - direct.q_via))) > 1e-2
    assert path_clear(arm, HOME, way.q_via, lo, hi)
    assert arm.fk(way.q_via).distance_to(way.via)[0] < 1e-3


def test_pose_path_gap_measures_the_links_over_the_face_where_they_are_over_the_object(arm: ArmModel) -> None:
    model = arm
    """The gap of a Cartesian way is the links' height over the face's plane (all but the
    wrist and the sensor), counted only over the object's likely box: the elbow 5 cm under
    a face through a point above it reads -5 cm; the same face with the box elsewhere
    (the elbow beside the object) reads nothing."""
    from skills.transit import pose_path_gap

    pts = link_points(model, HOME)
    tool = pts[-1]
    far = pts[np.linalg.norm(pts - tool, axis=1) > 0.2]
    low = far[np.argmin(far[:, 2])]  # the lowest link point that counts
    face = (low + np.array([0.0, 0.0, 0.05]), np.array([0.0, 0.0, 1.0]))
    start = model.fk(HOME)
    way = [Pose(start.position + np.array([0.0, 0.01, 0.0]), start.quat_xyzw)]
    g0, g = pose_path_gap(model, HOME, way, low - 0.02, low + 0.02, face=face)
    assert g0 == pytest.approx(-0.05, abs=1e-6)
    assert g == pytest.approx(-0.05, abs=0.01)
    g0, g = pose_path_gap(model, HOME, way, low + 1.0, low + 1.1, face=face)
    assert g0 == np.inf and g == np.inf
    # without a face: the distance to the box
    g0, _ = pose_path_gap(model, HOME, way, low + np.array([0.0, 0.0, -0.4]), low + np.array([0.1, 0.1, -0.3]))
    assert g0 == pytest.approx(0.3, abs=1e-6)


def _turned(pose: Pose, deg: float) -> Pose:
    """``pose`` turned about its own z axis (the pad's normal) by ``deg``."""
    return pose @ Pose.from_xyz_rpy([0, 0, 0], [0.0, 0.0, np.radians(deg)])


def test_a_pad_turn_that_winds_the_last_joint_onto_its_limit_is_not_followable(arm: ArmModel) -> None:
    q = HOME.copy()
    q[6] = arm.ik_upper[6] - 0.3          # the last joint 0.3 rad from its limit
    now = arm.fk(q)
    # turning the pad a quarter turn about its normal: one way the last joint has 0.3 rad
    # left, and the others cannot make up the rest on the way
    ways = {deg: followable(arm, q, now, [_turned(now, deg)]) for deg in (90.0, -90.0)}
    assert sorted(ways.values()) == [False, True]
    # both end poses have an IK solution: a check of the end pose alone passes both
    for deg in ways:
        arm.ik(_turned(now, deg), q0=q)
    # a short straight move is followable; one through a singular posture (the free joints'
    # Jacobian below the threshold) is not, with the threshold
    assert followable(arm, q, now, [Pose(now.position + [0.0, 0.01, 0.0], now.quat_xyzw)])
    assert not followable(arm, q, now, [Pose(now.position + [0.0, 0.01, 0.0], now.quat_xyzw)],
                          min_singular=10.0)


def test_the_lifted_way_turns_the_pad_in_joint_space_above_the_surface(arm: ArmModel) -> None:
    q = HOME.copy()
    q[6] = arm.ik_upper[6] - 0.3
    now = arm.fk(q)
    blocked = next(_turned(now, d) for d in (90.0, -90.0) if not followable(arm, q, now, [_turned(now, d)]))
    target = Pose(blocked.position + 0.01 * blocked.R[:, 0], blocked.quat_xyzw)
    n = -now.R[:, 2]                      # the surface faces the pad, 1 cm below it
    surface = (now.position - 0.01 * n, n)
    far = np.array([0.0, 0.0, -2.0])
    way = lifted_way(arm, q, now, target, surface, far - 0.05, far + 0.05, pad_half_m=(0.027, 0.013))
    assert way is not None
    joints = [leg for leg in way if not isinstance(leg, Pose)]
    assert len(joints) == 1
    q_joint = joints[0]
    # the joint leg ends where the pad is over the target (lifted, or at it)
    end = arm.fk(q_joint)
    off = end.position - target.position
    assert np.linalg.norm(off - float(off @ n) * n) < 1e-3 and float(off @ n) >= -1e-4
    assert end.distance_to(target)[1] < 1e-3
    if isinstance(way[-1], Pose):
        assert way[-1].distance_to(target)[0] < 1e-9
    # along the joint line the pad's corners stay above the surface
    corners = np.array([[x, y, 0.0] for x in (-0.027, 0.027) for y in (-0.013, 0.013)])
    q_from = arm.ik(way[0], q0=q, restarts=0) if isinstance(way[0], Pose) else q
    for s in np.linspace(0.0, 1.0, 21):
        pose = arm.fk(q_from + s * (q_joint - q_from))
        heights = (corners @ pose.R.T + pose.position - surface[0]) @ n
        assert float(np.min(heights)) > 0.0


def test_lifted_way_to_the_same_pose_puts_the_arm_into_an_accepted_configuration(arm: ArmModel) -> None:
    """reconfigure's way: the pad stays where it is, the arm goes (lifted off the face, in
    joint space) into another IK solution that the predicate accepts — here one whose wrist
    (joint 6) is well off the limit the arm's solution sits near (1.97 of 2.07 rad); none
    when the predicate accepts nothing."""
    now = arm.fk(HOME)
    q = arm.ik(now, q0=np.array([-0.57, 1.71, -1.11, 1.31, 1.3, 1.97, 0.65]), restarts=0)
    assert q[5] > 1.9
    surface = (now.position + 0.01 * now.R[:, 2], -now.R[:, 2])
    far = np.array([0.0, 0.0, -2.0])

    def roomy(qs: np.ndarray, pose: Pose) -> bool:
        return bool(abs(qs[5]) < 1.5)

    args = (arm, q, now, now, surface, far - 0.05, far + 0.05)
    assert lifted_way(*args, pad_half_m=(0.027, 0.013), lifts_m=(0.04,), accept=lambda qs, pose: False,
                      extra_seeds=24) is None
    way = lifted_way(*args, pad_half_m=(0.027, 0.013), lifts_m=(0.04,), accept=roomy, extra_seeds=24)
    assert way is not None and len(way) == 3
    up, q_over, back = way
    assert isinstance(q_over, np.ndarray) and roomy(q_over, up)
    assert float((up.position - now.position) @ surface[1]) == pytest.approx(0.04)
    assert arm.fk(q_over).distance_to(up)[0] < 1e-3 and back.distance_to(now)[0] < 1e-9


def test_room_to_level_the_pad_is_missing_where_the_wrist_sits_near_its_limit(arm: ArmModel) -> None:
    """reconfigure asks whether the arm can tilt the pad 40 deg about its axes where it levels
    the pad (skills.edge_search._tilt_room): at the home posture it can;
    with the pad in the same pose but the arm on a branch whose wrist (joint 6) sits 0.1 rad
    from its limit, one of the four tilts runs the wrist into it — and only that one counts
    when the turn asked for is the others."""
    from types import SimpleNamespace

    from skills.edge_search import _tilt_room

    ctx = SimpleNamespace(model=arm, controller=SimpleNamespace(singular_value_threshold=0.06))
    now = arm.fk(HOME)
    assert _tilt_room(ctx, HOME, now)
    q = arm.ik(now, q0=np.array([-0.57, 1.71, -1.11, 1.31, 1.3, 1.97, 0.65]), restarts=0)
    assert arm.ik_upper[5] - q[5] < 0.15
    assert not _tilt_room(ctx, q, now)
    blocked = [t for t in ([0, 1.0, 0], [0, -1.0, 0], [1.0, 0, 0], [-1.0, 0, 0])
               if not _tilt_room(ctx, q, now, turning=np.array(t))]
    assert len(blocked) == 1


def test_the_followable_length_ends_where_the_arm_stops_following(arm: ArmModel) -> None:
    """Stretching the arm away from its base: the line is followed up to a length short of
    the asked one, and a line a sample longer is not followable."""
    from skills.transit import FOLLOW_STEP_M, followable_length

    start = arm.fk(HOME)
    away = np.array([start.position[0], start.position[1], 0.0])
    length = followable_length(arm, HOME, start, away, 1.0)
    assert 0.05 < length < 1.0
    end = Pose(start.position + length * away / np.linalg.norm(away), start.quat_xyzw)
    beyond = Pose(start.position + (length + FOLLOW_STEP_M) * away / np.linalg.norm(away), start.quat_xyzw)
    assert followable(arm, HOME, start, [end])
    assert not followable(arm, HOME, start, [beyond])
    assert followable_length(arm, HOME, start, away, 0.02) == pytest.approx(0.02)
