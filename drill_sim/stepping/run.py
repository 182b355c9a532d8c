"""Run a simulator headless: apply a schedule, hand every sample to a sink, stop cleanly on a signal.

:func:`run_headless` is the loop behind ``drill-sim run``, ``drill-sim resim`` and the tests.
Per time step it applies the schedule's setpoints (calling the simulator only when a value
changes, so a held setpoint costs nothing and a recording shows each change once), steps, and
every ``1 / (output.rate · Δt)`` steps takes an :class:`Outputs` sample. Each sample goes to the
optional :class:`Sink` (a recording: :class:`drill_sim.io.sink.BagSink`) and is kept in memory
as numpy arrays (:class:`Samples`), so a caller computes its metrics (``drill_sim.analysis``)
without reading anything back. This module writes no file and computes no metric itself.

Stopping: SIGINT/SIGTERM only set a flag (:mod:`drill_sim.shutdown`); the loop checks it after
every simulator call, and :meth:`Simulator.advance` between its numba batches of ~50 ms, so a
signal is answered well within a second whatever the time step or mesh. It then closes the sink and returns the partial :class:`RunResult` with
``interrupted=True``. A second signal raises ``KeyboardInterrupt`` at once. Any exception,
:class:`~drill_sim.errors.SolverError` included, also closes the sink (so what was recorded
stays a valid bag) and is re-raised.
"""

from __future__ import annotations

import math
import operator
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from drill_sim.config import Config, DriveMode
from drill_sim.outputs import FIELD_DTYPES, Outputs
from drill_sim.shutdown import stop_on_signals
from drill_sim.stepping.schedule import HOIST_CHANNELS, HOOK_LOAD, SPEED, TORQUE, WOB, Schedule

if TYPE_CHECKING:
    from drill_sim.stepping.simulator import Simulator


class Sink(Protocol):
    """Where a run's record goes: the config at the start, each command change, each sample.

    ``channel`` is a schedule channel: ``top_drive_speed`` [rad/s], ``top_drive_torque``
    [N·m] or ``hook_load`` [N] (:data:`~drill_sim.stepping.schedule.CHANNELS`); times are
    simulated seconds. :meth:`close` is called once, on return or on an exception.
    """

    def start(self, config: Config, time: float) -> None:
        """The run begins at simulated ``time`` with the resolved ``config``."""

    def command(self, channel: str, time: float, value: float) -> None:
        """The command on ``channel`` is ``value`` from simulated ``time`` on."""

    def write(self, outputs: Outputs) -> None:
        """One output sample."""

    def close(self) -> None:
        """The run is over (finished, stopped or failed)."""


