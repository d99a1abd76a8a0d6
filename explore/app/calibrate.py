"""``explore calibrate FILE --sensor NAME_OR_FILE --out OUT.yaml [--topics MAP.yaml]``.

Reads a recording of presses (a ROS 2 bag folder or a bare ``.mcap`` file: tactile frames as
``sensor_msgs/msg/Image`` ``mono16`` / ``16UC1``, the wrist F/T sensor as
``geometry_msgs/msg/WrenchStamped``), fits the sensor's characteristic curve, per-taxel gains,
dead taxels, noise and PSF σ (:mod:`explore.haptic.calibration`), and writes the given sensor
file with the fitted fields replaced, atomically, with a comment header naming the recording
and the residuals. ``docs/calibration.md`` has what is fitted from which presses and the
tolerances.

The bag is read by one function, :func:`read_press_recording` (``rosbags``' reader), so that
it can be swapped for the run logger's reader.
"""
from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from explore.app.rawlog.topics import DEFAULT_TOPICS as RAW_TOPICS
from explore.app.rawlog.topics import load_topic_map
from explore.config import load_yaml_text, parse_model
from explore.errors import ConfigError, ExploreError
from explore.haptic.calibration import (
    CalibrationResult,
    calibrated_spec,
    fit_calibration,
    force_at_frames,
    zeroed_normal_force,
)
from explore.io import write_bytes
from explore.specs import SensorFile, TactileSensorSpec
from sim.sensor_files import load_sensor_file

__all__ = ["DEFAULT_TOPICS", "PressData", "read_press_recording", "calibrate_recording",
           "sensor_file_text", "add_parser", "cmd_calibrate"]

#: the topics a recording is read from unless ``--topics`` names others (the run logger's)
DEFAULT_TOPICS = {key: RAW_TOPICS[key] for key in ("tactile", "wrench")}
_ENCODINGS = {"mono16": np.uint16, "16UC1": np.uint16, "mono8": np.uint8, "8UC1": np.uint8}


@dataclass(frozen=True)
class PressData:
    """A recording read back: frames ``(N, rows, cols)`` at ``frame_time_s``, the wrench's
    force ``(M, 3)`` at ``wrench_time_s`` (s, the messages' header stamps)."""

    name: str
    frames: NDArray
    frame_time_s: NDArray
    force: NDArray
    wrench_time_s: NDArray


def read_press_recording(path: str | Path, topics: dict[str, str] | None = None) -> PressData:
    """The tactile frames and F/T forces of a ROS 2 bag folder or ``.mcap`` file."""
    # deferred: rosbags adds 0.1 s to explore --help (the CLI imports this module), only to read a bag
    from rosbags.highlevel import AnyReader

    # deferred: rosbags adds 0.1 s to explore --help (the CLI imports this module), only to read a bag
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    names = {**DEFAULT_TOPICS, **(topics or {})}
    if not path.exists():
        raise ConfigError(f"{path}: no such recording")
    try:
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
        reader.open()
    except Exception as exc:  # rosbags raises its own types for every malformed bag
        raise ConfigError(f"{path}: not a readable ROS 2 bag or MCAP file ({type(exc).__name__}: {exc})") from None
    try:
        have = {c.topic: c for c in reader.connections}
        for key in ("tactile", "wrench"):
            if names[key] not in have:
                raise ConfigError(f"{path}: no topic {names[key]!r} ({key}) in the recording; it has "
                                  f"{sorted(have) or 'none'} (map them with --topics)")
        frames: list[NDArray] = []
        ft: list[float] = []
        force: list[tuple[float, float, float]] = []
        wt: list[float] = []
        tc, wc = have[names["tactile"]], have[names["wrench"]]
        for conn, _, raw in reader.messages(connections=[tc, wc]):
            msg: Any = reader.deserialize(raw, conn.msgtype)  # a sensor_msgs Image or a WrenchStamped
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if conn is tc:
                dtype = _ENCODINGS.get(msg.encoding)
                if dtype is None:
                    raise ConfigError(f"{path}: {names['tactile']}: image encoding {msg.encoding!r} is not one of "
                                      f"{sorted(_ENCODINGS)}")
                dt = np.dtype(dtype).newbyteorder(">" if msg.is_bigendian else "<")
                row = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(msg.height, msg.step)
                img = row[:, : msg.width * dt.itemsize].copy().view(dt).reshape(msg.height, msg.width)
                frames.append(img.astype(np.int64))
                ft.append(t)
            else:
                f = msg.wrench.force
                force.append((f.x, f.y, f.z))
                wt.append(t)
    finally:
        reader.close()
    if not frames:
        raise ConfigError(f"{path}: no messages on {names['tactile']!r}")
    if not force:
        raise ConfigError(f"{path}: no messages on {names['wrench']!r}")
    shapes = {f.shape for f in frames}
    if len(shapes) > 1:
        raise ConfigError(f"{path}: {names['tactile']}: frames of several sizes {sorted(shapes)}")
    order = np.argsort(ft, kind="stable")
    return PressData(path.name, np.stack(frames)[order], np.asarray(ft)[order], np.asarray(force, dtype=float),
                     np.asarray(wt))


