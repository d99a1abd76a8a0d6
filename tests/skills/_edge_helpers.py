"""The pad, contacts and skill run shared by the edge-primitive tests (``test_edge_*.py``)."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from explore.haptic.fusion import AlignmentTracker, Contact, ContactKind
from skills.base import ShapeEstimate, SkillOutputs
from skills.primitives import SkillRun

PAD = (0.0536, 0.0264)


def _contact(x: float, kind: ContactKind, y: float = 0.0) -> Contact:
    feats = {} if kind is ContactKind.FTS else {"tactile": {"contact_type": "edge", "edge_direction": [1.0, 0.0]}}
    return Contact(0.0, kind, np.array([x, y, 0.2]), np.array([0.0, 0.0, 1.0]), 5.0, np.zeros(2), 0.001,
                   True, feats)


def _run(contacts: list[Contact]) -> tuple[SkillRun, SimpleNamespace]:
    out = SkillOutputs()
    run = SkillRun("t", {}, out, AlignmentTracker(PAD, accept_unsafe=False), PAD, 0.0)
    ctx = SimpleNamespace(estimate=ShapeEstimate())
    for c in contacts:
        out.contacts.append(c)
        run.edge_contacts.append(c)
    return run, ctx
