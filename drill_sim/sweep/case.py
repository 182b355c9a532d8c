"""One case of a sweep: build the rig, run it, score it. What a Dask worker executes.

:func:`run_case` is the whole runner: it takes a :class:`Case` (plain, picklable data made by
the client from the spec: the resolved config, the schedule, the controller and its gains)
and returns the case's row (inputs, every ``drill-sim analyze`` metric, status, wall time).
It never raises: a solver that does not converge, or a non-finite state, makes the row's
status ``diverged``; any other failure ``error``; both carry the one-line message. The worker
builds one :class:`~drill_sim.stepping.simulator.Simulator` per case; there is no ROS and no
recording unless the case asks for a bag.

How a case runs:

* without a controller (``controller: none``, the drive's own speed loop), through
  :func:`~drill_sim.stepping.run.run_headless`, exactly as ``drill-sim run`` would, split at
  the scenario's formation changes (``Simulator.retune`` between the pieces);
* with one of :mod:`drill_sim.controllers` (``stiff_pi``, ``soft_torque``, ``soft_speed``,
  ``ztorque``), in-process: every control period (``control_rate``, 100 Hz by default) the
  controller gets the surface measurement of the sample just taken (top-drive speed, motor
  and surface torque, hook load; no downhole bit speed, as ``drill-sim cil`` runs them) and
  the driller's setpoint (the schedule's ``top_drive_speed``, else
  ``top_drive.initial_speed_cmd``), and its command holds for the period. Hook-load entries
  of the schedule and formation changes act at period boundaries, as in ``drill-sim cil``.

Scoring: the samples from ``score_from`` to the end go through
:func:`drill_sim.analysis.windows.analyze`, the function behind ``drill-sim analyze``, so a
sweep's metrics and those of ``drill-sim analyze`` on the case's bag come from the same code.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from drill_sim.config import Config, from_mapping, with_overrides
from drill_sim.errors import ConfigError, DrillSimError, SolverError
from drill_sim.outputs import Outputs
from drill_sim.stepping.run import apply_command
from drill_sim.stepping.schedule import HOIST_CHANNELS, SPEED, TORQUE, Schedule

if TYPE_CHECKING:
    from drill_sim.controllers import Controller

OK, DIVERGED, ERROR, LOST = "ok", "diverged", "error", "lost"
#: Statuses of a finished case; ``lost`` (its worker died every time it ran) is retried on a re-run.
FINAL = (OK, DIVERGED, ERROR)
RPM_TO_RAD_S = 2.0 * math.pi / 60.0
MIN_SCORED_SAMPLES = 4


@dataclass(frozen=True)
class Case:
    """Everything one case needs, as plain data (it travels to a worker, maybe on another host)."""

    index: int  # position in the design (row order of the table)
    repeat: int
    inputs: dict[str, Any]  # axis key -> value: the row's input columns
    config: dict[str, Any]  # the resolved rig config (``Config.model_dump(mode="json")``)
    duration: float  # [s] simulated
    score_from: float  # [s] metrics over [score_from, duration]
    wob: float | None = None  # [N] static WOB at t = 0 to set through the hook load (``wob`` axis)
    controller: str | None = None  # None: the drive's own speed loop
    gains: dict[str, float] = field(default_factory=dict)
    control_rate: float = 100.0  # [Hz]
    schedule: Schedule = field(default_factory=Schedule)
    formation: tuple[tuple[float, dict[str, float]], ...] = ()  # (time [s], {config key: value})
    bag: str | None = None  # bag directory to record into, if kept

    @property
    def case_id(self) -> str:
        """A stable hash of everything that decides the result (not the index, not the bag)."""
        payload = {
            "config": self.config, "duration": self.duration, "score_from": self.score_from, "wob": self.wob,
            "controller": self.controller, "gains": sorted(self.gains.items()), "control_rate": self.control_rate,
            "schedule": [(p.time, p.channel, p.value, p.ramp) for p in self.schedule.setpoints],
            "formation": [(t, sorted(v.items())) for t, v in self.formation], "repeat": self.repeat,
        }
        text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=repr)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def controller_gains(name: str) -> tuple[str, ...]:
    """The numeric gains a sweep may set on controller ``name`` (``controller.<gain>`` axes).

    ``stiff_pi``: the arguments of ``StiffPI.from_config`` (``kp``, ``ki``, default: the
    drive's own); the others: the float arguments of their constructor (``kp_factor``,
    ``gain``, ``max_correction`` ...) and ``stick_slip_frequency`` [Hz] (default: the first
    torsional mode).
    """
    from drill_sim.controllers import CONTROLLERS, StiffPI

    cls = CONTROLLERS[name]
    signature = inspect.signature(StiffPI.from_config if cls is StiffPI else cls.__init__)
    names = [p.name for p in signature.parameters.values() if str(p.annotation).startswith("float")]
    return tuple(names) if cls is StiffPI else (*names, "stick_slip_frequency")


def _build_controller(name: str, config: Config, gains: dict[str, float]) -> Controller:
    from drill_sim.controllers import CONTROLLERS, StiffPI, string_parameters

    cls = CONTROLLERS[name]
    if cls is StiffPI:
        return StiffPI.from_config(config, **gains)
    rest = dict(gains)
    build: Callable[..., Controller] = cls  # the string-model controllers take the string first
    return build(string_parameters(config, rest.pop("stick_slip_frequency", None)), **rest)


def static_wob_rig(config: Config, wob: float):  # -> Simulator
    """A simulator of ``config`` with the initial hook load that puts a static WOB of ``wob`` [N] on the bit.

    On bottom the static WOB falls one for one as the hook load rises (W = W_v − HL + flow
    drag), so one static solve gives the hook load and a second confirms it; a hook load that
    lifts the bit off the rock takes one more correction.
    """
    from drill_sim.stepping.simulator import Simulator

    if config.bit.initial_standoff > 0:
        raise ConfigError("wob: the bit starts off bottom (bit.initial_standoff > 0); a static WOB needs it on bottom")
    sim = Simulator(config)
    for _ in range(3):
        static = sim.equilibrium.wob
        if abs(static - wob) <= 1e-6 * max(wob, 1.0):
            return sim
        hook = sim.config.top_drive.initial_hook_load + static - wob
        if hook < 0.0:
            raise ConfigError(f"wob: {wob:g} N is more than the string can put on the bit "
                              f"(it would need a hook load of {hook:g} N)")
        sim = Simulator(with_overrides(sim.config, {"top_drive.initial_hook_load": float(hook)}))
    raise ConfigError(f"wob: cannot reach a static WOB of {wob:g} N (got {sim.equilibrium.wob:g} N)")


class _Diverged(DrillSimError):
    """The state went non-finite without the solver noticing."""


class SampleSink:
    """Where a case's samples go: kept in memory for scoring, and into a bag if one is kept.

    A :class:`~drill_sim.stepping.run.Sink` over an optional :class:`~drill_sim.io.sink.BagSink`.
    A case split at formation changes runs :func:`run_headless` once per piece into the same
    sink, so :meth:`close` (the end of a piece) keeps the bag open and :meth:`finish` closes it;
    each piece records the config it starts with, the retuned one included.
    """

    def __init__(self, bag: str | None) -> None:
        from drill_sim.io.recorder import BagRecorder
        from drill_sim.io.sink import BagSink

        self.bag = BagSink(BagRecorder(bag, overwrite=True)) if bag else None
        self.samples: list[Outputs] = []

    @property
    def directory(self) -> Path | None:
        return self.bag.directory if self.bag is not None else None

    def start(self, config: Config, time: float) -> None:
        if self.bag is not None:
            self.bag.start(config, time)

    def command(self, channel: str, time: float, value: float) -> None:
        if self.bag is not None:
            self.bag.command(channel, time, value)

    def write(self, outputs: Outputs) -> None:
        if not self.samples or outputs.time > self.samples[-1].time:  # a piece starts with the last sample
            self.samples.append(outputs)
            if self.bag is not None:
                self.bag.write(outputs)

    def close(self) -> None:
        """The end of one piece of the case; the bag stays open for the next (:meth:`finish`)."""

    def finish(self) -> None:
        if self.bag is not None:
            self.bag.close()

    def run_data(self, config: Config, score_from: float):  # -> RunData
        """The samples from ``score_from`` on as :class:`~drill_sim.analysis.rundata.RunData`."""
        from drill_sim.analysis.rundata import Lateral, from_arrays

        s = [o for o in self.samples if o.time >= score_from - 1e-9]
        if len(s) < MIN_SCORED_SAMPLES:
            raise ConfigError(f"score_from: {score_from:g} s leaves {len(s)} samples to score (need {MIN_SCORED_SAMPLES})")
        t = np.array([o.time for o in s])
        field_of = {name: np.array([getattr(o, name) for o in s]) for name in
                    ("bit_speed", "top_drive_speed", "wob", "tob", "surface_torque", "rop", "hook_load")}
        bad = ~np.isfinite(field_of["bit_speed"])
        if bad.any():
            raise _Diverged(f"the bit speed is not finite from t = {t[np.argmax(bad)]:.3f} s")
        lat = [o.lateral for o in s]
        lateral = Lateral(time=t, axial_position=lat[0].axial_position.copy(),
                          y=np.array([x.y for x in lat]), z=np.array([x.z for x in lat]),
                          radial=np.array([x.radial for x in lat]),
                          contact_force=np.array([x.contact_force for x in lat]))
        return from_arrays(t, field_of["bit_speed"], field_of["top_drive_speed"], name="case",
                           threshold=config.output.stick_speed, bit_radius=config.bit.radius, lateral=lateral,
                           wob=field_of["wob"], tob=field_of["tob"], surface_torque=field_of["surface_torque"],
                           rop=field_of["rop"], hook_load=field_of["hook_load"])


def run_case(case: Case) -> dict[str, Any]:
    """Run ``case`` and return its row; a diverging or failing case is a row with its error."""
    from drill_sim.analysis.windows import analyze
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.simulator import Simulator

    start = time.perf_counter()
    row: dict[str, Any] = {"case_id": case.case_id, "index": case.index, "repeat": case.repeat,
                           "inputs": dict(case.inputs), "status": OK, "error": None, "metrics": {},
                           "bag": None, "worker": _worker_name()}
    sink = None
    try:
        config = from_mapping(case.config, f"case {case.index}")
        sim = Simulator(config) if case.wob is None else static_wob_rig(config, case.wob)
        config = sim.config
        sink = SampleSink(case.bag)
        formation = sorted(case.formation, key=lambda change: change[0])
        if case.controller is None:
            ends = [t for t, _ in formation if 0.0 < t < case.duration] + [case.duration]
            for end in ends:
                while formation and formation[0][0] <= sim.time + 1e-9:
                    sim.retune(formation.pop(0)[1])
                run_headless(sim, end - sim.time, case.schedule, sink, progress=False)
        else:
            _run_controlled(sim, case, formation, sink)
        row["metrics"] = {k: json_safe(v) for k, v in analyze(sink.run_data(config, case.score_from)).whole.items()}
        row["bag"] = str(sink.directory) if sink.directory is not None else None
    except (SolverError, _Diverged, FloatingPointError, ZeroDivisionError) as err:
        row.update(status=DIVERGED, error=_message(err))
    except Exception as err:  # noqa: BLE001 (a case's failure is data; the sweep goes on)
        row.update(status=ERROR, error=_message(err))
    finally:
        if sink is not None:
            sink.finish()
            if row["status"] != OK and sink.directory is not None:
                row["bag"] = str(sink.directory)  # the recording up to the failure is valid
    row["wall_time"] = time.perf_counter() - start
    return row


def _run_controlled(sim, case: Case, formation: list[tuple[float, dict[str, float]]], sink: SampleSink) -> None:
    """Step ``sim`` one control period at a time under ``case.controller``."""
    from drill_sim.controllers import Measurement

    if any(p.channel == TORQUE for p in case.schedule.setpoints):
        raise ConfigError(f"{case.schedule.source}: a schedule with top_drive_torque cannot drive a controller "
                          "(the controller commands the drive; give top_drive_speed setpoints)")
    if case.controller is None:
        raise ValueError("_run_controlled: the case names no controller")
    controller = _build_controller(case.controller, sim.config, case.gains)
    period = 1.0 / case.control_rate
    steps = round(period / sim.dt)
    if steps < 1 or abs(steps * sim.dt - period) > 1e-9 * period:
        raise ConfigError(f"control_rate: {case.control_rate:g} Hz is not a whole number of time steps "
                          f"of {sim.dt:g} s")
    period = steps * sim.dt
    periods = round(case.duration / period)
    setpoint = sim.config.top_drive.initial_speed_cmd
    sink.start(sim.config, sim.time)
    hoist: tuple[str, float] | None = None
    for k in range(periods + 1):
        while formation and formation[0][0] <= sim.time + 1e-9:
            sim.retune(formation.pop(0)[1])
        out = sim.outputs()
        sink.write(out)
        if k == periods:
            break
        wanted = case.schedule.commands_at(sim.time)
        wanted_hoist = next(((c, wanted[c]) for c in HOIST_CHANNELS if c in wanted), hoist)
        if wanted_hoist is not None and wanted_hoist != hoist:
            hoist = wanted_hoist
            apply_command(sim, *hoist)
            sink.command(hoist[0], sim.time, hoist[1])
        measured = Measurement(out.time, out.top_drive_speed, out.motor_torque, out.surface_torque, out.hook_load,
                               math.nan, wanted.get(SPEED, setpoint))
        command = controller.update(measured, period)
        if command.torque is not None:
            sim.set_torque_command(command.torque)
            sink.command(TORQUE, sim.time, command.torque)
        elif command.speed is not None:
            sim.set_speed_command(command.speed)
            sink.command(SPEED, sim.time, command.speed)
        sim.advance(period)


def json_safe(value: Any) -> Any:
    """``value`` as JSON-safe plain data: numpy scalars as Python ones, NaN and inf as None,
    dicts (string keys) and sequences recursively."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def _message(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return text if isinstance(err, DrillSimError) and text else f"{type(err).__name__}: {text}"


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return "local"
