"""Tests of ``skills``."""
