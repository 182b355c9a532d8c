"""sim_node against a hostile controller and a hostile environment (issue 13).

Each test drives the node as a separate process through the test harness: bad start
parameters, arrays and booleans as parameter values (a Hypothesis stream of them), absurd
``~/step`` requests, a controller sending only NaN, a command burst faster than the node can
take, a full disk under the recording, and a replay of a recording to a transient-local
subscriber. What must hold: one line and exit 2 at start, or a node that stays alive, answers,
counts what it refused or lost, and stops on SIGTERM.
"""

from __future__ import annotations

import math
import re
import resource
import signal
import subprocess
import sys
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64
from std_srvs.srv import Trigger

import drill_sim_msgs.msg as drill_msgs
import drill_sim_msgs.srv as drill_srvs

from rosharness import SHORT, SIM_NODE, Controller, NodeProcess, ros_env  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]

LOCKSTEP = {"mode": "lockstep"}
STATE = "drill/state"


def _connect(start_node, controller_for, params=LOCKSTEP, **kwargs) -> tuple[NodeProcess, Controller]:
    from diagnostic_msgs.msg import DiagnosticArray

    node = start_node(params, **kwargs)
    ctl = controller_for(node)
    ctl.subscribe(STATE, drill_msgs.DrillState, latched=True)
    ctl.subscribe("diagnostics", DiagnosticArray)
    ctl.wait_connected()
    ctl.spin_until(lambda: len(ctl.received[STATE]) >= 1, 10, "the initial state (t = 0)")
    return node, ctl


def _diagnostics(ctl: Controller) -> tuple[int, str, dict[str, str]] | None:
    if not ctl.received["diagnostics"]:
        return None
    status = ctl.received["diagnostics"][-1].status[0]
    level = status.level if isinstance(status.level, int) else int.from_bytes(status.level, "little")
    return level, status.message, {kv.key: kv.value for kv in status.values}


def _wait_diagnostics(ctl: Controller, done, timeout: float, what: str) -> dict[str, str]:
    ctl.spin_until(lambda: (d := _diagnostics(ctl)) is not None and done(*d), timeout, what)
    return _diagnostics(ctl)[2]


@pytest.mark.parametrize(("params", "overrides", "needle"), [
    ({"set": "notalist"}, None, "set: expected a list of key=value strings"),
    ({"mode": "5"}, None, "mode: 5 is not a string"),
    ({"publish_rate": "1e9"}, None, "publish_rate: 1e+09 Hz is outside"),
    ({"control_period": "86400.0"}, None, "control_period: 86400 s is outside"),
    ({"top_drive.max_torque": "[1, 2]"}, None, "top_drive.max_torque: a list value is not accepted"),
    ({"top_drive.max_torque": "true"}, None, "top_drive.max_torque: True is a boolean"),
    ({"record": "/proc/x/run.mcap"}, None, "cannot record to /proc/x/run/run.mcap"),
    ({"foxglove_port": "70000"}, None, "foxglove_port: 70000 is not 0 (off) or a port 1..65535"),
    ({"foxglove_port": "true"}, None, "foxglove_port: True is not a whole number"),
    ({"realtime_priority": "100"}, None, "realtime_priority: 100 is not 0 (off) or a SCHED_FIFO priority 1..99"),
    ({"realtime_priority": "-1"}, None, "realtime_priority: -1 is not 0 (off)"),
    ({"realtime_priority": "50.0"}, None, "realtime_priority: 50.0 is not 0 (off)"),
    ({}, ["solver.time_step=1e-9"], "solver.time_step: 1e-09 s is below"),
])
def test_bad_start_parameters_are_one_line_and_exit_2(tmp_path, domain, params, overrides, needle) -> None:
    args = [str(SIM_NODE), "--ros-args"]
    sets = ", ".join(f"'{item}'" for item in (overrides if overrides is not None else SHORT))
    if "set" not in params:
        args += ["-p", f"set:=[{sets}]"]
    if "record" not in params:
        args += ["-p", f"record:={tmp_path / 'bag'}"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120, env=ros_env(domain))
    assert proc.returncode == 2, proc.stdout + proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("sim_node: error:")]
    assert len(errors) == 1 and needle in errors[0], proc.stderr
    assert "Traceback" not in proc.stdout + proc.stderr


