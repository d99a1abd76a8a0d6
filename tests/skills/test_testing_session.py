"""skills.testing.SceneSession: the F/T sensor can be replaced by another sensor file."""
from __future__ import annotations

import pytest

from explore.errors import ConfigError
from skills.testing import SceneSession


def test_scene_session_takes_another_ft_sensor_file() -> None:
    with SceneSession("default", seed=0) as s:
        assert s.robot.ft_spec.name == "ftc50_40" and s.robot.ft_spec.drift_torque_nm == 0.0
    with SceneSession("default", seed=0, ft_sensor="ftc50_40_drift") as s:
        assert s.robot.ft_spec.name == "ftc50_40_drift" and s.robot.ft_spec.drift_torque_nm > 0.0
        assert s.robot.tactile_spec.name == "wts0614"  # the tactile sensor is kept


def test_scene_session_rejects_a_sensor_file_without_ft() -> None:
    with pytest.raises(ConfigError, match="no force_torque section"):
        SceneSession("default", seed=0, ft_sensor="wts0614")
