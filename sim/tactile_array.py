"""Simulated tactile matrix on a compliant pad (the foam model).

One frame (:meth:`TactileArray.sample`) is built from one batched ray cast, one contact
query and numpy:

1. **Foam depth over the whole pad face.** Rays run along the pad's outward normal from
   ``foam_thickness`` behind the contact surface up to the surface, in the pad link's frame
   (``parentLinkIndex``: the link's centre-of-mass frame, so the pad's inertial origin must
   be at zero). The robot is masked out (``collisionFilterMask = ray_mask``). A ray that
   hits an object at fraction ``f`` gives depth ``d = foam · (1 − f)``. Rays sit on a grid
   over the *whole* pad rectangle: ``subsamples²`` cells per taxel on the active area and
   cells of the same size (clipped at the pad edge) on the border beyond it.
2. **Pressure from the engine's contact force.** The pad is a rigid backing on foam
   springs (:mod:`sim.foam`) whose face lies ``contact_recess_m`` behind the sensing
   surface, so depth alone says where the object presses but not how hard. For each
   touching object the push along the pad normal, ``F_n = -(Σ f_contact) · z_pad`` (normal
   and friction forces of its ``getContactPoints``), is shared over the cells whose rays hit
   that object in proportion to ``depth × cell area``. The share on border cells is dropped
   (the pad border is blind: FTS-contacts), the rest is summed per taxel. So the taxel sum
   equals the F/T normal force whenever the whole contact lies on the active area, tilted
   or not; an object touching the pad but hit by no ray (pad side, back) gives no taxel signal.
3. **Point spread of the foam.** A 2-D Gaussian PSF (seed 001, ch. 2: simulated WTS 0614
   with a Gaussian point-spread function) with ``σ = psf_sigma_m`` applied on the taxel
   grid in taxel units (``scipy.ndimage.gaussian_filter``, ``mode="reflect"``, columns
   renormalised): mass-preserving, so the taxel sum is kept. Precomputed as a matrix.
4. **Read-out.** Taxel pressure ``p = F_taxel / pitch²``; counts
   ``c = spec.pressure_to_counts(p) + N(0, noise_counts)`` (noise from the given generator
   only), rounded to integers and clipped to ``[0, max_counts]``. A sensor file's per-taxel
   ``taxel_gain`` scales ``p`` before the curve (``c = curve(g · p)``) and its ``dead_taxels``
   read 0 (after the noise is drawn: the generator's stream is the same); without them
   (the defaults) no array work is added.

The critical angle (no taxel reaches ``threshold_counts`` when the pad is tilted far
enough against a plane) follows from the recess: the plane touches the backing's low edge,
and the wedge it makes in the foam layer reaches the outermost taxel centre, ``b + pitch/2``
in from the edge (b the border), while ``tan α ≲ recess / (b + pitch/2)``; the pad rocking
on its foam (it turns towards the plane by the moment over the tilt spring) adds a few
degrees. Because the share of the force, not the depth, is thresholded, a taxel reads as
soon as its ray touches the wedge. The shipped presets were tuned with ``subsamples=1`` (one
ray per taxel centre); finer sampling puts rays nearer the active edge and raises the
critical angle.

Known limits: Bullet's ray cast against a sphere reads up to ~0.15 mm too deep where the
ray meets the surface obliquely (rim of the footprint); planes and boxes match to 1e-9 m.
Convex meshes are seen with their collision margin, as the contact sees them.
Cost: one ``rayTestBatch`` of ``n_rays`` (128 for the WTS 0614) dominates. PyBullet's rays
carry the fixed collision group 0x1 and run the narrow phase against every body whose
*mask* has that bit before ``collisionFilterMask`` drops the hit, so the arm's links must
not have 0x1 in their mask (``sim.world`` sets the groups so: ~1 ms per frame on the iiwa
otherwise, ~0.09 ms with). When no force is shared out (free motion), the array stages are
skipped: their result is exactly zero, so the frame is the same; the ray results are then
only turned into ``last_depth_m`` when that is read. The read-out (noise, rounding,
clipping, integer counts) is one compiled call (:func:`_readout`).
Everything is deterministic for a given generator state.
"""
from __future__ import annotations

import math
from operator import itemgetter

import numba
import numpy as np
import pybullet as p
from numpy.typing import NDArray
from scipy.ndimage import gaussian_filter

from explore.specs import TactileSensorSpec
from explore.types import TactileFrame
from sim.world import ROBOT_GROUP, WORLD_GROUP

__all__ = ["TactileArray", "WORLD_GROUP", "ROBOT_GROUP", "psf_matrix", "ray_grid"]


