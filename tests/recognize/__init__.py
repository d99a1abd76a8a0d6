"""Tests of ``explore.recognize`` (object recognition from touch)."""
