"""A Foxglove WebSocket client for the tests: the protocol as the Foxglove app speaks it.

Plain ``websockets`` (sync API), no Foxglove code: JSON ``serverInfo``/``advertise``/
``advertiseServices``/``status``/``parameterValues`` from the server; binary message data
(``0x01`` + subscription id + timestamp + payload) and service responses (``0x03``); from
the client ``subscribe``, client ``advertise`` + binary ``0x01`` client message data,
``getParameters``/``setParameters`` and binary ``0x02`` service call requests. Every wait has
a deadline and says what did not arrive.
"""

from __future__ import annotations

import json
import struct
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
TIMEOUT = 10.0


class FoxgloveClient:
    def __init__(self, url: str, timeout: float = TIMEOUT) -> None:
        self._connection = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=timeout, max_size=None)
        self.ws = self._connection.__enter__()  # a context manager since websockets 17.1; closed in close()
        self.channels: dict[str, dict[str, Any]] = {}  # topic -> advertised channel
        self.services: dict[str, dict[str, Any]] = {}  # name -> advertised service
        self.statuses: list[dict[str, Any]] = []
        self.parameter_values: list[dict[str, Any]] = []
        self.messages: dict[int, list[tuple[int, bytes]]] = defaultdict(list)  # subscription -> (ns, payload)
        self.responses: dict[int, bytes] = {}  # call id -> response payload
        self.failures: dict[int, str] = {}  # call id -> error message
        self._subscriptions: dict[str, int] = {}
        self._next_id = 1
        self._info: dict[str, Any] | None = None
        self.until(lambda: self._info is not None, "serverInfo", timeout)
        self.server_info: dict[str, Any] = self._info or {}

    # ------------------------------------------------------------------ receiving

    def _handle(self, frame: str | bytes) -> None:
        if isinstance(frame, str):
            msg = json.loads(frame)
            op = msg["op"]
            if op == "serverInfo":
                self._info = msg
            elif op == "advertise":
                self.channels.update({c["topic"]: c for c in msg["channels"]})
            elif op == "unadvertise":
                gone = set(msg["channelIds"])
                self.channels = {k: c for k, c in self.channels.items() if c["id"] not in gone}
            elif op == "advertiseServices":
                self.services.update({s["name"]: s for s in msg["services"]})
            elif op == "status":
                self.statuses.append(msg)
            elif op == "parameterValues":
                self.parameter_values.append(msg)
            elif op == "serviceCallFailure":
                self.failures[msg["callId"]] = msg["message"]
            return
        opcode = frame[0]
        if opcode == 0x01:
            sub, stamp = struct.unpack_from("<IQ", frame, 1)
            self.messages[sub].append((stamp, bytes(frame[13:])))
        elif opcode == 0x03:
            _service, call, length = struct.unpack_from("<III", frame, 1)
            self.responses[call] = bytes(frame[13 + length:])

    def until(self, done: Callable[[], bool], what: str, timeout: float = TIMEOUT) -> Any:
        deadline = time.monotonic() + timeout
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what}; statuses: {self.statuses[-5:]}")
            try:
                self._handle(self.ws.recv(timeout=min(left, 0.2)))
            except TimeoutError:
                continue
        return None

    def drain(self, seconds: float = 0.2) -> None:
        """Take in whatever arrives during ``seconds``."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            try:
                self._handle(self.ws.recv(timeout=left))
            except TimeoutError:
                return

    # ------------------------------------------------------------------ sending

    def _id(self) -> int:
        self._next_id += 1
        return self._next_id

    def send(self, frame: str | bytes | dict[str, Any]) -> None:
        self.ws.send(json.dumps(frame) if isinstance(frame, dict) else frame)

    def subscribe(self, topic: str, timeout: float = TIMEOUT) -> int:
        self.until(lambda: topic in self.channels, f"the channel {topic} to be advertised", timeout)
        sub = self._id()
        self.send({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": self.channels[topic]["id"]}]})
        self._subscriptions[topic] = sub
        return sub

    def next_message(self, topic: str, timeout: float = TIMEOUT) -> tuple[int, bytes]:
        """The oldest message on a subscribed topic not taken yet (waits for one)."""
        sub = self._subscriptions[topic]
        self.until(lambda: bool(self.messages[sub]), f"a message on {topic}", timeout)
        return self.messages[sub].pop(0)

    def received(self, topic: str) -> list[tuple[int, bytes]]:
        return self.messages[self._subscriptions[topic]]

    def advertise(self, topic: str, schema_name: str = "std_msgs/msg/Float64", encoding: str = "cdr") -> int:
        channel = self._id()
        self.send({"op": "advertise", "channels": [{"id": channel, "topic": topic, "encoding": encoding,
                                                    "schemaName": schema_name}]})
        return channel

    def publish(self, channel: int, payload: bytes) -> None:
        self.send(b"\x01" + struct.pack("<I", channel) + payload)

    def call(self, service: str, payload: bytes, timeout: float = TIMEOUT) -> bytes:
        """Call and wait; AssertionError with the server's message if the call failed."""
        self.until(lambda: service in self.services, f"the service {service} to be advertised", timeout)
        call = self._id()
        encoding = b"cdr"
        self.send(b"\x02" + struct.pack("<III", self.services[service]["id"], call, len(encoding)) + encoding + payload)
        self.until(lambda: call in self.responses or call in self.failures, f"the answer of {service}", timeout)
        if call in self.failures:
            raise AssertionError(f"{service} failed: {self.failures[call]}")
        return self.responses[call]

    def parameters(self, names: list[str] | None = None, request: str = "get") -> dict[str, Any]:
        """``getParameters`` and wait for the answer: {name: value}."""
        tag = f"{request}-{self._id()}"
        self.send({"op": "getParameters", "parameterNames": names or [], "id": tag})
        return self._parameter_answer(tag)

    def set_parameters(self, values: dict[str, Any]) -> dict[str, Any]:
        tag = f"set-{self._id()}"
        self.send({"op": "setParameters", "id": tag,
                   "parameters": [{"name": k, "value": v, **({"type": "float64"} if isinstance(v, float) else {})}
                                  for k, v in values.items()]})
        return self._parameter_answer(tag)

    def _parameter_answer(self, tag: str) -> dict[str, Any]:
        def answer() -> dict[str, Any] | None:
            for msg in self.parameter_values:
                if msg.get("id") == tag:
                    return {p["name"]: p.get("value") for p in msg["parameters"]}
            return None

        self.until(lambda: answer() is not None, f"the parameterValues answer {tag}")
        result = answer()
        assert result is not None
        return result

    def alive(self) -> bool:
        try:
            self.ws.ping().wait(TIMEOUT)
            return True
        except (ConnectionClosed, TimeoutError):
            return False

    def close(self) -> None:
        self._connection.__exit__(None, None, None)
