"""Fixtures of the tests under ``tests/explore``: the padded iiwa of the motion tests
(``test_motion*.py``)."""
from __future__ import annotations

from pathlib import Path

import pytest

from explore.testing import padded_urdf
from explore.types import PadGeometry


@pytest.fixture(scope="module")
def padded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, PadGeometry]:
    return padded_urdf("iiwa")