_KEY_LINKS = 1 << 16  # (object, link) → one integer key
# fields of a rayTestBatch result: (object id, link index, hit fraction, position, normal)
_OBJECT, _LINK, _FRACTION = itemgetter(0), itemgetter(1), itemgetter(2)
_NOISE_BLOCK = 256  # frames of read-out noise drawn per generator call (~1 s at 250 Hz)


@numba.njit(cache=True, fastmath=False, nogil=True)
def _readout(counts: NDArray, noise: NDArray, k: int, noise_counts: float,
             max_counts: float, out: NDArray) -> None:
    """Integer counts ``out = clip(rint(counts + noise_counts * noise[k]), 0, max_counts)``.

    Element by element what ``np.rint``, ``np.maximum``, ``np.minimum`` and
    ``astype(np.int32)`` did on the float array (bit-identical counts). ``counts`` is the
    curve's output, or zeros for a frame without force (``0 + x == x``; only the sign of a
    zero could differ, and it does not survive the clip). ``out`` is an int32 array of the
    same shape, allocated by the caller (returning a new array from compiled code costs more).
    """
    rows, cols = counts.shape
    for i in range(rows):
        for j in range(cols):
            c = np.rint(counts[i, j] + noise_counts * noise[k, i, j])
            if c < 0.0:
                c = 0.0
            if c > max_counts:
                c = max_counts
            out[i, j] = np.int32(c)


