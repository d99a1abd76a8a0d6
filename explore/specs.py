"""Typed models of the sensor YAML files (the simulator's presets are ``sim/sensors/*.yaml``,
loaded by name with :func:`sim.sensor_files.load_sensor_file`; any file by path with
``explore.config.load_model(path, SensorFile)``).

The same models describe a simulated sensor and a real one: the simulator reads them to
synthesise readings, the haptic layer reads them to calibrate and interpret readings.
Defaults are the paper's sensors with their sources cited.
"""
from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from explore.config import StrictModel

__all__ = [
    "TactilePerceptionParams",
    "TactileSensorSpec",
    "ForceTorqueSensorSpec",
    "FaultSpec",
    "FAULT_NAMES",
    "SensorFile",
]

# Weiss WTS 0614: 6 x 14 cells at 3.4 mm (seed 001, ch. 2; seed 004, sec. III).
_WTS_PITCH_M = 0.0034
#: the widest row of the pad's box backing when a sensor file gives no ``backing_cells``: the
#: backing is split into an odd number of rows along the pad's x axis
#: (:attr:`TactileSensorSpec.backing_grid`). PyBullet keeps at most 4 contact points per pair
#: of shapes, and a pad pressed on a triangle mesh (the bag-of-words reliefs) as one box sank
#: up to 1.3 mm into it between its 4 points and was pushed out at 18 N (docs/safety.md);
#: 6 mm makes the WTS pad 1 x 5 rows of 53.6 x 5.3 mm
BACKING_ROW_M = 0.006
# Weiss DSA-class sensors report 12-bit values.
_WTS_BITS = 12
# WTS 0614 frame rate: up to 270 frames/s (issue 3); we run the sim at 250 Hz by default.
_WTS_RATE_HZ = 250.0
# SCHUNK FTC 50-40: +-150 N, +-4 Nm (Mx, My), +-8 Nm (Mz), 5 % accuracy, 1 kHz (seed 003, 3.2).
_FTC_FORCE_RANGE_N = (150.0, 150.0, 150.0)
_FTC_TORQUE_RANGE_NM = (4.0, 4.0, 8.0)
_FTC_RATE_HZ = 1000.0


class TactilePerceptionParams(StrictModel):
    """How the haptic layer reads a tactile frame: intent thresholds and the contact
    classifier's parameters (:class:`explore.haptic.tactile.TactilePerception` documents what
    each does). The ``perception:`` section of a sensor file's ``tactile:``; every key is
    optional, the defaults are the documented ones.

    Frozen: to change a parameter make a new object (:meth:`replace`) and give it to the
    perception (``perception.params = new``), which rebuilds what depends on it once.
    """

    model_config = {"title": "tactile perception"}

    max_threshold_pa: float = Field(0.0, ge=0.0, description="a frame whose maximum pressure is below this is unintentional (seed 004)")
    sum_threshold_pa: float = Field(0.0, ge=0.0, description="a frame whose summed pressure is below this is unintentional (seed 004)")
    min_active_taxels: int = Field(1, ge=1, description="fewer taxels above threshold: no contact")
    border_taxels: int | None = Field(
        None, ge=1, le=256, description="width of the 9 regions' border bands, taxels; none: max(1, min(rows, cols) // 3)")
    surface_fraction: float = Field(0.85, gt=0.0, le=1.0, description="active area fraction from which a contact is SURFACE")
    edge_ratio: float = Field(0.2, ge=0.0, le=1.0, description="elongated: width² ≤ edge_ratio · length²")
    edge_max_width_taxels: float = Field(2.5, gt=0.0, description="a thin (line) imprint is at most this wide, pitches")
    point_max_radius_m: float = Field(0.006, gt=0.0, le=1.0, description="a POINT contact's largest equivalent radius")
    sigma_floor_m: float | None = Field(None, ge=0.0, le=1.0, description="floor of the position σ; none: pitch / 10")
    normal_gap_deg: float = Field(30.0, gt=0.0, le=360.0, description="a jump of the boundary normals' angle above this starts an edge")
    min_edge_taxels: int = Field(3, ge=2, description="boundary edges with fewer taxels are dropped")
    straight_tol_taxels: float = Field(0.45, ge=0.0, description="an edge is straight when its rms line residual is within this, pitches")
    corner_min_angle_deg: float = Field(20.0, gt=0.0, le=90.0, description="a corner's two edges are at least this far apart")
    min_edge_length_taxels: float = Field(3.0, ge=0.0, description="an edge (or elongated imprint) is at least this long, pitches")
    round_tol_taxels: float = Field(0.35, ge=0.0, description="a round outline's taxels lie within this rms of one circle, pitches")
    arc_ratio: float = Field(1.2, gt=0.0, description="a bent edge is split only when the circle's rms exceeds this × the two lines'")
    curvature_unit_m: float = Field(0.0254, gt=0.0, description="length unit Table III (seed 000) is read in; default the inch")

    def replace(self, **changes: object) -> "TactilePerceptionParams":
        """A copy with ``changes`` applied, validated like a file (``model_copy`` would not)."""
        return type(self).model_validate({**self.model_dump(), **changes})


