"""One local Ray instance for the batch tests that need it (started once, ~5-10 s), shut down
after the last test of this folder: the tests after it start their own (``bench batch``
measures a fresh instance's start-up; a second ``ray.init`` in the process is an error)."""
from __future__ import annotations

import pytest


@pytest.fixture(scope="package")
def ray_local():
    """A real local Ray instance (2 CPUs, no dashboard) in this process, or a clean skip
    when Ray cannot start on this machine."""
    ray = pytest.importorskip("ray")
    if not ray.is_initialized():
        try:
            ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
                     configure_logging=False)
        except Exception as exc:  # pragma: no cover - depends on the machine
            pytest.skip(f"ray cannot start here: {type(exc).__name__}: {exc}")
    yield ray
    ray.shutdown()