def test_an_integer_for_a_float_parameter_is_taken(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for, params={**LOCKSTEP, "publish_rate": "5"})
    reply = ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=1))
    assert reply.success and math.isclose(reply.time, 0.2, abs_tol=1e-9), reply.message
    assert node.signal(signal.SIGTERM) == 0


def _value(kind: str, raw):  # noqa: ANN001
    types = {"double": ParameterType.PARAMETER_DOUBLE, "integer": ParameterType.PARAMETER_INTEGER,
             "bool": ParameterType.PARAMETER_BOOL, "string": ParameterType.PARAMETER_STRING,
             "double_array": ParameterType.PARAMETER_DOUBLE_ARRAY, "integer_array": ParameterType.PARAMETER_INTEGER_ARRAY,
             "byte_array": ParameterType.PARAMETER_BYTE_ARRAY, "string_array": ParameterType.PARAMETER_STRING_ARRAY}
    fields = {"double": "double_value", "integer": "integer_value", "bool": "bool_value", "string": "string_value",
              "double_array": "double_array_value", "integer_array": "integer_array_value",
              "byte_array": "byte_array_value", "string_array": "string_array_value"}
    return ParameterValue(type=types[kind], **{fields[kind]: raw})


PARAMETER_VALUES = st.one_of(
    st.tuples(st.just("double"), st.floats(allow_nan=True, allow_infinity=True)),
    st.tuples(st.just("integer"), st.integers(min_value=-2**63, max_value=2**63 - 1)),
    st.tuples(st.just("bool"), st.booleans()),
    st.tuples(st.just("string"), st.sampled_from(["yes", "1e5", "abc", "", "nan", "[1,2]", "0.3"])),
    st.tuples(st.just("double_array"), st.lists(st.floats(allow_nan=False), max_size=3)),
    st.tuples(st.just("integer_array"), st.lists(st.integers(-5, 5), max_size=3)),
    st.tuples(st.just("byte_array"), st.lists(st.binary(min_size=1, max_size=1), max_size=3)),
    st.tuples(st.just("string_array"), st.lists(st.text(max_size=3), max_size=2)),
)
RUNTIME_KEYS = st.sampled_from(["top_drive.max_torque", "bit.rgd.friction", "contact.kinetic_friction",
                                "mud.density", "top_drive.speed_kp", "output.stick_speed"])


def test_any_parameter_set_is_applied_or_refused_and_the_node_lives(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    refused = 0

    @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.lists(st.tuples(RUNTIME_KEYS, PARAMETER_VALUES), min_size=1, max_size=2))
    def one_update(update) -> None:
        nonlocal refused
        request = SetParameters.Request(parameters=[ParameterMsg(name=key, value=_value(*value))
                                                    for key, value in update])
        results = ctl.call(SetParameters, "/sim_node/set_parameters", request).results
        assert len(results) == len(update)
        for result in results:
            if not result.successful:
                assert result.reason and "\n" not in result.reason, result.reason
                refused += 1
        assert node.alive(), node.log()

    one_update()
    reply = ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=2))
    assert node.alive() and reply.message, node.log()  # answered: stepped, or a solver failure kept the last state
    assert refused > 0
    rejections = _wait_diagnostics(ctl, lambda level, msg, v: int(v["parameter_rejections"]) > 0, 5,
                                   "diagnostics counting parameter rejections")
    assert int(rejections["parameter_rejections"]) >= 1
    assert "Traceback" not in node.log()
    assert node.signal(signal.SIGTERM) == 0


def test_absurd_step_is_refused_and_the_node_answers_on(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    for periods in (4294967295, 1_000_000_000):
        started = time.monotonic()
        reply = ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=periods))
        assert not reply.success and "at most 60 s (6000 periods" in reply.message, reply.message
        assert time.monotonic() - started < 5
    assert ctl.call(Trigger, "/sim_node/reset", Trigger.Request()).success
    assert ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=3)).success
    assert node.signal(signal.SIGTERM) == 0


