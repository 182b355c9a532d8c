"""A sweep spec (YAML): the base rig, the axes, the sampling, what to keep. Validated up front.

::

    description: stick-slip map of the default rig
    base:
      config: ../default.yaml           # a rig config (relative to this file, or a stock name), or
      # scenario: ../scenarios/stick_slip.yaml   # a scenario: config, set, commands, formation, duration
      set: [sections.0.length=1200]     # overrides, as drill-sim run --set
      controller: none                  # none (the drive's own loop) | stiff_pi | soft_torque | soft_speed | ztorque
      gains: {}                         # controller gains, e.g. {kp_factor: 0.8}
      schedule: ../schedules/rpm_ramp.yaml   # command schedule (default: the scenario's, or none)
      control_rate: 100                 # Hz, how often a controller acts
    duration: 30                        # s simulated per case (default: the scenario's)
    score_from: 10                      # s: metrics over [score_from, duration] (default: the scenario's, or 0)
    axes:                               # crossed as a grid; ranges are drawn under random/lhs
      - {key: drive_rpm, range: [15, 150], count: 10}     # rev/min -> top_drive.initial_speed_cmd
      - {key: wob, values: [40.0e+3, 160.0e+3, 280.0e+3]} # N, static WOB at t = 0 -> the hook load
      - {key: contact.kinetic_friction, range: [0.15, 0.35]}  # any config key (drill-sim params)
      - {key: controller, values: [stiff_pi, soft_torque]}
      - {key: controller.kp_factor, values: [0.5, 1.0]}   # a gain of every controller in the sweep
      - {key: schedule, values: [none, ../schedules/rpm_ramp.yaml]}
    sampling: {method: grid, samples: 50, seed: 0}         # grid | random | lhs
    repeats: 1
    metrics: [severity, stick_fraction]  # drill-sim analyze metric names (default: all)
    keep_bags: none                     # none | all | failed | [design indices]
    plots:                              # what drill-sim sweep --plot draws
      - {kind: map, x: drive_rpm, y: wob, metrics: [severity, stick_fraction], boundary: {metric: severity, level: 1.0},
         title: Stick-slip map}
      - {kind: box, by: controller, metrics: [severity]}

Axis keys: a dotted config key (``contact.kinetic_friction``, ``sections.0.length``: the keys of
``drill-sim run --set``), ``drive_rpm`` [rev/min] (the drive speed command,
``top_drive.initial_speed_cmd`` = value·2π/60; a schedule's speed entries take over from their
time), ``wob`` [N] (the static weight on bit at t = 0, reached through
``top_drive.initial_hook_load``), ``controller``, ``controller.<gain>``, ``schedule`` (a file,
or ``none``). An axis has ``values`` (a list) or a numeric ``range: [low, high]`` with
``scale: linear|log`` and, under grid sampling, ``count`` points; see :mod:`.sampling`.

Every problem is a :class:`SpecError` with one line naming the file and the key; so is a case
whose config the rig refuses (``case 7 (contact.kinetic_friction=0.5): contact: ...``), found
before anything runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from drill_sim import config as cfg
from drill_sim.errors import DrillSimError
from drill_sim.stepping.schedule import DRIVE_CHANNELS, HOIST_CHANNELS, TORQUE, Schedule

from . import sampling
from .case import RPM_TO_RAD_S, Case, controller_gains

DRIVE_RPM, WOB, CONTROLLER, SCHEDULE = "drive_rpm", "wob", "controller", "schedule"
GAIN_PREFIX = "controller."
NONE = "none"
#: Display of the derived axes: (label, unit, scale from SI-as-given to display).
AXIS_DISPLAY: dict[str, tuple[str, str, float]] = {
    DRIVE_RPM: ("drive speed", "rpm", 1.0),
    WOB: ("static WOB", "kN", 1e-3),
}


class SpecError(DrillSimError):
    """A sweep spec that cannot be used (one line naming the key)."""


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=False)


class Axis(_Model):
    key: str = Field(min_length=1)
    values: list[Any] | None = None
    range: tuple[float, float] | None = None
    count: int | None = Field(default=None, ge=1)
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _one_kind(self) -> Axis:
        if (self.values is None) == (self.range is None):
            raise ValueError("give either values (a list) or range: [low, high]")
        if self.values is not None and not self.values:
            raise ValueError("values: empty axis (give at least one value)")
        if self.values is not None and self.count is not None:
            raise ValueError("count: only a range has a count")
        if self.range is not None:
            low, high = self.range
            if not (math.isfinite(low) and math.isfinite(high)) or not low < high:
                raise ValueError(f"range: [{low:g}, {high:g}] must be finite with low < high")
            if self.scale == "log" and low <= 0:
                raise ValueError(f"range: a log scale needs low > 0, got {low:g}")
        return self


class Sampling(_Model):
    method: Literal["grid", "random", "lhs"] = "grid"
    samples: int | None = Field(default=None, ge=1)
    seed: int = Field(default=0, ge=0)


class Base(_Model):
    config: str | None = None
    scenario: str | None = None
    set: list[str] = []
    controller: str = NONE
    gains: dict[str, float] = {}
    schedule: str | None = None
    control_rate: float = Field(default=100.0, gt=0)

    @model_validator(mode="after")
    def _config_or_scenario(self) -> Base:
        if self.config is not None and self.scenario is not None:
            raise ValueError("scenario: give a config or a scenario, not both")
        return self


class Boundary(_Model):
    metric: str = "severity"
    level: float = 1.0


class MapPlot(_Model):
    kind: Literal["map"]
    x: str
    y: str
    metrics: list[str] = ["severity", "stick_fraction"]
    boundary: Boundary | None = Boundary()
    title: str | None = None  # default: the spec file's name


class BoxPlot(_Model):
    kind: Literal["box"]
    by: str
    metrics: list[str] = ["severity"]
    title: str | None = None


Plot = Annotated[MapPlot | BoxPlot, Field(discriminator="kind")]


class SweepSpec(_Model):
    description: str = ""
    base: Base = Base()
    axes: list[Axis] = []
    sampling: Sampling = Sampling()
    repeats: int = Field(default=1, ge=1)
    duration: float | None = Field(default=None, gt=0)
    score_from: float | None = Field(default=None, ge=0)
    metrics: list[str] | None = None
    keep_bags: Literal["none", "all", "failed"] | list[Annotated[int, Field(ge=0)]] = "none"
    plots: list[Plot] = []

    @field_validator("metrics")
    @classmethod
    def _known_metrics(cls, value: list[str] | None) -> list[str] | None:
        from drill_sim.analysis.windows import BY_KEY

        if value is not None:
            if not value:
                raise ValueError("empty list (leave metrics out to keep all)")
            for name in value:
                if name not in BY_KEY:
                    raise ValueError(f"{name!r} is not a drill-sim analyze metric (known: {', '.join(BY_KEY)})")
        return value


@dataclass
class Sweep:
    """A validated spec with its files read: what the runner and the plots work from."""

    path: Path
    spec: SweepSpec
    base_config: cfg.Config
    duration: float
    score_from: float
    metrics: tuple[str, ...]
    base_schedule: Schedule = field(default_factory=Schedule)
    base_schedule_name: str = NONE
    formation: tuple[tuple[float, dict[str, float]], ...] = ()
    schedules: dict[str, Schedule] = field(default_factory=dict)  # schedule axis value -> schedule
    _built: list[Case] | None = field(default=None, repr=False)  # the cases, built once

    @property
    def axis_keys(self) -> tuple[str, ...]:
        return tuple(a.key for a in self.spec.axes)

    def points(self) -> list[sampling.Point]:
        s = self.spec
        axes = [sampling.AxisDesign(a.key, tuple(a.values) if a.values is not None else None,
                                    a.range[0] if a.range else None, a.range[1] if a.range else None,
                                    a.count, a.scale == "log") for a in s.axes]
        return sampling.design(axes, s.sampling.method, s.sampling.samples, s.sampling.seed, s.repeats)

    def cases(self, bag_dir: Path | None = None) -> list[Case]:
        """Every case of the design, in order, each with its config validated (SpecError if refused)."""
        if self._built is None:
            self._built = [self._case(index, point) for index, point in enumerate(self.points())]
        keep = self.spec.keep_bags
        wanted = set(keep) if isinstance(keep, list) else set()
        if bag_dir is None or keep in ("none", "failed"):
            return list(self._built)
        return [replace(case, bag=str(bag_dir / case.case_id)) if keep == "all" or case.index in wanted else case
                for case in self._built]

    def _case(self, index: int, point: sampling.Point) -> Case:
        base = self.spec.base
        controller = None if base.controller == NONE else base.controller
        gains = dict(base.gains)
        schedule = self.base_schedule
        overrides: dict[str, Any] = {}
        wob = None
        for key, value in point.values.items():
            if key == CONTROLLER:
                controller = None if value == NONE else value
            elif key.startswith(GAIN_PREFIX):
                gains[key.removeprefix(GAIN_PREFIX)] = float(value)
            elif key == SCHEDULE:
                schedule = self.schedules[str(value)]
            elif key == DRIVE_RPM:
                overrides["top_drive.initial_speed_cmd"] = float(value) * RPM_TO_RAD_S
            elif key == WOB:
                wob = float(value)
            else:
                overrides[key] = value
        for key, channels in ((DRIVE_RPM, DRIVE_CHANNELS), (WOB, HOIST_CHANNELS)):
            first = [sp for sp in schedule.setpoints if sp.channel in channels and sp.time == 0.0]
            if key in point.values and first:
                raise SpecError(f"{self.path}: case {index}: {key} would have no effect: {schedule.source} "
                                f"sets {first[0].channel} from t = 0 (commands[{first[0].index}])")
        try:
            config = cfg.with_overrides(self.base_config, overrides) if overrides else self.base_config
            schedule.check_against(config)
        except DrillSimError as err:
            shown = ", ".join(f"{k}={_show(v)}" for k, v in point.values.items())
            message = str(err).removeprefix("parameter update: ")
            raise SpecError(f"{self.path}: case {index} ({shown}): {message}") from None
        if controller is None and gains:
            raise SpecError(f"{self.path}: case {index}: controller gains {sorted(gains)} without a controller")
        if controller is not None:
            steps = 1.0 / (base.control_rate * config.solver.time_step)
            if round(steps) < 1 or abs(steps - round(steps)) > 1e-6:
                raise SpecError(f"{self.path}: base.control_rate: {base.control_rate:g} Hz is not a whole number of "
                                f"time steps of {config.solver.time_step:g} s (case {index})")
            torque = [sp for sp in schedule.setpoints if sp.channel == TORQUE]
            if torque:
                raise SpecError(f"{self.path}: case {index}: {schedule.source}: commands[{torque[0].index}] sets "
                                "top_drive_torque, but the controller commands the drive")
        return Case(index=index, repeat=point.repeat, inputs=dict(point.values), config=config.model_dump(mode="json"),
                    duration=self.duration, score_from=self.score_from, wob=wob, controller=controller, gains=gains,
                    control_rate=base.control_rate, schedule=schedule, formation=self.formation)


def _show(value: Any) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def load(path: str | Path) -> Sweep:
    """Read and validate a spec file; every problem is one :class:`SpecError` line naming the key."""
    path = Path(path)
    if not path.is_file():
        raise SpecError(f"{path}: sweep spec not found")
    data = cfg.read_yaml(path, SpecError)
    if not isinstance(data, dict):
        raise SpecError(f"{path}: a sweep spec is a mapping (description, base, axes, ...)")
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as err:
        raise SpecError(f"{path}: {cfg.one_line(err)}") from None
    return resolve(spec, path)


def resolve(spec: SweepSpec, path: Path) -> Sweep:
    """Read the files a spec names and check every axis against the rig."""
    from drill_sim.analysis.windows import METRICS

    where = str(path)
    base = spec.base
    formation: tuple[tuple[float, dict[str, float]], ...] = ()
    schedule, schedule_name = Schedule(), NONE
    duration, score_from = spec.duration, spec.score_from
    try:
        if base.scenario is not None:
            # the scenario file format of drill-sim cil (being moved out of ros/: one import to change)
            from drill_sim.cil.scenario import Scenario

            scenario = Scenario.load(_file(path, base.scenario, "base.scenario"))
            config_path, overrides = scenario.config_path, [*scenario.overrides, *base.set]
            schedule, schedule_name = scenario.schedule, base.scenario
            formation = tuple((t, dict(v)) for t, v in scenario.formation)
            duration = scenario.duration if duration is None else duration
            score_from = scenario.score_from if score_from is None else score_from
        else:
            config_path = _file(path, base.config, "base.config") if base.config is not None else None
            overrides = list(base.set)
        base_config = cfg.load(config_path, overrides)
        if base.schedule is not None:
            schedule_name = base.schedule
            schedule = _schedule(path, base.schedule, "base.schedule")
    except SpecError:
        raise
    except DrillSimError as err:
        raise SpecError(f"{where}: base: {err}") from None
    if duration is None:
        raise SpecError(f"{where}: duration: missing (simulated seconds per case)")
    score_from = 0.0 if score_from is None else score_from
    if score_from >= duration:
        raise SpecError(f"{where}: score_from: {score_from:g} s is not before the end of the case ({duration:g} s)")
    sweep = Sweep(path, spec, base_config, float(duration), float(score_from),
                  tuple(spec.metrics) if spec.metrics is not None else tuple(m.key for m in METRICS),
                  schedule, schedule_name, formation)
    _check_axes(sweep)
    _check_plots(sweep)
    sweep.cases()  # every case's config validated now, not on a worker an hour in
    return sweep


def _file(spec_path: Path, name: str, key: str) -> Path:
    """A file named in the spec: relative to the spec's folder, else a stock config (config/)."""
    from drill_sim.io.errors import BagError
    from drill_sim.io.resources import config_dir

    candidate = spec_path.parent / name
    if candidate.is_file():
        return candidate
    try:
        stock = config_dir() / name
    except BagError:  # no stock configs on this install
        stock = None
    if stock is not None and stock.is_file():
        return stock
    raise SpecError(f"{spec_path}: {key}: {name} not found (relative to {spec_path.parent or '.'})")


