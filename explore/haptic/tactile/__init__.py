"""Tactile perception (being split into one module per concept)."""
from explore.haptic.tactile.perception import *  # noqa: F401,F403
from explore.haptic.tactile.perception import __all__  # noqa: F401
