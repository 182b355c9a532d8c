"""Test harness: the node as a child process, and a controller in the test process.

Each test gets its own ROS domain (random id) with discovery limited to localhost, so tests
cannot hear each other or another machine. The controller uses its own rclpy Context and a
SingleThreadedExecutor driven by ``spin_once`` with timeouts (never the EventsExecutor).
Every wait has a deadline and a message saying what did not happen, plus the node's log.
"""

from __future__ import annotations

import random
import subprocess
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from pathlib import Path
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from drill_sim.ros.cil import ros_env

SIM_NODE = Path(sys.executable).parent / "sim_node"
SHORT = ["sections.0.length=200", "top_drive.initial_speed_cmd=0"]
START_TIMEOUT = 30.0


class NodeProcess:
    """``sim_node`` started with ``--ros-args``; output goes to a log file shown on failure."""

    def __init__(self, tmp: Path, domain: int, params: dict[str, str], overrides: list[str] | None = None,
                 name: str = "node") -> None:
        self.log_path = tmp / f"{name}.log"
        self.bag = tmp / f"{name}-bag"
        args = [str(SIM_NODE), "--ros-args", "-p", f"record:={self.bag}"]
        sets = ", ".join(f"'{item}'" for item in (SHORT if overrides is None else overrides))
        args += ["-p", f"set:=[{sets}]"]
        for key, value in params.items():
            args += ["-p", f"{key}:={value}"]
        self._log = open(self.log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=ros_env(domain))

    def log(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")[-4000:]

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, signum: int, timeout: float = 15.0) -> int:
        self.proc.send_signal(signum)
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"sim_node did not exit within {timeout} s of signal {signum}\n{self.log()}") from None

    def stop(self) -> None:
        if self.alive():
            self.proc.kill()
            self.proc.wait(10)
        self._log.close()


class Controller:
    """What a user's controller does: subscribe to the rig, publish commands, call services."""

    def __init__(self, domain: int, node_log: Callable[[], str]) -> None:
        from std_msgs.msg import Float64

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = Node("test_controller", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.node_log = node_log
        self.received: dict[str, list[Any]] = defaultdict(list)
        self._subs: list[Any] = []
        self.pubs = {name: self.node.create_publisher(Float64, name, 100)
                     for name in ("top_drive/speed_cmd", "top_drive/torque_cmd", "hook_load_cmd", "wob_cmd")}

    def subscribe(self, name: str, msgtype: Any, latched: bool = False) -> None:
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        self._subs.append(self.node.create_subscription(msgtype, name, self.received[name].append, qos))

    def spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}\n--- sim_node log ---\n"
                                     f"{self.node_log()}")
            self.executor.spin_once(timeout_sec=0.05)

    def wait_connected(self, timeout: float = START_TIMEOUT) -> None:
        """Until every subscription has a publisher and every command publisher a subscriber."""
        self.spin_until(lambda: all(s.get_publisher_count() > 0 for s in self._subs)
                        and all(p.get_subscription_count() > 0 for p in self.pubs.values()),
                        timeout, "sim_node's topics to connect")

    def send(self, name: str, value: float) -> None:
        from std_msgs.msg import Float64

        self.pubs[name].publish(Float64(data=float(value)))

    def call(self, srv_type: Any, name: str, request: Any, timeout: float = 20.0) -> Any:
        client = self.node.create_client(srv_type, name)
        try:
            self.spin_until(lambda: client.service_is_ready(), START_TIMEOUT, f"service {name}")
            future = client.call_async(request)
            self.spin_until(future.done, timeout, f"the reply of {name}")
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        """Idempotent."""
        if not self.context.ok():
            return
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def free_domain() -> int:
    return random.SystemRandom().randint(1, 200)