def _schedule(spec_path: Path, name: str, key: str) -> Schedule:
    try:
        return Schedule.load(_file(spec_path, name, key))
    except SpecError:
        raise
    except DrillSimError as err:
        raise SpecError(f"{spec_path}: {key}: {err}") from None


def _check_axes(sweep: Sweep) -> None:
    from drill_sim.controllers import CONTROLLERS

    where, spec = sweep.path, sweep.spec
    keys = cfg.flat(sweep.base_config)
    seen: set[str] = set()
    controllers = {spec.base.controller}
    for i, axis in enumerate(spec.axes):
        at = f"{where}: axes[{i}]"
        if axis.key in seen:
            raise SpecError(f"{at}.key: {axis.key} appears twice")
        seen.add(axis.key)
        numeric = axis.range is not None or all(_is_number(v) for v in axis.values or ())
        if axis.key == CONTROLLER:
            for v in axis.values or ():
                if v != NONE and v not in CONTROLLERS:
                    raise SpecError(f"{at}.values: {v!r} is not a controller (known: {NONE}, {', '.join(CONTROLLERS)})")
            if axis.range is not None:
                raise SpecError(f"{at}.range: a controller axis takes values (names)")
            controllers = set(axis.values or ())
        elif axis.key == SCHEDULE:
            if axis.range is not None:
                raise SpecError(f"{at}.range: a schedule axis takes values (files, or {NONE})")
            for j, v in enumerate(axis.values or ()):
                name = str(v)
                sweep.schedules[name] = Schedule() if name == NONE else _schedule(where, name, f"axes[{i}].values[{j}]")
        elif axis.key.startswith(GAIN_PREFIX) or axis.key in (DRIVE_RPM, WOB):
            if not numeric:
                raise SpecError(f"{at}.values: {axis.key} takes numbers")
        elif axis.key not in keys:
            raise SpecError(f"{at}.key: {axis.key} is not a config key, {DRIVE_RPM}, {WOB}, {CONTROLLER}, "
                            f"{GAIN_PREFIX}<gain> or {SCHEDULE} (config keys: drill-sim params)")
        elif axis.range is not None and not _is_number(keys[axis.key]):
            raise SpecError(f"{at}.range: {axis.key} is not numeric ({keys[axis.key]!r})")
        if axis.range is not None and spec.sampling.method == sampling.GRID and axis.count is None:
            raise SpecError(f"{at}.count: a range needs a count under grid sampling (or sampling.method: random/lhs)")
        if axis.range is not None and spec.sampling.method != sampling.GRID and axis.count is not None:
            raise SpecError(f"{at}.count: {spec.sampling.method} sampling draws sampling.samples points; "
                            "count is for grid sampling")
        if axis.key == DRIVE_RPM:
            top = sweep.base_config.top_drive.max_speed / RPM_TO_RAD_S
            worst = max(axis.range or [float(v) for v in axis.values or ()])
            if worst > top or min(axis.range or [float(v) for v in axis.values or ()]) < 0:
                raise SpecError(f"{at}: {DRIVE_RPM} must be within [0, {top:.4g}] rpm (top_drive.max_speed)")
    if any(a.range is not None for a in spec.axes) and spec.sampling.method != sampling.GRID \
            and spec.sampling.samples is None:
        raise SpecError(f"{where}: sampling.samples: missing ({spec.sampling.method} sampling of the range axes)")
    if spec.sampling.method != sampling.GRID and not any(a.range is not None for a in spec.axes):
        raise SpecError(f"{where}: sampling.method: {spec.sampling.method} needs at least one range axis to draw")
    real = {c for c in controllers if c != NONE}
    gain_keys = [k.removeprefix(GAIN_PREFIX) for k in seen if k.startswith(GAIN_PREFIX)] + list(spec.base.gains)
    for gain in gain_keys:
        if NONE in controllers:
            raise SpecError(f"{where}: {GAIN_PREFIX}{gain}: a gain needs a controller in every case (not {NONE})")
        for name in sorted(real):
            if gain not in controller_gains(name):
                raise SpecError(f"{where}: {GAIN_PREFIX}{gain}: not a gain of {name} "
                                f"(its gains: {', '.join(controller_gains(name))})")
    if spec.base.controller != NONE and spec.base.controller not in CONTROLLERS:
        raise SpecError(f"{where}: base.controller: {spec.base.controller!r} is not a controller "
                        f"(known: {NONE}, {', '.join(CONTROLLERS)})")
    if isinstance(spec.keep_bags, list):
        size = len(sweep.points())
        for index in spec.keep_bags:
            if index >= size:
                raise SpecError(f"{where}: keep_bags: case {index} is beyond the design ({size} cases)")


def _check_plots(sweep: Sweep) -> None:
    keys = sweep.axis_keys
    for i, plot in enumerate(sweep.spec.plots):
        at = f"{sweep.path}: plots[{i}]"
        for name in plot.metrics + ([plot.boundary.metric] if isinstance(plot, MapPlot) and plot.boundary else []):
            if name not in sweep.metrics:
                raise SpecError(f"{at}: metric {name!r} is not kept (metrics: {', '.join(sweep.metrics)})")
        for role, key in ((("x", plot.x), ("y", plot.y)) if isinstance(plot, MapPlot) else (("by", plot.by),)):
            if key not in keys:
                raise SpecError(f"{at}.{role}: {key} is not an axis ({', '.join(keys) or 'none'})")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