class Samples:
    """A run's output samples as arrays: ``samples.wob`` or ``samples["wob"]``, one value per sample.

    The columns are ``time`` and every :data:`~drill_sim.outputs.SCALAR_FIELDS` field of
    :class:`Outputs` (the same samples as a recording's ``drill/state``), with the dtypes of
    :data:`~drill_sim.outputs.FIELD_DTYPES`.
    """

    def __init__(self, columns: dict[str, np.ndarray]) -> None:
        if set(columns) != set(FIELD_DTYPES):
            raise ValueError(f"samples need the columns {sorted(FIELD_DTYPES)}, got {sorted(columns)}")
        self.columns = columns

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["columns"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return int(self.columns["time"].size)


class _SampleBuffer:
    """Preallocated columns, filled :data:`_BLOCK` samples at a time.

    Each sample is kept as the tuple of its scalars (one C-level getter call) and a block of
    them is written into the columns in one numpy operation: per sample, a cell assignment
    for every field, interleaved with the simulator's kernels, cost about 25 µs.
    """

    def __init__(self, capacity: int) -> None:
        self.count = 0
        self.columns = {name: np.zeros(capacity, dtype=dtype) for name, dtype in FIELD_DTYPES.items()}
        self._rows: list[tuple[object, ...]] = []

    def add(self, out: Outputs) -> None:
        self._rows.append(_ROW(out))
        if len(self._rows) >= _BLOCK:
            self._fold()

    def _fold(self) -> None:
        if not self._rows:
            return
        block = np.array(self._rows, dtype=np.float64).reshape(len(self._rows), len(self.columns))
        i, n = self.count, len(self._rows)
        if i + n > self.columns["time"].size:  # cannot happen with the exact capacity; grow rather than fail
            self.columns = {k: np.resize(v, max(i + n, 2 * v.size)) for k, v in self.columns.items()}
        for k, column in enumerate(self.columns.values()):
            column[i : i + n] = block[:, k]  # uint8 regime and bool stuck are exact in float64
        self.count += n
        self._rows = []

    def freeze(self) -> Samples:
        self._fold()
        return Samples({k: v[: self.count].copy() for k, v in self.columns.items()})


_BLOCK = 1024  # samples per fold
_ROW = operator.attrgetter(*FIELD_DTYPES)


@dataclass(frozen=True)
class RunResult:
    """What a run did: its timing and its samples (metrics: :mod:`drill_sim.analysis`)."""

    simulated_time: float  # [s] simulated by this run (less than asked if interrupted)
    wall_time: float  # [s]
    real_time_factor: float  # simulated / wall time (> 1: faster than real time)
    output_rate: float  # [Hz] effective sample rate, 1 / (decimation · Δt)
    interrupted: bool  # stopped early by SIGINT/SIGTERM
    stop_signal: int | None  # the signal that stopped it
    samples: Samples


def decimation(sim: Simulator) -> int:
    """Time steps per output sample: round(1 / (output.rate · Δt)), at least 1."""
    return max(1, int(round(1.0 / (sim.config.output.rate * sim.dt))))


def _current_commands(sim: Simulator) -> dict[str, float]:
    """The commands in force in the simulator, keyed like :meth:`Schedule.commands_at`."""
    commands = sim.commands()
    drive = (TORQUE, commands.torque) if commands.mode is DriveMode.TORQUE else (SPEED, commands.speed)
    hoist = (HOOK_LOAD, commands.hook_load_cmd) if commands.wob_cmd is None else (WOB, commands.wob_cmd)
    return {drive[0]: drive[1], hoist[0]: hoist[1]}


def apply_command(sim: Simulator, channel: str, value: float) -> None:
    """Set the simulator's command on schedule ``channel`` (:data:`~drill_sim.stepping.schedule.CHANNELS`) to ``value`` (SI)."""
    if channel == SPEED:
        sim.set_speed_command(value)
    elif channel == TORQUE:
        sim.set_torque_command(value)
    elif channel == WOB:
        sim.set_wob_command(value)
    else:
        sim.set_hook_load_command(value)


def run_headless(
    sim: Simulator,
    duration: float,
    schedule: Schedule | None = None,
    sink: Sink | None = None,
    progress: bool = True,
) -> RunResult:
    """Advance ``sim`` by ``duration`` simulated seconds (whole steps) and return the result.

    Schedule times are the simulator's clock (``sim.time``, 0 after construction or reset).
    The sink gets the resolved config at the start, the commands in force at the start (so a
    recording states its inputs even without a schedule), every change of a command, and
    every output sample; it is closed on return and on an exception.
    """
    if not math.isfinite(duration) or duration < 0:
        raise ValueError(f"duration must be a finite number of seconds >= 0, got {duration!r}")
    schedule = schedule if schedule is not None else Schedule()
    schedule.check_against(sim.config, sim.hook_limits.check)
    every = decimation(sim)
    n_steps = int(round(duration / sim.dt))
    first_step = sim.state.steps
    buffer = _SampleBuffer(n_steps // every + 1)
    bar = None
    start_wall = time.perf_counter()

    def sample() -> None:
        out = sim.outputs()
        buffer.add(out)
        if sink is not None:
            sink.write(out)

    try:
        if sink is not None:
            sink.start(sim.config, sim.time)
        # commands at the start: the simulator's, overridden by the schedule's
        applied = _current_commands(sim)
        start = schedule.commands_at(sim.time)
        for track in ((SPEED, TORQUE), HOIST_CHANNELS):  # the schedule's channel replaces the simulator's
            if any(channel in start for channel in track):
                for channel in track:
                    applied.pop(channel, None)
        applied.update(start)
        for channel, value in applied.items():
            apply_command(sim, channel, value)
            if sink is not None:
                sink.command(channel, sim.time, value)
        drive = SPEED if SPEED in applied else TORQUE
        hoist = HOOK_LOAD if HOOK_LOAD in applied else WOB
        last: dict[str, object] = {"drive": (drive, applied[drive]), "hoist": (hoist, applied[hoist])}

        sample()
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=round(n_steps * sim.dt, 6), unit="s", unit_scale=False, desc="simulated",
                       bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s [{elapsed}<{remaining}{postfix}]")
        last_postfix = start_wall
        with stop_on_signals() as stop:
            k = 0
            while k < n_steps:
                if schedule:
                    for channel, value in schedule.commands_at(sim.time).items():
                        key = "hoist" if channel in HOIST_CHANNELS else "drive"
                        state = (channel, value)
                        if last[key] != state:
                            apply_command(sim, channel, value)
                            last[key] = state
                            if sink is not None:
                                sink.command(channel, sim.time, value)
                # to the next output sample in one go, unless a command changes on the way
                block = min(every - k % every, n_steps - k)
                if block > 1 and schedule and not schedule.steady(sim.time, sim.time + (block - 0.5) * sim.dt):
                    block = 1
                if block == 1:
                    sim.step()
                elif not sim.advance(block * sim.dt, stop=lambda: stop.requested):
                    break  # asked to stop inside a long block (tiny step, fine mesh): at a whole step
                k += block
                if k % every == 0:
                    sample()
                    if bar is not None:
                        bar.update(min(bar.total, k * sim.dt) - bar.n)
                        now = time.perf_counter()
                        if now - last_postfix > 0.5:
                            rtf = (sim.state.steps - first_step) * sim.dt / (now - start_wall)
                            bar.set_postfix_str(f"RTF {rtf:.2f}", refresh=False)
                            last_postfix = now
                if stop.requested:
                    break
    finally:
        if bar is not None:
            bar.close()
        if sink is not None:
            sink.close()
    wall = time.perf_counter() - start_wall
    simulated = (sim.state.steps - first_step) * sim.dt
    return RunResult(
        simulated_time=simulated,
        wall_time=wall,
        real_time_factor=simulated / wall if wall > 0 else math.inf,
        output_rate=1.0 / (every * sim.dt),
        interrupted=stop.signum is not None,
        stop_signal=stop.signum,
        samples=buffer.freeze(),
    )