def _axis_cells(n: int, pitch: float, offset: float, half_pad: float, s: int
                ) -> tuple[NDArray, NDArray, NDArray]:
    """1-D cells along one pad axis: (centres, widths, taxel index or -1 on the border)."""
    h = pitch / s
    a0 = offset - n * pitch / 2.0
    centres = list(a0 + (np.arange(n * s) + 0.5) * h)
    widths = [h] * (n * s)
    index: list[int | np.integer] = list(np.arange(n * s) // s)
    lo_border = a0 + half_pad  # from the pad edge -half_pad up to a0
    hi_border = half_pad - (a0 + n * pitch)
    for side, border in ((-1, lo_border), (1, hi_border)):
        edge = a0 if side < 0 else a0 + n * pitch
        m = int(math.ceil(border / h - 1e-9)) if border > 1e-12 else 0
        for k in range(m):
            w = min(h, border - k * h)
            c = edge + side * (k * h + w / 2.0)
            centres.append(c)
            widths.append(w)
            index.append(-1)
    return np.array(centres), np.array(widths), np.array(index, dtype=np.int64)


def ray_grid(spec: TactileSensorSpec, subsamples: int = 1) -> tuple[NDArray, NDArray, NDArray]:
    """Cells covering the pad face in the pad surface frame.

    Returns ``(xy (n, 2), area (n,), taxel (n,))`` where ``taxel`` is the flat taxel index
    ``i * cols + j`` of a cell on the active area, or -1 on the border.
    """
    lx, ly = spec.pad_size_m
    xc, xw, xi = _axis_cells(spec.cols, spec.pitch_m, spec.active_offset_m[0], lx / 2.0, subsamples)
    yc, yw, yi = _axis_cells(spec.rows, spec.pitch_m, spec.active_offset_m[1], ly / 2.0, subsamples)
    X, Y = np.meshgrid(xc, yc)
    WX, WY = np.meshgrid(xw, yw)
    IX, IY = np.meshgrid(xi, yi)
    taxel = np.where((IX >= 0) & (IY >= 0), IY * spec.cols + IX, -1)
    return np.stack([X.ravel(), Y.ravel()], axis=1), (WX * WY).ravel(), taxel.ravel()


def psf_matrix(spec: TactileSensorSpec) -> NDArray:
    """(n, n) matrix of the Gaussian point spread on the flattened taxel grid, columns sum to 1."""
    n = spec.rows * spec.cols
    sigma_px = spec.psf_sigma_m / spec.pitch_m
    if sigma_px <= 0.0:
        return np.eye(n)
    M = np.empty((n, n))
    impulse = np.zeros((spec.rows, spec.cols))
    for k in range(n):
        impulse.flat[k] = 1.0
        M[:, k] = gaussian_filter(impulse, sigma_px, mode="reflect").ravel()
        impulse.flat[k] = 0.0
    return M / M.sum(axis=0, keepdims=True)


class TactileArray:
    """The tactile matrix of one pad link (see the module docstring for the model).

    ``sample(t)`` returns a full :class:`~explore.types.TactileFrame` now; the caller holds
    it until the next frame is due. Diagnostics of the last frame: ``last_depth_m``
    (per ray), ``last_taxel_force_n`` (rows, cols; after the PSF, before noise) and
    ``last_normal_force_n`` (sum of the contact forces along the pad normal).
    """

    def __init__(
        self,
        client: int,
        body: int,
        pad_link: int,
        spec: TactileSensorSpec,
        pad_thickness_m: float,
        rng: np.random.Generator,
        ray_mask: int = WORLD_GROUP,
        *,
        subsamples: int = 1,
    ) -> None:
        if subsamples < 1:
            raise ValueError(f"subsamples must be >= 1, got {subsamples}")
        self.client = client
        self.body = body
        self.pad_link = pad_link
        self.spec = spec
        self.pad_thickness_m = float(pad_thickness_m)
        self.ray_mask = int(ray_mask)
        self.subsamples = int(subsamples)
        self._rng = rng
        self._sequence = 0
        # the pad's contact is PyBullet's rigid one; its compliance is the foam spring (sim.foam)

        xy, area, taxel = ray_grid(spec, self.subsamples)
        z_surface = self.pad_thickness_m / 2.0
        z_start = z_surface - spec.foam_thickness_m
        self.n_rays = len(area)
        self._from = [(float(x), float(y), z_start) for x, y in xy]
        self._to = [(float(x), float(y), z_surface) for x, y in xy]
        self.ray_xy_m = xy
        self._area = area
        self._active = np.flatnonzero(taxel >= 0)
        self._active_taxel = taxel[self._active]
        self._n_taxels = spec.rows * spec.cols
        self._area_per_taxel = np.bincount(self._active_taxel, area[self._active], minlength=self._n_taxels)
        self._psf = psf_matrix(spec)
        self._psf_is_identity = spec.psf_sigma_m <= 0.0
        self._last_depth: NDArray | None = np.zeros(self.n_rays)
        self._last_rays: tuple | None = None  # ray results of the last frame (for last_depth_m)
        self.last_taxel_force_n = np.zeros((spec.rows, spec.cols))
        self.last_normal_force_n = 0.0
        self._no_hit_key = np.full(self.n_rays, -1, dtype=np.int64)  # read-only, shared
        # read-out noise, drawn in blocks: one generator call per _NOISE_BLOCK frames fills
        # the same values in the same order as one standard_normal((rows, cols)) per frame
        self._noise = np.empty((0, spec.rows, spec.cols))
        self._noise_next = 0
        # the kernel only reads these (not flagged read-only: that would be another numba type)
        self._zero_counts = np.zeros((spec.rows, spec.cols))  # the curve's output for no force
        self._no_noise = np.zeros((1, spec.rows, spec.cols))  # stands in when noise_counts == 0
        # the sensor file's calibration: None when it is the default (nothing to do per frame)
        self._gain = spec.gain_matrix() if spec.calibrated_per_taxel else None
        self._dead = spec.dead_mask() if spec.dead_taxels else None

    @property
    def last_depth_m(self) -> NDArray:
        """Foam depth per ray (m) of the last frame (converted from its ray results on the
        first read). A frame without a pressing contact on the pad casts no rays (its counts
        do not depend on them): then the rays are cast on this read, which gives the frame's
        depths if read before the world steps again."""
        if self._last_depth is None:
            if self._last_rays is None:
                self._last_rays = self._ray_cast()
            self._last_depth = self._depth_and_key(self._last_rays)[0]
        return self._last_depth

    @last_depth_m.setter
    def last_depth_m(self, depth: NDArray) -> None:
        self._last_depth = depth

    # --- per frame ---------------------------------------------------------------------

    def _ray_cast(self) -> tuple:
        """One rayTestBatch over the pad face (the raw PyBullet results)."""
        return p.rayTestBatch(self._from, self._to, parentObjectUniqueId=self.body,
                              parentLinkIndex=self.pad_link, collisionFilterMask=self.ray_mask,
                              physicsClientId=self.client)

    def _cast(self) -> tuple[NDArray, NDArray]:
        """One rayTestBatch: (depth per ray in m, (object, link) key per ray, -1 if no hit)."""
        return self._depth_and_key(self._ray_cast())

    def _depth_and_key(self, res: tuple) -> tuple[NDArray, NDArray]:
        """Ray results → (depth per ray in m, (object, link) key per ray, -1 if no hit)."""
        # C-level iteration over the result tuples (map + itemgetter) instead of list
        # comprehensions: ~2 µs per column instead of ~6
        n = self.n_rays
        if max(map(_OBJECT, res)) < 0:  # nothing within the foam (free motion): no array work
            return np.zeros(n), self._no_hit_key
        frac = np.fromiter(map(_FRACTION, res), float, n)
        obj = np.fromiter(map(_OBJECT, res), np.int64, n)
        link = np.fromiter(map(_LINK, res), np.int64, n)
        hit = obj >= 0
        key = np.where(hit, obj * _KEY_LINKS + link + 1, -1)
        depth = np.where(hit, self.spec.foam_thickness_m * (1.0 - frac), 0.0)
        return depth, key

    def depth_map(self) -> NDArray:
        """(rows, cols) foam depth per taxel in m (mean over its cells) from one ray cast."""
        depth, _ = self._cast()
        a = self._active
        per = np.bincount(self._active_taxel, depth[a] * self._area[a], minlength=self._n_taxels)
        return (per / self._area_per_taxel).reshape(self.spec.rows, self.spec.cols)

    def _normal_forces(self) -> dict[int, float]:
        """Push into the pad along its normal per touching (object, link), in N."""
        cps = p.getContactPoints(bodyA=self.body, linkIndexA=self.pad_link, physicsClientId=self.client)
        if not cps:
            return {}
        quat = p.getLinkState(self.body, self.pad_link, physicsClientId=self.client)[5]
        m = p.getMatrixFromQuaternion(quat)
        zx, zy, zz = m[2], m[5], m[8]  # pad z axis in the world
        forces: dict[int, float] = {}
        for c in cps:
            # Force on the pad (A): normal c[7] (on B, pointing B→A) and the two friction terms.
            n, d1, d2 = c[7], c[11], c[13]
            push = -(c[9] * (n[0] * zx + n[1] * zy + n[2] * zz)
                     + c[10] * (d1[0] * zx + d1[1] * zy + d1[2] * zz)
                     + c[12] * (d2[0] * zx + d2[1] * zy + d2[2] * zz))
            key = c[2] * _KEY_LINKS + c[4] + 1
            forces[key] = forces.get(key, 0.0) + push
        return forces

    def taxel_forces(self) -> NDArray:
        """(rows, cols) taxel forces in N after the point spread (no noise, no curve)."""
        return self._taxel_forces()[0]

    def _taxel_forces(self) -> tuple[NDArray, bool]:
        """:meth:`taxel_forces` and whether the frame is all zero (no force shared out)."""
        forces = self._normal_forces()
        # the rays are cast only if some force is to be shared out over them (free motion
        # costs no ray batch) and become arrays only then
        res = self._ray_cast() if any(fn > 0.0 for fn in forces.values()) else None
        self._last_rays, self._last_depth = res, None
        depth = key = None
        share = None
        total = 0.0
        for k, fn in forces.items():
            if fn <= 0.0:
                continue
            total += fn
            if depth is None:
                assert res is not None  # a force > 0 had the rays cast
                depth, key = self._depth_and_key(res)
                self._last_depth = depth
            hit = key == k
            w = depth[hit] * self._area[hit]
            wsum = float(w.sum())
            if wsum > 0.0:
                if share is None:
                    share = np.zeros(self.n_rays)
                share[hit] = fn * w / wsum
        self.last_normal_force_n = total
        if share is None:
            # nothing shared out (no contact, or no ray on a touching object): the bincount
            # and the PSF of zeros are exactly zero, so skip them
            out = np.zeros((self.spec.rows, self.spec.cols))
            self.last_taxel_force_n = out
            return out, True
        a = self._active
        taxel: NDArray = np.bincount(self._active_taxel, share[a], minlength=self._n_taxels)
        if not self._psf_is_identity:
            taxel = self._psf @ taxel
        out = taxel.reshape(self.spec.rows, self.spec.cols)
        self.last_taxel_force_n = out
        return out, False

    def _next_noise(self) -> int:
        """Index of this frame's read-out noise in ``self._noise`` (drawn in blocks)."""
        k = self._noise_next
        if k == len(self._noise):
            spec = self.spec
            self._noise = self._rng.standard_normal((_NOISE_BLOCK, spec.rows, spec.cols))
            k = 0
        self._noise_next = k + 1
        return k

    def sample(self, time_s: float) -> TactileFrame:
        """A full frame now: depth → pressure → spread → curve → noise → integer counts."""
        spec = self.spec
        taxel, empty = self._taxel_forces()
        # the curve maps zero pressure to exactly 0 counts: a frame without force is noise only
        if empty:
            base = self._zero_counts
        elif self._gain is None:
            base = spec.pressure_to_counts(taxel / spec.taxel_area_m2)
        else:
            base = spec.pressure_to_counts(self._gain * (taxel / spec.taxel_area_m2))
        nc = spec.noise_counts
        counts = np.empty(self._zero_counts.shape, dtype=np.int32)
        if nc > 0.0:
            k = self._next_noise()  # before reading self._noise: it may draw a new block
            _readout(base, self._noise, k, nc, spec.max_counts, counts)
        else:
            _readout(base, self._no_noise, 0, 0.0, spec.max_counts, counts)
        if self._dead is not None:
            counts[self._dead] = 0
        frame = TactileFrame._trusted(counts, float(time_s), spec, self._sequence)
        self._sequence += 1
        return frame
