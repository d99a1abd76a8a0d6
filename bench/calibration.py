"""Calibration from a recording of presses, against known parameters (``explore bench calibration``).

:func:`simulate_presses` records presses on the tactile test stand (``sim/testing_rig.py``:
the pad on a lift above a flat box, then above small spheres) with a sensor file of KNOWN
parameters — tactile frames at the sensor's frame rate, the F/T sensor (``sim/ft_sensor.py``,
with its noise and the pad's weight in the reading) at every physics step — and
:func:`write_bag` writes it as a ROS 2 bag (MCAP storage, ``rosbags``' writer: frames as
``sensor_msgs/msg/Image`` ``mono16``, the wrench as ``geometry_msgs/msg/WrenchStamped``).
:func:`calibration_errors` simulates, writes, reads the bag back the way ``explore
calibrate`` does, fits, and returns each fitted parameter against the truth; the replay
bench calls it (its ``calibration_errors`` key). :func:`bench_calibration` runs it for the
two truths of ``docs/calibration.md``: a clean sensor with non-default curve, PSF and
noise, and the same with 3 dead taxels and a 10 % gain error on 8 taxels.
"""
from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from numpy.typing import NDArray
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from explore.app.calibrate import calibrate_recording, read_press_recording
from explore.app.progress import Stages
from explore.app.rawlog.topics import DEFAULT_TOPICS
from explore.specs import ForceTorqueSensorSpec, TactileSensorSpec
from sim.ft_sensor import ForceTorqueSensor
from sim.testing_rig import TestingRig

__all__ = ["PressRecording", "truth_spec", "simulate_presses", "write_bag", "calibration_errors",
           "bench_calibration"]

#: the default topics of a recording (the raw log's: explore.app.rawlog.topics)
TACTILE_TOPIC = DEFAULT_TOPICS["tactile"]
WRENCH_TOPIC = DEFAULT_TOPICS["wrench"]

#: the flat presses (N) and the point presses (N) of a recording
FLAT_FORCES_N = (4.0, 8.0, 15.0, 25.0, 40.0)
POINT_FORCES_N = (0.5, 1.0)
#: where the sphere presses: (row, col) of a taxel and an offset from its centre in pitches
POINT_PLACES = ((2, 3, 0.0, 0.0), (3, 6, 0.25, 0.1), (2, 9, 0.5, 0.0), (3, 11, 0.0, 0.45),
                (1, 5, -0.3, 0.3), (4, 8, 0.4, -0.4), (2, 7, -0.5, 0.0), (3, 2, 0.15, -0.2))
INDENTER_RADIUS_M = 0.003  # a 6 mm ball (docs/calibration.md: how to record)
#: the variant's faults: 3 dead taxels and a +10 % gain on a 2 x 4 block
DEAD_TAXELS = ((1, 3), (4, 10), (2, 12))
GAIN_BLOCK = ((3, 5), (2, 4))  # (first row, first col), (rows, cols)
GAIN_ERROR = 0.10


@dataclass(frozen=True)
class PressRecording:
    """Frames ``(N, rows, cols)`` int counts at ``frame_time_s``, wrenches ``(M, 6)`` at
    ``wrench_time_s`` (the F/T sensor's raw reading, pad weight included)."""

    frames: NDArray
    frame_time_s: NDArray
    wrench: NDArray
    wrench_time_s: NDArray


def truth_spec(*, faulty: bool = False, base: TactileSensorSpec | None = None) -> TactileSensorSpec:
    """The known sensor: ``base`` (default the WTS 0614 preset's model) with a curve scale of
    80 kPa, PSF σ 2.0 mm, noise 3 counts; ``faulty``: also :data:`DEAD_TAXELS` and a
    :data:`GAIN_ERROR` gain on the :data:`GAIN_BLOCK` taxels."""
    spec = base if base is not None else TactileSensorSpec(name="wts0614")
    data = spec.model_dump()
    data.update(curve_pressure_pa=80_000.0, psf_sigma_m=0.002, noise_counts=3.0)
    if faulty:
        g = np.ones((spec.rows, spec.cols))
        (i0, j0), (ni, nj) = GAIN_BLOCK
        g[i0:i0 + ni, j0:j0 + nj] = 1.0 + GAIN_ERROR
        data.update(taxel_gain=g.tolist(), dead_taxels=[list(t) for t in DEAD_TAXELS])
    return TactileSensorSpec.model_validate(data)


