"""The pad's foam springs (sim/foam.py): the F/T sensor reads the springs, whatever the contact."""
from __future__ import annotations

import json
import math

import numpy as np
import pybullet as p
import pytest

from explore.haptic.motion import ArmModel
from sim.foam import FOAM_JOINTS
from sim.robot import SimRobot
from sim.sensor_files import load_sensor_file
from sim.testing_rig import TestingRig
from sim.world import World

SPEC = load_sensor_file("wts0614").tactile


def _edge_box(rig: TestingRig, yaw_deg: float, offset_m: float) -> int:
    """A 0.30 x 0.12 x 0.15 m box whose long top edge runs under the pad's long axis, ``offset_m``
    off its centre line and turned ``yaw_deg`` about the vertical: the pad lies across the edge."""
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=(0.15, 0.06, 0.075), physicsClientId=rig.client)
    body = rig._add_object(shape, (0.0, 0.0, -0.075))
    q = p.getQuaternionFromEuler([0.0, 0.0, math.radians(yaw_deg)])
    R = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
    centre = np.array([0.0, offset_m, 0.0]) + R @ np.array([0.0, -0.06, -0.075])
    p.resetBasePositionAndOrientation(body, centre.tolist(), q, physicsClientId=rig.client)
    rig._floor_top_z = 0.0
    return body


def _held(rig: TestingRig, tilt_deg: float) -> tuple[float, float, int]:
    """Press 6 N at ``tilt_deg``, hold 0.3 s: (F/T normal force, the spring's force plus the
    pad's weight along its normal (the pad faces down: the weight pulls it off the spring),
    contact points)."""
    rig.press(6.0, math.radians(tilt_deg))
    rig.hold(6.0, 0.3)
    points = len(p.getContactPoints(rig.body, linkIndexA=rig.pad_link, physicsClientId=rig.client))
    weight = rig.pad_mass_kg * 9.81 * math.cos(math.radians(tilt_deg))
    return rig.normal_force_n(), SPEC.foam_stiffness_n_per_m * rig.foam.compression_m() + weight, points


def test_the_ft_force_is_the_foam_spring_force_whatever_the_contact() -> None:
    seen = []
    for case in ("flat", "tilted", "sphere", "edge"):
        with TestingRig(SPEC) as rig:
            tilt = 0.0
            if case in ("flat", "tilted"):
                rig.add_floor()
                tilt = 10.0 if case == "tilted" else 0.0
            elif case == "sphere":
                rig.add_sphere(0.02, gap_m=0.001)
            else:
                _edge_box(rig, 1.2, 0.004)
                tilt = -1.2
            f_ft, f_spring, points = _held(rig, tilt)
        assert f_ft == pytest.approx(6.0, abs=0.06), case
        # at rest the spring carries the whole normal load (the pad's tilt is small: cos > 0.99)
        assert f_spring == pytest.approx(f_ft, rel=0.02), case
        seen.append(points)
    assert len(set(seen)) >= 3  # 4 flat, 2 tilted, 1 sphere: the reading does not follow the count


def test_a_level_pad_on_a_face_rocks_flat_and_reads_no_moment() -> None:
    with TestingRig(SPEC) as rig:
        rig.add_floor()
        rig.press(8.0, math.radians(3.0))  # the stand is tilted by 3 degrees
        rig.hold(8.0, 0.3)
        _, R = rig.pad_surface_pose()
        moment = rig.contact_wrench()[3:]
    tilt = math.degrees(math.acos(min(1.0, -R[2, 2])))  # the pad's normal against world -z
    assert tilt < 0.5  # the foam let the pad lie flat on the face
    # the moment is the rocking spring's: k_x x 3 degrees, about the pad's long axis
    assert abs(moment[0]) == pytest.approx(SPEC.foam_tilt_stiffness_nm_per_rad[0] * math.radians(3.0), rel=0.2)


def test_the_foam_joints_are_simulation_only() -> None:
    with World(seed=0) as world:
        robot = SimRobot(world, "iiwa")
        names = {p.getJointInfo(robot.body, j, physicsClientId=world.client)[1].decode()
                 for j in range(p.getNumJoints(robot.body, physicsClientId=world.client))}
        model = ArmModel.from_robot(robot)
        foam = {n for n, _, _ in FOAM_JOINTS}
        assert foam <= names  # PyBullet has them ...
        assert len(robot.joint_names) == 7 and not foam & set(robot.joint_names)
        assert model.model.nq == 7  # ... Pinocchio and the arm's joints do not
        np.testing.assert_allclose(model.fk(robot.joint_state().q).position, robot.tool_pose().position, atol=1e-4)


def test_a_pad_turned_by_a_degree_over_a_turning_box_edge_stays_under_the_force_limit(tmp_path) -> None:
    """Regression: with PyBullet's per-point contact springs this run jumped 6.0 -> 20.7 N in one
    tick at 6.44 s, when the box-box manifold came back from 1 point to 4 (docs/safety.md)."""
    from explore.app.cli import main

    code = main(["run", "edge_continuous", "--seed", "0", "--fault", "object_rotate_deg=10", "--fault",
                 "disturb_delay_s=0.5", "--max-sim-time", "7", "--no-record", "-q", "--out", str(tmp_path)])
    result = json.loads((tmp_path / "result.json").read_text())
    assert code in (0, 1) and result["status"] in ("success", "timeout")
    assert result["max_force_n"] < 10.0


