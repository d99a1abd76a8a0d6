"""Tests of ``examples/`` (the example scripts and files)."""