class TactileSensorSpec(StrictModel):
    """A tactile sensor matrix on a compliant pad.

    Geometry (pad surface frame, x along the long side): taxel ``(i, j)`` (row i, column j)
    has its centre at ``x = offset_x + (j - (cols-1)/2) * pitch``,
    ``y = offset_y + (i - (rows-1)/2) * pitch``. The pad rectangle extends ``border_m``
    beyond the active area on each side, so contacts there are seen by the F/T sensor only.

    Mechanics (``sim/foam.py``): the pad is a rigid backing whose contact face lies
    ``contact_recess_m`` behind the sensing surface, on a spring-damper along its normal
    (``foam_stiffness_n_per_m``, ``foam_damping_n_s_per_m``) and on two rocking springs about
    its x and y axes (``foam_tilt_*``) between it and the F/T sensor. The wrench the F/T
    sensor reads is the springs', so it never depends on how many contact points the engine
    reports.

    Characteristic curve (pressure p in Pa → counts c, what the haptic layer inverts):
    ``c = c_max * (1 - exp(-p / curve_pressure_pa))`` with ``c_max = 2**adc_bits - 1``,
    clipped at saturation; inverse ``p = -curve_pressure_pa * ln(1 - c / c_max)``.

    Per-taxel calibration (what ``explore calibrate`` fits, :mod:`explore.haptic.calibration`):
    ``taxel_gain`` (rows × cols, default all 1) scales a taxel's pressure before the curve,
    ``c = c_max (1 - exp(-g p / curve_pressure_pa))``, so the inverse divides by it;
    ``dead_taxels`` (``[row, col]`` pairs, default none) read 0 in the simulator and are
    known-dead to the haptic layer from the first frame (:mod:`explore.haptic.health`
    repairs them from their neighbours).
    """

    model_config = {"title": "tactile sensor"}

    name: str = "tactile"
    rows: int = Field(6, ge=1, le=256, description="taxel rows (along pad y)")
    cols: int = Field(14, ge=1, le=256, description="taxel columns (along pad x, long side)")
    pitch_m: float = Field(_WTS_PITCH_M, gt=0.0, le=0.05)
    active_offset_m: tuple[float, float] = Field((0.0, 0.0), description="active-area centre in pad frame")
    border_m: tuple[float, float] = Field(
        (0.003, 0.003), description="pad border beyond the active area, (x, y) each side"
    )
    foam_thickness_m: float = Field(0.006, gt=0.0, le=0.05)
    foam_stiffness_n_per_m: float = Field(
        12_000.0, gt=0.0, le=1e7,
        description="the foam's spring along the pad normal (between the F/T sensor and the pad)")
    foam_damping_n_s_per_m: float = Field(35.0, ge=0.0, le=1e5, description="the foam's damping along the normal")
    foam_tilt_stiffness_nm_per_rad: tuple[float, float] = Field(
        (2.1, 8.6), description="the foam's springs against the pad rocking about its x and y axes")
    foam_tilt_damping_nms_per_rad: tuple[float, float] = Field(
        (0.005, 0.016), description="the foam's damping of the rocking about x and y")
    contact_recess_m: float = Field(
        0.0013, gt=0.0, le=0.05,
        description="foam layer in front of the pad's rigid backing; with the border it sets the critical angle")
    edge_radius_m: float = Field(
        0.0, ge=0.0, le=0.01,
        description="0: the backing is a box; > 0: a convex hull with its edges rounded by this much")
    backing_cells: tuple[int, int] | None = Field(
        None, description="the box backing as (nx, ny) boxes side by side, each its own contact shape "
                          "(PyBullet keeps at most 4 contact points per pair of shapes); none: an odd "
                          "number of rows along x, at most BACKING_ROW_M wide")
    psf_sigma_m: float = Field(0.0015, ge=0.0, description="Gaussian point-spread of the foam")
    noise_counts: float = Field(2.0, ge=0.0, description="std of additive noise in counts")
    adc_bits: int = Field(_WTS_BITS, ge=4, le=16)
    curve_pressure_pa: float = Field(60_000.0, gt=0.0, description="scale of the characteristic curve")
    threshold_counts: int = Field(40, ge=0, description="a taxel below this reads as no contact")
    frame_rate_hz: float = Field(_WTS_RATE_HZ, gt=0.0, le=10_000.0)
    taxel_gain: tuple[tuple[float, ...], ...] | None = Field(
        None, description="per-taxel gain (rows lists of cols values > 0) on the pressure before the curve; "
                          "none: all 1")
    dead_taxels: tuple[tuple[int, int], ...] = Field(
        (), description="taxels that give no usable reading, [row, col] each: read 0 in the simulator, "
                        "repaired from their neighbours by the haptic layer from the start")
    perception: TactilePerceptionParams = Field(
        default_factory=TactilePerceptionParams,
        description="how the haptic layer reads the frames (thresholds, contact classifier)")

    @property
    def backing_grid(self) -> tuple[int, int]:
        """The backing's cells (nx, ny): :attr:`backing_cells`, or (1, n) rows along the pad's
        x axis, n the fewest odd count of rows at most :data:`BACKING_ROW_M` wide; (1, 1) for a
        rounded backing (one hull). Measured on the rig (docs/safety.md): rows only, because a
        seam across a pad border that presses on a face (cells split along x, the pad 30 deg on
        a floor) made the force jitter (std 0.13 N against one box's 0.007 N); odd, because a
        seam along the pad's centre line, where an edge the pad lies across runs (4 x 2 cells),
        put 35 % of the contact normal in the pad's plane."""
        if self.edge_radius_m > 0.0:
            return (1, 1)
        if self.backing_cells is not None:
            return self.backing_cells
        n = max(1, math.ceil(self.pad_size_m[1] / BACKING_ROW_M - 1e-9))
        return (1, n if n % 2 else n + 1)

    @model_validator(mode="after")
    def _check(self) -> "TactileSensorSpec":
        if self.backing_cells is not None and min(self.backing_cells) < 1:
            raise ValueError(f"backing_cells {list(self.backing_cells)} must be two counts >= 1")
        if min(self.foam_tilt_stiffness_nm_per_rad) <= 0 or min(self.foam_tilt_damping_nms_per_rad) < 0:
            raise ValueError("foam_tilt_stiffness_nm_per_rad must be > 0 and foam_tilt_damping_nms_per_rad >= 0")
        if self.contact_recess_m >= self.foam_thickness_m:
            raise ValueError(
                f"contact_recess_m {self.contact_recess_m} must be below foam_thickness_m {self.foam_thickness_m} "
                "(the rays must reach behind the rigid backing's face)"
            )
        if self.threshold_counts >= self.max_counts:
            raise ValueError(
                f"threshold_counts {self.threshold_counts} must be below the ADC maximum {self.max_counts}"
            )
        if self.taxel_gain is not None:
            g = self.taxel_gain
            if len(g) != self.rows or any(len(row) != self.cols for row in g):
                shape = f"{len(g)} rows of " + "/".join(sorted({str(len(row)) for row in g}) or ["0"])
                raise ValueError(f"taxel_gain must be {self.rows} rows of {self.cols} values (rows x cols), "
                                 f"got {shape}")
            bad = [(i, j, v) for i, row in enumerate(g) for j, v in enumerate(row) if not v > 0.0]
            if bad:
                i, j, v = bad[0]
                raise ValueError(f"taxel_gain must be > 0 on every taxel, got {v} at [{i}, {j}]")
        seen: set[tuple[int, int]] = set()
        for i, j in self.dead_taxels:
            if not (0 <= i < self.rows and 0 <= j < self.cols):
                raise ValueError(f"dead_taxels: [{i}, {j}] is outside the {self.rows} x {self.cols} array")
            if (i, j) in seen:
                raise ValueError(f"dead_taxels: [{i}, {j}] is listed twice")
            seen.add((i, j))
        return self

    def gain_matrix(self) -> np.ndarray:
        """(rows, cols) per-taxel gain, all 1 without ``taxel_gain``."""
        if self.taxel_gain is None:
            return np.ones((self.rows, self.cols))
        return np.array(self.taxel_gain, dtype=float)

    def dead_mask(self) -> np.ndarray:
        """(rows, cols) bool, True on the ``dead_taxels``."""
        m = np.zeros((self.rows, self.cols), dtype=bool)
        for i, j in self.dead_taxels:
            m[i, j] = True
        return m

    @property
    def calibrated_per_taxel(self) -> bool:
        """Whether the file sets a per-taxel gain other than 1 (the inverse curve then
        depends on the taxel)."""
        return self.taxel_gain is not None and any(v != 1.0 for row in self.taxel_gain for v in row)

    @property
    def max_counts(self) -> int:
        return (1 << self.adc_bits) - 1

    @property
    def taxel_area_m2(self) -> float:
        return self.pitch_m * self.pitch_m

    @property
    def active_size_m(self) -> tuple[float, float]:
        return (self.cols * self.pitch_m, self.rows * self.pitch_m)

    @property
    def pad_size_m(self) -> tuple[float, float]:
        ax, ay = self.active_size_m
        return (ax + 2 * self.border_m[0] + 2 * abs(self.active_offset_m[0]),
                ay + 2 * self.border_m[1] + 2 * abs(self.active_offset_m[1]))

    def taxel_centres_m(self) -> np.ndarray:
        """(rows, cols, 2) array of taxel centres (x, y) in the pad surface frame."""
        j = (np.arange(self.cols) - (self.cols - 1) / 2.0) * self.pitch_m + self.active_offset_m[0]
        i = (np.arange(self.rows) - (self.rows - 1) / 2.0) * self.pitch_m + self.active_offset_m[1]
        xx, yy = np.meshgrid(j, i)
        return np.stack([xx, yy], axis=-1)

    def pressure_to_counts(self, pressure_pa: np.ndarray) -> np.ndarray:
        """Characteristic curve, as floats (the simulator adds noise and quantises)."""
        p = np.maximum(np.asarray(pressure_pa, dtype=float), 0.0)
        return self.max_counts * (1.0 - np.exp(-p / self.curve_pressure_pa))

    def counts_to_pressure(self, counts: np.ndarray) -> np.ndarray:
        """Inverse characteristic curve; a saturated taxel reads as the curve's 99.9 % point."""
        c = np.clip(np.asarray(counts, dtype=float), 0.0, self.max_counts * 0.999)
        return -self.curve_pressure_pa * np.log1p(-c / self.max_counts)

    @property
    def saturation_pressure_pa(self) -> float:
        return float(-self.curve_pressure_pa * math.log1p(-0.999))


