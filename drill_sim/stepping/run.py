"""Run a simulator headless: apply a schedule, record, show progress, stop cleanly on a signal.

:func:`run_headless` is the loop behind ``drill-sim run`` and the tests. Per time step it
applies the schedule's setpoints (calling the simulator only when a value changes, so a held
setpoint costs nothing and the recording shows each change once), steps, and every
``1 / (output.rate · Δt)`` steps takes an :class:`Outputs` sample, which is recorded and kept in
memory as numpy arrays (:class:`Samples`) so callers can compute metrics without reading the
bag back.

Stopping: SIGINT/SIGTERM only set a flag (a handler that raised inside a recorder write could
leave a half-written record); the loop checks it after every step, closes the recording and
returns the partial :class:`RunSummary` with ``interrupted=True``. A second signal raises
``KeyboardInterrupt`` at once, for a loop that is stuck. The handlers are installed for the
duration of the run only (and only in the main thread, where Python allows it) and the
previous ones are restored. Any exception, :class:`~drill_sim.errors.SolverError` included,
also closes the recording, so what was recorded stays a valid bag, and is re-raised.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

import numpy as np

from drill_sim.analysis import metrics
from drill_sim.config import DriveMode, dump
from drill_sim.io import topics
from drill_sim.io.recorder import BagRecorder

from drill_sim.outputs import Outputs
from drill_sim.stepping.schedule import HOOK_LOAD, SPEED, TORQUE, Schedule
from drill_sim.stepping.simulator import Simulator

if TYPE_CHECKING:  # the live server's SDK is only imported by those who serve
    from drill_sim.io.live import HeadlessLive

RAD_S_TO_RPM = 60.0 / (2.0 * math.pi)

#: Scalar :class:`Outputs` fields kept in :class:`Samples` (float64 arrays).
FLOAT_FIELDS = (
    "bit_speed", "bit_rpm", "wob", "tob", "surface_torque", "top_drive_speed", "top_drive_speed_cmd",
    "motor_torque", "hook_load", "depth_of_cut", "rop", "bit_depth",
)  # fmt: skip

_COMMAND_TOPICS = {
    SPEED: topics.TOP_DRIVE_SPEED_CMD,
    TORQUE: topics.TOP_DRIVE_TORQUE_CMD,
    HOOK_LOAD: topics.HOOK_LOAD_CMD,
}


@dataclass(frozen=True)
class Samples:
    """The recorded samples as arrays (same samples as the bag's ``drill/state``)."""

    time: np.ndarray
    bit_speed: np.ndarray
    bit_rpm: np.ndarray
    wob: np.ndarray
    tob: np.ndarray
    surface_torque: np.ndarray
    top_drive_speed: np.ndarray
    top_drive_speed_cmd: np.ndarray
    motor_torque: np.ndarray
    hook_load: np.ndarray
    depth_of_cut: np.ndarray
    rop: np.ndarray
    bit_depth: np.ndarray
    regime: np.ndarray  # uint8 BitRegime
    stuck: np.ndarray  # bool

    def __len__(self) -> int:
        return int(self.time.size)


class _SampleBuffer:
    """Preallocated arrays filled one :class:`Outputs` at a time."""

    def __init__(self, capacity: int) -> None:
        self.count = 0
        self.time = np.zeros(capacity)
        self.floats = {name: np.zeros(capacity) for name in FLOAT_FIELDS}
        self.regime = np.zeros(capacity, dtype=np.uint8)
        self.stuck = np.zeros(capacity, dtype=bool)

    def add(self, out: Outputs) -> None:
        i = self.count
        if i == self.time.size:  # cannot happen with the exact capacity; grow rather than fail
            self._grow()
        self.time[i] = out.time
        for name, array in self.floats.items():
            array[i] = getattr(out, name)
        self.regime[i] = int(out.regime)
        self.stuck[i] = out.stuck
        self.count += 1

    def _grow(self) -> None:
        n = max(1, 2 * self.time.size)
        self.time = np.resize(self.time, n)
        self.floats = {k: np.resize(v, n) for k, v in self.floats.items()}
        self.regime = np.resize(self.regime, n)
        self.stuck = np.resize(self.stuck, n)

    def freeze(self) -> Samples:
        n = self.count
        return Samples(
            time=self.time[:n].copy(),
            regime=self.regime[:n].copy(),
            stuck=self.stuck[:n].copy(),
            **{k: v[:n].copy() for k, v in self.floats.items()},
        )


@dataclass(frozen=True)
class RunSummary:
    """What a run did. Speeds in rad/s; the ``*_rpm`` properties give rev/min."""

    simulated_time: float  # [s] simulated by this run (less than asked if interrupted)
    wall_time: float  # [s]
    real_time_factor: float  # simulated / wall time (> 1: faster than real time)
    bit_speed_min: float
    bit_speed_mean: float
    bit_speed_max: float
    stick_time: float  # [s] with |bit speed| < output.stick_speed (between samples: linear)
    stick_fraction: float  # stick time / sampled time span
    n_samples: int
    output_rate: float  # [Hz] effective sample rate, 1 / (decimation · Δt)
    interrupted: bool  # stopped early by SIGINT/SIGTERM
    stop_signal: int | None  # the signal that stopped it
    output: Path | None  # the bag directory, if recorded
    samples: Samples

    @property
    def bit_rpm_min(self) -> float:
        return self.bit_speed_min * RAD_S_TO_RPM

    @property
    def bit_rpm_mean(self) -> float:
        return self.bit_speed_mean * RAD_S_TO_RPM

    @property
    def bit_rpm_max(self) -> float:
        return self.bit_speed_max * RAD_S_TO_RPM


class StopRequest:
    """SIGINT/SIGTERM handler: the first signal asks for a clean stop (at the next step, so
    nothing interrupts a bag write), the second aborts with KeyboardInterrupt."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


@contextmanager
def _stop_on_signals(stop: StopRequest) -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous: dict[int, Any] = {}
    try:
        for signum in (signal.SIGINT, signal.SIGTERM):
            previous[signum] = signal.signal(signum, stop)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def decimation(sim: Simulator) -> int:
    """Time steps per output sample: round(1 / (output.rate · Δt)), at least 1."""
    return max(1, int(round(1.0 / (sim.config.output.rate * sim.dt))))


def _current_commands(sim: Simulator) -> dict[str, float]:
    """The commands in force in the simulator, keyed like :meth:`Schedule.commands_at`."""
    commands = sim.commands()
    drive = (TORQUE, commands.torque) if commands.mode is DriveMode.TORQUE else (SPEED, commands.speed)
    return {drive[0]: drive[1], HOOK_LOAD: commands.hook_load_cmd}


def _apply(sim: Simulator, channel: str, value: float) -> None:
    if channel == SPEED:
        sim.set_speed_command(value)
    elif channel == TORQUE:
        sim.set_torque_command(value)
    else:
        sim.set_hook_load_command(value)


def run_headless(
    sim: Simulator,
    duration: float,
    schedule: Schedule | None = None,
    recorder: BagRecorder | None = None,
    progress: bool = True,
    live: HeadlessLive | None = None,
) -> RunSummary:
    """Advance ``sim`` by ``duration`` simulated seconds (whole steps) and return the summary.

    Schedule times are the simulator's clock (``sim.time``, 0 after construction or reset).
    The recorder is opened if needed and always closed on return or exception; it gets the
    resolved config at the start, the commands in force at the start (so a bag states its
    inputs even without a schedule), every change of a command, and every output sample.
    ``live`` (``drill-sim run --live``) gets the config and every sample too, and closes with
    the run; its clients' commands take effect at the next sample.
    """
    if not math.isfinite(duration) or duration < 0:
        raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration!r}")
    schedule = schedule if schedule is not None else Schedule()
    schedule.check_against(sim.config)
    every = decimation(sim)
    n_steps = int(round(duration / sim.dt))
    first_step = sim.state.steps
    buffer = _SampleBuffer(n_steps // every + 1)
    stop = StopRequest()
    bar = None
    start_wall = time.perf_counter()
    try:
        if recorder is not None:
            recorder.open()
            recorder.write_config(dump(sim.config), sim.time)
        if live is not None:
            live.write_config(dump(sim.config), sim.time)
        # commands at the start: the simulator's, overridden by the schedule's
        applied = _current_commands(sim)
        start = schedule.commands_at(sim.time)
        if TORQUE in start or SPEED in start:
            applied.pop(TORQUE, None)
            applied.pop(SPEED, None)
        applied.update(start)
        for channel, value in applied.items():
            _apply(sim, channel, value)
            if recorder is not None:
                recorder.write_command(_COMMAND_TOPICS[channel], sim.time, value)
        drive = SPEED if SPEED in applied else TORQUE
        last = {"drive": (drive, applied[drive]), HOOK_LOAD: applied[HOOK_LOAD]}

        _sample(sim, buffer, recorder, live)
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=round(n_steps * sim.dt, 6), unit="s", unit_scale=False, desc="simulated",
                       bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}{postfix}]")
        last_postfix = start_wall
        with _stop_on_signals(stop):
            k = 0
            while k < n_steps:
                if schedule:
                    for channel, value in schedule.commands_at(sim.time).items():
                        key = HOOK_LOAD if channel == HOOK_LOAD else "drive"
                        state = value if channel == HOOK_LOAD else (channel, value)
                        if last[key] != state:
                            _apply(sim, channel, value)
                            last[key] = state
                            if recorder is not None:
                                recorder.write_command(_COMMAND_TOPICS[channel], sim.time, value)
                # to the next output sample in one go, unless a command changes on the way
                block = min(every - k % every, n_steps - k)
                if block > 1 and schedule and not schedule.steady(sim.time, sim.time + (block - 0.5) * sim.dt):
                    block = 1
                if block == 1:
                    sim.step()
                else:
                    sim.advance(block * sim.dt)
                k += block
                if k % every == 0:
                    _sample(sim, buffer, recorder, live)
                    if bar is not None:
                        bar.update(min(bar.total, k * sim.dt) - bar.n)
                        now = time.perf_counter()
                        if now - last_postfix > 0.5:
                            rtf = (sim.state.steps - first_step) * sim.dt / (now - start_wall)
                            bar.set_postfix_str(f"RTF {rtf:.2f}", refresh=False)
                            last_postfix = now
                if stop.signum is not None:
                    break
    finally:
        if bar is not None:
            bar.close()
        if recorder is not None:
            recorder.close()
        if live is not None:
            live.close()
    wall = time.perf_counter() - start_wall
    return _summary(sim, buffer.freeze(), first_step, wall, every, stop.signum, recorder)


def _sample(sim: Simulator, buffer: _SampleBuffer, recorder: BagRecorder | None,
            live: HeadlessLive | None = None) -> None:
    out = sim.outputs()
    buffer.add(out)
    if recorder is not None:
        recorder.write_outputs(out)
    if live is not None:
        live.write_outputs(out)


def _summary(
    sim: Simulator, samples: Samples, first_step: int, wall: float, every: int, signum: int | None,
    recorder: BagRecorder | None,
) -> RunSummary:
    simulated = (sim.state.steps - first_step) * sim.dt
    speed = samples.bit_speed
    threshold = sim.config.output.stick_speed
    return RunSummary(
        simulated_time=simulated,
        wall_time=wall,
        real_time_factor=simulated / wall if wall > 0 else math.inf,
        bit_speed_min=float(speed.min()),
        bit_speed_mean=float(speed.mean()),
        bit_speed_max=float(speed.max()),
        stick_time=metrics.stick_time(samples.time, speed, threshold),
        stick_fraction=metrics.stick_fraction(samples.time, speed, threshold),
        n_samples=len(samples),
        output_rate=1.0 / (every * sim.dt),
        interrupted=signum is not None,
        stop_signal=signum,
        output=recorder.directory if recorder is not None else None,
        samples=samples,
    )
