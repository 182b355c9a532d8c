"""``sim_node -p foxglove_port:=PORT``: the node served to a Foxglove WebSocket client, no ROS on its side.

Lockstep, so every answer is exact: the client's commands, service calls and parameter
updates take the node's ROS paths (a command advances the lockstep rig by one control period,
as a ROS command does).
"""

from __future__ import annotations

import math
import signal
import socket
import sys
import time
from pathlib import Path

from rosbags.highlevel import AnyReader

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # test/foxglove_client.py

from foxglove_client import FoxgloveClient

from drill_sim.io import topics as t
from drill_sim.io.messages import deserialize, float64_msg, serialize, service_type, typestore


def _free_port() -> int:
    with socket.socket() as probe:  # the OS may hand it out again before the node binds it (rarely)
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def _client(node, port: int, timeout: float = 60.0) -> FoxgloveClient:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return FoxgloveClient(f"ws://localhost:{port}", timeout=2)
        except OSError:
            assert node.alive(), f"sim_node exited\n{node.log()}"
            assert time.monotonic() < deadline, f"no live server on port {port}\n{node.log()}"
            time.sleep(0.2)


def _step(client: FoxgloveClient, periods: int):
    step = service_type("drill_sim_msgs/srv/Step")
    request = serialize(typestore().types[step.request](periods=periods), step.request)
    reply = deserialize(client.call("/sim_node/step", request), step.response)
    assert reply.success, reply.message
    return reply


def test_foxglove_client_watches_and_drives_the_node(start_node) -> None:
    port = _free_port()
    node = start_node({"mode": "lockstep", "foxglove_port": str(port)})
    client = _client(node, port)
    try:
        info = client.server_info
        assert {"clientPublish", "services", "parameters", "time"} <= set(info["capabilities"])
        assert info["name"] == "/sim_node"
        client.until(lambda: {"/sim_node/reset", "/sim_node/step"} <= set(client.services), "the services")
        client.subscribe("/drill/state")
        client.subscribe("/drill_sim/config")
        first = _step(client, 10)
        assert math.isclose(first.time, 0.1, abs_tol=1e-9)
        state = deserialize(client.next_message("/drill/state")[1], t.DRILL_STATE)
        assert state.top_drive_speed_cmd == 0.0

        # a command from the Publish panel: validated, applied, and (lockstep) one period taken
        speed = client.advertise("/top_drive/speed_cmd")
        client.publish(speed, serialize(float64_msg(6.0), t.FLOAT64))
        client.until(lambda: any(deserialize(p, t.DRILL_STATE).top_drive_speed_cmd == 6.0
                                 for _, p in client.received("/drill/state")), "the state after the command")
        later = _step(client, 300)
        assert abs(later.state.top_drive_speed - 6.0) < 0.3  # the drive followed
        client.publish(speed, serialize(float64_msg(math.nan), t.FLOAT64))
        client.until(lambda: "refused command on /top_drive/speed_cmd: value nan" in node.log(), "the refusal")
        assert _step(client, 1).state.top_drive_speed_cmd == 6.0

        # the field parameters, through the node's own parameter callback
        values = client.parameters()
        assert values["/sim_node.contact.kinetic_friction"] == 0.25
        assert client.set_parameters({"/sim_node.contact.kinetic_friction": -1.0}) == {
            "/sim_node.contact.kinetic_friction": 0.25}
        assert "greater than or equal to 0" in node.log()
        assert client.set_parameters({"/sim_node.contact.kinetic_friction": 0.2}) == {
            "/sim_node.contact.kinetic_friction": 0.2}
        client.until(lambda: any("kinetic_friction: 0.2" in deserialize(p, t.STRING).data
                                 for _, p in client.received("/drill_sim/config")), "the new config")

        trigger = service_type("std_srvs/srv/Trigger")
        reset = deserialize(client.call("/sim_node/reset", serialize(typestore().types[trigger.request](),
                                                                     trigger.request)), trigger.response)
        assert reset.success, reset.message
        assert _step(client, 1).state.top_drive_speed_cmd == 0.0  # initial commands again
        assert client.alive()
    finally:
        client.close()
    assert node.signal(signal.SIGTERM) == 0
    with AnyReader([node.bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/top_drive/speed_cmd"]
        values = [reader.deserialize(raw, c.msgtype).data for c, _, raw in reader.messages(connections=conns)]
    assert len(values) == 2 and values[0] == 6.0 and math.isnan(values[1])  # as received, the refused one too


def test_port_in_use_stops_the_node_with_one_line_and_no_bag(start_node) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        node = start_node({"mode": "lockstep", "foxglove_port": str(port)})
        assert node.proc.wait(60) == 2, node.log()
    assert f"cannot start the live Foxglove server on 127.0.0.1:{port}" in node.log()
    assert "Traceback" not in node.log()
    # refused before the bag was opened: at most the empty directory of the start's recording-path check
    assert not node.bag.exists() or not any(node.bag.iterdir())
