"""A minimal external controller (not ours): answers every drill/state with a speed command.

Run by test_cil.py as ``python external_speed_controller.py 4.0`` through
``drill-sim cil --controller COMMAND``: it only uses rclpy and the rig's topics.
"""

import sys

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64

from drill_sim_msgs.msg import DrillState


def main() -> None:
    speed = float(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("external_controller")
    pub = node.create_publisher(Float64, "top_drive/speed_cmd", 10)
    node.create_subscription(DrillState, "drill/state", lambda s: pub.publish(Float64(data=speed)), QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
