"""The raw log's part in ``explore run`` (:mod:`explore.app.run` calls these three)."""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Iterable

from explore.app.rawlog.writer import LoggingRobot, finish_run_log, start_run_log
from explore.app.results import file_versions

__all__ = ["run_record", "start_run_log", "finish_log"]

log = logging.getLogger(__name__)


def run_record(plan: Any, seed: int, paths: Any, files: Iterable[Path]) -> dict[str, Any]:
    """The ``explore.run`` metadata record: the plan, seed, robot, scene and sensor files (as
    the plan names them and resolved) and the SHA-256 of every file the run used (the plan's,
    its skills', the scene's, the robot's, the sensors')."""
    used = [Path(f) for f in files] + [p for p in (paths.tactile, paths.force_torque) if p is not None]
    return {
        "command": "explore run",
        "plan": plan.name,
        "plan_file": str(plan.path),
        "seed": int(seed),
        "robot": plan.robot,
        "scene": plan.scene,
        "sensors": {"tactile": plan.sensors.tactile, "force_torque": plan.sensors.force_torque},
        "resolved": {"robot": str(paths.robot), "scene": str(paths.scene),
                     "tactile": str(paths.tactile) if paths.tactile else None,
                     "force_torque": str(paths.force_torque) if paths.force_torque else None},
        "files": file_versions(dict.fromkeys(used), relative_to=Path.cwd()),
    }


def finish_log(robot: LoggingRobot, status: str, sim_time_s: float) -> dict[str, Any]:
    """Publish the run's log; what ``result.json`` says of it (``extra.log``). A log that
    cannot be finished is removed (never a half file under its name) and reported as
    ``{"path", "error"}``: the run's result is not lost over it."""
    try:
        return finish_run_log(robot, status, sim_time_s)
    except Exception as exc:
        log.exception("writing the raw log failed")
        robot.log.abort()
        return {"path": str(robot.log.path), "error": f"{type(exc).__name__}: {exc}"}
