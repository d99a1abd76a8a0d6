"""Test-session settings shared by every test folder."""
from __future__ import annotations

import os
import tempfile

# explore run records each finished run's sim time in the user's cache (the progress bar's
# expected time, explore.app.progress.RunTimes): the tests write theirs into a folder of
# their own, not the user's home; subprocesses inherit it
os.environ["XDG_CACHE_HOME"] = tempfile.mkdtemp(prefix="explore_test_cache_")
