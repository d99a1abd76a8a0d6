"""Primitives: the registered, typed, non-blocking building blocks of skills.

A primitive is a class registered by name with a typed parameter model::

    @primitive("guarded_move", GuardedMoveParams, kind="movement", events=("contact", "no_contact"))
    class GuardedMove(Primitive):
        def start(self, ctx, run): ...
        def tick(self, ctx, run) -> PrimitiveStatus: ...

A skill file calls it by name with arguments (``{guarded_move: {max_travel_m: 0.05}}``);
the arguments are validated against the model when the file is loaded (unknown or
misspelt keys are errors with "did you mean") and again, once ``$`` expressions are
evaluated, when the call starts. One instance serves one call: ``start`` once, then ``tick``
every control tick until it returns ``DONE`` or ``FAILED``; it may raise events
(``run.raise_event``) that the skill's transitions read. A primitive commands
``ctx.controller`` and never steps the robot. :func:`primitive_schema` exports the registry
(names, parameters with types, defaults and units) for ``explore skills show``.

Kinds, one module each behind the one registry (:mod:`skills.primitives.registry`: the
decorator, the lookup, the base classes and the shared helpers): **movement** primitives
move in the tool or world frame (move_relative, move_to, move_above, save_pose,
guarded_move, depart: :mod:`~skills.primitives.movement`); **control** primitives close a
loop on the sensors or set them up (press_to_force, hold, zero_force_align,
rotate_about_contact, set_sensors: :mod:`~skills.primitives.control`); **domain**
primitives build the skill's estimates (record_contact, detect_corner, edge_under_pad, mark_corner,
align_to_edge_estimate, step_along_edge, reverse_direction, fit_edge, classify_region:
:mod:`~skills.primitives.domain`; find_edge's in :mod:`skills.edge_search`). Importing this
package registers every one of them, in that order; the names below are re-exported so
``from skills.primitives import X`` works for each. A test that replaces a function a
primitive calls (``monkeypatch.setattr``) patches the module that calls it, not this one.

Units: metres, seconds of sim time, newtons; angles in parameters are degrees (``_deg``).
Motion primitives lower or raise the controller's speed limits for their own motion and
restore them in :meth:`Primitive.end`.
"""
from __future__ import annotations

# registration order: registry, then movement, control, domain (isort: split keeps it)
from skills.primitives.registry import (
    PRIMITIVES,
    REST_JOINT_SPEED_RAD_S,
    REST_WAIT_S,
    Direction,
    Primitive,
    PrimitiveInfo,
    PrimitiveStatus,
    SkillRun,
    Vec3,
    _MoveTo,
    _pose_with,
    contact_view,
    get_primitive,
    param,
    primitive,
    primitive_schema,
    weighted_line,
)

# isort: split
from skills.primitives.movement import (
    BLOCKED_SIDE_FRACTION,
    BLOCKED_SIDE_OFFSET_M,
    COMPLIANT_REST_MAX_S,
    DEPART_ROCKS_DEG,
    DEPART_TILTS_DEG,
    DEPART_TURNS_DEG,
    SETTLE_JOINT_SPEED_RAD_S,
    SETTLE_MAX_S,
    SETTLE_MIN_S,
    Depart,
    DepartParams,
    GuardedMove,
    GuardedMoveParams,
    MoveAbove,
    MoveAboveParams,
    MoveRelative,
    MoveRelativeParams,
    MoveTo,
    MoveToParams,
    PoseArg,
    SavePose,
    SavePoseParams,
    departure,
)

# isort: split
from skills.primitives.control import (
    ALIGN_BLOCKED_FORCE,
    ALIGN_FOLLOW_M,
    ALIGN_FOLLOW_RAD,
    CEILING_FRACTION,
    Hold,
    HoldParams,
    PressParams,
    PressToForce,
    RotateAboutContact,
    RotateAboutContactParams,
    SetSensors,
    SetSensorsParams,
    ZeroForceAlign,
    ZeroForceAlignParams,
    force_limit_n,
    force_rate,
)

# isort: split
from skills.primitives.domain import (
    BEYOND_CORNER_M,
    FACE,
    LEADING_RESIDUAL,
    STEP_ROLLS_DEG,
    AlignParams,
    AlignToEdgeEstimate,
    ClassifyRegion,
    ClassifyRegionParams,
    DetectCorner,
    DetectCornerParams,
    EdgeUnderPad,
    EdgeUnderPadParams,
    FitEdge,
    FitEdgeParams,
    MarkCorner,
    MarkCornerParams,
    RecordContact,
    RecordContactParams,
    ReverseDirection,
    ReverseParams,
    StepAlongEdge,
    StepParams,
    edge_evidence,
    tactile_corner,
)

__all__ = [
    "PrimitiveStatus",
    "Primitive",
    "PrimitiveInfo",
    "SkillRun",
    "PRIMITIVES",
    "primitive",
    "get_primitive",
    "primitive_schema",
    "contact_view",
    "param",
    # the rest of the names the package has always offered, re-exported from its modules
    "REST_JOINT_SPEED_RAD_S",
    "REST_WAIT_S",
    "Direction",
    "Vec3",
    "weighted_line",
    "BLOCKED_SIDE_FRACTION",
    "BLOCKED_SIDE_OFFSET_M",
    "COMPLIANT_REST_MAX_S",
    "DEPART_ROCKS_DEG",
    "DEPART_TILTS_DEG",
    "DEPART_TURNS_DEG",
    "SETTLE_JOINT_SPEED_RAD_S",
    "SETTLE_MAX_S",
    "SETTLE_MIN_S",
    "Depart",
    "DepartParams",
    "GuardedMove",
    "GuardedMoveParams",
    "MoveAbove",
    "MoveAboveParams",
    "MoveRelative",
    "MoveRelativeParams",
    "MoveTo",
    "MoveToParams",
    "PoseArg",
    "SavePose",
    "SavePoseParams",
    "departure",
    "ALIGN_BLOCKED_FORCE",
    "ALIGN_FOLLOW_M",
    "ALIGN_FOLLOW_RAD",
    "CEILING_FRACTION",
    "Hold",
    "HoldParams",
    "PressParams",
    "PressToForce",
    "RotateAboutContact",
    "RotateAboutContactParams",
    "SetSensors",
    "SetSensorsParams",
    "ZeroForceAlign",
    "ZeroForceAlignParams",
    "force_limit_n",
    "force_rate",
    "BEYOND_CORNER_M",
    "FACE",
    "LEADING_RESIDUAL",
    "STEP_ROLLS_DEG",
    "AlignParams",
    "AlignToEdgeEstimate",
    "ClassifyRegion",
    "ClassifyRegionParams",
    "DetectCorner",
    "DetectCornerParams",
    "EdgeUnderPad",
    "EdgeUnderPadParams",
    "FitEdge",
    "FitEdgeParams",
    "MarkCorner",
    "MarkCornerParams",
    "RecordContact",
    "RecordContactParams",
    "ReverseDirection",
    "ReverseParams",
    "StepAlongEdge",
    "StepParams",
    "edge_evidence",
    "tactile_corner",
    # private names, re-exported so that the old dotted path keeps working for the code and tests that import them
    "_MoveTo",
    "_pose_with",
]

# the find_edge skill's primitives register themselves on import (they build on the above)
import skills.edge_search  # noqa: E402,F401  (after every name it imports from this module)
