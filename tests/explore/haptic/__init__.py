"""Tests of ``explore.haptic``."""
