"""Bags written by ``rosbags``' own writer (not explore's), as a real robot's recorder would.

:func:`write_press_bag` writes a rosbag2 bag of one press of a pad on a flat surface with
standard ROS 2 messages under a robot's own topic and frame names (:data:`ROBOT_TOPICS`,
:data:`ROBOT_FRAMES`; :data:`TOPIC_MAP_YAML` maps them): joint states at 500 Hz, raw F/T
samples at 1 kHz, tactile frames (a pressure blob in the middle of a 6 x 14 WTS 0614, raw
counts, mono16) at 100 Hz, the pad pose and tf. The force rises to ``force_n`` over 0.3 s,
holds 0.6 s and falls. Options break it on purpose (a topic left out, a wrong type, another
frame size) for the bad-input tests.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

#: the robot's own topics (key → topic)
ROBOT_TOPICS = {"joint_state": "/iiwa/joint_states", "wrench": "/ft_sensor/raw", "tactile": "/wts/frame",
                "tool_pose": "/pad/pose", "command": "/iiwa/command", "tf": "/tf"}
#: its frames
ROBOT_FRAMES = {"world": "base_link", "ft": "ft_sensor", "tool": "pad_surface"}

TOPIC_MAP_YAML = "topics:\n" + "".join(f"  {k}: {v}\n" for k, v in ROBOT_TOPICS.items()) + \
    "frames:\n" + "".join(f"  {k}: {v}\n" for k, v in ROBOT_FRAMES.items())

_PAD_XYZ = (0.5, 0.0, 0.2)
_PAD_QUAT = (1.0, 0.0, 0.0, 0.0)    # x, y, z, w: the pad's normal points down (180° about x)
_FT_STANDOFF_M = 0.03               # the F/T frame lies this far behind the pad surface


def force_at(t: float, force_n: float) -> float:
    """The press profile: 0 until 0.2 s, up to ``force_n`` by 0.5 s, held to 1.1 s, 0 by 1.4 s."""
    if t < 0.2 or t > 1.4:
        return 0.0
    if t < 0.5:
        return force_n * (t - 0.2) / 0.3
    if t <= 1.1:
        return force_n
    return force_n * (1.4 - t) / 0.3


def write_press_bag(path: Path, *, force_n: float = 4.0, duration_s: float = 1.8, rows: int = 6, cols: int = 14,
                    storage: str = "mcap", skip: tuple[str, ...] = (), wrong_type: str | None = None) -> Path:
    """Write the bag at ``path`` (a rosbag2 folder); see the module docstring."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Vec, Quat = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    Point, PoseM = T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Pose"]

    def header(ns: int, frame: str) -> Any:
        return Header(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=frame)

    types = {"joint_state": "sensor_msgs/msg/JointState", "wrench": "geometry_msgs/msg/WrenchStamped",
             "tactile": "sensor_msgs/msg/Image", "tool_pose": "geometry_msgs/msg/PoseStamped",
             "command": "sensor_msgs/msg/JointState", "tf": "tf2_msgs/msg/TFMessage"}
    if wrong_type is not None:
        types[wrong_type] = "sensor_msgs/msg/Imu"
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    f = ROBOT_FRAMES
    names = [f"iiwa_joint_{i}" for i in range(1, 8)]
    q = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.3, 0.0])
    yy, xx = np.mgrid[0:rows, 0:cols]
    blob = np.exp(-(((xx - (cols - 1) / 2) / 2.0) ** 2 + ((yy - (rows - 1) / 2) / 1.5) ** 2))
    with Writer(path, version=9, storage_plugin=plugin) as w:
        con = {k: w.add_connection(ROBOT_TOPICS[k], types[k], typestore=ts) for k in types if k not in skip}

        def put(key: str, ns: int, msg: Any) -> None:
            if key in con:
                w.write(con[key], ns, ts.serialize_cdr(msg, types[key]))

        def bad(ns: int) -> Any:
            imu = T["sensor_msgs/msg/Imu"]
            return imu(header=header(ns, "imu"), orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0),
                       orientation_covariance=np.zeros(9), angular_velocity=Vec(x=0.0, y=0.0, z=0.0),
                       angular_velocity_covariance=np.zeros(9), linear_acceleration=Vec(x=0.0, y=0.0, z=0.0),
                       linear_acceleration_covariance=np.zeros(9))

        for k in range(int(duration_s * 1000) + 1):
            ns = k * 1_000_000
            t = k / 1000.0
            fz = force_at(t, force_n)
            if wrong_type == "wrench":
                put("wrench", ns, bad(ns))
            else:  # the force the surface exerts on the pad: along −z of the pad (its normal is +z)
                put("wrench", ns, T["geometry_msgs/msg/WrenchStamped"](
                    header=header(ns, f["ft"]),
                    wrench=T["geometry_msgs/msg/Wrench"](force=Vec(x=0.0, y=0.0, z=-fz),
                                                         torque=Vec(x=0.0, y=0.0, z=0.0))))
            if k % 2 == 0:
                put("joint_state", ns, T["sensor_msgs/msg/JointState"](
                    header=header(ns, ""), name=names, position=q, velocity=np.zeros(7), effort=np.zeros(7)))
                put("tool_pose", ns, T["geometry_msgs/msg/PoseStamped"](
                    header=header(ns, f["world"]),
                    pose=PoseM(position=Point(x=_PAD_XYZ[0], y=_PAD_XYZ[1], z=_PAD_XYZ[2]),
                               orientation=Quat(x=_PAD_QUAT[0], y=_PAD_QUAT[1], z=_PAD_QUAT[2], w=_PAD_QUAT[3]))))
                ft_z = _PAD_XYZ[2] + _FT_STANDOFF_M  # the pad faces down: the sensor sits above it
                tfs = [T["geometry_msgs/msg/TransformStamped"](
                    header=header(ns, f["world"]), child_frame_id=child,
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=Vec(x=_PAD_XYZ[0], y=_PAD_XYZ[1], z=z),
                        rotation=Quat(x=_PAD_QUAT[0], y=_PAD_QUAT[1], z=_PAD_QUAT[2], w=_PAD_QUAT[3])))
                    for child, z in ((f["ft"], ft_z), (f["tool"], _PAD_XYZ[2]))]
                put("tf", ns, T["tf2_msgs/msg/TFMessage"](transforms=tfs))
                put("command", ns, T["sensor_msgs/msg/JointState"](
                    header=header(ns, ""), name=names, position=q, velocity=np.zeros(0), effort=np.zeros(0)))
            if k % 10 == 0:
                counts = np.clip(np.round(blob * 90.0 * fz), 0, 4095).astype("<u2")
                put("tactile", ns, T["sensor_msgs/msg/Image"](
                    header=header(ns, f["tool"]), height=rows, width=cols, encoding="mono16", is_bigendian=0,
                    step=2 * cols, data=np.frombuffer(counts.tobytes(), dtype=np.uint8)))
    return path
