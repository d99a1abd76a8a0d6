"""Skills keep under their force limit by themselves: the saturated force loop, its ceiling,
the press's penetration cap (scripted plane robot, no PyBullet)."""
from __future__ import annotations

from pathlib import Path

import pytest

from bench.combined import handover
from skills.base import SkillStatus
from skills.primitives import CEILING_FRACTION, force_rate
from tests.skills.test_engine import POKE, library, run

#: POKE in F/T-only mode (the mode whose border contacts the penetration cap guards)
POKE_FTS = POKE.replace("name: poke", "name: poke_fts").replace(
    "      - guarded_move: {max_travel_m: $reach_m, speed_m_s: 0.02}",
    "      - set_sensors: {mode: fts}\n      - guarded_move: {max_travel_m: $reach_m, speed_m_s: 0.02}")


def test_force_rate_backs_off_faster_than_it_presses() -> None:
    assert force_rate(10.0, 0.004, 0.01, 0.05) == pytest.approx(0.01)        # pressing: v_max
    assert force_rate(-10.0, 0.004, 0.01, 0.05) == pytest.approx(-0.04)      # overshoot: faster back
    assert force_rate(-100.0, 0.004, 0.01, 0.05) == pytest.approx(-0.05)     # ... up to the retreat limit
    assert force_rate(-100.0, 0.004, 0.01) == pytest.approx(-0.01)           # symmetric without one


def test_force_rate_ceiling_below_the_limit() -> None:
    limit = 20.0
    at = CEILING_FRACTION * limit
    # set point 8 N, force at the ceiling: straight back at the retreat speed
    assert force_rate(8.0 - at, 0.004, 0.01, 0.05, at, limit) == pytest.approx(-0.05)
    # below the ceiling: the plain loop
    assert force_rate(8.0 - 10.0, 0.004, 0.01, 0.05, 10.0, limit) == pytest.approx(-0.008)
    # a set point above the ceiling is left to the engine's guard (no silent cap)
    assert force_rate(25.0 - at, 0.004, 0.01, 0.05, at, limit) == pytest.approx(0.01)


def test_press_stops_at_its_penetration_cap_on_a_soft_contact(tmp_path: Path) -> None:
    """8 N on a 2.5 kN/m contact needs 3.2 mm: the press holds at 1.8 mm (at least half the
    force reached) instead, so a stiffer contact at that depth could not reach 20 N."""
    lib = library(tmp_path, POKE_FTS)
    status, out, rt, robot, plane = run(lib, "poke_fts", {"press_n": 8.0}, stiffness_n_per_m=2500.0,
                                        tactile=False)
    assert status is SkillStatus.SUCCESS, out.failure
    assert 4.0 <= out.max_force_n < 7.5 and rt.max_force_n < 7.5


def test_press_is_not_capped_when_the_tactile_sensor_tracks(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"press_n": 8.0}, stiffness_n_per_m=2500.0)
    assert status is SkillStatus.SUCCESS, out.failure
    # poke presses twice, each a TS-contact at the set force
    assert [c.kind.value for c in out.contacts] == ["TS", "TS"]
    assert [c.force_n for c in out.contacts] == pytest.approx([8.0, 8.0], abs=0.5)


def test_press_reaches_its_force_on_a_stiff_contact(tmp_path: Path) -> None:
    lib = library(tmp_path, POKE)
    status, out, *_ = run(lib, "poke", {"press_n": 8.0}, stiffness_n_per_m=10000.0)
    assert status is SkillStatus.SUCCESS, out.failure
    # poke presses twice, each a TS-contact at the set force
    assert [c.kind.value for c in out.contacts] == ["TS", "TS"]
    assert [c.force_n for c in out.contacts] == pytest.approx([8.0, 8.0], abs=0.5)


def test_handover_counts() -> None:
    assert handover(["FTS", "FTS", "TS", "TS"]) == (2, True, False)
    assert handover(["FTS", "TS", "FTS", "TS"]) == (1, True, True)
    assert handover(["FTS", "FTS"]) == (2, False, False)
    assert handover([]) == (0, False, False)


def test_force_rate_ceiling_watches_the_magnitude_when_the_loop_regulates_the_normal_part() -> None:
    """A loop on the normal force (5 N set, 6 N normal) with a 16 N sideways jam (|F| = 17 N
    above the 16 N ceiling) backs off: the set point it passes, not f_err + |F| = 16 N, is
    what the ceiling compares."""
    limit = 20.0
    assert force_rate(5.0 - 6.0, 0.004, 0.01, 0.03, 17.0, limit, 5.0) == pytest.approx(-0.03)
    assert force_rate(5.0 - 6.0, 0.004, 0.01, 0.03, 15.0, limit, 5.0) == pytest.approx(-0.004)  # below


def test_handover_ignores_bounds() -> None:
    from bench.combined import BOUND, contact_kind

    assert contact_kind({"kind": "TS", "features": {"border_bound": "+y"}}) == BOUND
    assert contact_kind({"kind": "TS", "features": {}}) == "TS"
    assert contact_kind({"kind": "FTS"}) == "FTS"
    # the pad's corner on a face (bounds), the edge on the pad border (FTS), then TS control
    assert handover(["FTS", BOUND, BOUND, "FTS", "TS", "TS"]) == (2, True, False)
    assert handover(["FTS", BOUND, "TS", BOUND, "TS"]) == (1, True, False)
    assert handover([BOUND, "TS", "FTS"]) == (0, True, True)
