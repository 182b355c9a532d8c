"""Live view without ROS: a Foxglove WebSocket server inside the simulating process.

Foxglove (app or web) opens a *Foxglove WebSocket* connection to ``ws://HOST:PORT`` and sees
the rig as it would see a ROS graph through ``foxglove_bridge``: one channel per topic of
:mod:`.topics` that the simulator publishes, named as in a bag (``/drill/state``, ...), CDR
payloads with ``ros2msg`` schemas (the text the recorder writes into a bag,
:func:`~.messages.schema_text`), so the shipped layout ``layouts/foxglove.json`` works on the
live connection as on a recording. The server is ``foxglove-sdk`` (Rust core, PyPI wheel).

What a client may do, each through a callback of the owner (the ROS node, or the headless run
via :class:`LiveSink`):

* publish ``std_msgs/Float64`` on the command topics (Foxglove's Publish panel): ``on_command``;
* call services (the node's ``reset`` and ``step``): :meth:`LiveServer.add_service`;
* get and set the field parameters (Foxglove's Parameters panel): ``parameters`` and
  ``set_parameters``.

Threads: the SDK calls back on its own threads while the owner steps the simulator on its
thread, so nothing a client sends touches the simulator directly. Each accepted request is
queued and run by the owner in :meth:`LiveServer.poll` (``wake`` tells the owner there is
work); service calls and parameter updates wait for that answer (at most
``request_timeout_s``), commands do not.

Hostile input: whatever a client sends that cannot be used (a malformed frame, a command on
an unknown or wrongly typed channel, CDR that does not decode, a NaN command, an unknown
parameter) is refused, counted (:attr:`LiveServer.refused`), logged (throttled, via ``warn``)
and reported to the clients as a Foxglove status message; the server carries on. Frames that
are not even protocol messages (bad JSON, unknown opcodes) are refused and logged by the SDK
itself before they reach this module.

Cost when nobody is connected: :meth:`LiveServer.publish` returns after one test of the set
of subscribed channels; nothing is serialised. With clients, each sample is serialised once
per subscribed topic (:func:`~.messages.encode_outputs`, as the recorder does).
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Future
from concurrent.futures import TimeoutError as FutureTimeout
from typing import Any, Self

import foxglove
from foxglove import Channel, Context, MessageSchema, Parameter, Schema, Service, ServiceRequest, ServiceSchema
from foxglove.websocket import Capability, ChannelView, Client, ClientChannel, ServerListener, StatusLevel

from drill_sim import config as cfg
from drill_sim.errors import CommandError, LiveServerError
from drill_sim.outputs import Outputs
from drill_sim.stepping.runtime import runtime_keys
from drill_sim.stepping.simulator import Simulator

from . import topics as t
from .messages import (
    deserialize,
    diagnostics_msg,
    encode_outputs,
    schema_text,
    seconds_to_ns,
    serialize,
    service_type,
    string_msg,
)
from .sink import COMMAND_TOPICS, BagSink

DEFAULT_PORT = 8765  # Foxglove's default for a "Foxglove WebSocket" connection
DEFAULT_HOST = "127.0.0.1"  # this machine only; another host is an explicit choice
WARN_INTERVAL_S = 2.0  # wall seconds between warnings of one kind
REQUEST_TIMEOUT_S = 10.0  # wall seconds a service call or parameter update waits for the simulator
_ACCEPTED_COMMAND_SCHEMAS = (t.FLOAT64, "std_msgs/Float64")  # ROS 2 and ROS 1 style names of the type

_log = logging.getLogger("drill_sim.live")


class LiveServer:
    """The Foxglove WebSocket server: channels for the rig's topics, client input to callbacks.

    ``port`` 0 picks a free port (tests); ``namespace`` prefixes the topic names as in a bag
    (root by default). Callbacks (each optional; without one the capability is not offered):

    * ``on_command(topic, value)``: a command from a client, ``topic`` relative
      (``top_drive/speed_cmd``); run in :meth:`poll`. A :class:`CommandError` it raises is
      logged as a refusal;
    * ``parameters()``: {key: value} of the field parameters; called on the SDK's thread,
      so it must only read;
    * ``set_parameters({key: value})``: apply, or raise :class:`ConfigError` (nothing
      changed); run in :meth:`poll`;
    * ``wake()``: called from the SDK's thread whenever :meth:`poll` has work;
    * ``warn(text)``: where refusals are logged (default: the ``drill_sim.live`` logger).

    ``parameter_prefix`` is put before each key on the wire (the node uses ``/sim_node.``,
    the name ``foxglove_bridge`` would give a ROS parameter).
    """

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        host: str = DEFAULT_HOST,
        *,
        namespace: str = "/",
        name: str = "drill_sim",
        on_command: Callable[[str, float], None] | None = None,
        parameters: Callable[[], dict[str, Any]] | None = None,
        set_parameters: Callable[[dict[str, Any]], None] | None = None,
        parameter_prefix: str = "",
        wake: Callable[[], None] | None = None,
        warn: Callable[[str], None] | None = None,
        request_timeout_s: float = REQUEST_TIMEOUT_S,
    ) -> None:
        if not 0 <= int(port) <= 65535:
            raise LiveServerError(f"live server port {port!r} is not in 0..65535")
        self.host, self.requested_port, self.namespace, self.name = host, int(port), namespace, name
        self._on_command, self._parameters, self._set_parameters = on_command, parameters, set_parameters
        self.parameter_prefix = parameter_prefix
        self._wake = wake or (lambda: None)
        self._warn = warn or _log.warning
        self.request_timeout_s = request_timeout_s
        self._context = Context()
        self._server: Any = None
        self._services: list[Service] = []
        self._queue: deque[_Work] = deque()  # append (SDK threads) and popleft (owner) are thread-safe
        self._lock = threading.Lock()
        self._subscribed: dict[int, int] = {}  # channel id -> number of client subscriptions
        self._client_channels: dict[tuple[int, int], str | None] = {}  # (client, channel) -> topic, None: refused
        self._last_warn: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self._latched: dict[int, tuple[bytes, int]] = {}  # channel id -> last message (the config)
        self._in_client_update = False
        self.commands_received = 0
        self.refused = 0
        self.last_refusal = ""
        self._channels: dict[str, Channel] = {}
        for topic in t.ALL_TOPICS:
            if topic.direction is t.Direction.OUTPUT:
                self._channels[topic.name] = Channel(
                    t.qualify(topic.name, namespace),
                    schema=Schema(name=topic.msgtype, encoding="ros2msg", data=schema_text(topic.msgtype).encode()),
                    message_encoding="cdr",
                    context=self._context,
                )
        self._by_channel_id = {channel.id(): name for name, channel in self._channels.items()}
        self._commands = {t.qualify(topic.name, namespace): topic.name for topic in t.INPUT_TOPICS}
        self._commands.update({topic.name: topic.name for topic in t.INPUT_TOPICS})

    # ------------------------------------------------------------------ lifecycle

    def add_service(self, name: str, srv_type: str, handler: Callable[[bytes], bytes]) -> None:
        """Offer a service (before :meth:`start`): ``handler(request CDR) -> response CDR``, run in :meth:`poll`.

        ``srv_type`` as :func:`~.messages.service_type` takes it; Foxglove's Service Call panel
        gets the request and response schemas and speaks CDR. An exception from the handler is
        the error the caller sees.
        """
        if self._server is not None:
            raise RuntimeError("add services before start()")
        srv = service_type(srv_type)
        schema = ServiceSchema(
            srv_type,
            request=MessageSchema(encoding="cdr", schema=Schema(
                name=srv.request_schema_name, encoding="ros2msg", data=schema_text(srv.request).encode())),
            response=MessageSchema(encoding="cdr", schema=Schema(
                name=srv.response_schema_name, encoding="ros2msg", data=schema_text(srv.response).encode())),
        )

        def call(request: ServiceRequest) -> bytes:
            payload = bytes(request.payload)
            try:
                return self._call(lambda: handler(payload))
            except Exception as err:  # noqa: BLE001 - any failure is the caller's error text, never the SDK's
                reason = " ".join(str(err).split()) or type(err).__name__
                self._refuse(f"service:{name}", f"service call {name} failed: {reason}")
                raise RuntimeError(reason) from None

        self._services.append(Service(name, schema=schema, handler=call))

    def start(self) -> LiveServer:
        """Bind and serve; :class:`LiveServerError` (one line) if the address cannot be used."""
        if self._server is not None:
            return self
        capabilities = [Capability.Time]
        if self._on_command is not None:
            capabilities.append(Capability.ClientPublish)
        if self._services:
            capabilities.append(Capability.Services)
        if self._parameters is not None:
            capabilities.append(Capability.Parameters)
        try:
            self._server = foxglove.start_server(
                name=self.name, host=self.host, port=self.requested_port, capabilities=capabilities,
                server_listener=_Listener(self), supported_encodings=["cdr"], services=self._services,
                context=self._context,
            )
        except (RuntimeError, ValueError, OverflowError) as err:
            reason = str(err).removeprefix("FoxgloveError: ")
            raise LiveServerError(f"cannot start the live Foxglove server on {self.host}:{self.requested_port}: "
                                  f"{reason}") from None
        return self

    @property
    def port(self) -> int:
        """The port served (the one picked when 0 was asked)."""
        return self._server.port if self._server is not None else self.requested_port

    @property
    def url(self) -> str:
        """What to type into Foxglove's "Foxglove WebSocket" connection."""
        host = "localhost" if self.host in ("127.0.0.1", "::1") else self.host
        return f"ws://{host}:{self.port}"

    @property
    def clients_subscribed(self) -> bool:
        """True while at least one client subscribes to at least one channel."""
        return bool(self._subscribed)

    def stop(self) -> None:
        """Stop serving (idempotent); requests still queued fail with a message saying so."""
        server, self._server = self._server, None
        if server is not None:
            port = server.port
            server.stop()
            _wait_until_released(self.host, port)
        self.poll(refuse=True)

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------------------ owner's side

    def poll(self, refuse: bool = False) -> int:
        """Run what clients asked for since the last call, on the caller's thread; returns how many.

        ``refuse`` (used by :meth:`stop`) answers waiting requests with an error instead.
        """
        done = 0
        while self._queue:  # a plain test: this runs once per sample, nearly always with nothing to do
            work = self._queue.popleft()
            if refuse:
                work.refuse()
            else:
                work()
            done += 1
        return done

    def publish(self, out: Outputs) -> None:
        """One sample on every output topic somebody subscribed to (nothing at all if nobody did)."""
        if not self._subscribed or self._server is None:
            return
        names = [name for name, channel in self._channels.items() if channel.has_sinks()]
        if not names:
            return
        time_ns = seconds_to_ns(out.time)
        self._server.broadcast_time(time_ns)
        for name, data in encode_outputs(out, names):
            self._channels[name].log(data, log_time=time_ns)

    def publish_config(self, yaml_text: str, time_s: float) -> None:
        """The resolved config on ``drill_sim/config``, kept for clients that subscribe later."""
        channel = self._channels[t.CONFIG.name]
        time_ns = seconds_to_ns(time_s)
        data = serialize(string_msg(yaml_text), t.STRING)
        self._latched[channel.id()] = (data, time_ns)
        channel.log(data, log_time=time_ns)
        # a change made through ROS or a reset: tell the Parameters panel (a client's own
        # update is answered by the SDK with the values on_set_parameters returns)
        if self._server is not None and self._parameters is not None and not self._in_client_update:
            self._server.publish_parameter_values(self._parameter_list(None))

    def publish_diagnostics(self, time_s: float, name: str, level: int, message: str, values: dict[str, str]) -> None:
        """The node's health on ``diagnostics`` (what the ROS topic and the bag carry)."""
        channel = self._channels[t.DIAGNOSTICS.name]
        if channel.has_sinks():
            time_ns = seconds_to_ns(time_s)
            channel.log(serialize(diagnostics_msg(time_ns, name, level, message, values), t.DIAGNOSTIC_ARRAY),
                        log_time=time_ns)

    # ------------------------------------------------------------------ client side (SDK threads)

    def _subscribe(self, channel: ChannelView, add: bool) -> None:
        with self._lock:
            count = self._subscribed.get(channel.id, 0) + (1 if add else -1)
            if count > 0:
                self._subscribed[channel.id] = count
            else:
                self._subscribed.pop(channel.id, None)
        latched = self._latched.get(channel.id)
        name = self._by_channel_id.get(channel.id)
        if add and latched is not None and name is not None:  # a late subscriber gets the config
            self._channels[name].log(latched[0], log_time=latched[1])

    def _client_advertise(self, client: Client, channel: ClientChannel) -> None:
        topic = self._commands.get(channel.topic)
        key = (client.id, channel.id)
        if topic is None:
            commands = ", ".join(sorted(t.qualify(x.name, self.namespace) for x in t.INPUT_TOPICS))
            reason = f"not a command topic (commands: {commands})"
        elif channel.encoding != "cdr":
            reason = f"encoding {channel.encoding!r}; only cdr is accepted"
        elif channel.schema_name not in _ACCEPTED_COMMAND_SCHEMAS:
            reason = f"type {channel.schema_name!r}; commands are {t.FLOAT64}"
        else:
            self._client_channels[key] = topic
            return
        self._client_channels[key] = None
        self._refuse(f"advertise:{channel.topic}:{reason}", f"refused a client channel on {channel.topic!r}: {reason}")

    def _message_data(self, client: Client, channel_id: int, data: bytes) -> None:
        key = (client.id, channel_id)
        if key not in self._client_channels:
            self._refuse("data:unknown", f"refused a client message on channel {channel_id}, which it never advertised")
            return
        topic = self._client_channels[key]
        if topic is None:
            self._refuse("data:refused", f"refused a client message on channel {channel_id}, refused at advertise")
            return
        shown = t.qualify(topic, self.namespace)
        try:
            value = float(deserialize(bytes(data), t.FLOAT64).data)
        except Exception as err:  # noqa: BLE001 - rosbags raises several kinds for bad CDR; none may stop us
            self._refuse(f"cdr:{topic}", f"refused a client command on {shown}: not a CDR std_msgs/Float64 "
                                         f"({len(data)} bytes): {' '.join(str(err).split())}")
            return
        with self._lock:
            self.commands_received += 1
        self._queue.append(_Work(lambda: self._apply_command(topic, value)))
        self._wake()

    def _apply_command(self, topic: str, value: float) -> None:
        assert self._on_command is not None
        try:
            self._on_command(topic, value)
        except CommandError as err:
            self._refuse(f"value:{topic}", f"refused a client command on {t.qualify(topic, self.namespace)}: "
                                           f"value {value!r}: {err}; keeping the last valid command")

    def _parameter_list(self, names: list[str] | None) -> list[Parameter]:
        assert self._parameters is not None
        values = self._parameters()
        prefix = self.parameter_prefix
        wanted = values if not names else [n.removeprefix(prefix) for n in names if n.removeprefix(prefix) in values]
        return [Parameter(prefix + key, value=_wire(values[key])) for key in wanted]

    def _get_parameters(self, names: list[str]) -> list[Parameter]:
        return self._parameter_list(names)

    def _set_client_parameters(self, params: list[Parameter]) -> list[Parameter]:
        known = self._parameters() if self._parameters is not None else {}
        updates: dict[str, Any] = {}
        for param in params:
            key, value = param.name.removeprefix(self.parameter_prefix), param.get_value()
            if key not in known:
                self._refuse(f"param:{param.name}", f"refused a client parameter update: {param.name!r} is not a "
                                                    f"run-time parameter")
            elif value is None:  # "unset" in the protocol; a rig parameter always has a value
                self._refuse(f"param:{param.name}", f"refused a client parameter update: {param.name!r} needs a value")
            elif isinstance(value, bool) or not isinstance(value, int | float | str):  # as sim_node refuses them
                self._refuse(f"param:{param.name}", f"refused a client parameter update: {param.name}: a "
                                                    f"{type(value).__name__} value is not accepted (expected one number)")
            else:
                updates[key] = value
        if updates and self._set_parameters is not None:
            try:
                self._call(lambda: self._apply_parameters(updates))
            except Exception as err:  # noqa: BLE001 - ConfigError, a timeout, a stopping server: all refusals
                self._refuse("param:update", f"refused a client parameter update: {' '.join(str(err).split())}")
        return self._parameter_list([param.name for param in params])

    def _apply_parameters(self, updates: dict[str, Any]) -> None:
        assert self._set_parameters is not None
        self._in_client_update = True
        try:
            self._set_parameters(updates)
        finally:
            self._in_client_update = False

    def _call(self, fn: Callable[[], Any]) -> Any:
        """Run ``fn`` on the owner's thread (at its next :meth:`poll`) and wait for the result."""
        future: Future[Any] = Future()
        self._queue.append(_Work(fn, future))
        self._wake()
        try:
            return future.result(timeout=self.request_timeout_s)
        except FutureTimeout:
            if future.cancel():  # not started: it will not run later behind the caller's back
                raise TimeoutError(f"the simulator did not answer within {self.request_timeout_s:g} s") from None
            return future.result()  # started just now: its answer is on the way

    def _refuse(self, kind: str, text: str) -> None:
        """Count, log (at most every WARN_INTERVAL_S per kind) and tell the clients."""
        with self._lock:  # SDK threads and the owner's thread refuse concurrently
            self.refused += 1
            self.last_refusal = text
            now = time.monotonic()
            if now - self._last_warn.get(kind, -math.inf) < WARN_INTERVAL_S:
                self._suppressed[kind] = self._suppressed.get(kind, 0) + 1
                return
            self._last_warn[kind] = now
            extra = self._suppressed.pop(kind, 0)
        message = f"live server: {text}" + (f" ({extra} more like it suppressed)" if extra else "")
        self._warn(message)
        server = self._server
        if server is not None:
            server.publish_status(message, StatusLevel.Warning)


