"""The live Foxglove server, through a real WebSocket client (test/foxglove_client.py).

Everything on 127.0.0.1 with a port the OS picks. Publishing tests use synthetic samples; the
command, parameter and run tests drive a real (short) simulator.
"""

from __future__ import annotations

import json
import math
import socket
import struct
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from foxglove_client import FoxgloveClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from io_samples import make_outputs
from mcap.reader import make_reader

from drill_sim.config import Config, load
from drill_sim.errors import LiveServerError
from drill_sim.io import BagRecorder, BagSink, read_bag
from drill_sim.io import live as live_module
from drill_sim.io import topics as t
from drill_sim.io.live import LiveServer, LiveSink
from drill_sim.io.messages import (
    deserialize,
    float64_msg,
    schema_text,
    seconds_to_ns,
    serialize,
    service_type,
    typestore,
)
from drill_sim.outputs import Outputs
from drill_sim.stepping.run import run_headless
from drill_sim.stepping.simulator import Simulator

ROOT = Path(__file__).resolve().parents[2]
SHORT = ("sections.0.length=200", "top_drive.initial_speed_cmd=0")
CDR_HEADER = b"\x00\x01\x00\x00"  # little-endian CDR encapsulation
LIVE_TOPICS = [topic for topic in t.ALL_TOPICS if topic.direction is t.Direction.OUTPUT]


def float64_cdr(value: float) -> bytes:
    return serialize(float64_msg(value), t.FLOAT64)


@pytest.fixture
def warnings() -> list[str]:
    return []


@pytest.fixture
def server(warnings: list[str]) -> Iterator[LiveServer]:
    live = LiveServer(0, warn=warnings.append).start()
    yield live
    live.stop()


@pytest.fixture
def client(server: LiveServer) -> Iterator[FoxgloveClient]:
    c = FoxgloveClient(server.url)
    yield c
    c.close()


@pytest.fixture(scope="module")
def config() -> Config:
    return load(ROOT / "config/default.yaml", SHORT)


@pytest.fixture
def headless(config: Config, warnings: list[str], tmp_path: Path) -> Iterator[tuple[LiveSink, Simulator]]:
    """A headless run's live sink around a recording, started as run_headless starts it."""
    sim = Simulator(config)
    live = LiveSink(sim, 0, inner=BagSink(BagRecorder(tmp_path / "live.mcap")), warn=warnings.append)
    live.start(sim.config, sim.time)
    yield live, sim
    live.close()  # idempotent: a test may have closed it to read the bag


def test_every_published_topic_is_served_with_the_schema_a_bag_carries(client: FoxgloveClient,
                                                                        tmp_path: Path) -> None:
    info = client.server_info
    assert info["capabilities"] == ["time"]  # no callbacks given: nothing a client could publish or call
    assert info["supportedEncodings"] == ["cdr"]
    client.until(lambda: len(client.channels) == len(LIVE_TOPICS), "every output topic to be advertised")
    with BagRecorder(tmp_path / "ref.mcap") as recorder:
        bag_file = recorder.paths.mcap
    with open(bag_file, "rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    bag_schemas = {summary.schemas[c.schema_id].name: summary.schemas[c.schema_id].data.decode()
                   for c in summary.channels.values()}
    for topic in LIVE_TOPICS:
        channel = client.channels[t.qualify(topic.name)]
        assert channel["encoding"] == "cdr" and channel["schemaEncoding"] == "ros2msg"
        assert channel["schemaName"] == topic.msgtype
        assert channel["schema"] == bag_schemas[topic.msgtype] == schema_text(topic.msgtype)
    assert "drill_sim_msgs/LateralStation" in client.channels["/lateral/state"]["schema"]  # dependencies included


def test_a_subscriber_decodes_drill_state_with_rosbags(server: LiveServer, client: FoxgloveClient) -> None:
    client.subscribe("/drill/state")
    client.until(lambda: server.clients_subscribed, "the subscription to reach the server")
    sample = make_outputs(7)
    server.publish(sample)
    stamp, payload = client.next_message("/drill/state")
    assert stamp == seconds_to_ns(sample.time)
    msg = typestore().deserialize_cdr(payload, t.DRILL_STATE)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(seconds_to_ns(sample.time), 1_000_000_000)
    assert msg.wob == sample.wob and msg.bit_speed == sample.bit_speed and msg.bit_depth == sample.bit_depth
    assert msg.regime == int(sample.regime) and msg.stuck == sample.stuck


