"""rosbag2 layout: where a recording's files go, QoS profiles and ``metadata.yaml``.

A recording is a rosbag2 directory: ``metadata.yaml`` plus one MCAP file, which is what
``ros2 bag``, rosbags and Foxglove expect. The CLI takes ``--out runs/default.mcap``; such a
path names the *bag directory* ``runs/default/`` holding ``runs/default/default.mcap``, so
several runs can share ``runs/``. A path without the ``.mcap`` suffix is the directory itself.
"""

from __future__ import annotations

import copy
import os
from dataclasses import dataclass
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import yaml

# libyaml when PyYAML has it (the same YAML, ~10x faster: a recording's close writes three documents)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def _dump(doc: Any) -> str:
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False)

ROSBAG2_VERSION = 9  # metadata version of rosbag2 in Jazzy/Kilted
STORAGE_ID = "mcap"
SERIALIZATION = "cdr"
ROS_DISTRO = "kilted"
_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # rmw's "infinite" duration


@dataclass(frozen=True)
class BagPaths:
    """The bag directory and the MCAP file inside it."""

    directory: Path
    mcap: Path

    @property
    def metadata(self) -> Path:
        return self.directory / "metadata.yaml"


def bag_paths(out: str | os.PathLike[str]) -> BagPaths:
    """Where a recording asked for as ``out`` lives (see the module docstring)."""
    path = Path(out)
    if path.suffix == ".mcap":
        directory = path.with_suffix("")
        return BagPaths(directory, directory / path.name)
    return BagPaths(path, path / f"{path.name}.mcap")


def qos_profiles(latched: bool = False, depth: int | None = None) -> list[dict[str, Any]]:
    """The offered QoS of one of the simulator's publishers, in rosbag2 v9 form (depth default: 1 latched, else 10)."""
    return [
        {
            "history": "keep_last",
            "depth": depth if depth is not None else 1 if latched else 10,
            "reliability": "reliable",
            "durability": "transient_local" if latched else "volatile",
            "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False,
        }
    ]


@cache
def qos_yaml(latched: bool = False, depth: int | None = None) -> str:
    """QoS as the YAML string stored in an MCAP channel's ``offered_qos_profiles``."""
    return _dump(qos_profiles(latched, depth)).strip()


@lru_cache(maxsize=64)
def _parsed_qos(text: str) -> list[dict[str, Any]]:
    """A channel's QoS YAML parsed (a recording has two or three distinct ones; copy before use)."""
    return yaml.load(text, Loader=_Loader) or []


@dataclass
class TopicStats:
    """What ``metadata.yaml`` says about one topic."""

    name: str
    msgtype: str
    type_hash: str
    offered_qos: str  # YAML string, as in the MCAP channel metadata
    message_count: int = 0


def metadata_dict(
    mcap_name: str, topics: list[TopicStats], start_ns: int, end_ns: int
) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` document."""
    count = sum(t.message_count for t in topics)
    if count == 0:
        start_ns = end_ns = 0
    duration = max(0, end_ns - start_ns)
    return {
        "rosbag2_bagfile_information": {
            "version": ROSBAG2_VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.msgtype,
                        "serialization_format": SERIALIZATION,
                        "offered_qos_profiles": copy.deepcopy(_parsed_qos(t.offered_qos)),
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [mcap_name],
            "files": [
                {
                    "path": mcap_name,
                    "starting_time": {"nanoseconds_since_epoch": start_ns},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": {"writer": "drill_sim"},
            "ros_distro": ROS_DISTRO,
        }
    }


def serialized_metadata(mcap_name: str, topics: list[TopicStats], start_ns: int, end_ns: int) -> str:
    """The inner document as YAML: what the MCAP's ``rosbag2`` metadata record holds."""
    doc = metadata_dict(mcap_name, topics, start_ns, end_ns)
    return _dump(doc["rosbag2_bagfile_information"])


def write_metadata(paths: BagPaths, topics: list[TopicStats], start_ns: int, end_ns: int) -> None:
    """Write ``metadata.yaml`` atomically (tmp + rename).

    On an OSError (a full disk) the temporary file is removed, not left behind empty, and
    the error is raised; an older ``metadata.yaml`` stays as it was.
    """
    doc = metadata_dict(paths.mcap.name, topics, start_ns, end_ns)
    tmp = paths.metadata.with_suffix(".yaml.tmp")
    try:
        tmp.write_text(_dump(doc), encoding="utf-8")
        os.replace(tmp, paths.metadata)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise
