"""The same episodes as Ray tasks on a local Ray instance."""
from __future__ import annotations

from explore.app.batch.executor import Episode, run_episodes

FN = "explore.app.batch.testing:noisy_square"


def test_ray_gives_the_same_results_and_handles_failures(tmp_path, ray_local):
    eps = [Episode(f"sq-{i}", FN, {"x": float(i), "seed": i}) for i in range(6)]
    eps += [Episode("crasher", "explore.app.batch.testing:crash", {}),
            Episode("bad", "explore.app.batch.testing:raise_error", {"message": "ray boom"})]
    local = run_episodes(eps, tmp_path / "local", workers=2, progress=False)
    remote = run_episodes(eps, tmp_path / "ray", workers=2, ray_address="local", progress=False)
    assert [r.id for r in remote] == [e.id for e in eps]
    assert {r.worker["backend"] for r in remote if r.ok} == {"ray"}
    assert [(r.status, r.attempts, r.result) for r in remote] == \
        [(r.status, r.attempts, r.result) for r in local]
    crasher, bad = remote[-2], remote[-1]
    assert crasher.status == "failed" and crasher.attempts == 2
    assert crasher.error.startswith("worker process died")
    assert "RuntimeError: ray boom" in bad.error
    # resume through Ray: nothing left to do but the failed ones
    again = run_episodes(eps[:6], tmp_path / "ray", ray_address="local", progress=False)
    assert [r.skipped for r in again] == [True] * 6