def _wire(value: Any) -> Any:
    """A parameter value as Foxglove shows it (whole floats stay floats: ParameterType.Float64)."""
    return float(value) if isinstance(value, float) else value


class _Work:
    """A queued request: ``fn`` run in :meth:`LiveServer.poll`; its result or error goes to ``future``."""

    def __init__(self, fn: Callable[[], Any], future: Future[Any] | None = None) -> None:
        self.fn, self.future = fn, future

    def __call__(self) -> None:
        if self.future is None:
            self.fn()
            return
        if not self.future.set_running_or_notify_cancel():
            return  # the caller gave up waiting (timeout)
        try:
            self.future.set_result(self.fn())
        except Exception as err:  # noqa: BLE001 - handed to the waiting client thread, which reports it
            self.future.set_exception(err)

    def refuse(self) -> None:
        if self.future is not None and self.future.set_running_or_notify_cancel():
            self.future.set_exception(RuntimeError("the live server is stopping"))


class _Listener(ServerListener):
    """SDK callbacks → :class:`LiveServer`; an unexpected error is logged, never raised into the SDK."""

    def __init__(self, live: LiveServer) -> None:
        self._live = live

    def _guard(self, what: str, fn: Callable[[], Any], default: Any = None) -> Any:
        try:
            return fn()
        except Exception as err:  # noqa: BLE001 - a bug here must not take the server down
            self._live._refuse(f"internal:{what}", f"{what} failed: {type(err).__name__}: {err}")
            return default

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        self._guard("subscribe", lambda: self._live._subscribe(channel, True))

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        self._guard("unsubscribe", lambda: self._live._subscribe(channel, False))

    def on_client_advertise(self, client: Client, channel: ClientChannel) -> None:
        self._guard("client advertise", lambda: self._live._client_advertise(client, channel))

    def on_client_unadvertise(self, client: Client, client_channel_id: int) -> None:
        self._live._client_channels.pop((client.id, client_channel_id), None)

    def on_message_data(self, client: Client, client_channel_id: int, data: bytes) -> None:
        self._guard("client message", lambda: self._live._message_data(client, client_channel_id, data))

    def on_get_parameters(self, client: Client, param_names: list[str],
                          request_id: str | None = None) -> list[Parameter]:
        return self._guard("get parameters", lambda: self._live._get_parameters(param_names), [])

    def on_set_parameters(self, client: Client, parameters: list[Parameter],
                          request_id: str | None = None) -> list[Parameter]:
        return self._guard("set parameters", lambda: self._live._set_client_parameters(parameters), [])


