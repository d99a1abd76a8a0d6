"""Deterministic fakes and scene runs for testing skills (the only ``skills`` module that may
import ``sim``).

- :func:`scripted_robot`: a PyBullet-free :class:`explore.testing.KinematicRobot` whose F/T
  sensor and tactile matrix replay scripted callables; :class:`PlaneContact` is such a
  script: a stiff plane the pad presses (force ∝ penetration, flat tactile imprint), so
  guarded moves, presses and whole state machines run in milliseconds.
- :class:`ScriptedSkill`: the one scripted-skill fake (:mod:`skills.scripted`, also in
  :mod:`planner.testing`): a :class:`~skills.base.SkillRunner` playing scripted statuses.
- :class:`SceneSession` / :func:`run_skill_on_scene`: a skill headless on a shipped or
  given scene (``sim/scenes``) with a seed and a start pose, returning a
  :class:`SkillTrace` (status, states visited, contacts, ticks, max force, sim time).
- :class:`SceneTruth`: the scene's ground truth from its file (object poses, box edges, a
  bar's top edge), e.g. the true edge of ``box_edge_tilted``.

The pytest fixture ``run_skill_on_scene`` comes with the package (the ``pytest11`` entry
point ``explore``, :mod:`skills.pytest_plugin`; :func:`run_skill_on_scene_fixture`).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from explore.errors import ConfigError
from explore.testing import KinematicRobot, padded_urdf
from explore.types import Pose, Wrench
from sim.sensor_files import load_sensor_file
from skills.base import SkillOutputs, SkillStatus
from skills.library import SkillLibrary
from skills.runtime import Runtime
from skills.scripted import ScriptedSkill

__all__ = [
    "scripted_robot",
    "PlaneContact",
    "plane_robot",
    "ScriptedSkill",
    "SkillTrace",
    "SceneTruth",
    "SceneSession",
    "run_skill_on_scene",
    "run_skill_on_scene_fixture",
    "pose_over_edge",
    "distance_to_segment",
    "home_q",
]


# ------------------------------------------------------------------------- scripted robot
def home_q(robot: str = "iiwa") -> NDArray:
    # deferred: the simulator: the pytest plugin imports this module in every test session
    from sim.arm import load_robot_file

    rf, _ = load_robot_file(robot)
    return np.radians(np.asarray(rf.home_q_deg, dtype=float))


def scripted_robot(wrench: Callable[[float, Pose], Wrench] | None = None,
                   tactile: Callable[[float, Pose], NDArray] | None = None,
                   robot: str = "iiwa", q0: NDArray | None = None, dt_s: float = 0.001) -> KinematicRobot:
    """A KinematicRobot of ``robot`` (same URDF as the simulator's) replaying scripts."""
    # deferred: the simulator: the pytest plugin imports this module in every test session
    from sim.arm import load_robot_file

    urdf, pad = padded_urdf(robot)
    rf, _ = load_robot_file(robot)
    return KinematicRobot(urdf, "pad_surface", pad, rf.tactile_spec(), rf.ft_spec(),
                          q0=home_q(robot) if q0 is None else q0, dt_s=dt_s,
                          external_wrench=wrench, tactile=tactile)


class PlaneContact:
    """A scripted stiff plane: ``n · p ≤ offset`` is solid (``n`` its outward normal).

    The pad's lowest point penetrating by ``d`` gives a force ``stiffness · d`` on the pad
    along ``n`` through the pad centre's projection (no torque: a flat press), and a uniform
    tactile imprint of the same total force. Use :meth:`wrench` and :meth:`tactile` as the
    scripts of :func:`scripted_robot`; ``pressure_counts(force)`` is the per-taxel level.
    """

    def __init__(self, normal: Sequence[float] | NDArray = (0.0, 0.0, 1.0), offset_m: float = 0.0,
                 stiffness_n_per_m: float = 5000.0, spec: Any = None, tactile_on: bool = True) -> None:
        n = np.asarray(normal, dtype=float)
        self.n = n / float(np.linalg.norm(n))
        self.offset_m = float(offset_m)
        self.k = float(stiffness_n_per_m)
        self.spec = spec
        self.tactile_on = tactile_on

    def depth(self, pose: Pose) -> float:
        return max(0.0, self.offset_m - float(self.n @ pose.position))

    def wrench(self, t: float, pose: Pose) -> Wrench:
        f = self.k * self.depth(pose)
        return Wrench(f * self.n, np.zeros(3), t, "world")

    def tactile(self, t: float, pose: Pose) -> NDArray:
        spec = self.spec
        assert spec is not None, "PlaneContact needs the tactile spec for tactile()"
        f = self.k * self.depth(pose) if self.tactile_on else 0.0
        p = f / (spec.rows * spec.cols * spec.taxel_area_m2)
        return np.full((spec.rows, spec.cols), float(spec.pressure_to_counts(np.array(p))))


def plane_robot(gap_m: float = 0.01, stiffness_n_per_m: float = 5000.0, tactile: bool = True,
                robot: str = "iiwa") -> tuple[KinematicRobot, PlaneContact]:
    """A scripted robot at its home pose facing a :class:`PlaneContact` ``gap_m`` ahead of
    the pad along its normal."""
    holder: dict[str, Any] = {}

    def wrench(t: float, p: Pose) -> Wrench:
        return holder["plane"].wrench(t, p) if "plane" in holder else Wrench(np.zeros(3), np.zeros(3), t, "world")

    def counts(t: float, p: Pose) -> NDArray:
        return holder["plane"].tactile(t, p) if "plane" in holder else np.zeros(holder["shape"])

    # deferred: the simulator: the pytest plugin imports this module in every test session
    from sim.arm import load_robot_file

    spec = load_robot_file(robot)[0].tactile_spec()
    holder["shape"] = (spec.rows, spec.cols)
    r = scripted_robot(wrench, counts, robot=robot)
    pose = r.tool_pose()
    z = pose.R[:, 2]
    plane = PlaneContact(-z, float(-z @ pose.position) - gap_m, stiffness_n_per_m, r.tactile_spec, tactile)
    holder["plane"] = plane
    r._frame = r._sample_tactile()  # the first frame, now with the plane's script
    return r, plane


# ------------------------------------------------------------------------- ground truth
@dataclass(frozen=True)
class TruthObject:
    name: str
    model: Any  # explore.profile.ObjectModel
    pose: Pose


class SceneTruth:
    """Ground truth of a scene file: where every object is (no PyBullet)."""

    def __init__(self, scene: Any) -> None:
        # deferred: the simulator: the pytest plugin imports this module in every test session
        from sim.scene import placed_objects

        self.scene = scene
        self.objects = [TruthObject(name, model, pose) for name, model, pose in placed_objects(scene)]

    @classmethod
    def load(cls, scene: str | Path) -> "SceneTruth":
        # deferred: the simulator: the pytest plugin imports this module in every test session
        from sim.scene import load_scene

        return cls(load_scene(scene))

    def object(self, name: str | None = None) -> TruthObject:
        if name is None:
            return self.objects[0]
        for o in self.objects:
            if o.name == name:
                return o
        raise KeyError(f"no object '{name}' in the scene (has {[o.name for o in self.objects]})")

    def box_edges(self, name: str | None = None) -> list[tuple[NDArray, NDArray]]:
        """The 12 edges (world end points) of a box object."""
        o = self.object(name)
        size = np.asarray(o.model.shape.size, dtype=float) / 2.0
        R, c = o.pose.R, o.pose.position
        corners = {(sx, sy, sz): c + R @ (np.array([sx, sy, sz]) * size)
                   for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)}
        out = []
        for a, pa in corners.items():
            for b, pb in corners.items():
                if a < b and sum(x != y for x, y in zip(a, b, strict=False)) == 1:
                    out.append((pa, pb))
        return out

    def highest_long_edge(self, name: str | None = None) -> tuple[NDArray, NDArray, NDArray]:
        """(start, end, outward bisector of the two faces) of a box's highest longest edge;
        start → end runs upwards."""
        o = self.object(name)
        size = np.asarray(o.model.shape.size, dtype=float)
        long_axis = int(np.argmax(size))
        R, c = o.pose.R, o.pose.position
        best = None
        others = [i for i in range(3) if i != long_axis]
        for s1 in (-1, 1):
            for s2 in (-1, 1):
                a = np.zeros(3)
                a[others[0]] = s1 * size[others[0]] / 2
                a[others[1]] = s2 * size[others[1]] / 2
                b = a.copy()
                a[long_axis] = -size[long_axis] / 2
                b[long_axis] = size[long_axis] / 2
                pa, pb = c + R @ a, c + R @ b
                h = pa[2] + pb[2]
                if best is None or h > best[0]:
                    n = np.zeros(3)
                    n[others[0]] = s1
                    n[others[1]] = s2
                    best = (h, pa, pb, R @ (n / np.linalg.norm(n)))
        _, pa, pb, bis = best  # type: ignore[misc]
        if pb[2] < pa[2]:
            pa, pb = pb, pa
        return pa, pb, bis

    def bar_top_edge(self, name: str | None = None) -> NDArray:
        """(N, 3) world points along the top edge of a bar object (its centre line lifted by
        half the section height)."""
        o = self.object(name)
        shape = o.model.shape
        pts, frames = shape.centreline()
        h = float(shape.section[1])
        local = pts + frames[:, :, 2] * (h / 2.0)
        return np.array([o.pose.transform_point(p) for p in local])


