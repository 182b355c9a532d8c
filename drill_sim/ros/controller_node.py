"""A ROS 2 node running one of the reference controllers of :mod:`drill_sim.controllers`.

``ros2 run drill_sim stiff_pi`` / ``soft_torque`` / ``soft_speed`` / ``ztorque`` (or
``python -m drill_sim.ros.controller_node --ros-args -p controller:=NAME``).

* **Subscribed:** ``drill/state`` (DrillState; the controller reads only the surface signals
  top-drive speed, motor torque, surface torque and hook load, plus the bit speed when
  ``downhole_rpm`` is true, as with a downhole tool), ``top_drive/speed_setpoint`` (Float64,
  rad/s, transient-local: the driller's setpoint, published by ``drill-sim cil``; until one
  arrives the ``speed_setpoint`` parameter holds).
* **Published:** ``top_drive/torque_cmd`` (Float64, N·m), or ``top_drive/speed_cmd`` for a
  controller that commands speed.
* **Parameters:** ``controller`` (stiff_pi | soft_torque | soft_speed | ztorque), ``config`` and
  ``set`` (the rig YAML and overrides the gains are derived from: ζ of the top section, J_td,
  f_s by modal analysis), ``stick_slip_frequency`` (Hz; 0: from the modal analysis), ``rate``
  (Hz, default 100), ``trigger`` (``state``: answer every state with one command, dt = the
  time between states, what a lockstep simulator needs; ``timer``: a timer at ``rate`` on the
  node clock using the latest state, for realtime/fast runs), ``speed_setpoint`` (rad/s),
  ``downhole_rpm`` (bool), ``fail_at`` / ``silent_at`` (simulated s, < 0 off: exit with code 1,
  or stop publishing, at that time; for testing the harness's failure reporting).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Float64

from drill_sim_msgs.msg import DrillState

from drill_sim import config as cfg
from drill_sim.controllers import Controller, Measurement, make
from drill_sim.errors import ConfigError, DrillSimError
from drill_sim.ros.settings import default_config_path
from drill_sim.shutdown import stop_on_signals

STATE_TOPIC = "drill/state"
SETPOINT_TOPIC = "top_drive/speed_setpoint"


class ControllerNode(Node):
    def __init__(self, default_controller: str = "stiff_pi", **kwargs: Any) -> None:
        super().__init__(kwargs.pop("node_name", "controller"), **kwargs)
        p: dict[str, Any] = {
            "controller": self.declare_parameter("controller", default_controller).value,
            "config": self.declare_parameter("config", "").value,
            "set": self.declare_parameter("set", [""]).value,
            "stick_slip_frequency": self.declare_parameter("stick_slip_frequency", 0.0).value,
            "rate": self.declare_parameter("rate", 100.0).value,
            "trigger": self.declare_parameter("trigger", "state").value,
            "speed_setpoint": self.declare_parameter("speed_setpoint", 0.0).value,
            "downhole_rpm": self.declare_parameter("downhole_rpm", False).value,
            "fail_at": self.declare_parameter("fail_at", -1.0).value,
            "silent_at": self.declare_parameter("silent_at", -1.0).value,
        }
        if p["trigger"] not in ("state", "timer"):
            raise ConfigError(f"trigger: {p['trigger']!r} is not state or timer")
        if not p["rate"] > 0:
            raise ConfigError(f"rate: {p['rate']!r} must be > 0")
        path = Path(p["config"]) if p["config"] else default_config_path()
        config = cfg.load(path, [s for s in p["set"] if s.strip()])
        f_s = p["stick_slip_frequency"] or None
        self.controller: Controller = make(p["controller"], config, f_s)
        self.period = 1.0 / p["rate"]
        self.setpoint = float(p["speed_setpoint"])
        self.downhole = bool(p["downhole_rpm"])
        self.fail_at, self.silent_at = p["fail_at"], p["silent_at"]
        self.exit_code: int | None = None
        self._last_state: Any = None
        self._last_time: float | None = None
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.torque_pub = self.create_publisher(Float64, "top_drive/torque_cmd", reliable)
        self.speed_pub = self.create_publisher(Float64, "top_drive/speed_cmd", reliable)
        self.create_subscription(Float64, SETPOINT_TOPIC, self._on_setpoint, latched)
        self.create_subscription(DrillState, STATE_TOPIC, self._on_state, QoSProfile(
            depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        if p["trigger"] == "timer":
            self.create_timer(self.period, self._on_timer)
        self.trigger = p["trigger"]
        self.get_logger().info(f"{self.controller.describe()}; {p['trigger']} trigger, {p['rate']:g} Hz")

    def _on_setpoint(self, msg: Float64) -> None:
        if math.isfinite(msg.data) and msg.data >= 0:
            self.setpoint = float(msg.data)

    def _measurement(self, state: Any) -> Measurement:
        t = state.header.stamp.sec + 1e-9 * state.header.stamp.nanosec
        return Measurement(t, state.top_drive_speed, state.motor_torque, state.surface_torque, state.hook_load,
                           state.bit_speed if self.downhole else math.nan, self.setpoint)

    def _act(self, m: Measurement, dt: float) -> None:
        if 0 <= self.fail_at <= m.time:
            self.get_logger().error(f"fail_at: exiting with code 1 at t = {m.time:.3f} s")
            self.exit_code = 1
            return
        if 0 <= self.silent_at <= m.time:
            return
        command = self.controller.update(m, dt)
        if command.torque is not None:
            self.torque_pub.publish(Float64(data=float(command.torque)))
        elif command.speed is not None:
            self.speed_pub.publish(Float64(data=float(command.speed)))

    def _on_state(self, state: Any) -> None:
        if self.trigger == "timer":
            self._last_state = state
            return
        m = self._measurement(state)
        if self._last_time is not None and m.time <= self._last_time:
            return  # a repeat (e.g. a republished state after a solver error): answered already
        dt = self.period if self._last_time is None else m.time - self._last_time
        self._last_time = m.time
        self._act(m, dt)

    def _on_timer(self) -> None:
        if self._last_state is not None:
            self._act(self._measurement(self._last_state), self.period)


def main(args: list[str] | None = None, default_controller: str = "stiff_pi") -> int:
    """Entry point of the controller nodes; exit code 2 on a bad parameter, 1 from ``fail_at``."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: ControllerNode | None = None
    code = 0
    with stop_on_signals() as stop:
        try:
            node = ControllerNode(default_controller)
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not stop.requested and rclpy.ok() and node.exit_code is None:
                executor.spin_once(timeout_sec=0.05)
            code = node.exit_code or 0
        except DrillSimError as err:
            print(f"controller: error: {err}", file=sys.stderr)
            code = 2
        except KeyboardInterrupt:
            code = 130
        finally:
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
    return code


def _entry(name: str):
    def run() -> int:
        return main(default_controller=name)
    run.__name__ = f"main_{name}"
    return run


main_stiff_pi = _entry("stiff_pi")
main_soft_torque = _entry("soft_torque")
main_soft_speed = _entry("soft_speed")
main_ztorque = _entry("ztorque")

if __name__ == "__main__":
    sys.exit(main())
