"""What ``explore run --log`` and ``explore replay`` call (:mod:`explore.app.cli` stays thin)."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from explore.errors import ConfigError

__all__ = ["check_log_option", "replay_command"]


def check_log_option(path: Path) -> None:
    """``--log FILE.mcap``: a file name ending in ``.mcap`` in a folder that can be made."""
    if path.is_dir():
        raise ConfigError(f"--log: '{path}' is a folder, expected a file name (e.g. {path / 'run.mcap'})")
    if path.suffix != ".mcap":
        raise ConfigError(f"--log: '{path}' should end in .mcap (the raw log is an MCAP file)")


def replay_command(log: str | Path, *, sensor: str | None, topics: str | Path | None, out: Path,
                   record: bool) -> dict[str, Any]:
    """``explore replay``: :func:`explore.app.rawlog.replay.replay_log`; ``result.json``'s content."""
    # deferred: heavy (the haptic kernels, rerun), loaded only for explore replay
    from explore.app.rawlog.replay import replay_log

    return replay_log(log, sensor=sensor, topics=topics, out_dir=out, record=record).result.to_dict()
