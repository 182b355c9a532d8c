"""sim_node as a separate process, driven from the test process as a user's controller would.

Lockstep mode throughout (except the kill test's recording check), so every result is exact
and no test depends on this machine's speed. The rig is the default one shortened to a 500 m
string (``sections.0.length=200``) with the top drive at rest, so each node starts in a
few seconds.
"""

from __future__ import annotations

import math
import signal
import time

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger

import drill_sim_msgs.msg as drill_msgs  # built by scripts/install_msgs.sh, part of the test setup
import drill_sim_msgs.srv as drill_srvs

from rosharness import Controller, NodeProcess

from drill_sim.io.recover import recover
from drill_sim.outputs import SCALAR_FIELDS

pytestmark = pytest.mark.ros

LOCKSTEP = {"mode": "lockstep"}
STATE = "drill/state"


def _connect(start_node, controller_for, params=LOCKSTEP, **kwargs) -> tuple[NodeProcess, Controller]:
    node = start_node(params, **kwargs)
    ctl = controller_for(node)
    ctl.subscribe(STATE, drill_msgs.DrillState, latched=True)
    ctl.subscribe("bit/rpm", Float64)
    ctl.subscribe("drill_sim/config", String, latched=True)
    ctl.wait_connected()
    ctl.spin_until(lambda: len(ctl.received[STATE]) >= 1, 10, "the initial state (t = 0)")
    return node, ctl


def _step(ctl: Controller, periods: int):
    reply = ctl.call(drill_srvs.Step, "/sim_node/step", drill_srvs.Step.Request(periods=periods))
    assert reply.success, reply.message
    return reply


def _answer(ctl: Controller, topic: str, value: float) -> None:
    """Send one command and wait for the state it advances the lockstep rig to."""
    count = len(ctl.received[STATE])
    ctl.send(topic, value)
    ctl.spin_until(lambda: len(ctl.received[STATE]) > count, 10, f"the state after {topic} = {value}")


def _fields(state) -> tuple:
    return (state.header.stamp.sec, state.header.stamp.nanosec, *(getattr(state, f) for f in SCALAR_FIELDS))