def calibrate_recording(data: PressData, spec: TactileSensorSpec, *, indenter_radius_m: float = 0.003,
                        fit_c_max: bool = False) -> CalibrationResult:
    """Zero the F/T normal axis, synchronise it with the frames and fit (the F/T sensor's
    z axis is taken along the pad normal: the pad's own frame, as ``sim/ft_sensor.py``)."""
    rows, cols = spec.rows, spec.cols
    if data.frames.shape[1:] != (rows, cols):
        h, w = data.frames.shape[1:]
        raise ConfigError(f"{data.name}: tactile frames are {h} x {w} (height x width), sensor '{spec.name}' is "
                          f"{rows} x {cols}")
    fz = force_at_frames(data.frame_time_s, data.wrench_time_s, data.force[:, 2], 1.0 / spec.frame_rate_hz)
    force, zero, sign, unloaded = zeroed_normal_force(fz, data.frames, spec.threshold_counts)
    return fit_calibration(data.frames, force, spec, unloaded=unloaded, indenter_radius_m=indenter_radius_m,
                           fit_c_max=fit_c_max, ft_zero_n=zero, ft_sign=sign)


def _summary_rows(fit: CalibrationResult, old: TactileSensorSpec) -> list[tuple[str, str, str]]:
    g = np.asarray(fit.taxel_gain)
    live = np.ones(g.shape, dtype=bool)
    for i, j in (*fit.dead_taxels, *fit.stuck_taxels):
        live[i, j] = False
    rows = [
        ("curve_pressure_pa", f"{old.curve_pressure_pa:.6g}", f"{fit.curve_pressure_pa:.6g}"),
        ("psf_sigma_m", f"{old.psf_sigma_m:.4g}", f"{fit.psf_sigma_m:.4g}"),
        ("noise_counts", f"{old.noise_counts:.4g}", f"{fit.noise_counts:.4g}"),
        ("taxel_gain", "all 1" if not old.calibrated_per_taxel else "per taxel",
         f"{g[live].min():.3f} .. {g[live].max():.3f} (median 1)"),
        ("dead_taxels", str(len(old.dead_taxels)),
         f"{len(fit.dead_taxels)} dead, {len(fit.stuck_taxels)} stuck: "
         + (", ".join(f"[{i}, {j}]" for i, j in (*fit.dead_taxels, *fit.stuck_taxels)) or "none")),
    ]
    if fit.c_max_fitted:
        rows.append(("c_max (check)", f"{old.max_counts}", f"{fit.c_max:.1f} ± {fit.c_max_std:.1f}"))
    return rows


def _residual_lines(fit: CalibrationResult) -> list[str]:
    r = fit.residuals
    return [
        f"flat presses: {fit.presses['flat']} ({fit.frames['flat']} frames), rms {r['flat_rms_counts']:.2f} counts, "
        f"force balance rms {100 * r['flat_force_balance_rel_rms']:.2f} %",
        f"point contacts: {fit.presses['point']} ({fit.frames['point_used']} of {fit.frames['point']} frames used), "
        f"rms {r['point_rms_counts']:.2f} counts, force balance rms {100 * r['point_force_balance_rel_rms']:.1f} %",
        f"unloaded frames: {fit.frames['unloaded']}; F/T zero {fit.ft_zero_n:.3f} N, normal = "
        f"{'-' if fit.ft_sign < 0 else '+'}(F_z - zero)",
    ]