def test_nothing_is_serialised_for_topics_nobody_subscribed(server: LiveServer,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[object] = []
    real = live_module.encode_outputs
    monkeypatch.setattr(live_module, "encode_outputs", lambda out, names=None: calls.append(names) or real(out, names))
    server.publish(make_outputs(0))
    assert calls == []  # no client at all
    c = FoxgloveClient(server.url)
    try:
        c.drain()
        server.publish(make_outputs(1))
        assert calls == []  # connected, subscribed to nothing
        c.subscribe("/bit/wob")
        c.until(lambda: server.clients_subscribed, "the subscription")
        server.publish(make_outputs(2))
        assert calls == [["bit/wob"]]
        _, payload = c.next_message("/bit/wob")
        assert deserialize(payload, t.FLOAT64).data == make_outputs(2).wob
    finally:
        c.close()


def test_a_late_subscriber_gets_the_config(server: LiveServer, client: FoxgloveClient) -> None:
    server.publish_config("a: 1\n", 0.0)
    client.subscribe("/drill_sim/config")
    _, payload = client.next_message("/drill_sim/config")
    assert deserialize(payload, t.STRING).data == "a: 1\n"


def _poll_until(live: LiveSink, sim: Simulator, done, what: str, client: FoxgloveClient) -> None:
    def step() -> bool:
        live.write(sim.outputs())  # a sample of the run: where the sink applies what clients sent
        return done()

    client.until(step, what)


def test_a_client_speed_command_moves_the_rig(headless: tuple[LiveSink, Simulator], warnings: list[str],
                                              tmp_path: Path) -> None:
    live, sim = headless
    client = FoxgloveClient(live.server.url)
    try:
        channel = client.advertise("/top_drive/speed_cmd")
        client.publish(channel, float64_cdr(4.0))
        _poll_until(live, sim, lambda: sim.commands().speed == 4.0, "the speed command to reach the simulator", client)
        sim.advance(3.0)
        assert sim.outputs().top_drive_speed == pytest.approx(4.0, rel=0.05)  # the drive followed
        hook = client.advertise("hook_load_cmd")  # a relative name is the same topic
        client.publish(hook, float64_cdr(5.0e5))
        _poll_until(live, sim, lambda: sim.commands().hook_load_cmd == 5.0e5, "the hook load command", client)
    finally:
        client.close()
    assert warnings == [] and live.server.refused == 0 and live.server.commands_received == 2
    live.close()
    bag = read_bag(tmp_path / "live.mcap")
    assert list(bag["top_drive/speed_cmd"].value) == [4.0]  # recorded as received


def test_hostile_client_input_is_refused_logged_and_the_server_carries_on(
        headless: tuple[LiveSink, Simulator], warnings: list[str]) -> None:
    live, sim = headless
    client = FoxgloveClient(live.server.url)
    try:
        client.send("{not json")
        client.send(b"\x09garbage")  # unknown opcode
        client.send(b"\x01\x02")  # client message data cut short
        client.publish(4242, float64_cdr(3.0))  # a channel never advertised
        speed = client.advertise("/top_drive/speed_cmd")
        client.publish(speed, b"\x00\x01")  # not CDR
        client.publish(speed, CDR_HEADER + b"\x00\x00")  # a truncated float64
        client.publish(speed, float64_cdr(3.0) + b"trailing")
        client.publish(speed, float64_cdr(math.nan))
        client.publish(speed, float64_cdr(-1.0))  # negative speed
        client.publish(speed, float64_cdr(1e9))  # beyond top_drive.max_speed
        wrong_type = client.advertise("/top_drive/speed_cmd", schema_name="std_msgs/msg/String")
        client.publish(wrong_type, float64_cdr(3.0))
        wrong_topic = client.advertise("/bit/wob")  # an output topic is not a command
        client.publish(wrong_topic, float64_cdr(3.0))
        json_channel = client.advertise("/top_drive/speed_cmd", encoding="json")
        client.publish(json_channel, b'{"data": 3.0}')
        for _ in range(20):
            live.write(sim.outputs())
            client.drain(0.05)
        assert sim.commands().speed == 0.0  # nothing got through
        # the SDK refuses what is not a protocol message; this module refuses the rest
        assert len([s for s in client.statuses if "live server" not in s["message"]]) >= 3
        refusals = "\n".join(warnings)
        for expected in ("not a CDR std_msgs/Float64 (2 bytes)", "value nan", "nan is not finite",
                         "std_msgs/msg/String", "not a command topic", "only cdr"):
            assert expected in refusals, expected
        # 3 bad CDR, 3 bad values (one warning a kind per 2 s), 3 bad channels and a message on each
        assert live.server.refused == 12
        assert any("live server" in s["message"] for s in client.statuses)  # the user is told, too
        # still serving: a valid command goes through and the state streams
        client.publish(speed, float64_cdr(2.5))
        _poll_until(live, sim, lambda: sim.commands().speed == 2.5, "a valid command after the bad ones", client)
        client.subscribe("/drill/state")
        client.until(lambda: live.server.clients_subscribed, "the subscription")
        live.write(sim.outputs())
        _, payload = client.next_message("/drill/state")
        assert deserialize(payload, t.DRILL_STATE).top_drive_speed_cmd == 2.5
    finally:
        client.close()


@pytest.fixture(scope="module")
def fuzz_target() -> Iterator[tuple[LiveServer, FoxgloveClient, int, list[tuple[str, float]]]]:
    got: list[tuple[str, float]] = []
    live = LiveServer(0, on_command=lambda topic, value: got.append((topic, value)), warn=lambda text: None).start()
    client = FoxgloveClient(live.url)
    channel = client.advertise("/top_drive/torque_cmd")
    yield live, client, channel, got
    client.close()
    live.stop()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(payload=st.one_of(st.binary(max_size=40), st.binary(max_size=8).map(lambda b: CDR_HEADER + b)))
def test_arbitrary_command_payloads_never_hurt_the_server(fuzz_target, payload: bytes) -> None:
    live, client, channel, got = fuzz_target
    refused, received = live.refused, live.commands_received
    got.clear()
    client.publish(channel, payload)
    client.until(lambda: live.refused > refused or live.commands_received > received,
                 "the server to accept or refuse the payload")
    live.poll()
    try:
        expected = deserialize(payload, t.FLOAT64).data
    except Exception:  # noqa: BLE001 - whatever rosbags raises, the server must have refused it
        assert got == [] and live.refused == refused + 1
    else:
        assert len(got) == 1 and got[0][0] == "top_drive/torque_cmd"
        assert got[0][1] == expected or (math.isnan(got[0][1]) and math.isnan(expected))
    assert client.alive()


def test_field_parameters_get_set_and_refuse(headless: tuple[LiveSink, Simulator], warnings: list[str],
                                             tmp_path: Path) -> None:
    live, sim = headless
    client = FoxgloveClient(live.server.url)
    try:
        assert "parameters" in client.server_info["capabilities"]
        values = client.parameters()
        assert values["bit.rgd.friction"] == sim.config.bit.rgd.friction
        assert "mesh.max_element_length" not in values  # only what may change during a run
        client.send({"op": "setParameters", "id": "s1",
                     "parameters": [{"name": "bit.rgd.friction", "value": 0.5, "type": "float64"}]})
        _poll_until(live, sim, lambda: any(m.get("id") == "s1" for m in client.parameter_values),
                    "the answer to a valid update", client)
        answer = next(m for m in client.parameter_values if m.get("id") == "s1")
        assert answer["parameters"] == [{"name": "bit.rgd.friction", "type": "float64", "value": 0.5}]
        assert sim.config.bit.rgd.friction == 0.5
        client.send({"op": "setParameters", "id": "s2",
                     "parameters": [{"name": "bit.rgd.friction", "value": -3.0, "type": "float64"},
                                    {"name": "mesh.max_element_length", "value": 1.0, "type": "float64"}]})
        _poll_until(live, sim, lambda: any(m.get("id") == "s2" for m in client.parameter_values),
                    "the answer to a bad update", client)
        answer = next(m for m in client.parameter_values if m.get("id") == "s2")
        assert answer["parameters"] == [{"name": "bit.rgd.friction", "type": "float64", "value": 0.5}]  # unchanged
        assert sim.config.bit.rgd.friction == 0.5
        refusals = "\n".join(warnings)
        assert "mesh.max_element_length' is not a run-time parameter" in refusals
        assert "bit.rgd.friction: Input should be greater than or equal to 0" in refusals  # the reason, named
    finally:
        client.close()
    live.close()
    configs = read_bag(tmp_path / "live.mcap")["drill_sim/config"]
    assert len(configs) == 2 and "friction: 0.5" in configs.value[1]  # the start, then the accepted change


@pytest.mark.parametrize(("value", "kind"), [(True, "bool"), ([1.0, 2.0], "list"), ({"a": 1.0}, "dict")])
def test_a_parameter_value_that_is_not_one_number_is_refused(headless: tuple[LiveSink, Simulator],
                                                              warnings: list[str], value: object, kind: str) -> None:
    live, sim = headless
    before = sim.config.bit.rgd.friction
    client = FoxgloveClient(live.server.url)
    try:  # refused on the SDK's thread, before anything is queued for the run: answered without a poll
        answer = client.set_parameters({"bit.rgd.friction": value})
    finally:
        client.close()
    assert answer == {"bit.rgd.friction": before} and sim.config.bit.rgd.friction == before
    assert live.server.refused == 1
    assert f"bit.rgd.friction: a {kind} value is not accepted (expected one number)" in "\n".join(warnings)


def test_services_run_on_the_owners_thread_and_report_errors(warnings: list[str]) -> None:
    trigger = service_type("std_srvs/srv/Trigger")
    step = service_type("drill_sim_msgs/srv/Step")
    store = typestore()
    calls: list[bytes] = []

    def reset(request: bytes) -> bytes:
        calls.append(request)
        return serialize(store.types[trigger.response](success=True, message="reset done"), trigger.response)

    def broken(request: bytes) -> bytes:
        raise ValueError("the rig is on fire")

    live = LiveServer(0, warn=warnings.append, request_timeout_s=2.0)
    live.add_service("/sim_node/reset", "std_srvs/srv/Trigger", reset)
    live.add_service("/sim_node/step", "drill_sim_msgs/srv/Step", broken)
    live.start()
    client = FoxgloveClient(live.url)
    try:
        advertised = client.services
        client.until(lambda: len(advertised) == 2, "both services")
        assert advertised["/sim_node/reset"]["type"] == "std_srvs/srv/Trigger"
        assert advertised["/sim_node/step"]["response"]["schemaName"] == "drill_sim_msgs/srv/Step_Response"
        assert "MSG: drill_sim_msgs/DrillState" in advertised["/sim_node/step"]["response"]["schema"]
        stop = threading.Event()

        def owner() -> None:  # the simulator's thread, as the node's executor would be
            while not stop.is_set():
                live.poll()
                stop.wait(0.01)

        thread = threading.Thread(target=owner)
        thread.start()
        try:
            answer = client.call("/sim_node/reset", CDR_HEADER + b"\x00")
            with pytest.raises(AssertionError, match="the rig is on fire"):
                client.call("/sim_node/step", serialize(store.types[step.request](periods=3), step.request))
        finally:
            stop.set()
            thread.join()
        msg = store.deserialize_cdr(answer, trigger.response)
        assert msg.success and msg.message == "reset done" and calls == [CDR_HEADER + b"\x00"]
        with pytest.raises(AssertionError, match="did not answer within 2 s"):
            client.call("/sim_node/reset", CDR_HEADER + b"\x00")  # nobody polls
        live.poll()
        assert len(calls) == 1  # the timed-out call does not run behind the caller's back
        assert any("the rig is on fire" in w for w in warnings)
    finally:
        client.close()
        live.stop()


class _LetTheClientCatchUp(LiveSink):
    """Closes only once ``client`` has every sample written (a stopping server drops what it has not sent)."""

    def __init__(self, sim: Simulator, inner: BagSink, client: list[FoxgloveClient]) -> None:
        super().__init__(sim, 0, inner=inner)
        self.client, self.written = client, 0

    def write(self, outputs: Outputs) -> None:
        super().write(outputs)
        self.written += 1

    def close(self) -> None:
        c = self.client[0]
        c.until(lambda: len(c.received("/drill/state")) == self.written, "every sample before the run closes")
        super().close()


def test_a_headless_run_streams_every_sample(config: Config, tmp_path: Path) -> None:
    sim = Simulator(config)
    clients: list[FoxgloveClient] = []
    live = _LetTheClientCatchUp(sim, BagSink(BagRecorder(tmp_path / "run.mcap")), clients)
    client = FoxgloveClient(live.server.url)
    clients.append(client)
    try:
        client.subscribe("/drill/state")
        client.subscribe("/drill_sim/config")
        client.until(lambda: live.server.clients_subscribed, "the subscriptions")
        result = run_headless(sim, 0.5, sink=live, progress=False)
        assert live.written == len(result.samples) == len(client.received("/drill/state"))
        stamps = [stamp for stamp, _ in client.received("/drill/state")]
        assert stamps == [seconds_to_ns(x) for x in result.samples.time]
        wob = [deserialize(payload, t.DRILL_STATE).wob for _, payload in client.received("/drill/state")]
        assert wob == list(result.samples.wob)
        assert len(client.received("/drill_sim/config")) == 1
    finally:
        client.close()
    assert not client.alive()  # the run closed the server
    bag = read_bag(tmp_path / "run.mcap")  # and the recording inside it: the same samples
    assert list(bag["drill/state"]["wob"]) == list(result.samples.wob)


def test_a_port_in_use_or_a_bad_host_is_a_one_line_error() -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(LiveServerError, match=f"cannot start the live Foxglove server on 127.0.0.1:{port}: "
                                                  "Failed to bind port: Address already in use"):
            LiveServer(port).start()
    with pytest.raises(LiveServerError, match="on no.such.host.invalid:0: Failed to bind port: failed to lookup"):
        LiveServer(0, "no.such.host.invalid").start()
    with pytest.raises(LiveServerError, match="not in 0..65535"):
        LiveServer(70000)


def test_float64_cdr_is_what_ros_sends() -> None:
    assert float64_cdr(3.0) == CDR_HEADER + struct.pack("<d", 3.0)


def _layout_paths(node: object) -> list[str]:
    """Every message path (``/topic.field[0].sub``) a Foxglove layout refers to."""
    if isinstance(node, dict):
        return [p for key, value in node.items() for p in
                ([value] if key in ("value", "topicPath") and isinstance(value, str) else _layout_paths(value))]
    if isinstance(node, list):
        return [p for item in node for p in _layout_paths(item)]
    return []


def _resolve(msgtype: str, fields: str) -> str:
    """The type a field path ends at, walking the typestore's definitions (KeyError if a field is missing)."""
    store = typestore()
    node: tuple = ("name", msgtype)
    for part in fields.split("."):
        name, _, index = part.partition("[")
        assert node[0] == "name", f"{part} of a non-message"
        entries = dict(store.fielddefs[node[1]][1])
        kind, detail = entries[name]
        if index:
            assert kind.name in ("SEQUENCE", "ARRAY"), f"{name} is not an array"
            kind, detail = detail[0]
        node = ("name", detail) if kind.name == "NAME" else ("base", detail[0])
    return node[1]


def test_the_shipped_layout_finds_every_topic_and_field_live(client: FoxgloveClient) -> None:
    layout = json.loads((ROOT / "layouts" / "foxglove.json").read_text())
    paths = _layout_paths(layout["configById"])
    assert len(paths) > 20
    client.until(lambda: len(client.channels) == len(LIVE_TOPICS), "every output topic")
    for path in paths:
        topic, _, fields = path.partition(".")
        assert topic in client.channels, f"{path}: {topic} is not served"
        assert _resolve(client.channels[topic]["schemaName"], fields) in ("float64", "uint8", "bool", "string"), path
