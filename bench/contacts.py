"""``explore bench contacts``: contact-position accuracy of TS and FTS (seed 003, sec. 4.1).

A small fixed sphere (the reference contact) is pressed into the pad at known pad points:
TS references along a line across the pad at 1 cm spacing (and a second line 5 mm off the
centre line), FTS references on the pad border (at the rim, 0.5 mm inside it, also 1 cm apart).
Each press: position the pad 1 cm above the sphere, move along the pad normal until the
compensated F/T normal force reaches 5 N, hold 0.1 s, then read the haptic layer: the TS
position (centre of pressure of the tactile image) and the FTS border point. Errors are the
distances in the pad plane to the reference point.
"""
from __future__ import annotations

import numpy as np
import pybullet as p

from explore.app.progress import Stages
from explore.errors import ConfigError
from explore.haptic.motion import ArmModel, CartesianController, move_to
from explore.haptic.perception import HapticLayer
from explore.types import Pose
from sim.robot import SimRobot
from sim.sensor_files import load_sensor_file
from sim.world import WORLD_GROUP, WORLD_MASK, World

__all__ = ["bench_contacts", "press_at_pad_point"]

_SPHERE_R_M = 0.003
_RIM_INSET_M = 0.0005  # FTS references sit this far inside the pad rim
_PRESS_N = 5.0


def _sphere(world: World, centre: np.ndarray) -> int:
    c = world.client
    col = p.createCollisionShape(p.GEOM_SPHERE, radius=_SPHERE_R_M, physicsClientId=c)
    body = p.createMultiBody(0, col, -1, centre.tolist(), physicsClientId=c)
    p.setCollisionFilterGroupMask(body, -1, WORLD_GROUP, WORLD_MASK, physicsClientId=c)
    return body


def press_at_pad_point(robot: SimRobot, ctrl: CartesianController, haptic: HapticLayer,
                       top_w: np.ndarray, pad_xy: np.ndarray, orientation: Pose,
                       force_n: float = _PRESS_N, speed_m_s: float = 0.01) -> dict:
    """Press the pad (orientation fixed) so the point ``top_w`` meets pad point ``pad_xy``."""
    R = orientation.R
    above = top_w - R @ np.array([pad_xy[0], pad_xy[1], 0.0]) - R[:, 2] * 0.01
    move_to(robot, ctrl, Pose(above, orientation.quat_xyzw), timeout_s=5.0, tol_m=2e-4, tol_rad=2e-3)
    haptic.reset()
    ctrl.set_twist([0.0, 0.0, speed_m_s], frame="tool")
    state = haptic.update()
    for _ in range(4000):
        ctrl.update()
        robot.step()
        state = haptic.update()
        if state.normal_force_n >= force_n:
            break
    ctrl.hold()
    ts, fts = [], []
    for _ in range(100):
        ctrl.update()
        robot.step()
        state = haptic.update()
        if state.tactile.in_contact:
            ts.append(state.tactile.contact_position_m.copy())
        if state.kinesthetic.in_contact and state.kinesthetic.border_point_m is not None:
            fts.append(np.asarray(state.kinesthetic.border_point_m, dtype=float))
    # depart
    move_to(robot, ctrl, Pose(above, orientation.quat_xyzw), timeout_s=5.0, tol_m=1e-3, tol_rad=5e-3)
    return {
        "force_n": state.normal_force_n,
        "ts": np.mean(ts, axis=0) if ts else None,
        "fts": np.mean(fts, axis=0) if fts else None,
        "contact": None if state.contact is None else state.contact.kind.value,
    }


def bench_contacts(seed: int = 0, ft_sensor: str = "ftc50_40", progress: bool = True) -> dict:
    """Press the references; ``ft_sensor`` names the F/T sensor file (shipped name or path);
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    ft_spec = load_sensor_file(ft_sensor).force_torque
    if ft_spec is None:
        raise ConfigError(f"sensor file {ft_sensor!r} has no force_torque section")
    with Stages("bench contacts", enabled=progress) as bar, World(seed=seed) as world:
        presses = bar.stage("loading the arm", total=None, unit="presses")
        robot = SimRobot(world, "iiwa", ft_spec=ft_spec)
        model = ArmModel.from_robot(robot)
        ctrl = CartesianController(robot, model, max_linear_speed_m_s=0.1)
        haptic = HapticLayer(robot)
        home = robot.tool_pose()
        top = home.position + home.R[:, 2] * 0.03  # the sphere top 3 cm in front of the pad
        _sphere(world, top + home.R[:, 2] * _SPHERE_R_M)
        spec = robot.tactile_spec
        lx, ly = robot.pad.size_m
        ax, ay = spec.active_size_m
        half_ax = ax / 2
        ts_refs = [np.array([x, y]) for y in (0.0, 0.005)
                   for x in np.arange(-0.02, 0.0201, 0.01) if abs(x) <= half_ax - spec.pitch_m / 2]
        # border: at the pad's rim (as the paper's FTS references), 1 cm apart along each side
        bx = lx / 2 - _RIM_INSET_M
        by = ly / 2 - _RIM_INSET_M
        fts_refs = [np.array([x, s * by]) for s in (-1, 1) for x in np.arange(-0.02, 0.0201, 0.01)]
        fts_refs += [np.array([s * bx, y]) for s in (-1, 1) for y in (-0.005, 0.0, 0.005)]

        ts_err: list[float] = []
        fts_err: list[float] = []
        kinds: dict[str, dict[str, int]] = {"ts_refs": {}, "fts_refs": {}}
        missed_ts = missed_fts = 0
        presses.update(completed=0, total=len(ts_refs) + len(fts_refs), description="TS references")
        for ref in ts_refs:
            r = press_at_pad_point(robot, ctrl, haptic, top, ref, home)
            presses.advance()
            if r["ts"] is None:
                missed_ts += 1
            else:
                ts_err.append(float(np.linalg.norm(r["ts"] - ref)))
            kinds["ts_refs"][r["contact"] or "none"] = kinds["ts_refs"].get(r["contact"] or "none", 0) + 1
        presses.update(description="FTS references")
        for ref in fts_refs:
            r = press_at_pad_point(robot, ctrl, haptic, top, ref, home)
            presses.advance()
            if r["fts"] is None:
                missed_fts += 1
            else:
                fts_err.append(float(np.linalg.norm(r["fts"] - ref)))
            kinds["fts_refs"][r["contact"] or "none"] = kinds["fts_refs"].get(r["contact"] or "none", 0) + 1

    def rmse(e: list[float]) -> float | None:
        return round(float(np.sqrt(np.mean(np.square(e)))) * 1e3, 3) if e else None

    return {
        "ts_rmse_mm": rmse(ts_err),
        "fts_rmse_mm": rmse(fts_err),
        "taxel_pitch_mm": round(spec.pitch_m * 1e3, 3),
        "ts_max_error_mm": round(max(ts_err) * 1e3, 3) if ts_err else None,
        "fts_max_error_mm": round(max(fts_err) * 1e3, 3) if fts_err else None,
        "ts_references": len(ts_refs),
        "fts_references": len(fts_refs),
        "ts_missed": missed_ts,
        "fts_missed": missed_fts,
        "fused_kind_at_references": kinds,
        "press_force_n": _PRESS_N,
        "ft_sensor": ft_spec.name,
        "seed": seed,
    }
