"""Headless runs: the sink sees every input and sample, schedules, determinism, clean stops."""

from __future__ import annotations

import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest
from rigs import ROOT, SHORT

from drill_sim.config import Config, dump, load
from drill_sim.errors import SolverError
from drill_sim.io import BagRecorder, BagSink, read_bag, read_config
from drill_sim.io import topics as t
from drill_sim.outputs import FIELD_DTYPES, Outputs
from drill_sim.stepping.run import run_headless
from drill_sim.stepping.schedule import HOOK_LOAD, SPEED, TORQUE, Schedule
from drill_sim.stepping.simulator import Simulator


@pytest.fixture(scope="module")
def config() -> Config:
    return load(ROOT / "config/default.yaml", SHORT)


class ListSink:
    """A sink that keeps every call, to see exactly what run_headless reports."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, object]] = []

    def start(self, config: Config, time: float) -> None:
        self.calls.append(("start", (config, time)))

    def command(self, channel: str, time: float, value: float) -> None:
        self.calls.append(("command", (channel, time, value)))

    def write(self, outputs: Outputs) -> None:
        self.calls.append(("write", outputs))

    def close(self) -> None:
        self.calls.append(("close", None))

    def of(self, kind: str) -> list[object]:
        return [arg for name, arg in self.calls if name == kind]


def test_the_sink_gets_the_config_each_command_change_and_every_sample(config: Config) -> None:
    sink = ListSink()
    schedule = Schedule.from_entries([{"time": 0.0, "top_drive_speed": 3.0},
                                      {"time": 0.25, "top_drive_speed": 3.0},  # no change: not reported
                                      {"time": 0.5, "top_drive_torque": 12000.0, "hook_load": 940e3}])
    result = run_headless(Simulator(config), 1.0, schedule, sink, progress=False)
    assert sink.calls[0] == ("start", (config, 0.0)) and sink.calls[-1] == ("close", None)
    commands = sink.of("command")
    assert set(commands[:2]) == {(SPEED, 0.0, 3.0), (HOOK_LOAD, 0.0, config.top_drive.initial_hook_load)}  # at start
    assert commands[2:] == [(TORQUE, pytest.approx(0.5), 12000.0), (HOOK_LOAD, pytest.approx(0.5), 940e3)]
    written = sink.of("write")
    assert len(written) == len(result.samples) == 101
    np.testing.assert_array_equal([o.wob for o in written], result.samples.wob)  # type: ignore[attr-defined]
    assert set(result.samples) == set(FIELD_DTYPES)
    assert all(result.samples[name].dtype == dtype for name, dtype in FIELD_DTYPES.items())


def test_the_sink_is_closed_when_the_run_fails(config: Config, monkeypatch: pytest.MonkeyPatch) -> None:
    sim, sink = Simulator(config), ListSink()
    monkeypatch.setattr(sim, "advance", lambda duration, stop=None: (_ for _ in ()).throw(SolverError(sim.time, 30, 0.5)))
    with pytest.raises(SolverError, match=r"t = 0\.000000 s after 30 iterations"):
        run_headless(sim, 1.0, sink=sink, progress=False)
    assert sink.calls[-1] == ("close", None) and len(sink.of("write")) == 1  # the sample at t = 0


def test_run_records_every_topic_and_matches_the_in_memory_samples(config: Config, tmp_path: Path) -> None:
    sim = Simulator(config)
    schedule = Schedule.from_entries([
        {"time": 0.0, "top_drive_speed": 3.0},
        {"time": 0.5, "top_drive_speed": 5.0},
        {"time": 0.8, "top_drive_torque": 15000.0},
    ])
    sink = BagSink(BagRecorder(tmp_path / "run.mcap"))
    result = run_headless(sim, 1.0, schedule, sink, progress=False)
    assert result.simulated_time == pytest.approx(1.0)
    assert len(result.samples) == 101 and result.output_rate == pytest.approx(100.0)
    assert not result.interrupted and sink.directory == tmp_path / "run"
    bag = read_bag(tmp_path / "run.mcap")
    for topic in t.OUTPUT_TOPICS:
        assert len(bag[topic.name]) == 101, topic.name
    state = bag["drill/state"]
    for name in result.samples:
        if name != "time":
            np.testing.assert_array_equal(state[name], result.samples[name], err_msg=name)
    np.testing.assert_allclose(state.time, result.samples.time, atol=1e-9)
    assert read_config(tmp_path / "run.mcap") == dump(config)
    speed_cmd = bag["top_drive/speed_cmd"]
    np.testing.assert_allclose(speed_cmd.time, [0.0, 0.5])
    np.testing.assert_array_equal(speed_cmd.value, [3.0, 5.0])
    np.testing.assert_array_equal(bag["top_drive/torque_cmd"].value, [15000.0])
    np.testing.assert_allclose(bag["top_drive/torque_cmd"].time, [0.8])
    np.testing.assert_array_equal(bag["hook_load_cmd"].value, [config.top_drive.initial_hook_load])
    cmd = result.samples.top_drive_speed_cmd
    assert cmd[0] == 3.0 and cmd[60] == 5.0
    motor = result.samples.motor_torque
    assert np.all(motor[81:] == 15000.0)  # torque mode from 0.8 s


def test_ramp_is_applied_every_step(config: Config) -> None:
    sim = Simulator(config)
    schedule = Schedule.from_entries([{"time": 0.0, "top_drive_speed": 3.0},
                                      {"time": 0.2, "top_drive_speed": 4.0, "ramp": True}])
    result = run_headless(sim, 0.3, schedule, progress=False)
    cmd = result.samples.top_drive_speed_cmd
    # the command applied before the step that ends at t: schedule(t - dt)
    np.testing.assert_allclose(cmd[1:21], 3.0 + (result.samples.time[1:21] - sim.dt) / 0.2, rtol=1e-12)
    assert np.all(cmd[21:] == 4.0)


def test_identical_inputs_give_bit_identical_runs(config: Config) -> None:
    schedule = Schedule.from_entries([{"time": 0.0, "top_drive_speed": 4.0, "hook_load": 940e3},
                                      {"time": 0.4, "top_drive_speed": 2.0, "ramp": True}])
    runs = [run_headless(Simulator(config), 0.8, schedule, progress=False) for _ in range(2)]
    sim = Simulator(config)
    run_headless(sim, 0.3, progress=False)
    sim.reset()
    runs.append(run_headless(sim, 0.8, schedule, progress=False))
    for other in runs[1:]:
        for name in runs[0].samples:
            np.testing.assert_array_equal(other.samples[name], runs[0].samples[name], err_msg=name)


def test_sigint_stops_cleanly_and_restores_handlers(config: Config, tmp_path: Path) -> None:
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    sim = Simulator(config)
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        result = run_headless(sim, 600.0, sink=BagSink(BagRecorder(tmp_path / "cut.mcap")), progress=False)
    finally:
        timer.cancel()
    assert result.interrupted and result.stop_signal == signal.SIGINT
    assert 0 < result.simulated_time < 600.0
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before
    assert (tmp_path / "cut" / "metadata.yaml").is_file()
    assert len(read_bag(tmp_path / "cut.mcap")["drill/state"]) == len(result.samples)


def test_solver_error_closes_the_recording(config: Config, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sim = Simulator(config)
    advance = sim.advance

    def failing_advance(duration: float, stop: object = None) -> bool:
        if sim.time >= 0.25 - 1e-9:
            raise SolverError(sim.time + sim.dt, 30, 0.5)
        return advance(duration)

    monkeypatch.setattr(sim, "advance", failing_advance)
    with pytest.raises(SolverError, match="t = 0.252000 s"):
        run_headless(sim, 1.0, sink=BagSink(BagRecorder(tmp_path / "fail.mcap")), progress=False)
    state = read_bag(tmp_path / "fail.mcap")["drill/state"]
    assert len(state) == 26 and state.time[-1] == pytest.approx(0.25)


def test_progress_bar_runs(config: Config, capsys: pytest.CaptureFixture[str]) -> None:
    run_headless(Simulator(config), 0.2, progress=True)
    captured = capsys.readouterr()
    assert "simulated" in captured.err and "0.2/0.2 s" in captured.err
    assert captured.out == ""  # the bar goes to stderr, stdout stays for the summary


@pytest.mark.parametrize("duration", [-1.0, float("nan"), float("inf")])
def test_a_duration_that_is_no_time_is_refused(config: Config, duration: float) -> None:
    with pytest.raises(ValueError, match="duration must be a finite number of seconds >= 0"):
        run_headless(Simulator(config), duration, progress=False)


def test_stock_configs_load_and_the_lab_rig_steps_stably() -> None:
    default = load(ROOT / "config/default.yaml")
    assert default.string_length == 3000.0
    assert [s.distance_from_bit for s in default.sections[2].stabilisers] == [10.0, 40.0]
    lab = load(ROOT / "config/lab_scale.yaml")
    sim = Simulator(lab)
    assert sim.model.vertical_weight - lab.top_drive.initial_hook_load == pytest.approx(14.7, abs=0.05)
    result = run_headless(sim, 1.0, progress=False)
    assert np.all(np.isfinite(result.samples.bit_speed))
    assert result.samples.top_drive_speed[-1] == pytest.approx(lab.top_drive.initial_speed_cmd, rel=0.2)
