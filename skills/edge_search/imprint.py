"""Reading a face's boundary edge from the tactile imprint: the world line of a pressed surface
bounded by an edge (:func:`imprint_edge_w`), and whether the imprint is a strip narrower than
the pad (:func:`_strip`)."""
from __future__ import annotations

import numpy as np

from explore.haptic.tactile import ContactType, TactileFeatures
from explore.types import Pose


def _strip(f: TactileFeatures) -> bool:
    """A pressed surface bounded by an edge that does not reach the array's side beyond it
    (towards the surface): a face narrower than the pad (a bar's top), not a face's border."""
    esn = f.edge_surface_normal
    if esn is None:
        return False
    sx, sy = float(esn[0]), float(esn[1])
    side = (3 if sy > 0 else 2) if abs(sy) >= abs(sx) else (1 if sx > 0 else 0)
    return not bool(f.sides[side])


def imprint_edge_w(f: TactileFeatures, pose: Pose) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """World (point, direction, outward) of a face's boundary edge seen by the tactile image,
    or ``None``: the imprint must be a pressed surface bounded by an edge (``edge_surface_normal``
    set); ``outward`` is the in-plane unit vector from the surface over the edge."""
    if not f.in_contact or f.contact_type not in (ContactType.EDGE, ContactType.CORNER):
        return None
    esn = getattr(f, "edge_surface_normal", None)
    if esn is None or f.edge_point_m is None or f.edge_direction is None:
        return None
    pt, dr = f.edge_point_m, f.edge_direction
    # the face's border the scan crosses runs along the pad's long side (the scan leads with
    # the short side): of a corner's two edges, or several, take the straight one most along x
    edges = [e for e in f.boundary_edges if e.straight and not e.closed]
    if len(edges) > 1:
        e = max(edges, key=lambda k: (abs(float(k.direction[0])), k.length_m))
        pt, dr, esn = e.point_m, e.direction, e.surface_normal
    R = pose.R
    point = pose.transform_point(np.array([float(pt[0]), float(pt[1]), 0.0]))
    d = R @ np.array([float(dr[0]), float(dr[1]), 0.0])
    out = -(R @ np.array([float(esn[0]), float(esn[1]), 0.0]))
    return point, d / float(np.linalg.norm(d)), out / float(np.linalg.norm(out))
