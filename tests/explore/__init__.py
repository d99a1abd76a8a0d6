"""Tests of ``explore``."""