def pose_over_edge(a: NDArray, b: NDArray, outward: NDArray, at: float = 0.5, standoff_m: float = 0.02,
                   pitch_deg: float = 0.0, yaw_deg: float = 0.0, roll_deg: float = 0.0) -> Pose:
    """A pad pose ``standoff_m`` off the edge ``a → b`` at fraction ``at`` of its length, its
    long side along the edge and its normal against ``outward`` (the faces' bisector) rolled
    about the edge by ``roll_deg`` (towards the world's −z for positive values; an edge of
    90° is touched on its line by any normal within 45° of the bisector), then misaligned:
    pitched by ``pitch_deg`` about the pad's y axis (the edge inclined to the pad plane: what
    the critical angle limits; positive brings the pad's −x end closer) and turned by
    ``yaw_deg`` about its normal (in the pad plane)."""
    d = (b - a) / float(np.linalg.norm(b - a))
    z = -np.asarray(outward, dtype=float)
    z = z - float(z @ d) * d
    z /= float(np.linalg.norm(z))
    if roll_deg:
        down = np.array([0.0, 0.0, -1.0]) - float(d[2] * -1.0) * d  # world down, ⟂ to the edge
        sign = 1.0 if float(np.cross(z, down) @ d) >= 0 else -1.0
        z = Rotation.from_rotvec(d * sign * math.radians(roll_deg)).apply(z)
    R = Rotation.from_matrix(np.column_stack([d, np.cross(z, d), z]))
    R = R * Rotation.from_euler("yz", [math.radians(pitch_deg), math.radians(yaw_deg)])
    p = a + at * (b - a)
    return Pose(p - standoff_m * z, R.as_quat())


