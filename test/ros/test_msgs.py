"""drill_sim_msgs built into the venv: the generated Python types and a real rclpy round trip.

The package is built by ``scripts/install_msgs.sh VENV``. Without it these tests skip on a
developer's machine and fail under CI (``CI`` set), where the script must have run.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace

import pytest
from rigs import make_outputs

pytestmark = pytest.mark.ros

# Before anything starts DDS: stay on this machine and off other tests' domains.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
DOMAIN_ID = 1 + os.getpid() % 100  # 1..100, all valid for the localhost port map
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)

try:
    import drill_sim_msgs.msg  # noqa: F401
    from drill_sim_msgs.msg import DrillState, LateralState, LateralStation
    from drill_sim_msgs.srv import Step
except ImportError as exc:  # pragma: no cover - depends on the install
    if os.environ.get("CI"):
        raise
    pytest.skip(f"drill_sim_msgs not built ({exc}); run scripts/install_msgs.sh .venv",
                allow_module_level=True)

import rclpy  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy  # noqa: E402

TIMEOUT = 15.0  # s of wall time for discovery + delivery


def test_types_construct_with_fields_and_constants():
    state = DrillState(bit_speed=2.5, bit_rpm=23.87, wob=1.2e5, tob=3.4e3, regime=DrillState.REGIME_STICK,
                       stuck=True)
    state.header.stamp.sec = 12
    state.header.stamp.nanosec = 500_000_000
    assert state.regime == 2 and state.stuck and state.header.stamp.sec == 12
    assert (DrillState.REGIME_OFF_BOTTOM, DrillState.REGIME_CUTTING, DrillState.REGIME_SLIDING) == (0, 1, 3)

    lateral = LateralState(stations=[LateralStation(axial_position=100.0 * i, y=1e-3, z=-2e-3,
                                                     radial=5e-3, contact_force=10.0 * i) for i in range(3)])
    assert [s.axial_position for s in lateral.stations] == [0.0, 100.0, 200.0]

    request = Step.Request()
    assert request.periods == 0
    request.periods = 7
    response = Step.Response(success=True, message="ok", time=1.25, state=state)
    assert response.state.bit_speed == 2.5 and response.time == 1.25
    assert Step.Request.get_fields_and_field_types() == {"periods": "uint32"}
    assert Step.Response.get_fields_and_field_types() == {
        "success": "boolean", "message": "string", "time": "double",
        "state": "drill_sim_msgs/DrillState"}


@pytest.fixture
def ros_context():
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def make_node(name: str):
        node = rclpy.create_node(name, context=context)
        nodes.append(node)
        executor.add_node(node)
        return node

    yield executor, make_node
    executor.shutdown()
    for node in nodes:
        node.destroy_node()
    rclpy.shutdown(context=context)


def _spin_until(executor: SingleThreadedExecutor, done, action=None) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not done():
        assert time.monotonic() < deadline, "timed out"
        if action is not None:
            action()
        executor.spin_once(timeout_sec=0.05)


def test_publish_subscribe_drill_state_between_two_nodes(ros_context):
    executor, make_node = ros_context
    pub_node, sub_node = make_node("drill_state_pub"), make_node("drill_state_sub")
    qos = QoSProfile(depth=10, reliability=QoSReliabilityPolicy.RELIABLE,
                     durability=QoSDurabilityPolicy.VOLATILE)
    received: list[DrillState] = []
    sub_node.create_subscription(DrillState, "drill/state", received.append, qos)
    publisher = pub_node.create_publisher(DrillState, "drill/state", qos)

    sent = DrillState(bit_speed=3.0, bit_rpm=28.65, wob=9.5e4, tob=2.1e3, hook_load=1.0e6,
                      bit_depth=2500.0, regime=DrillState.REGIME_CUTTING, stuck=False)
    sent.header.stamp.sec = 42

    # Discovery is asynchronous: keep publishing until one sample gets through.
    _spin_until(executor, lambda: bool(received), lambda: publisher.publish(sent))
    got = received[0]
    assert got == sent
    assert got.header.stamp.sec == 42 and got.regime == DrillState.REGIME_CUTTING


def test_rclpy_and_the_recorder_agree_on_the_wire() -> None:
    """What the node publishes (rclpy's C serialiser, the colcon-built type) is what a bag reader decodes
    with the typestore built from msg_defs, and the other way round: the built package is not stale."""
    from rclpy.serialization import deserialize_message, serialize_message

    from drill_sim.io import topics
    from drill_sim.io.messages import deserialize, drill_state_msg, serialize
    from drill_sim.outputs import SCALAR_FIELDS
    from drill_sim.ros.conversions import drill_state

    out = replace(make_outputs(5), time=12.5)
    from_rclpy = deserialize(serialize_message(drill_state(out)), topics.DRILL_STATE)
    from_rosbags = deserialize_message(serialize(drill_state_msg(out), topics.DRILL_STATE), DrillState)
    for name in SCALAR_FIELDS:
        assert getattr(from_rclpy, name) == getattr(from_rosbags, name) == getattr(out, name), name
    assert (from_rclpy.header.stamp.sec, from_rclpy.header.stamp.nanosec) == (12, 500_000_000)
    assert list(DrillState.get_fields_and_field_types()) == ["header", *SCALAR_FIELDS]