def test_speed_command_turns_the_bit(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    at_rest = _step(ctl, 10).state
    assert abs(at_rest.bit_rpm) < 1.0
    _answer(ctl, "top_drive/speed_cmd", 10.0)
    reply = _step(ctl, 150)  # 1.5 s
    assert reply.state.top_drive_speed_cmd == 10.0
    assert reply.state.bit_rpm > 50.0, reply.state
    ctl.spin_until(lambda: ctl.received["bit/rpm"] and ctl.received["bit/rpm"][-1].data > 50.0, 5,
                   "bit/rpm to show the bit turning")
    assert math.isclose(reply.time, 0.01 * 161, rel_tol=0, abs_tol=1e-9)


def test_lower_hook_load_raises_wob(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    before = ctl.received[STATE][0]
    _answer(ctl, "hook_load_cmd", before.hook_load - 100e3)
    after = _step(ctl, 400).state  # 4 s: the 50 kN/s rate limit, then the string settles
    assert after.hook_load == pytest.approx(before.hook_load - 100e3)
    assert after.wob > before.wob + 10e3, (before.wob, after.wob)


def test_wob_cmd_holds_the_wob_through_the_hook_load(start_node, controller_for) -> None:
    """The autodriller (issue 9): a WOB set-point on /wob_cmd moves the hook load until the WOB is it."""
    node, ctl = _connect(start_node, controller_for)
    before = ctl.received[STATE][0]
    target = before.wob - 15e3
    _answer(ctl, "top_drive/speed_cmd", 6.0)  # turning: at rest the wall's static friction holds the string
    _answer(ctl, "wob_cmd", target)
    _step(ctl, 1500)  # 15 s: K_ad = 0.5 1/s, under stick-slip
    ctl.spin_until(lambda: len(ctl.received[STATE]) > 1500, 10, "the states of the 15 s")
    late = [state.wob for state in ctl.received[STATE][-500:]]  # the last 5 s, every sample
    assert sum(late) / len(late) == pytest.approx(target, rel=0.05), (before.wob, sum(late) / len(late))
    assert ctl.received[STATE][-1].hook_load > before.hook_load + 5e3  # the hoist took the load up
    _answer(ctl, "wob_cmd", -1.0)  # the log line may reach the file after the state reached us
    ctl.spin_until(lambda: "refused command on /wob_cmd: value -1.0" in node.log(), 10, "the refusal in the log")


def _lockstep_run(start_node, controller_for, name: str) -> list[tuple]:
    node, ctl = _connect(start_node, controller_for, name=name)
    for k in range(60):  # each state answered by one command
        _answer(ctl, "top_drive/speed_cmd", 0.2 * k)
    _answer(ctl, "hook_load_cmd", 900e3)
    _step(ctl, 20)
    ctl.spin_until(lambda: len(ctl.received[STATE]) == 82, 10, "82 states")
    states = [_fields(s) for s in ctl.received[STATE]]
    ctl.close()
    assert node.signal(signal.SIGTERM) == 0  # one rig per domain at a time
    return states


def test_two_lockstep_runs_are_identical(start_node, controller_for) -> None:
    first = _lockstep_run(start_node, controller_for, "first")
    second = _lockstep_run(start_node, controller_for, "second")
    assert len(first) == len(second) == 82
    assert first == second
    assert first[-1][2 + SCALAR_FIELDS.index("top_drive_speed")] > 0.5  # the drive turned: not two identical rests


def test_bad_commands_are_refused_and_the_node_keeps_publishing(start_node, controller_for) -> None:
    from diagnostic_msgs.msg import DiagnosticArray

    node, ctl = _connect(start_node, controller_for)
    ctl.subscribe("diagnostics", DiagnosticArray)
    _answer(ctl, "top_drive/speed_cmd", 5.0)
    for bad in (math.nan, -1.0, 1e9, math.inf):
        _answer(ctl, "top_drive/speed_cmd", bad)  # still advances: the node answers every command
        assert ctl.received[STATE][-1].top_drive_speed_cmd == 5.0
    _answer(ctl, "hook_load_cmd", -5.0)
    _answer(ctl, "top_drive/torque_cmd", 1e9)
    assert _step(ctl, 5).state.top_drive_speed_cmd == 5.0
    assert node.alive()

    def refused() -> str | None:
        for array in ctl.received["diagnostics"]:
            values = {kv.key: kv.value for kv in array.status[0].values}
            if values.get("commands_refused") == "6":
                return values["last_refusal"]
        return None

    ctl.spin_until(lambda: refused() is not None, 5, "diagnostics reporting 6 refused commands")
    assert "torque_cmd" in refused()
    log = node.log()
    assert "refused command on /top_drive/speed_cmd: value nan" in log
    assert "refused command on /hook_load_cmd: value -5.0" in log


def _counts(bag) -> dict[str, int]:
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert sum(1 for _ in reader.messages()) == sum(counts.values())  # every message reads
    return counts


def test_sigterm_closes_the_bag_with_every_message(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    for value in (2.0, 4.0, 6.0):
        _answer(ctl, "top_drive/speed_cmd", value)
    _answer(ctl, "hook_load_cmd", 940e3)
    _step(ctl, 30)
    ctl.send("top_drive/speed_cmd", math.nan)  # refused, still recorded as received
    ctl.spin_until(lambda: len(ctl.received[STATE]) == 36, 10, "36 states")
    published = len(ctl.received[STATE])  # t = 0, 5 answers, 30 steps
    assert node.signal(signal.SIGTERM) == 0, node.log()
    counts = _counts(node.bag)
    for name in ("drill/state", "bit/rpm", "bit/wob", "bit/tob", "top_drive/speed", "top_drive/torque",
                 "hook_load", "bit/wrench", "lateral/state"):
        assert counts["/" + name] == published, (name, counts)
    assert counts["/top_drive/speed_cmd"] == 4
    assert counts["/hook_load_cmd"] == 1
    assert counts["/drill_sim/config"] == 1
    assert (node.bag / "metadata.yaml").is_file()


def test_every_output_topic_reaches_an_rclpy_subscriber_as_its_own_type(start_node, controller_for) -> None:
    """The node publishes the bag encoder's CDR raw: a subscriber of each stock or drill_sim type reads it."""
    from geometry_msgs.msg import WrenchStamped

    node = start_node(LOCKSTEP)
    ctl = controller_for(node)
    ctl.subscribe(STATE, drill_msgs.DrillState, latched=True)
    subscribed = {"bit/wrench": WrenchStamped, "lateral/state": drill_msgs.LateralState, "bit/rpm": Float64,
                  "bit/wob": Float64, "bit/tob": Float64, "top_drive/speed": Float64, "top_drive/torque": Float64,
                  "hook_load": Float64}
    for name, msgtype in subscribed.items():
        ctl.subscribe(name, msgtype)
    ctl.wait_connected()
    ctl.spin_until(lambda: len(ctl.received[STATE]) >= 1, 10, "the initial state (t = 0)")
    _answer(ctl, "top_drive/speed_cmd", 6.0)
    _step(ctl, 20)
    ctl.spin_until(lambda: all(len(ctl.received[n]) >= 21 for n in subscribed), 10, "21 samples on every topic")
    wrench, lateral = ctl.received["bit/wrench"][-1], ctl.received["lateral/state"][-1]
    # the latched state topic may already hold a later sample: compare with the state of the wrench's stamp
    state = next(s for s in reversed(ctl.received[STATE]) if s.header.stamp == wrench.header.stamp)
    assert wrench.header.frame_id == "bit" and state.header.frame_id == ""
    assert (wrench.wrench.force.z, wrench.wrench.torque.z) == (state.wob, state.tob)
    assert (wrench.wrench.force.x, wrench.wrench.torque.y) == (0.0, 0.0)
    assert ctl.received["bit/rpm"][-1].data == state.bit_rpm and ctl.received["hook_load"][-1].data == state.hook_load
    assert ctl.received["top_drive/speed"][-1].data == state.top_drive_speed
    assert len(lateral.stations) >= 1 and lateral.header.stamp == state.header.stamp
    assert all(math.isfinite(s.radial) and s.radial == pytest.approx(math.hypot(s.y, s.z)) for s in lateral.stations)
    assert [s.axial_position for s in lateral.stations] == sorted(s.axial_position for s in lateral.stations)
    assert node.signal(signal.SIGTERM) == 0


def test_kill_9_leaves_a_bag_that_recover_repairs(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    _answer(ctl, "top_drive/speed_cmd", 6.0)
    _step(ctl, 200)
    ctl.spin_until(lambda: len(ctl.received[STATE]) == 202, 10, "202 states")
    time.sleep(2.5)  # the node flushes once a second even when idle
    assert node.signal(signal.SIGKILL) == -signal.SIGKILL
    assert not (node.bag / "metadata.yaml").exists()
    result = recover(node.bag)
    assert result.truncated
    counts = _counts(node.bag)
    assert counts["/drill/state"] == 202
    assert counts["/top_drive/speed_cmd"] == 1


def _set(ctl: Controller, name: str, value: float):
    request = SetParameters.Request(parameters=[ParameterMsg(
        name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
    return ctl.call(SetParameters, "/sim_node/set_parameters", request).results[0]


def _get(ctl: Controller, name: str) -> float:
    return ctl.call(GetParameters, "/sim_node/get_parameters", GetParameters.Request(names=[name])).values[0].double_value


def test_bad_parameter_update_is_rejected_with_its_reason(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    ctl.spin_until(lambda: len(ctl.received["drill_sim/config"]) == 1, 5, "the latched config")
    bad = _set(ctl, "contact.kinetic_friction", -1.0)
    assert not bad.successful
    assert "contact.kinetic_friction" in bad.reason and "greater than or equal to 0" in bad.reason
    worse = _set(ctl, "contact.static_friction", 0.1)  # below kinetic friction
    assert not worse.successful and "kinetic_friction" in worse.reason
    assert _get(ctl, "contact.kinetic_friction") == 0.25
    assert _get(ctl, "contact.static_friction") == 0.35
    frozen = _set(ctl, "mesh.max_element_length", 5.0)  # not a run-time key: not even declared
    assert not frozen.successful
    good = _set(ctl, "bit.rgd.intrinsic_specific_energy", 160e6)
    assert good.successful, good.reason
    ctl.spin_until(lambda: len(ctl.received["drill_sim/config"]) == 2, 5, "the config rebroadcast")
    assert "intrinsic_specific_energy: 160000000.0" in ctl.received["drill_sim/config"][-1].data
    _step(ctl, 1)
    assert node.signal(signal.SIGTERM) == 0
    assert _counts(node.bag)["/drill_sim/config"] == 2


def test_reset_restarts_the_rig_on_a_monotonic_clock(start_node, controller_for) -> None:
    node, ctl = _connect(start_node, controller_for)
    _answer(ctl, "top_drive/speed_cmd", 8.0)
    before = _step(ctl, 50)
    reply = ctl.call(Trigger, "/sim_node/reset", Trigger.Request())
    assert reply.success, reply.message
    after = _step(ctl, 1)
    assert after.time > before.time
    assert after.state.top_drive_speed_cmd == 0.0  # initial commands again


def test_watchdog_ramps_the_drive_down_when_commands_stop(start_node, controller_for) -> None:
    params = {**LOCKSTEP, "watchdog.timeout": "0.2", "watchdog.action": "ramp_down", "watchdog.ramp_rate": "10.0"}
    node, ctl = _connect(start_node, controller_for, params=params)
    _answer(ctl, "top_drive/speed_cmd", 5.0)
    assert _step(ctl, 20).state.top_drive_speed_cmd == 5.0  # 0.2 s: not yet
    assert _step(ctl, 30).state.top_drive_speed_cmd == pytest.approx(5.0 - 10.0 * 0.3, abs=0.11)
    assert _step(ctl, 50).state.top_drive_speed_cmd == 0.0
    assert "watchdog: no command for 0.2 s" in node.log()
    _answer(ctl, "top_drive/speed_cmd", 4.0)  # a command re-arms it
    assert _step(ctl, 5).state.top_drive_speed_cmd == 4.0


def test_fast_mode_publishes_clock_and_takes_commands(start_node, controller_for) -> None:
    from rosgraph_msgs.msg import Clock

    node = start_node({"mode": "fast"})
    ctl = controller_for(node)
    ctl.subscribe("/clock", Clock)
    ctl.subscribe("bit/rpm", Float64)
    ctl.wait_connected()
    ctl.spin_until(lambda: len(ctl.received["/clock"]) > 50, 10, "/clock")
    ctl.send("top_drive/speed_cmd", 10.0)
    ctl.spin_until(lambda: ctl.received["bit/rpm"] and ctl.received["bit/rpm"][-1].data > 50.0, 20,
                   "bit/rpm to follow the speed command")
    stamps = [c.clock.sec + 1e-9 * c.clock.nanosec for c in ctl.received["/clock"]]
    assert all(b > a for a, b in zip(stamps, stamps[1:]))
    # services get executor turns between the periods of a node stepping flat out
    reply = ctl.call(Trigger, "/sim_node/reset", Trigger.Request(), timeout=5.0)
    assert reply.success, reply.message
    assert node.signal(signal.SIGTERM) == 0
