"""The node's rclpy side of the messages: QoS, stamps, the few message objects it still builds.

The output samples go out as CDR bytes from :func:`drill_sim.io.messages.serialize_outputs`,
the recorder's encoder, published raw (:meth:`SimNode._publish`), so the wire and the bag carry
the same bytes by construction. What remains here is what needs *rosidl-generated* objects:
the publishers' message classes, the config string, and the ``DrillState`` of a ``~/step`` reply
(built from :func:`~drill_sim.io.messages.drill_state_fields`, the same mapping the encoder
follows); ``/clock`` goes out as bytes too (:func:`~drill_sim.io.messages.clock_cdr`).
Conventions: ``bit/wrench`` is frame ``bit`` with ``force.z = wob`` and ``torque.z = tob``,
header stamps are simulated time.

``drill_sim_msgs`` (DrillState, LateralState, Step) is built from ``msg_defs/`` by
``scripts/install_msgs.sh`` (or colcon); the node needs it.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time
from drill_sim_msgs.msg import DrillState, LateralState
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64, Header, String

from drill_sim.io import topics as t
from drill_sim.io.messages import drill_state_fields, seconds_to_ns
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


def string(text: str) -> String:
    return String(data=text)


def drill_state(out: Outputs) -> DrillState:
    """``drill_sim_msgs/DrillState`` from the sample."""
    return DrillState(header=header(out.time), **drill_state_fields(out))


#: The rosidl-generated class of every message type the node publishes or takes, by ROS type name.
MESSAGE_CLASSES: dict[str, type] = {
    t.FLOAT64: Float64, t.WRENCH_STAMPED: WrenchStamped, t.DRILL_STATE: DrillState, t.LATERAL_STATE: LateralState,
    t.STRING: String,
}
