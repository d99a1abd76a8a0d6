"""Tactile perception: from one raw tactile frame to contact features in the pad frame.

Modules, one concept each: :mod:`.features` (what it reports: :class:`TactileFeatures`,
:class:`BoundaryEdge`, :class:`ContactType`, the world contact), :mod:`.geometry` (what
depends on the sensor spec only), :mod:`.perception` (:class:`TactilePerception`, its
parameters one frozen :class:`~explore.specs.TactilePerceptionParams` from the sensor file),
:mod:`.edges` (seed 000's boundary-edge fitting), :mod:`.api` (the cached default perception
of a spec and one-call functions).

Pipeline (one frame; what it computes and in which order is written out below in numpy and
Python scalars, the *reference*; the same computation runs as one compiled numba kernel call
per frame, see "Speed" at the end):

1. **Calibration** (seed 003, 3.1.1: "the voltage image has to be transferred to a pressure
   image ... characteristic curve"): counts → pressure (Pa) through
   :meth:`TactileSensorSpec.counts_to_pressure`; taxels below ``spec.threshold_counts`` read
   0 Pa. Integer frames go through a per-spec look-up table that also yields the binary
   contact mask and a saturation flag per taxel, so calibration is a single ``take``.
   Unintentional frames are dropped with the max/sum thresholds of seed 004's
   preprocessing (:func:`is_intentional`).
2. **Moments** (seed 003, eqs. 1-9): raw moments ``m_pq`` (eq. 1) of the pressure image
   ``f(x, y)``, centre of gravity ``x_c = m10/m00, y_c = m01/m00`` (eqs. 2-3; this is the
   centre of pressure, CoP), second-order central moments μ20, μ02, μ11 (eqs. 4-7),
   eccentricity ε (eq. 8) and orientation θ (eq. 9, the quality measure q1). All moments
   of the frame, and the per-region and per-side taxel counts, come out of **one** matrix
   product with a per-spec design matrix.
3. **Centring quality** q2 (eq. 11) and the **9-region vector** (seed 003, Fig. 5).
4. **CoC vs CoP and ZMP** (seed 001, ch. 2): the centre of contact (CoC) is the centroid of
   the binarised image, the centre of pressure (CoP) the pressure-weighted one; the ZMP
   features are their offset ``CoP − CoC``, proportional to the moment of force the load
   exerts about the in-plane axes through the CoC (Fig. 2.12, 2.20). PCA of the contact
   region (eigenvalues λ1 ≥ λ2 of the binary region's covariance, Fig. 2.10) separates
   point from edge contacts.
5. **Boundary edges** (seed 000, IV-A, Fig. 3/4 and Table I): boundary taxels of the contact
   region (image borders are not edges: the surface goes on beyond the pad), grouped by
   their outward normal into edges, each fitted with a line (and a circle for the
   curvature class of Table III), with the side of the edge the pressed surface lies on.
   Computed when the contact type needs it (thick regions touching the pad border) and
   otherwise on first access of :attr:`TactileFeatures.boundary_edges`. Each taxel's 3×3
   neighbourhood is a 9-bit code looked up in per-spec tables (boundary taxel? outward
   normal, its angle); the few tens of boundary taxels are then handled with small numpy
   calls or Python scalars, whichever costs less at that size (a numpy call costs about a
   microsecond whatever its size), with the same results to the bit.

Speed: the reference costs some 20 numpy calls per frame and as many again per boundary-edge
analysis, tens of microseconds of per-call overhead. :mod:`explore.haptic._tactile_kernels`
ports it line by line to numba (``njit(cache=True)``, no object mode): one call per integer
frame does calibration, moments, features, contact type and the boundary edges, and returns
one float array (plus the edge taxels) from which the result is built, its array fields being
views of that array, each its own slice; the :class:`BoundaryEdge` objects are built when
:attr:`TactileFeatures.boundary_edges` is first read. The results are the reference's to the
bit (same IEEE operations in the same order; where the reference's value comes from numpy's
BLAS or LAPACK the kernel reproduces their order and is checked against them, and the rare
decisions that hinge on numpy's own summation order within 1e-12 go back to the reference).
Float frames, pressure images and other integer dtypes take numpy's ``V.T @ B`` and then the
kernel. The first call compiles the kernels (some 12 s; cached in ``__pycache__``, later
processes load them in a fraction of a second); without numba, or with
``EXPLORE_TACTILE_JIT=0``, the reference runs.

Coordinates: metres in the pad surface frame (``docs/conventions.md``): taxel ``(i, j)``
(row i along y, column j along x) sits at :meth:`TactileSensorSpec.taxel_centres_m`.
Angles are radians in the pad x-y plane, counter-clockwise from +x.
"""
from explore.haptic.tactile.api import (
    boundary_edges,
    calibrate,
    extract_features,
    features_from_pressure,
    perception_for,
)
from explore.haptic.tactile.features import (
    BORDER_REGIONS,
    CORNER_REGIONS,
    CURVATURE_CLASSES_TABLE_III,
    INTERIOR_REGION,
    REGION_NAMES,
    SIDE_NAMES,
    BoundaryEdge,
    ContactType,
    TactileFeatures,
    WorldContact,
    curvature_classes,
    to_world,
    truncated_side,
)
from explore.haptic.tactile.perception import TactilePerception, is_intentional
from explore.specs import TactilePerceptionParams

__all__ = [
    "ContactType",
    "REGION_NAMES",
    "CORNER_REGIONS",
    "BORDER_REGIONS",
    "INTERIOR_REGION",
    "SIDE_NAMES",
    "CURVATURE_CLASSES_TABLE_III",
    "curvature_classes",
    "BoundaryEdge",
    "TactileFeatures",
    "WorldContact",
    "TactilePerception",
    "TactilePerceptionParams",
    "calibrate",
    "is_intentional",
    "extract_features",
    "features_from_pressure",
    "boundary_edges",
    "to_world",
    "truncated_side",
    "perception_for",
]
