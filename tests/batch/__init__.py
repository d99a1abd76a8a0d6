"""Tests of ``explore.app.batch`` (batch experiments)."""
