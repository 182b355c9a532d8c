"""Launch one simulated rig: ``ros2 launch drill_sim sim.launch.py [arg:=value ...]``.

For a ROS 2 install (colcon); the PyPI-wheel setup has no ``ros2 launch``, run
``sim_node --ros-args -p mode:=... -r __ns:=/rig1`` there instead. Arguments map one to one
onto the node's parameters; ``namespace`` pushes every topic and service under it, so several
rigs can run side by side (``namespace:=rig1``, ``namespace:=rig2``).
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

ARGUMENTS = {
    "namespace": ("", "namespace of the rig (topics, services)"),
    "mode": ("realtime", "realtime | fast | lockstep"),
    "config": ("", "rig YAML; empty: the installed config/default.yaml"),
    "publish_rate": ("0.0", "Hz; 0: the config's output.rate"),
    "control_period": ("0.0", "s per lockstep advance; 0: 1/publish_rate"),
    "record": ("", "bag path; empty: runs/sim_node-<UTC time>; 'none': no recording"),
    "watchdog_timeout": ("0.0", "s of command silence before the watchdog acts; 0: off"),
    "watchdog_action": ("hold", "hold | ramp_down"),
    "watchdog_ramp_rate": ("1.0", "rad/s^2 for ramp_down"),
    "use_sim_time": ("false", "let the node itself follow /clock (not needed by the simulator)"),
}


def generate_launch_description() -> LaunchDescription:
    args = [DeclareLaunchArgument(name, default_value=default, description=text)
            for name, (default, text) in ARGUMENTS.items()]
    conf = {name: LaunchConfiguration(name) for name in ARGUMENTS}
    node = Node(
        package="drill_sim",
        executable="sim_node",
        name="sim_node",
        namespace=conf["namespace"],
        output="screen",
        emulate_tty=True,
        parameters=[{
            "mode": conf["mode"],
            "config": conf["config"],
            "publish_rate": ParameterValue(conf["publish_rate"], value_type=float),
            "control_period": ParameterValue(conf["control_period"], value_type=float),
            "record": conf["record"],
            "watchdog.timeout": ParameterValue(conf["watchdog_timeout"], value_type=float),
            "watchdog.action": conf["watchdog_action"],
            "watchdog.ramp_rate": ParameterValue(conf["watchdog_ramp_rate"], value_type=float),
            "use_sim_time": ParameterValue(conf["use_sim_time"], value_type=bool),
        }],
    )
    return LaunchDescription([*args, node])
