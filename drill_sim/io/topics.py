"""The one place where topic names and their message types live.

Names are relative (no leading slash), as a ROS node declares them, so a node pushed into a
namespace moves all of them together. A bag holds fully-qualified names, as rosbag2 records
them; :func:`qualify` turns one into the other. The recorder, the reader and the ROS node all
take their names from here, so a rename is one edit. So is each output topic's QoS (reliable,
durability, depth): the node's publishers and the offered QoS recorded in a bag both come from
:class:`Topic`, so a replay (``drill-sim replay``, ``ros2 bag play``) offers what the node offered.

``bit/wrench`` convention: frame ``bit``, z along the hole axis pointing downhole (the
drilling direction), positive rotation about +z is the drilling rotation. The wrench is the
one the bit exerts on the rock: ``force.z = wob`` (compressive WOB pushes the rock downhole)
and ``torque.z = tob`` (the resisting torque on the bit is the bit's torque on the rock).
x and y components are zero.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

FLOAT64 = "std_msgs/msg/Float64"
STRING = "std_msgs/msg/String"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
DRILL_STATE = "drill_sim_msgs/msg/DrillState"
LATERAL_STATE = "drill_sim_msgs/msg/LateralState"
LATERAL_STATION = "drill_sim_msgs/msg/LateralStation"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"

WRENCH_FRAME_ID = "bit"


class Direction(Enum):
    """Whether the simulator publishes the topic or subscribes to it."""

    OUTPUT = "output"
    INPUT = "input"


@dataclass(frozen=True)
class Topic:
    """A topic: relative name, ROS message type, and which way it flows.

    ``setter`` names the :class:`~drill_sim.stepping.simulator.Simulator` method a command
    topic calls with its value (every way a command arrives, ROS or Foxglove, uses it).
    """

    name: str
    msgtype: str
    direction: Direction
    latched: bool = False  # transient-local durability: a late subscriber gets the last `depth` messages
    depth: int = 10  # history depth the node offers (and the bag records as offered QoS)
    setter: str = ""  # input topics: the Simulator method that applies the command


DRILL_STATE_TOPIC = Topic("drill/state", DRILL_STATE, Direction.OUTPUT, latched=True)  # a late controller gets the last state
BIT_RPM = Topic("bit/rpm", FLOAT64, Direction.OUTPUT)
BIT_WOB = Topic("bit/wob", FLOAT64, Direction.OUTPUT)
BIT_TOB = Topic("bit/tob", FLOAT64, Direction.OUTPUT)
TOP_DRIVE_SPEED = Topic("top_drive/speed", FLOAT64, Direction.OUTPUT)
TOP_DRIVE_TORQUE = Topic("top_drive/torque", FLOAT64, Direction.OUTPUT)
HOOK_LOAD = Topic("hook_load", FLOAT64, Direction.OUTPUT)
BIT_WRENCH = Topic("bit/wrench", WRENCH_STAMPED, Direction.OUTPUT)
LATERAL_STATE_TOPIC = Topic("lateral/state", LATERAL_STATE, Direction.OUTPUT)
CONFIG = Topic("drill_sim/config", STRING, Direction.OUTPUT, latched=True, depth=1)
DIAGNOSTICS = Topic("diagnostics", DIAGNOSTIC_ARRAY, Direction.OUTPUT)  # the node's health, ~1 Hz

TOP_DRIVE_SPEED_CMD = Topic("top_drive/speed_cmd", FLOAT64, Direction.INPUT, setter="set_speed_command")
TOP_DRIVE_TORQUE_CMD = Topic("top_drive/torque_cmd", FLOAT64, Direction.INPUT, setter="set_torque_command")
HOOK_LOAD_CMD = Topic("hook_load_cmd", FLOAT64, Direction.INPUT, setter="set_hook_load_command")
WOB_CMD = Topic("wob_cmd", FLOAT64, Direction.INPUT, setter="set_wob_command")  # [N] autodriller set-point; a hook_load_cmd ends it

#: Topics written once per :class:`~drill_sim.outputs.Outputs` sample.
OUTPUT_TOPICS: tuple[Topic, ...] = (
    DRILL_STATE_TOPIC,
    BIT_RPM,
    BIT_WOB,
    BIT_TOB,
    TOP_DRIVE_SPEED,
    TOP_DRIVE_TORQUE,
    HOOK_LOAD,
    BIT_WRENCH,
    LATERAL_STATE_TOPIC,
)
#: Command topics the simulator listens to (recorded as they are received).
INPUT_TOPICS: tuple[Topic, ...] = (TOP_DRIVE_SPEED_CMD, TOP_DRIVE_TORQUE_CMD, HOOK_LOAD_CMD, WOB_CMD)
#: Every topic a recording can hold.
ALL_TOPICS: tuple[Topic, ...] = (*OUTPUT_TOPICS, CONFIG, DIAGNOSTICS, *INPUT_TOPICS)

_BY_NAME = {t.name: t for t in ALL_TOPICS}


def qualify(name: str, namespace: str = "/") -> str:
    """Resolve a relative topic name in ``namespace`` as ROS would: ``qualify('bit/rpm', 'rig1')``
    is ``/rig1/bit/rpm``. Absolute names (leading slash) are returned unchanged."""
    if name.startswith("/"):
        return name
    ns = "/" + namespace.strip("/")
    return f"{ns.rstrip('/')}/{name}"


def topic(name: str) -> Topic:
    """Look a topic up by relative (``bit/rpm``) or root-qualified (``/bit/rpm``) name."""
    try:
        return _BY_NAME[name.lstrip("/")]
    except KeyError:
        raise KeyError(f"unknown drill_sim topic {name!r}; known: {sorted(_BY_NAME)}") from None