def test_sigterm_ends_a_long_step_within_a_second_and_diagnostics_flow_meanwhile(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    client = ctl.node.create_client(drill_srvs.Step, "/sim_node/step")
    ctl.spin_until(client.service_is_ready, 20, "~/step")
    seen = len(ctl.received["diagnostics"])
    client.call_async(drill_srvs.Step.Request(periods=6000))  # 60 s simulated: many wall seconds
    ctl.spin_until(lambda: len(ctl.received["diagnostics"]) >= seen + 2, 15, "diagnostics during the long step")
    sent = time.time()
    node.proc.send_signal(signal.SIGTERM)
    assert node.proc.wait(10) == 0, node.log()
    answered = re.search(r"\[INFO\] \[(\d+\.\d+)\] \[sim_node\]: stopping on signal 15", node.log())
    assert answered and float(answered.group(1)) - sent < 1.0, node.log()  # the step was cut short in time
    with AnyReader([node.bag]) as reader:  # closed with its index
        assert reader.message_count > 0


def test_a_controller_sending_only_nan_trips_the_watchdog(start_node, controller_for) -> None:
    params = {**LOCKSTEP, "watchdog.timeout": "0.2", "watchdog.action": "ramp_down", "watchdog.ramp_rate": "10.0"}
    node, ctl = _connect(start_node, controller_for, params=params)
    for _ in range(30):  # 0.3 s of NaN answers, each advancing the rig one period
        count = len(ctl.received[STATE])
        ctl.send("top_drive/speed_cmd", math.nan)
        ctl.spin_until(lambda count=count: len(ctl.received[STATE]) > count, 10, "the state after a NaN")
    assert "watchdog: no command for 0.2 s" in node.log()
    _wait_diagnostics(ctl, lambda level, msg, v: v["watchdog"].startswith("TRIPPED") and v["commands_refused"] == "30",
                      5, "diagnostics showing the watchdog tripped after 30 refusals")


def test_a_refusal_warns_for_a_while_not_for_the_rest_of_the_run(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    ctl.send("top_drive/speed_cmd", math.nan)
    _wait_diagnostics(ctl, lambda level, msg, v: level == 1 and "refused" in msg, 5, "WARN for the refusal")
    values = _wait_diagnostics(ctl, lambda level, msg, v: level == 0, 20, "OK again once the refusal is old")
    assert values["commands_refused"] == "1"  # the total stays


# At 1 kHz, the fastest controller the command queue is sized for, nothing may go uncounted. (At
# 5 kHz ~2 % of the commands were lost without a sequence gap or a message_lost event, 4849
# received + 46 counted of 5001: a known limit, in the README's limits, not a test that may pass.)
def test_a_command_burst_is_taken_or_counted_never_silently_dropped(start_node, controller_for) -> None:
    rate_hz = 1000.0
    node, ctl = _connect(start_node, controller_for, params={"mode": "fast"})
    sent = 3000
    publisher = ctl.pubs["top_drive/speed_cmd"]
    started = time.perf_counter()
    period = 1.0 / rate_hz  # paced (unpaced, Python publishes at ~15 kHz)
    for k in range(sent):
        publisher.publish(Float64(data=1.0 + (k % 10) * 0.1))
        due = started + (k + 1) * period
        while time.perf_counter() < due:
            pass
    rate = sent / (time.perf_counter() - started)
    time.sleep(1.0)
    publisher.publish(Float64(data=2.0))  # the last one: a gap before it shows too
    def accounted(level, msg, v) -> bool:  # noqa: ANN001
        return int(v["commands_received"]) + int(v["commands_lost"]) + int(v["commands_lost_dds"]) >= sent + 1

    try:
        values = _wait_diagnostics(ctl, accounted, 30, f"every one of {sent + 1} commands received or counted lost")
    except AssertionError:
        raise AssertionError(f"diagnostics: {_diagnostics(ctl)}; published at {rate:.0f} Hz") from None
    assert int(values["commands_received"]) + int(values["commands_lost"]) == sent + 1, (values, rate)
    received, lost = int(values["commands_received"]), int(values["commands_lost"])
    assert received >= min(sent, 1000), (received, lost, rate)  # the node keeps up with a 1 kHz controller
    if lost:
        assert "commands lost on /top_drive/speed_cmd" in node.log()
    assert node.signal(signal.SIGTERM) == 0


def test_full_disk_stops_the_recording_and_the_rig_runs_on(tmp_path, domain) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (1_500_000, 1_500_000))

    bag = tmp_path / "bag"
    log = open(tmp_path / "node.log", "wb")  # noqa: SIM115
    sets = ", ".join(f"'{item}'" for item in SHORT)
    proc = subprocess.Popen([str(SIM_NODE), "--ros-args", "-p", "mode:=fast", "-p", f"record:={bag}",
                             "-p", f"set:=[{sets}]"], stdout=log, stderr=subprocess.STDOUT, env=ros_env(domain),
                            preexec_fn=limit)
    ctl = Controller(domain, lambda: (tmp_path / "node.log").read_text(errors="replace")[-4000:])
    try:
        ctl.subscribe("diagnostics", DiagnosticArray)
        ctl.subscribe("bit/rpm", Float64)
        ctl.wait_connected()
        values = _wait_diagnostics(ctl, lambda level, msg, v: level == 2 and v["recording_error"], 120,
                                   "diagnostics at ERROR for the recording")
        assert "File too large" in values["recording_error"] and "readable up to t =" in values["recording_error"]
        count = len(ctl.received["bit/rpm"])
        ctl.spin_until(lambda: len(ctl.received["bit/rpm"]) > count + 50, 20, "the rig publishing on")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(15) == 0
    finally:
        ctl.close()
        if proc.poll() is None:
            proc.kill()
        log.close()
    text = (tmp_path / "node.log").read_text(errors="replace")
    assert text.count("recording stopped:") == 1 and "Traceback" not in text, text[-3000:]
    with AnyReader([bag]) as reader:  # in place, no recover
        assert 0 < reader.message_count == sum(1 for _ in reader.messages())


def test_replay_of_a_recording_reaches_a_transient_local_controller(start_node, controller_for, domain) -> None:
    node, ctl = _connect(start_node, controller_for)
    for _ in range(3):
        ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=10))
    ctl.spin_until(lambda: len(ctl.received[STATE]) >= 31, 10, "31 states")
    ctl.close()
    assert node.signal(signal.SIGTERM) == 0
    with AnyReader([node.bag]) as reader:
        state = next(c for c in reader.connections if c.topic == "/drill/state")
        assert state.ext.offered_qos_profiles[0].durability.name == "TRANSIENT_LOCAL"
        recorded = state.msgcount
    listener = Controller(domain, lambda: "")
    try:
        listener.subscribe(STATE, drill_msgs.DrillState, latched=True)  # as our controllers subscribe
        replay = subprocess.Popen([sys.executable, "-m", "drill_sim", "replay", str(node.bag), "--rate", "5",
                                   "--topics", "drill/state", "--wait-subscribers", "20", "--no-progress"],
                                  env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        listener.spin_until(lambda: len(listener.received[STATE]) >= recorded, 40, "the replayed states")
        assert replay.wait(30) == 0
    finally:
        listener.close()


def test_pub_waits_for_the_node_and_fails_loudly_without_one(start_node, controller_for, domain) -> None:
    lonely = subprocess.run([sys.executable, "-m", "drill_sim", "pub", "top_drive/speed_cmd", "5", "--wait", "1"],
                            capture_output=True, text=True, timeout=60, env=ros_env(domain))
    assert lonely.returncode == 2 and len(lonely.stderr.splitlines()) == 1, lonely.stderr
    assert "no subscriber matched within 1 s; nothing sent" in lonely.stderr
    node, ctl = _connect(start_node, controller_for)
    sent = subprocess.run([sys.executable, "-m", "drill_sim", "pub", "top_drive/speed_cmd", "5"],
                          capture_output=True, text=True, timeout=60, env=ros_env(domain))
    assert sent.returncode == 0, sent.stderr
    assert "to 1 subscriber(s)" in sent.stdout
    reply = ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=1))
    assert reply.state.top_drive_speed_cmd == 5.0


def test_a_reset_whose_statics_fail_is_refused_and_the_rig_runs_on(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    request = SetParameters.Request(parameters=[ParameterMsg(name="mud.flow_rate", value=_value("double", 0.2))])
    result = ctl.call(SetParameters, "/sim_node/set_parameters", request).results[0]
    reply = ctl.call(Trigger, "/sim_node/reset", Trigger.Request())
    if result.successful and not reply.success:  # this rig's statics do not converge at 0.2 m³/s
        assert "reset refused, the rig runs on" in reply.message
    assert node.alive(), node.log()
    assert ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=2)).message
    assert node.signal(signal.SIGTERM) == 0
