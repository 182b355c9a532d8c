"""Recording and reading simulator runs as ROS 2 bags (rosbag2 directory, MCAP storage).

Pure Python on rosbags + mcap: nothing here imports ROS, so recording works without a ROS
install and the ROS node reuses the same topic names (:mod:`.topics`) and types.
"""

from __future__ import annotations

from .bagmeta import BagPaths, bag_paths
from .errors import BagError
from .messages import outputs_to_messages, typestore
from .reader import TopicSeries, read_bag, read_config, resolve_bag
from .recorder import BagRecorder
from .recover import RecoveryResult, recover
from .topics import ALL_TOPICS, INPUT_TOPICS, OUTPUT_TOPICS, Topic, qualify

__all__ = [
    "ALL_TOPICS",
    "BagError",
    "BagPaths",
    "BagRecorder",
    "INPUT_TOPICS",
    "OUTPUT_TOPICS",
    "RecoveryResult",
    "Topic",
    "TopicSeries",
    "bag_paths",
    "outputs_to_messages",
    "qualify",
    "read_bag",
    "read_config",
    "recover",
    "resolve_bag",
    "typestore",
]
