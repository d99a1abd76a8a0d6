"""Tests of the project (``pytest`` from the checkout)."""