def sensor_file_text(sensor: SensorFile, fit: CalibrationResult, recording: str) -> str:
    """The calibrated sensor file: ``sensor`` with its tactile section's fitted fields
    replaced, a comment header with the recording's name and the residuals."""
    assert sensor.tactile is not None  # checked by the caller
    tactile = calibrated_spec(sensor.tactile, fit)
    out = sensor.model_copy(update={"tactile": tactile})
    data = out.model_dump(mode="json")
    if data["tactile"].get("taxel_gain") is None:
        data["tactile"].pop("taxel_gain", None)
    header = [f"# Calibrated by 'explore calibrate' from the recording {recording}",
              "# (docs/calibration.md). Fitted: curve_pressure_pa, taxel_gain, dead_taxels, noise_counts,",
              "# psf_sigma_m; every other field is the given sensor file's."]
    header += [f"# {line}" for line in _residual_lines(fit)]
    if fit.stuck_taxels:
        header.append("# stuck taxels (listed in dead_taxels): "
                      + ", ".join(f"[{i}, {j}]" for i, j in fit.stuck_taxels))
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)
    return "\n".join(header) + "\n" + text


def cmd_calibrate(args: argparse.Namespace) -> int:
    sensor = load_sensor_file(args.sensor)
    if sensor.tactile is None:
        raise ConfigError(f"--sensor {args.sensor!r}: the sensor file has no tactile section")
    if not (math.isfinite(args.indenter_radius) and args.indenter_radius > 0):
        raise ConfigError(f"--indenter-radius must be a positive number of metres, got {args.indenter_radius:g}")
    topics = None
    if args.topics is not None:
        topic_map = load_topic_map(args.topics)  # the raw log's map: the same file serves both
        topics = {key: topic_map.topic(key) for key in DEFAULT_TOPICS}
    data = read_press_recording(args.file, topics)
    try:
        fit = calibrate_recording(data, sensor.tactile, indenter_radius_m=args.indenter_radius,
                                  fit_c_max=args.fit_c_max)
    except ExploreError as exc:
        raise ConfigError(f"{data.name}: {exc}") from None
    text = sensor_file_text(sensor, fit, data.name)
    _check_loads(text, args.out)
    try:
        write_bytes(args.out, text.encode("utf-8"))
    except OSError as exc:
        raise ConfigError(f"--out {args.out}: cannot write it ({exc.strerror or exc})") from None
    old = sensor.tactile
    rows = _summary_rows(fit, old)
    w = max(len(r[0]) for r in rows)
    w1 = max(len("given"), *(len(r[1]) for r in rows))
    print(f"{'field':<{w}}  {'given':<{w1}}  fitted")
    for name, a, b in rows:
        print(f"{name:<{w}}  {a:<{w1}}  {b}")
    for line in _residual_lines(fit):
        print(line)
    print(f"written     {args.out}")
    return 0


def _check_loads(text: str, out: str) -> None:
    """The text must load back as a sensor file (nothing is written otherwise)."""
    parse_model(SensorFile, load_yaml_text(text, str(out)))


def add_parser(sub: Any, path_type: Any) -> None:
    """Register ``explore calibrate`` on the CLI's sub-command parsers."""
    c = sub.add_parser("calibrate", help="fit a tactile sensor file to a recording of presses (docs/calibration.md)")
    c.add_argument("file", type=path_type, help="the recording: a ROS 2 bag folder or an .mcap file")
    c.add_argument("--sensor", required=True, type=path_type, metavar="NAME|FILE",
                   help="the sensor file to calibrate: a shipped name (sim/sensors: wts0614, ...) or a path")
    c.add_argument("--out", required=True, type=path_type, metavar="OUT.yaml", help="the calibrated sensor file")
    c.add_argument("--topics", default=None, type=path_type, metavar="MAP.yaml",
                   help="topic names: 'topics: {tactile: NAME, wrench: NAME}' (default /explore/tactile, "
                        "/explore/wrench)")
    c.add_argument("--indenter-radius", type=float, default=0.003, metavar="M",
                   help="radius of the sphere of the point presses, m (default 0.003)")
    c.add_argument("--fit-c-max", action="store_true",
                   help="also fit the curve's maximum (reported as a check; the file keeps 2**adc_bits - 1)")
    c.set_defaults(func=cmd_calibrate)