class ForceTorqueSensorSpec(StrictModel):
    """A 6-axis wrist force-torque sensor; readings saturate at its range.

    Noise: white Gaussian per axis. "5 % class accuracy" (FTC 50-40, seed 003) is taken as
    3 sigma of the noise being 5 % of the paper's 8 N working force (0.13 N); after the
    haptic layer's median filter this is well inside the sensor's class.
    """

    model_config = {"title": "force-torque sensor"}

    name: str = "ft"
    force_range_n: tuple[float, float, float] = _FTC_FORCE_RANGE_N
    torque_range_nm: tuple[float, float, float] = _FTC_TORQUE_RANGE_NM
    noise_force_n: float = Field(0.13, ge=0.0, description="noise std per force axis")
    noise_torque_nm: float = Field(0.004, ge=0.0, description="noise std per torque axis")
    bias: tuple[float, float, float, float, float, float] = (0.0,) * 6
    calibration_error_fs: float = Field(
        0.0, ge=0.0, le=0.5,
        description="3-sigma error of each entry of the calibration (gain and cross-talk) matrix, as a "
                    "fraction of full scale at a full-scale load; one matrix per sensor instance")
    drift_force_n: float = Field(
        0.0, ge=0.0, le=50.0,
        description="stationary 1-sigma of a slowly wandering zero offset of each force axis (temperature, "
                    "creep, hysteresis): not removed by the bias, the same within a press, changed by the next")
    drift_torque_nm: float = Field(
        0.0, ge=0.0, le=2.0, description="the same for each torque axis")
    drift_time_s: float = Field(
        2.0, gt=0.0, le=3600.0, description="correlation time of the zero drift (Ornstein-Uhlenbeck)")
    rate_hz: float = Field(_FTC_RATE_HZ, gt=0.0, le=100_000.0)
    thickness_m: float = Field(0.03, gt=0.0, le=0.2, description="standoff flange→pad (sensor body)")
    mass_kg: float = Field(0.1, ge=0.0)

    @model_validator(mode="after")
    def _check(self) -> "ForceTorqueSensorSpec":
        for name, rng in (("force_range_n", self.force_range_n), ("torque_range_nm", self.torque_range_nm)):
            if min(rng) <= 0:
                raise ValueError(f"{name} must be positive on every axis, got {rng}")
        return self

    @property
    def range(self) -> np.ndarray:
        return np.array(self.force_range_n + self.torque_range_nm)


