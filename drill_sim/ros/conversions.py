"""Outputs → rclpy messages (the live counterpart of :mod:`drill_sim.io.messages`).

:mod:`drill_sim.io.messages` builds *rosbags* message objects for the recorder; a publisher
needs the *rosidl-generated* classes instead. Both take their field values from the same
mappings (:func:`~drill_sim.io.messages.drill_state_fields`,
:func:`~drill_sim.io.messages.lateral_station_fields`) and follow the same conventions:
``bit/wrench`` is frame ``bit`` with ``force.z = wob`` and ``torque.z = tob``, header stamps
are simulated time.

``drill_sim_msgs`` (DrillState, LateralState, Step) is built from ``msg_defs/`` by
``scripts/install_msgs.sh`` (or colcon); the node needs it.
"""

from __future__ import annotations

from collections.abc import Callable

from builtin_interfaces.msg import Time
from drill_sim_msgs.msg import DrillState, LateralState, LateralStation
from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Header, String

from drill_sim.io import topics as t
from drill_sim.io.messages import drill_state_fields, lateral_station_fields, seconds_to_ns
from drill_sim.outputs import Outputs


def qos(topic: t.Topic) -> QoSProfile:
    """The QoS the node offers on ``topic`` (and the bag records): reliable, keep-last ``depth``."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=topic.depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if topic.latched else DurabilityPolicy.VOLATILE)


def stamp(time_s: float) -> Time:
    """Simulated seconds as ``builtin_interfaces/Time`` (integer ns, as the bag stores it)."""
    sec, nanosec = divmod(seconds_to_ns(time_s), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def header(time_s: float, frame_id: str = "") -> Header:
    return Header(stamp=stamp(time_s), frame_id=frame_id)


def float64(value: float) -> Float64:
    return Float64(data=float(value))


def string(text: str) -> String:
    return String(data=text)


def clock(time_s: float) -> Clock:
    return Clock(clock=stamp(time_s))


def wrench(out: Outputs) -> WrenchStamped:
    """The bit's wrench on the rock (convention in :mod:`drill_sim.io.topics`)."""
    return WrenchStamped(
        header=header(out.time, t.WRENCH_FRAME_ID),
        wrench=Wrench(force=Vector3(x=0.0, y=0.0, z=float(out.wob)),
                      torque=Vector3(x=0.0, y=0.0, z=float(out.tob))),
    )


def drill_state(out: Outputs) -> DrillState:
    """``drill_sim_msgs/DrillState`` from the sample."""
    return DrillState(header=header(out.time), **drill_state_fields(out))


def lateral_state(out: Outputs) -> LateralState:
    """``drill_sim_msgs/LateralState``: one ``LateralStation`` per sensor station."""
    stations = [LateralStation(**fields) for fields in lateral_station_fields(out)]
    return LateralState(header=header(out.time), stations=stations)


#: The stock-type output topics of a sample, each with its message builder, keyed by relative topic name.
SCALAR_BUILDERS: dict[str, Callable[[Outputs], Float64 | WrenchStamped]] = {
    t.BIT_RPM.name: lambda out: float64(out.bit_rpm),
    t.BIT_WOB.name: lambda out: float64(out.wob),
    t.BIT_TOB.name: lambda out: float64(out.tob),
    t.TOP_DRIVE_SPEED.name: lambda out: float64(out.top_drive_speed),
    t.TOP_DRIVE_TORQUE.name: lambda out: float64(out.motor_torque),
    t.HOOK_LOAD.name: lambda out: float64(out.hook_load),
    t.BIT_WRENCH.name: wrench,
}


def scalar_messages(out: Outputs) -> dict[str, Float64 | WrenchStamped]:
    """The stock-type output messages of one sample, keyed by relative topic name."""
    return {name: build(out) for name, build in SCALAR_BUILDERS.items()}