def simulate_presses(spec: TactileSensorSpec, *, seed: int = 0, ft_spec: ForceTorqueSensorSpec | None = None,
                     flat_forces_n: tuple[float, ...] = FLAT_FORCES_N,
                     point_forces_n: tuple[float, ...] = POINT_FORCES_N,
                     point_places: tuple[tuple[int, int, float, float], ...] = POINT_PLACES,
                     hold_s: float = 0.08, free_s: float = 0.2,
                     indenter_radius_m: float = INDENTER_RADIUS_M) -> PressRecording:
    """A recording of presses with ``spec`` on the test stand: ``free_s`` in free space, each
    flat press (held ``hold_s``) then free space, each sphere press at each place and force
    (held ``hold_s``). Only the held phases and free space are recorded (the approach is
    not: a real recording would be cut the same way, or the fit leaves ramps out)."""
    ft_spec = ft_spec if ft_spec is not None else ForceTorqueSensorSpec()
    frames: list[NDArray] = []
    frame_t: list[float] = []
    wrench: list[NDArray] = []
    wrench_t: list[float] = []
    with TestingRig(spec, seed=seed) as rig:
        # the rig has switched the joint sensor on already; the sensor model switches it on
        # itself (PyBullet would warn of a second switch-on)
        p.enableJointForceTorqueSensor(rig.body, rig.ft_joint, False, physicsClientId=rig.client)
        ft = ForceTorqueSensor(rig.client, rig.body, rig.ft_joint, ft_spec, np.random.default_rng([seed, 1]))
        steps_per_frame = max(1, int(round(1.0 / (spec.frame_rate_hz * rig.dt_s))))
        n_step = [0]

        def record(duration_s: float, force_n: float | None) -> None:
            for _ in range(int(round(duration_s / rig.dt_s))):
                if force_n is None:
                    rig.step()
                else:
                    rig.hold(force_n, rig.dt_s)
                n_step[0] += 1
                w = ft.read(rig.time_s)
                wrench.append(w.as_array().copy())
                wrench_t.append(rig.time_s)
                if n_step[0] % steps_per_frame == 0:
                    frames.append(np.asarray(rig.sample().counts).copy())
                    frame_t.append(rig.time_s)

        rig.set_height(0.05)
        record(free_s, None)
        floor = rig.add_floor()
        for f in flat_forces_n:
            rig.press(f)
            record(hold_s, f)
            rig.retract()
            record(free_s / 4, None)
        rig.remove_object(floor)
        centres = spec.taxel_centres_m()
        for i, j, di, dj in point_places:
            x, y = centres[i, j] + np.array([dj, di]) * spec.pitch_m
            rig.set_height(0.05)
            sphere = rig.add_sphere(indenter_radius_m, (float(x), float(y)), gap_m=0.001)
            for f in point_forces_n:
                rig.press(f)
                record(hold_s, f)
            rig.remove_object(sphere)
            rig.retract()
            record(free_s / 4, None)
    return PressRecording(np.array(frames), np.array(frame_t), np.array(wrench), np.array(wrench_t))


def write_bag(path: str | Path, rec: PressRecording, *, tactile_topic: str = TACTILE_TOPIC,
              wrench_topic: str = WRENCH_TOPIC, frame_id: str = "pad") -> Path:
    """``rec`` as a ROS 2 bag folder at ``path`` (MCAP storage, ``rosbags`` writer): frames as
    ``sensor_msgs/msg/Image`` (``mono16``, height = rows, width = cols, little-endian), the
    wrench as ``geometry_msgs/msg/WrenchStamped``; message times = sample times."""
    ts = get_typestore(Stores.ROS2_HUMBLE)
    Image = ts.types["sensor_msgs/msg/Image"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    WrenchStamped = ts.types["geometry_msgs/msg/WrenchStamped"]
    Wrench = ts.types["geometry_msgs/msg/Wrench"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]

    def header(t: float) -> Any:
        ns = int(round(t * 1e9))
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame_id)

    path = Path(path)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        tc = w.add_connection(tactile_topic, Image.__msgtype__, typestore=ts)
        wc = w.add_connection(wrench_topic, WrenchStamped.__msgtype__, typestore=ts)
        events = [(t, 1, k) for k, t in enumerate(rec.wrench_time_s)] + \
                 [(t, 0, k) for k, t in enumerate(rec.frame_time_s)]
        for t, kind, k in sorted(events):
            stamp = int(round(t * 1e9))
            if kind == 0:
                img = np.asarray(rec.frames[k], dtype="<u2")
                rows, cols = img.shape
                msg = Image(header=header(t), height=rows, width=cols, encoding="mono16", is_bigendian=0,
                            step=2 * cols, data=np.frombuffer(img.tobytes(), dtype=np.uint8))
                w.write(tc, stamp, ts.serialize_cdr(msg, Image.__msgtype__))
            else:
                f = rec.wrench[k]
                msg = WrenchStamped(header=header(t), wrench=Wrench(
                    force=Vector3(x=float(f[0]), y=float(f[1]), z=float(f[2])),
                    torque=Vector3(x=float(f[3]), y=float(f[4]), z=float(f[5]))))
                w.write(wc, stamp, ts.serialize_cdr(msg, WrenchStamped.__msgtype__))
    return path