def test_a_rounded_backing_presses_like_the_box_on_a_face() -> None:
    rounded = SPEC.model_copy(update={"edge_radius_m": 0.001})
    with TestingRig(rounded) as rig:
        shape = p.getCollisionShapeData(rig.body, rig.pad_link, physicsClientId=rig.client)
        rig.add_floor()
        res = rig.press(8.0)
        counts = rig.sample().counts
    assert shape[0][2] == p.GEOM_MESH  # the convex hull, not the box
    assert res.normal_force_n == pytest.approx(8.0, abs=0.08)
    assert counts.max() > rounded.threshold_counts


def test_an_edge_radius_too_large_for_the_pad_is_a_config_error() -> None:
    from explore.errors import ConfigError
    from sim.foam import backing_mesh

    with pytest.raises(ConfigError, match="edge_radius_m 0.01 is too large"):
        backing_mesh(SPEC.model_copy(update={"edge_radius_m": 0.01}), 0.012)


def _press_on_relief(cells: tuple[int, int] | None) -> tuple[float, float, float]:
    """Press 8 N level on the centre of the bag-of-words cross (a fixed triangle mesh, its
    relief top 6 mm above the slab) and hold 0.5 s: (settle time s, F/T normal-force std N over
    the hold, deepest contact mm)."""
    from pathlib import Path

    from sim.objects import read_obj_triangles

    spec = SPEC.model_copy(update={"backing_cells": cells})
    with TestingRig(spec) as rig:
        V, idx = read_obj_triangles(Path(__file__).resolve().parents[2] / "sim/objects/bow_meshes/bow_cross.obj",
                                    np.full(3, 1e-3))
        col = p.createCollisionShape(p.GEOM_MESH, vertices=V.tolist(), indices=idx,
                                     flags=p.GEOM_FORCE_CONCAVE_TRIMESH | p.GEOM_CONCAVE_INTERNAL_EDGE,
                                     physicsClientId=rig.client)
        body = rig._add_object(col, (0.0, 0.0, 0.0))
        rig._floor_top_z = 0.006
        settle = rig.press(8.0, 0.0, max_time_s=1.0).settle_time_s
        forces, deepest = [], 0.0
        for _ in range(500):
            rig.hold(8.0, rig.dt_s)
            forces.append(rig.normal_force_n())
            deepest = min([deepest] + [c[8] for c in p.getContactPoints(rig.body, body, physicsClientId=rig.client)])
    return settle, float(np.std(forces)), -1e3 * deepest


def test_the_split_backing_rests_on_a_triangle_mesh_where_one_box_sinks_in() -> None:
    # PyBullet keeps at most 4 contact points per pair of shapes: one box backing on the
    # relief's 1.5 mm triangles sinks in between them and is pushed out again (the chatter
    # and the 18 N of bench safety's name_by_pressing, docs/safety.md); each of the default
    # 5 rows has its own 4
    assert SPEC.backing_grid == (1, 5)
    settle, std, deep = _press_on_relief(None)
    assert settle < 0.3 and std < 0.05 and deep < 0.05
    settle1, std1, deep1 = _press_on_relief((1, 1))  # the mechanism is still there for one box
    assert not settle1 < 0.3 and std1 > 10 * std and deep1 > 0.1


def test_backing_cells_are_checked() -> None:
    with pytest.raises(ValueError, match="backing_cells"):
        type(SPEC).model_validate({**SPEC.model_dump(), "backing_cells": (0, 2)})


def _across_edge(cells: tuple[int, int]) -> tuple[float, float]:
    """The pad 25 deg over a box edge that runs along its long axis through its centre, 6 N
    held 0.3 s: (the force-weighted share of the contact normals in the pad's plane, the F/T
    moment about the pad's y axis, N m)."""
    spec = SPEC.model_copy(update={"backing_cells": cells})
    with TestingRig(spec) as rig:
        body = _edge_box(rig, 1.2, 0.0)
        rig.press(6.0, math.radians(-25.0))
        rig.hold(6.0, 0.3)
        R = rig.pad_rotation()
        cps = p.getContactPoints(rig.body, body, physicsClientId=rig.client)
        total = sum(c[9] for c in cps)
        lateral = sum(c[9] * float(np.linalg.norm((R.T @ np.array(c[7]))[:2])) for c in cps) / total
        return lateral, float(rig.contact_wrench()[4])


def test_an_edge_along_the_pads_centre_line_meets_no_seam() -> None:
    # odd cell counts: no seam on the centre lines. With 4 x 2 cells the edge lay on the
    # seam between the two rows and met the cells' own edges: 35 % of the contact normal in
    # the pad's plane, the moment 0.099 instead of one box's 0.077 N m
    lateral, moment = _across_edge(SPEC.backing_grid)
    lateral1, moment1 = _across_edge((1, 1))
    assert lateral < 0.02 and lateral1 < 0.02
    assert moment == pytest.approx(moment1, rel=0.05)
    lateral2, moment2 = _across_edge((4, 2))  # the seam: what odd counts avoid
    assert lateral2 > 0.1 and moment2 > 1.1 * moment1


def _border_on_a_face(cells: tuple[int, int]) -> float:
    """The pad 30 deg on a floor (its border presses the face), 8 N: the F/T force's std (N)
    over 0.2 s of holding."""
    spec = SPEC.model_copy(update={"backing_cells": cells})
    with TestingRig(spec) as rig:
        rig.add_floor()
        rig.press(8.0, math.radians(30.0))
        forces = []
        for _ in range(200):
            rig.hold(8.0, rig.dt_s)
            forces.append(rig.normal_force_n())
    return float(np.std(forces))


def test_a_pressed_border_meets_no_seam() -> None:
    # rows along x only: with cells split along x (3 x 3) the seams cross the pressed border
    # and the force jitters (std 0.13 N against one box's 0.007 N)
    assert _border_on_a_face(SPEC.backing_grid) < 0.03
    assert _border_on_a_face((3, 3)) > 0.08