class FaultSpec(StrictModel):
    """Sensor and world faults the simulator injects (``sim/faults.py``); all off by default.

    The same names are the keys of a sensor file's ``faults:`` section and of
    ``explore run --fault NAME=VALUE``. Probabilities are per sample (F/T) or per frame
    (tactile), drawn from the run's generator; times are simulation time.
    """

    model_config = {"title": "faults"}

    tactile_dropout: float = Field(0.0, ge=0.0, lt=1.0, description="probability a tactile frame is lost (the last one is held)")
    tactile_nan: float = Field(0.0, ge=0.0, le=1.0, description="probability a tactile frame reads NaN on every taxel")
    stuck_taxels: int = Field(0, ge=0, le=65536, description="taxels stuck at a random reading")
    dead_taxels: int = Field(0, ge=0, le=65536, description="taxels that read 0")
    ft_saturation_n: float | None = Field(None, gt=0.0, description="F/T force axes clip at +-this (torques scaled alike)")
    ft_bias_drift_n_per_s: float = Field(0.0, ge=0.0, le=100.0, description="F/T force bias drifts at this rate, random direction")
    ft_nan: float = Field(0.0, ge=0.0, le=1.0, description="probability an F/T sample reads NaN")
    latency_s: float = Field(0.0, ge=0.0, le=1.0, description="F/T samples and tactile frames arrive this late")
    object_push_m: float = Field(0.0, ge=0.0, le=0.2, description="the touched object is pushed this far sideways")
    object_rotate_deg: float = Field(0.0, ge=-180.0, le=180.0, description="the touched object is turned about the vertical")
    disturb_delay_s: float = Field(1.0, ge=0.0, description="the push starts this long after the pad first touches the object")
    disturb_speed_m_s: float = Field(0.01, gt=0.0, le=1.0, description="speed of the push (and of the turn at the object's rim)")
    onset_s: float = Field(0.0, ge=0.0, description="sensor faults start at this simulation time")

    @property
    def active(self) -> list[str]:
        """Names of the faults that are switched on."""
        default = FaultSpec()
        timing = {"disturb_delay_s", "disturb_speed_m_s", "onset_s"}
        return [k for k in type(self).model_fields
                if k not in timing and getattr(self, k) != getattr(default, k)]

    def merged(self, other: "FaultSpec") -> "FaultSpec":
        """``self`` with every field ``other`` sets explicitly laid over it."""
        return self.model_copy(update={k: getattr(other, k) for k in other.model_fields_set})


#: every name ``--fault NAME=VALUE`` and a ``faults:`` section accept
FAULT_NAMES: tuple[str, ...] = tuple(FaultSpec.model_fields)


class SensorFile(StrictModel):
    """A sensor YAML file: a tactile matrix, an F/T sensor, or both, and optional faults."""

    model_config = {"title": "sensor file"}

    kind: Literal["sensor"] = "sensor"
    description: str = ""
    tactile: TactileSensorSpec | None = None
    force_torque: ForceTorqueSensorSpec | None = None
    faults: FaultSpec | None = None

    @model_validator(mode="after")
    def _need_one(self) -> "SensorFile":
        if self.tactile is None and self.force_torque is None:
            raise ValueError("a sensor file needs 'tactile', 'force_torque' or both")
        return self
