"""Finding an edge from a coarse prior: the domain primitives of the ``find_edge`` skill.

A user knows roughly where an object is (a box in the world, the region) and maybe which way
its edge runs; never the exact edge pose. ``find_edge`` (``skills/library/find_edge.yaml``)
turns that prior into a pad lying across a real edge, ready for the edge skills:

1. ``enter_region``: put the pad before the region, its normal along the approach direction,
   and set the guarded travel that crosses the whole region;
2. touch the object, press, level the pad on the face (zero-force alignment), record;
   ``scan_update`` checks the imprint: a flush face (TS ``surface``) starts the scan, an
   imprint that already shows an edge ends it;
3. ``scan_step``: palpate across the face, in its plane, towards the robot (or across
   ``edge_hint``), until the imprint shows the face's boundary inside the pad (the tactile
   *edge* feature of seed 000: a pressed surface bounded by a straight edge), or the pad
   finds nothing (it is past the border: the step is halved between the last face touch and
   the miss); it fails when the scan leaves the region with the face still under the pad;
4. ``place_across_edge``: turn the pad's long side along the edge and its normal
   ``across_deg`` over it (between the two faces, so only the edge line touches), pitched by
   ``tilt_deg`` for the tracking skill that follows, ``clearance_m`` off the edge.

The edge found (point, direction, the face's normal and the outward direction) is kept in
the skill's outputs as ``edge_prior``; it is a starting point, not an estimate: the edge
skills that follow measure the edge and check their own evidence.

The primitives, one module per concept (this package re-exports every name; a test that
replaces a function a primitive calls, ``monkeypatch.setattr``, patches the module that calls
it, not this one):

- :mod:`~skills.edge_search.region`: the region prior, the object's likely box, the scan state's key;
- :mod:`~skills.edge_search.imprint`: a face's boundary edge read from the tactile imprint;
- :mod:`~skills.edge_search.configuration`: reconfigure, room_along_edge (the arm's configuration);
- :mod:`~skills.edge_search.touch`: sidestep, turn_pad (a touch that met the object badly);
- :mod:`~skills.edge_search.enter`: enter_region;
- :mod:`~skills.edge_search.scan`: scan_update, scan_step (the face scan);
- :mod:`~skills.edge_search.place`: place_across_edge, turn_over_edge.

Importing it registers them (in that order); :mod:`skills.primitives` imports it.
"""
from __future__ import annotations

# the import order is the primitives' registration order
# isort: off
from skills.edge_search.region import _SCAN, _object_box, _region
from skills.edge_search.imprint import _strip, imprint_edge_w
from skills.edge_search.configuration import (
    ALIGN_ROOM_DEG,
    RECONFIGURE_LIFTS_M,
    RECONFIGURE_SEEDS,
    ROOM_DEPTH_M,
    Reconfigure,
    ReconfigureParams,
    RoomAlongEdge,
    RoomAlongEdgeParams,
    _tilt_room,
)
from skills.edge_search.touch import SIDESTEP_BACK_M, Sidestep, SidestepParams, TurnPad, TurnPadParams
from skills.edge_search.enter import EnterRegion, EnterRegionParams
from skills.edge_search.scan import (
    CONFIRM_DEG,
    CONFIRM_M,
    CONFIRM_SHIFT_M,
    MAX_CANDIDATES,
    RETOUCHES,
    ScanStep,
    ScanStepParams,
    ScanUpdate,
    ScanUpdateParams,
    _rejected,
    _retouch,
    _same_line,
)
from skills.edge_search.place import PlaceAcrossEdge, PlaceParams, TurnOverEdge, TurnOverEdgeParams, _across_candidates
# isort: on

__all__ = [
    "EnterRegion", "EnterRegionParams", "PlaceAcrossEdge", "PlaceParams", "Reconfigure", "ReconfigureParams",
    "RoomAlongEdge", "RoomAlongEdgeParams", "ScanStep", "ScanStepParams", "ScanUpdate", "ScanUpdateParams",
    "Sidestep", "SidestepParams", "TurnOverEdge", "TurnOverEdgeParams", "TurnPad", "TurnPadParams", "imprint_edge_w",
    "ALIGN_ROOM_DEG", "CONFIRM_DEG", "CONFIRM_M", "CONFIRM_SHIFT_M", "MAX_CANDIDATES", "RECONFIGURE_LIFTS_M",
    "RECONFIGURE_SEEDS", "RETOUCHES", "ROOM_DEPTH_M", "SIDESTEP_BACK_M",
    # private names re-exported for the tests (they patch the modules that use them)
    "_SCAN", "_across_candidates", "_object_box", "_region", "_rejected", "_retouch", "_same_line", "_strip",
    "_tilt_room",
]
