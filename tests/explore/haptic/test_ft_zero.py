"""The F/T force zero found again out of contact (explore.haptic.ft_zero) and, through the
haptic layer, a drifting F/T sensor that no longer reads as a contact."""
from __future__ import annotations

import numpy as np
import pytest

from explore.errors import ConfigError
from explore.haptic.ft_zero import ForceZeroTracker
from explore.haptic.perception import HapticLayer
from explore.specs import FaultSpec
from explore.types import Pose, Wrench
from sim.faults import FaultyRobot
from skills.testing import scripted_robot

DT = 0.001
DIRECTION = np.array([0.6, -0.8, 0.0])


def _feed(tracker: ForceZeroTracker, seconds: float, force, *, t0: float = 0.0, speed_m_s: float = 0.0,
          clear: bool = True, seed: int = 0) -> tuple[list[float], float]:
    """``force(t)`` (N, F/T axes) plus filtered read-out noise, the correction subtracted as
    the kinesthetic perception does; the residual force magnitudes seen, and the end time."""
    rng = np.random.default_rng(seed)
    seen = []
    t = t0
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        f = np.asarray(force(t), dtype=float) + rng.normal(0.0, 0.06, 3) - tracker.correction_n
        tracker.update(f, t, [speed_m_s * t, 0.0, 0.5], clear)
        seen.append(float(np.linalg.norm(f)))
    return seen, t


def test_a_drifting_zero_is_detected_and_removed_in_free_space_at_rest() -> None:
    tr = ForceZeroTracker()
    drift = lambda t: 0.2 * t * DIRECTION  # the fault's 0.2 N/s
    seen, t = _feed(tr, 60.0, drift)
    assert tr.detected
    # nothing is changed before the drift is detected (0.2 N, 1 s), and then it is
    # followed: the residual stays off the 0.5 N contact threshold for the rest of the minute
    # (12 N of drift by then)
    assert max(seen[2000:]) < 0.45 and np.median(seen) < 0.15
    assert np.linalg.norm(tr.correction_n - drift(t)) < 0.1


def test_noise_alone_is_no_drift_and_changes_nothing() -> None:
    tr = ForceZeroTracker()
    _feed(tr, 30.0, lambda t: np.zeros(3), speed_m_s=0.02)
    assert not tr.detected and np.array_equal(tr.correction_n, np.zeros(3))
    assert np.linalg.norm(tr.estimate_n) < 0.05


def test_a_light_contact_held_at_rest_is_not_taken_for_the_zero() -> None:
    """A 1 N press on the pad's blind border (the tactile sensor sees nothing) for 20 s."""
    tr = ForceZeroTracker()
    _feed(tr, 20.0, lambda t: np.array([0.0, 0.0, -1.0]))
    assert not tr.detected and np.linalg.norm(tr.estimate_n) < 0.05


def test_nothing_is_followed_while_the_tactile_sensor_sees_a_contact_or_a_press_is_on() -> None:
    tr = ForceZeroTracker()
    _feed(tr, 10.0, lambda t: 0.2 * t * DIRECTION, clear=False)  # touching, or the array is faulty
    assert not tr.detected and np.array_equal(tr.estimate_n, np.zeros(3))
    _feed(tr, 10.0, lambda t: np.array([0.0, 0.0, -8.0]) + 0.2 * t * DIRECTION, speed_m_s=0.02)
    assert not tr.detected  # an 8 N press, moving or not, is far above max_residual_n


def test_a_contact_that_grows_as_the_pad_moves_into_it_is_no_zero() -> None:
    """The pad moves at 5 mm/s into a soft contact (500 N/m: 2.5 N/s, under 3 N for a second):
    the force changes over every 5 mm of travel, so rule 2 never takes it."""
    tr = ForceZeroTracker()
    _feed(tr, 1.1, lambda t: np.array([0.0, 0.0, -500.0 * 0.005 * t]), speed_m_s=0.005)
    assert not tr.detected and np.linalg.norm(tr.estimate_n) < 0.15


def test_the_drift_of_a_long_press_is_removed_once_the_pad_moves_off() -> None:
    tr = ForceZeroTracker()
    drift = lambda t: 0.2 * t * DIRECTION
    _, t = _feed(tr, 5.0, drift)  # free space: found and followed
    c0 = tr.correction_n.copy()
    _, t = _feed(tr, 4.0, lambda t: drift(t) + np.array([0.0, 0.0, -8.0]), t0=t + DT)  # a 4 s press
    assert np.array_equal(tr.correction_n, c0)  # frozen while pressing: 0.8 N of drift piles up
    seen, t = _feed(tr, 1.0, drift, t0=t + DT, speed_m_s=0.02)  # the pad departs
    assert seen[0] > 0.5 and max(seen[-500:]) < 0.4  # off the contact threshold within half a second


def test_bad_settings_are_one_line_errors() -> None:
    with pytest.raises(ConfigError, match="time_constant_s must be a positive number, got 0"):
        ForceZeroTracker(time_constant_s=0)
    with pytest.raises(ConfigError, match="detect_n 4.0 must be below max_residual_n 3.0"):
        ForceZeroTracker(detect_n=4.0)


def _free_space_robot(seed: int = 0):
    """A scripted arm at rest in free space: the F/T carries the pad's weight plus read-out
    noise, the tactile array shows only its noise."""
    rng = np.random.default_rng(seed)

    def wrench(t: float, tool: Pose) -> Wrench:
        return Wrench(rng.normal(0.0, 0.13, 3), rng.normal(0.0, 0.004, 3), t, "world")

    def counts(t: float, tool: Pose) -> np.ndarray:
        return np.clip(np.rint(rng.normal(0.0, 2.0, (6, 14))), 0, None)

    return scripted_robot(wrench, counts)


def test_the_haptic_layer_reports_a_drifting_f_t_sensor_and_never_feels_it_as_a_contact() -> None:
    robot = FaultyRobot(_free_space_robot(), FaultSpec(ft_bias_drift_n_per_s=0.2), np.random.default_rng(1))
    haptic = HapticLayer(robot)
    in_contact = []
    for _ in range(int(20.0 / robot.dt_s)):  # 4 N of drift by the end
        in_contact.append(haptic.update().kinesthetic.in_contact)
        robot.step()
    assert not any(in_contact)
    summary = haptic.health.summary()
    assert "ft_bias_drift" in summary["detected"]
    event = next(e for e in summary["events"] if e["fault"] == "ft_bias_drift")
    assert 0.9 < event["time_s"] < 1.6  # 0.2 N of drift: after 1 s and the filter's lag
    assert np.linalg.norm(haptic.kinesthetic.zero_correction[:3]) == pytest.approx(4.0, abs=0.15)


def test_without_drift_the_layer_reads_as_before_bit_for_bit() -> None:
    """No drift: nothing detected, no correction: the same estimates as a layer without the
    tracker (its updates are fed but never applied)."""
    a, b = HapticLayer(_free_space_robot(3)), HapticLayer(_free_space_robot(3))
    b.ft_zero.update = lambda *args, **kw: False  # type: ignore[method-assign]
    for _ in range(3000):
        sa, sb = a.update(), b.update()
        assert np.array_equal(sa.kinesthetic.wrench_ft.force, sb.kinesthetic.wrench_ft.force)
        a.robot.step()
        b.robot.step()
    assert not a.ft_zero.detected and "ft_bias_drift" not in a.health.summary()["detected"]
