"""Object models: closed 2-D profiles of lines and circular arcs, and the object YAML.

The objects of the recognition experiments are uniform cross-section prisms standing on a
table (seed 000, sec. IV): a closed outline made of planar and curved sides, extruded along
z. :class:`Profile` is that outline as a first-class value shared by the simulator (which
builds collision bodies from it) and the recognizer (which needs, for every side, the data of
seed 000's Table IV: end-points in polar form, entrance/exit angles, curvature, length,
orientation). This package imports no simulator.

Geometry conventions
--------------------
- Profile coordinates are the object's own frame (metres); the reference point for polar
  coordinates is the origin. ``home`` is the pose ``(x, y, phi)`` of that frame on the table
  in the model's home placement (seed 000: "usually at the origin"); queries never apply it,
  :meth:`Profile.at_home` does.
- Outlines are counter-clockwise (interior on the left). A clockwise input is reversed when
  ``normalise=True`` (the default), otherwise it is an error.
- A heading is the direction of travel along the outline, ``atan2(dy, dx)``. The outward
  normal is the heading minus 90°.
- Curvature is signed: ``+1/r`` for a convex arc (turning left, counter-clockwise), ``-1/r``
  for a concave one, 0 for a line. A corner's *turn* is the signed exterior angle
  (heading out − heading in, in (−π, π)); positive turns are convex corners.
- Signed distance is negative inside, positive outside.
- Sampling an arc puts the polyline vertices *on* the arc, with at most ``chord_tol`` between
  each chord and the arc (sagitta) and at most 90° per chord; so a sampled convex arc lies
  inside the true one by ≤ ``chord_tol``, a concave arc outside by ≤ ``chord_tol``.

The object YAML (``kind: object``) is :class:`ObjectModel`; its ``shape`` is a
discriminated union on ``type``: ``box``, ``cylinder``, ``sphere``, ``profile``, ``bar``,
``mesh``. Every shape's frame has z = 0 at mid-height (box, cylinder and extruded profile
span ``[-h/2, h/2]``; a bar's centre line lies in z = 0); meshes keep their file's frame.

Modules: :mod:`explore.profile.pieces` (segments, arcs, the query results),
:mod:`explore.profile.geometry` (:class:`Profile`), :mod:`explore.profile.schema` (the object
YAML models). Every public name is re-exported here.
"""
from __future__ import annotations

from explore.profile.geometry import Profile
from explore.profile.pieces import (
    DEFAULT_CHORD_TOL_M,
    Arc,
    Corner,
    OutlineSample,
    Piece,
    ProfileError,
    Segment,
    Surface,
    wrap_angle,
)
from explore.profile.schema import (
    ArcPiece,
    BarBox,
    BarShape,
    Bend,
    BoxShape,
    Collision,
    CylinderShape,
    LinePiece,
    MeshShape,
    ObjectModel,
    ProfileShape,
    Shape,
    SphereShape,
    StraightRun,
)

__all__ = [
    "ProfileError",
    "Segment",
    "Arc",
    "Piece",
    "Surface",
    "Corner",
    "OutlineSample",
    "Profile",
    "DEFAULT_CHORD_TOL_M",
    # YAML models
    "LinePiece",
    "ArcPiece",
    "BoxShape",
    "CylinderShape",
    "SphereShape",
    "ProfileShape",
    "StraightRun",
    "Bend",
    "BarShape",
    "BarBox",
    "MeshShape",
    "Shape",
    "Collision",
    "ObjectModel",
    "wrap_angle",
]