def _errors(fit: Any, truth: TactileSensorSpec) -> dict[str, Any]:
    g_true = truth.gain_matrix()
    g_fit = np.asarray(fit.taxel_gain)
    live = ~truth.dead_mask()
    found = set(fit.dead_taxels) | set(fit.stuck_taxels)
    true_dead = set(truth.dead_taxels)
    return {
        "curve_pressure_pa": {"truth": truth.curve_pressure_pa, "fitted": fit.curve_pressure_pa,
                              "rel_error": fit.curve_pressure_pa / truth.curve_pressure_pa - 1.0},
        "psf_sigma_m": {"truth": truth.psf_sigma_m, "fitted": fit.psf_sigma_m,
                        "rel_error": fit.psf_sigma_m / truth.psf_sigma_m - 1.0},
        "noise_counts": {"truth": truth.noise_counts, "fitted": fit.noise_counts,
                         "rel_error": fit.noise_counts / truth.noise_counts - 1.0},
        "taxel_gain": {"max_abs_error": float(np.max(np.abs(g_fit - g_true)[live])),
                       "rms_error": float(np.sqrt(np.mean(((g_fit - g_true)[live]) ** 2)))},
        "dead_taxels": {"truth": sorted(true_dead), "fitted": sorted(found),
                        "missed": len(true_dead - found), "false": len(found - true_dead)},
        "residuals": dict(fit.residuals),
    }


def calibration_errors(*, faulty: bool = True, seed: int = 0, spec: TactileSensorSpec | None = None,
                       **simulate: Any) -> dict[str, Any]:
    """Simulate a recording with the known :func:`truth_spec`, write it as a bag, read it
    back and fit it as ``explore calibrate`` does; each fitted parameter against the truth
    (relative errors of the curve scale, PSF σ and noise; the gains' largest and rms
    absolute error on the live taxels; dead taxels missed and false), and the residuals."""
    truth = spec if spec is not None else truth_spec(faulty=faulty)
    rec = simulate_presses(truth, seed=seed, **simulate)
    with tempfile.TemporaryDirectory(prefix="calib_bench_") as tmp:
        bag = write_bag(Path(tmp) / "presses", rec)
        data = read_press_recording(bag)
    fit = calibrate_recording(data, truth, indenter_radius_m=simulate.get("indenter_radius_m", INDENTER_RADIUS_M))
    out = _errors(fit, truth)
    out["frames"] = dict(fit.frames)
    return out


def bench_calibration(*, seed: int = 0, progress: bool = True, **simulate: Any) -> dict[str, Any]:
    """:func:`calibration_errors` of the clean and the faulty truth (docs/calibration.md);
    ``progress``: a bar on stderr when it is a terminal (:class:`explore.app.progress.Stages`)."""
    out: dict[str, Any] = {}
    cases = (("clean", False), ("dead3_gain10", True))
    with Stages("bench calibration", enabled=progress) as bar:
        step = bar.stage("simulate, write, read and fit a recording", total=len(cases), unit="recordings")
        for name, faulty in cases:
            step.update(description=f"recording {name}: simulate, write, read, fit")
            out[name] = calibration_errors(faulty=faulty, seed=seed, **simulate)
            step.advance()
    worst = {
        "curve_pressure_rel": max(abs(out[k]["curve_pressure_pa"]["rel_error"]) for k in out),
        "psf_sigma_rel": max(abs(out[k]["psf_sigma_m"]["rel_error"]) for k in out),
        "noise_rel": max(abs(out[k]["noise_counts"]["rel_error"]) for k in out),
        "gain_max_abs": max(out[k]["taxel_gain"]["max_abs_error"] for k in out),
        "dead_missed_or_false": sum(out[k]["dead_taxels"]["missed"] + out[k]["dead_taxels"]["false"] for k in out),
    }
    return {"seed": seed, "worst": worst, **out}

