"""Raw logs in MCAP (ROS 2 messages) and offline replay of the haptic layer over them.

- :mod:`~explore.app.rawlog.topics`: the default topic and frame names, the topic map;
- :mod:`~explore.app.rawlog.writer`: the MCAP writer and the robot wrapper that logs a run;
- :mod:`~explore.app.rawlog.reader`: reading an MCAP file or a rosbag2 bag, the replay robot;
- :mod:`~explore.app.rawlog.replay`: ``explore replay``, the haptic layer over a log.

The message layout is in ``docs/real_data.md``.
"""
from explore.app.rawlog.reader import RawLog, ReplayCommandError, ReplayRobot, read_log
from explore.app.rawlog.topics import DEFAULT_FRAMES, DEFAULT_TOPICS, TopicMap, load_topic_map
from explore.app.rawlog.writer import LoggingRobot, RawLogWriter

__all__ = ["RawLog", "ReplayCommandError", "ReplayRobot", "read_log", "DEFAULT_FRAMES", "DEFAULT_TOPICS",
           "TopicMap", "load_topic_map", "LoggingRobot", "RawLogWriter"]
