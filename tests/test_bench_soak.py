"""bench/soak.py on a short soak: it runs the plan in a loop until the simulated time is
spent, and reports RSS samples (the 30-minute figure is `explore bench soak --json`)."""
from __future__ import annotations

from bench.soak import bench_soak, rss_bytes


def test_a_short_soak_spends_exactly_its_sim_time_and_reports_rss() -> None:
    r = bench_soak(sim_minutes=0.05, record=False, progress=False)  # 3 s: cut inside the first run
    assert r["sim_minutes"] == 0.05 and r["runs"] == 1 and r["statuses"] == {"timeout": 1}
    assert len(r["rss_samples_mib"]) == 2  # half-way (a soak shorter than 2 min) and the end
    first, end = r["rss_samples_mib"][0][1], r["rss_samples_mib"][-1][1]  # rounded to 0.1 MiB
    assert abs(r["rss_growth_ratio"] - end / first) < 1e-3
    assert r["rss_first_minute_mib"] > 10 and 0.5 < r["rss_growth_ratio"] < 2.0


def test_rss_is_this_process() -> None:
    before = rss_bytes()
    block = bytearray(64 * 1024 * 1024)
    block[::4096] = b"x" * len(block[::4096])  # touch every page
    assert rss_bytes() - before > 48 * 1024 * 1024