def distance_to_segment(p: NDArray, a: NDArray, b: NDArray) -> float:
    d = b - a
    t = float(np.clip((p - a) @ d / float(d @ d), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * d)))


# ------------------------------------------------------------------------- scene runs
@dataclass
class SkillTrace:
    """What one skill run on a scene did."""

    skill: str
    status: SkillStatus
    outputs: SkillOutputs
    states: list[str]
    contacts: list[Any]
    ticks: int
    max_force_n: float
    sim_time_s: float
    wall_time_s: float
    failure: str | None
    truth: SceneTruth | None = None
    values: dict[str, Any] = field(default_factory=dict)

    @property
    def contact_kinds(self) -> list[str]:
        return [c.kind.value for c in self.contacts]

    def state_sequence(self, collapse: bool = True) -> list[str]:
        """States visited, with repeats of the same state collapsed."""
        out: list[str] = []
        for s in self.states:
            if not collapse or not out or out[-1] != s:
                out.append(s)
        return out


class SceneSession:
    """A world with a scene, the iiwa (or another robot) and a :class:`Runtime`.

    ``place_pad(pose)`` teleports the arm (IK) so the pad surface is at ``pose`` and lets
    the sensors settle; ``run(skill, params)`` runs a skill of the library to the end.
    ``ft_sensor`` (a shipped sensor name or a path) replaces the robot file's F/T sensor.
    """

    def __init__(self, scene: str | Path, seed: int = 0, robot: str = "iiwa",
                 library: SkillLibrary | None = None, sensors: str = "combined",
                 ft_sensor: str | Path | None = None) -> None:
        # deferred: the haptic layer and simulator: the pytest plugin imports this module in every test session
        from explore.haptic.motion import ArmModel, CartesianController

        # deferred: the haptic layer and simulator: the pytest plugin imports this module in every test session
        from explore.haptic.perception import HapticLayer

        # deferred: the haptic layer and simulator: the pytest plugin imports this module in every test session
        from sim.robot import SimRobot

        # deferred: the haptic layer and simulator: the pytest plugin imports this module in every test session
        from sim.scene import build_scene, load_scene

        # deferred: the haptic layer and simulator: the pytest plugin imports this module in every test session
        from sim.world import World

        self.scene_file = load_scene(scene)
        self.truth = SceneTruth(self.scene_file)
        self.world = World(seed=seed)
        try:
            self.objects = build_scene(self.world.client, self.scene_file)
            ft_spec = None
            if ft_sensor is not None:
                ft_spec = load_sensor_file(ft_sensor).force_torque
                if ft_spec is None:
                    raise ConfigError(f"sensor file {str(ft_sensor)!r} has no force_torque section")
            self.robot = SimRobot(self.world, robot, ft_spec=ft_spec)
            model = ArmModel.from_robot(self.robot)
            ctrl = CartesianController(self.robot, model, mode="position")
            haptic = HapticLayer(self.robot, sensors=sensors)  # type: ignore[arg-type]
            self.runtime = Runtime(self.robot, haptic, ctrl, model, rng=self.world.spawn_rng())
        except Exception:
            self.world.close()
            raise
        self.library = library or SkillLibrary.default()

    def place_pad(self, pose: Pose, settle_s: float = 0.05) -> None:
        m = self.runtime.model
        q = m.ik(pose, q0=self.robot.q_home)
        self.robot.reset(q)
        self.runtime.controller.reset()
        self.runtime.haptic.reset()
        self.runtime.settle(settle_s)

    def run(self, skill: str, params: dict[str, Any] | None = None, timeout_s: float = 600.0) -> SkillTrace:
        lib = self.library
        bound = lib.bind(skill, params or {})
        runner = lib.create(skill, bound)
        rt = self.runtime
        t0, ticks0, w0 = rt.time_s(), rt.ticks, time.perf_counter()
        rt.max_force_n = 0.0
        status, out = rt.run_skill(runner, timeout_s)
        return SkillTrace(skill, status, out, list(out.states), list(out.contacts), rt.ticks - ticks0,
                          max(rt.max_force_n, out.max_force_n), rt.time_s() - t0, time.perf_counter() - w0,
                          out.failure, self.truth, dict(out.values))

    def close(self) -> None:
        self.world.close()

    def __enter__(self) -> "SceneSession":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def run_skill_on_scene(skill: str, scene: str | Path, params: dict[str, Any] | None = None, *,
                       seed: int = 0, start_pose: Pose | None = None, robot: str = "iiwa",
                       timeout_s: float = 600.0, library: SkillLibrary | None = None) -> SkillTrace:
    """Run one skill headless on a scene from a start pose (default: the robot's home)."""
    with SceneSession(scene, seed, robot, library) as s:
        if start_pose is not None:
            s.place_pad(start_pose)
        else:
            s.runtime.settle(0.05)
        return s.run(skill, params, timeout_s)


def run_skill_on_scene_fixture() -> Callable[..., SkillTrace]:
    """What the ``run_skill_on_scene`` pytest fixture yields (see tests/skills/conftest.py)."""
    return run_skill_on_scene