class LiveSink:
    """A headless run served to Foxglove (``drill-sim run --live``): a run :class:`~drill_sim.stepping.run.Sink`.

    It wraps the run's recording sink (``inner``, a :class:`~.sink.BagSink`, or none) and
    hands it everything first, so the bag is what it would be without the live view, plus
    what clients did. Client commands and parameter updates are applied at the next output
    sample (in :meth:`write`, on the run's thread), through the simulator's own validation
    and limits (:meth:`Simulator.set_speed_command
    <drill_sim.stepping.simulator.Simulator.set_speed_command>` and its siblings,
    :meth:`~drill_sim.stepping.simulator.Simulator.retune`), and recorded like a ROS node
    records them: every command as received, refused ones included, and the whole config
    after each accepted parameter change. A refused one is counted
    (:attr:`LiveServer.refused`), logged and reported to the clients. A later schedule
    change overrides a client's command. No services: a headless run has a fixed duration
    and schedule, so ``reset`` and ``step`` belong to ``sim_node``.

    The server binds here, in the constructor: a port in use fails (:class:`LiveServerError`)
    before the run starts and before the bag is opened.
    """

    def __init__(self, sim: Simulator, port: int = DEFAULT_PORT, host: str = DEFAULT_HOST, *,
                 inner: BagSink | None = None, warn: Callable[[str], None] | None = None) -> None:
        self._sim, self.inner = sim, inner
        self.server = LiveServer(port, host, on_command=self._command,
                                 parameters=lambda: runtime_keys(self._sim.config), set_parameters=self._retune,
                                 warn=warn).start()

    def _command(self, topic: str, value: float) -> None:
        if self.inner is not None:  # as received, before it is judged (a ROS node records so too)
            self.inner.command(_CHANNELS[topic], self._sim.time, value)
        getattr(self._sim, t.topic(topic).setter)(value)  # CommandError: refused, the last valid one stays

    def _retune(self, updates: dict[str, Any]) -> None:
        before = self._sim.config
        new = self._sim.retune(updates)  # ConfigError: nothing changed, the client is told why
        if new is not before:
            if self.inner is not None:
                self.inner.config_changed(new, self._sim.time)
            self.server.publish_config(cfg.dump(new), self._sim.time)

    # the Sink protocol

    def start(self, config: cfg.Config, time: float) -> None:
        if self.inner is not None:
            self.inner.start(config, time)
        self.server.publish_config(cfg.dump(config), time)

    def command(self, channel: str, time: float, value: float) -> None:
        """A schedule command: recorded; nothing to serve (``drill/state`` shows the command in force)."""
        if self.inner is not None:
            self.inner.command(channel, time, value)

    def write(self, outputs: Outputs) -> None:
        if self.inner is not None:
            self.inner.write(outputs)
        self.server.poll()
        self.server.publish(outputs)

    def close(self) -> None:
        """Stop serving and close ``inner`` (idempotent)."""
        try:
            self.server.stop()
        finally:
            if self.inner is not None:
                self.inner.close()


#: The schedule channel of each command topic (how a recording sink names a command).
_CHANNELS: dict[str, str] = {topic.name: channel for channel, topic in COMMAND_TOPICS.items()}


def _wait_until_released(host: str, port: int, timeout: float = 2.0) -> None:
    """Return once nothing listens on ``host:port`` any more (or after ``timeout`` seconds).

    The SDK's ``stop()`` only asks its runtime to close the listener, which happens about a
    millisecond later; a caller that restarts on the same port (a relaunched node, the next test)
    would otherwise get "Address already in use". The probe sets SO_REUSEADDR so that closed
    client connections in TIME_WAIT do not count as a listener.
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    deadline = time.monotonic() + timeout
    while True:
        with socket.socket(family) as probe:
            probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            try:
                probe.bind((host, port))
                return
            except OSError:
                if time.monotonic() > deadline:
                    return
        time.sleep(0.001)

