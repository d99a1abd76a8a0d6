"""``explore bench edge``'s bent-bar case: the continuous skill follows the bar and fits its
curve (a line fit of a bent bar's contacts fails by design: the case used to report 0/1)."""
from __future__ import annotations

import pytest

from bench.edge import _bent_bar


def test_the_bent_bar_case_follows_the_bar_and_fits_a_curve() -> None:
    r = _bent_bar(0)
    assert r["success"], r["failure"]
    assert r["radius_fit_m"] == pytest.approx(r["radius_true_m"], rel=0.05)
    assert r["contact_error_mm"] < 3.0 and r["endpoint_error_mm"] < 5.0
