"""Recording and reading simulator runs as ROS 2 bags (rosbag2 directory, MCAP storage).

| module | holds |
| --- | --- |
| :mod:`.topics` | every topic name and message type, once |
| :mod:`.messages` | the rosbags typestore (stock types + ``msg_defs/msg``); :class:`~drill_sim.outputs.Outputs` -> messages, and -> CDR for many at once |
| :mod:`.recorder` | :class:`BagRecorder`: crash-safe MCAP writing, samples in batches |
| :mod:`.mcap_writer` | the recorder's MCAP writer: many samples' message records in one numpy array |
| :mod:`.sink` | :class:`BagSink`: a headless run's :class:`~drill_sim.stepping.run.Sink` onto a recorder |
| :mod:`.live` | :class:`LiveServer`: the live Foxglove WebSocket server; :class:`LiveSink`: a headless run served by it |
| :mod:`.reader` | :func:`read_bag`: a bag as numpy arrays per topic |
| :mod:`.recover` | :func:`recover`: repair of a recording cut short |
| :mod:`.bagmeta`, :mod:`.resources`, :mod:`.errors` | rosbag2 layout and ``metadata.yaml``; shipped data files; :class:`BagError` |

Pure Python on rosbags + mcap (and foxglove-sdk for the live server): nothing here imports ROS, so recording works without a ROS
install and the ROS node reuses the same topic names and types. Attributes load on first use.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .bagmeta import BagPaths, bag_paths
    from .errors import BagError
    from .live import LiveServer, LiveSink
    from .messages import outputs_to_messages, typestore
    from .reader import TopicSeries, read_bag, read_config, resolve_bag
    from .recorder import BagRecorder
    from .recover import RecoveryResult
    from .sink import BagSink
    from .topics import ALL_TOPICS, INPUT_TOPICS, OUTPUT_TOPICS, Topic, qualify

__all__ = [
    "ALL_TOPICS",
    "INPUT_TOPICS",
    "OUTPUT_TOPICS",
    "BagError",
    "BagPaths",
    "BagRecorder",
    "BagSink",
    "LiveServer",
    "LiveSink",
    "RecoveryResult",
    "Topic",
    "TopicSeries",
    "bag_paths",
    "outputs_to_messages",
    "qualify",
    "read_bag",
    "read_config",
    "resolve_bag",
    "typestore",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "ALL_TOPICS": ".topics",
    "INPUT_TOPICS": ".topics",
    "OUTPUT_TOPICS": ".topics",
    "BagError": ".errors",
    "BagPaths": ".bagmeta",
    "BagRecorder": ".recorder",
    "BagSink": ".sink",
    "LiveServer": ".live",
    "LiveSink": ".live",
    "RecoveryResult": ".recover",
    "Topic": ".topics",
    "TopicSeries": ".reader",
    "bag_paths": ".bagmeta",
    "outputs_to_messages": ".messages",
    "qualify": ".topics",
    "read_bag": ".reader",
    "read_config": ".reader",
    "resolve_bag": ".reader",
    "typestore": ".messages",
})
