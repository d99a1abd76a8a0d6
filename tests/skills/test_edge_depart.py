"""Edge primitives, depart: it tilts, turns or rocks the pad where the arm does not reach or
follow straight back, and fails with the straight error where no way back is reached."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ._edge_helpers import PAD, _run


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
