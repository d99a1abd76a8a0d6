"""The raw log's topic names and frame names, and the topic map that renames them.

A raw log (``explore run … --log FILE.mcap``) and a replay (``explore replay``) name six
streams by a *key*; :data:`DEFAULT_TOPICS` gives each key its default topic, a topic-map
YAML (``--topics MAP.yaml``) gives a real robot's own names::

    topics:                       # every key optional; the defaults below otherwise
      joint_state: /iiwa/joint_states      # sensor_msgs/msg/JointState, one per control tick
      wrench: /ft_sensor/raw               # geometry_msgs/msg/WrenchStamped, raw, sensor frame
      tactile: /wts/frame                  # sensor_msgs/msg/Image, mono16 counts
      tool_pose: /pad/pose                 # geometry_msgs/msg/PoseStamped, world frame
      command: /iiwa/command               # sensor_msgs/msg/JointState (not read by replay)
      tf: /tf                              # tf2_msgs/msg/TFMessage: world→ft, world→tool
    frames:                       # optional: the frame ids in tf and in the headers
      world: base_link
      ft: ft_sensor
      tool: pad_surface

Unknown keys are one located error (``MAP.yaml:3: 'topics.wrenh': ... (did you mean
'wrench'?)``), like every other YAML of the project. Other helpers (calibration) use the same
default names and keys: import them from here.
"""
from __future__ import annotations

from pathlib import Path

from pydantic import Field, model_validator

from explore.config import StrictModel, load_model

__all__ = ["TOPIC_KEYS", "FRAME_KEYS", "DEFAULT_TOPICS", "DEFAULT_FRAMES", "MESSAGE_TYPES",
           "Topics", "Frames", "TopicMap", "load_topic_map"]

#: the streams of a raw log, by key
TOPIC_KEYS: tuple[str, ...] = ("joint_state", "wrench", "tactile", "tool_pose", "command", "tf")
#: the frames the log's headers and tf name, by key
FRAME_KEYS: tuple[str, ...] = ("world", "ft", "tool")

#: default topic per key
DEFAULT_TOPICS: dict[str, str] = {
    "joint_state": "/explore/joint_states",
    "wrench": "/explore/wrench",
    "tactile": "/explore/tactile",
    "tool_pose": "/explore/tool_pose",
    "command": "/explore/command",
    "tf": "/tf",
}
#: default frame id per key (the Robot protocol's frame names)
DEFAULT_FRAMES: dict[str, str] = {"world": "world", "ft": "ft", "tool": "tool"}

#: the ROS 2 message type of each stream
MESSAGE_TYPES: dict[str, str] = {
    "joint_state": "sensor_msgs/msg/JointState",
    "wrench": "geometry_msgs/msg/WrenchStamped",
    "tactile": "sensor_msgs/msg/Image",
    "tool_pose": "geometry_msgs/msg/PoseStamped",
    "command": "sensor_msgs/msg/JointState",
    "tf": "tf2_msgs/msg/TFMessage",
}


def _topic(key: str) -> str:
    return Field(DEFAULT_TOPICS[key], min_length=1, description=f"topic of the {key} stream ({MESSAGE_TYPES[key]})")


class Topics(StrictModel):
    """The topic of each stream."""

    model_config = {"title": "topics"}

    joint_state: str = _topic("joint_state")
    wrench: str = _topic("wrench")
    tactile: str = _topic("tactile")
    tool_pose: str = _topic("tool_pose")
    command: str = _topic("command")
    tf: str = _topic("tf")

    @model_validator(mode="after")
    def _distinct(self) -> "Topics":
        seen: dict[str, str] = {}
        for key in TOPIC_KEYS:
            if key == "command":
                continue
            t = getattr(self, key)
            if t in seen:
                raise ValueError(f"'{key}' and '{seen[t]}' both name topic '{t}' (each stream needs its own)")
            seen[t] = key
        return self


class Frames(StrictModel):
    """The frame ids of the world, the F/T sensor and the pad surface."""

    model_config = {"title": "frames"}

    world: str = Field(DEFAULT_FRAMES["world"], min_length=1)
    ft: str = Field(DEFAULT_FRAMES["ft"], min_length=1)
    tool: str = Field(DEFAULT_FRAMES["tool"], min_length=1)


class TopicMap(StrictModel):
    """A topic-map file: ``topics:`` and ``frames:``, both optional."""

    model_config = {"title": "topic map"}

    topics: Topics = Topics()
    frames: Frames = Frames()

    def topic(self, key: str) -> str:
        return str(getattr(self.topics, key))

    def by_topic(self) -> dict[str, str]:
        """``{topic: key}``."""
        return {self.topic(k): k for k in TOPIC_KEYS}


def load_topic_map(path: str | Path | None) -> TopicMap:
    """The topic map of ``path`` (``None``: the defaults); a bad file is one located
    :class:`~explore.errors.ConfigError`."""
    if path is None:
        return TopicMap()
    return load_model(path, TopicMap)
