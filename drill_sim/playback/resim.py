"""``drill-sim resim``: re-drive the simulator with a recording's commands and compare.

The recorded config (``drill_sim/config``, the first one; ``--set`` overrides it) builds the
simulator; the recorded commands (``top_drive/speed_cmd``, ``top_drive/torque_cmd``,
``hook_load_cmd``, each at its log time) become a :class:`~drill_sim.stepping.schedule.Schedule`;
the run lasts until the last recorded ``drill/state`` sample. Every DrillState field of the
new run is then compared with the recording at the recorded sample times (linear
interpolation if the sample times differ): max and RMS error, and the max error relative to
the field's peak magnitude in the recording. A headless ``drill-sim run`` is deterministic,
so an unchanged model reproduces it exactly (errors 0); a node recording (commands stamped at
receipt) reproduces it approximately.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from drill_sim.io import topics as t
from drill_sim.io.errors import BagError
from drill_sim.tables import format_table

COMPARED = ("bit_speed", "wob", "tob", "surface_torque", "top_drive_speed", "motor_torque", "hook_load",
            "depth_of_cut", "rop", "bit_depth")
_CHANNEL = {
    t.TOP_DRIVE_SPEED_CMD.name: "top_drive_speed",
    t.TOP_DRIVE_TORQUE_CMD.name: "top_drive_torque",
    t.HOOK_LOAD_CMD.name: "hook_load",
    t.WOB_CMD.name: "wob",
}
DEFAULT_TOLERANCE = 1e-6  # max error / peak |recorded value|


@dataclass(frozen=True)
class FieldError:
    field: str
    max_abs: float
    rms: float
    scale: float  # peak |recorded|
    relative: float  # max_abs / scale

    def ok(self, tolerance: float) -> bool:
        return self.relative <= tolerance or self.max_abs == 0.0


@dataclass
class ResimResult:
    errors: list[FieldError]
    samples: int
    duration: float
    commands: int
    notes: list[str] = field(default_factory=list)

    def ok(self, tolerance: float = DEFAULT_TOLERANCE) -> bool:
        return all(e.ok(tolerance) for e in self.errors)


def schedule_entries(series: dict[str, Any], config: Any, notes: list[str]) -> list[dict[str, Any]]:
    """Recorded command messages -> schedule entries (one per distinct time, last value wins)."""
    events: list[tuple[int, int, str, float]] = []
    order = 0
    for name, channel in _CHANNEL.items():
        s = series.get(name)
        if s is None:
            continue
        for time_ns, value in zip(s.time_ns.tolist(), s.value.tolist()):
            events.append((time_ns, order, channel, float(value)))
            order += 1
    events.sort()
    td = config.top_drive
    entries: dict[int, dict[str, Any]] = {}
    dropped = 0
    for time_ns, _, channel, value in events:
        bad = (not math.isfinite(value) or (channel != "top_drive_torque" and value < 0)
               or (channel == "top_drive_speed" and value > td.max_speed)
               or (channel == "top_drive_torque" and abs(value) > td.max_torque))
        if bad:
            dropped += 1
            continue
        # 1 ns early: the log time is the step's time rounded to ns, and may lie just after it
        entry = entries.setdefault(time_ns, {"time": max(0, time_ns - 1) * 1e-9})
        if channel in ("top_drive_speed", "top_drive_torque"):
            entry.pop("top_drive_speed", None)
            entry.pop("top_drive_torque", None)
        entry[channel] = value
    if dropped:
        notes.append(f"{dropped} recorded commands the simulator refuses (non-finite, negative, beyond limits) skipped")
    return [entries[k] for k in sorted(entries)]


def recorded_config(series: dict[str, Any], where: str, overrides: list[str] | tuple[str, ...] = ()) -> Any:
    from drill_sim import config as cfg

    s = series.get(t.CONFIG.name)
    if s is None or not len(s):
        raise BagError(f"{where}: no configuration recorded on /{t.CONFIG.name}; cannot re-simulate")
    try:
        data = yaml.safe_load(str(s.value[0]))
    except yaml.YAMLError:
        raise BagError(f"{where}: recorded configuration is not valid YAML") from None
    config = cfg.from_mapping(data, f"{where} (recorded config)")
    return cfg.with_overrides(config, list(overrides)) if overrides else config


def compare_state(recorded: Any, samples: Any) -> list[FieldError]:
    """Errors of every :data:`COMPARED` field of the new samples against the recording."""
    t_rec = recorded.time
    t_new = samples.time
    same = t_rec.size == t_new.size and np.allclose(t_rec, t_new, rtol=0, atol=1e-9)
    errors = []
    for name in COMPARED:
        rec = np.asarray(recorded[name], dtype=np.float64)
        new = np.asarray(getattr(samples, name), dtype=np.float64)
        if not same:
            inside = (t_rec >= t_new[0]) & (t_rec <= t_new[-1])
            rec = rec[inside]
            new = np.interp(t_rec[inside], t_new, new)
        diff = np.abs(new - rec)
        scale = float(np.max(np.abs(rec))) if rec.size else 0.0
        max_abs = float(np.max(diff)) if diff.size else math.nan
        rms = float(np.sqrt(np.mean(diff**2))) if diff.size else math.nan
        rel = max_abs / scale if scale > 0 else (0.0 if max_abs == 0 else math.inf)
        errors.append(FieldError(name, max_abs, rms, scale, rel))
    return errors


def resim(path: str | os.PathLike[str], overrides: list[str] | tuple[str, ...] = (),
          out: str | os.PathLike[str] | None = None, progress: bool = False, overwrite: bool = False) -> ResimResult:
    from drill_sim.io.reader import read_bag
    from drill_sim.io.recorder import BagRecorder
    from drill_sim.io.sink import BagSink
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.schedule import Schedule
    from drill_sim.stepping.simulator import Simulator

    series = read_bag(path)
    where = str(path)
    state = series.get(t.DRILL_STATE_TOPIC.name)
    if state is None or not len(state) or not state.msgtype.endswith("/DrillState"):
        raise BagError(f"{where}: no /{t.DRILL_STATE_TOPIC.name} samples to compare against")
    config = recorded_config(series, where, overrides)
    notes: list[str] = []
    cfg_series = series[t.CONFIG.name]
    if len(set(cfg_series.value.tolist())) > 1:
        notes.append("the config changed during the recording; only the first one is used")
    entries = schedule_entries(series, config, notes)
    schedule = Schedule.from_entries(entries, f"{where} (recorded commands)")
    duration = float(state.time[-1])
    sink = BagSink(BagRecorder(Path(out), overwrite=overwrite)) if out is not None else None
    result = run_headless(Simulator(config), duration, schedule, sink, progress=progress)
    errors = compare_state(state, result.samples)
    return ResimResult(errors, len(result.samples), result.simulated_time, len(entries), notes)


def format_result(result: ResimResult, tolerance: float) -> str:
    rows = [(e.field, f"{e.max_abs:.4g}", f"{e.rms:.4g}", f"{e.scale:.4g}", f"{e.relative:.3g}",
             "ok" if e.ok(tolerance) else "DIFFERS") for e in result.errors]
    head = (f"re-simulated {result.duration:.3f} s ({result.samples} samples) from {result.commands} recorded "
            f"command entries; tolerance {tolerance:g} of each field's peak")
    lines = [head, format_table(("field", "max |Δ|", "rms Δ", "peak |rec|", "max |Δ|/peak", ""), rows, right=(1, 2, 3, 4))]
    lines += [f"note: {n}" for n in result.notes]
    lines.append("result: reproduces the recording" if result.ok(tolerance)
                 else "result: DIFFERS from the recording")
    return "\n".join(lines)
