"""The metrics of a run, for the whole record and in rolling windows.

:data:`METRICS` lists every scalar metric once (key, label, unit, display scale), so the
terminal table, CSV, JSON, HTML report and the side-by-side comparison all agree on names
and units. Values are SI in the data (``wob`` in N, ``mse`` in Pa, ``rop`` in m/s); ``scale``
and ``unit`` are only for display.

Definitions (see :mod:`.metrics` for the exact functions):

* severity = (max Ω_b − min Ω_b) / (2 · mean Ω_b) of the bit speed samples;
* stuck where |Ω_b| < the stick threshold (the recorded config's ``output.stick_speed``);
  a stick-slip cycle starts at a stick onset that follows a slip in which the bit reached
  half the mean drive speed (:func:`release_speed`), so a stuck bit rattling across the
  threshold is one cycle; stick phases shorter than ``min_stick`` are ignored;
* period: 1 / dominant spectral peak of the bit speed, and the mean time between stick onsets;
* peak ratio = max Ω_b / mean top-drive speed;
* MSE (Teale) = mean WOB / A + mean(Ω_b·TOB) / (A · mean ROP), A = π · bit radius².
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from drill_sim.units import M_H_PER_M_S, RPM_PER_RAD_S

from . import metrics as m
from .rundata import RunData

DEFAULT_MIN_STICK = 0.02  # s: shorter dips under the threshold are a slip grazing it, not a stick


@dataclass(frozen=True)
class Metric:
    key: str
    label: str
    unit: str  # display unit
    scale: float = 1.0  # display value = SI value * scale
    fmt: str = ".4g"

    def show(self, value: Any) -> str:
        if value is None or (isinstance(value, float) and not math.isfinite(value)):
            return "-"
        if isinstance(value, int):
            return str(value)
        return format(float(value) * self.scale, self.fmt)


METRICS: tuple[Metric, ...] = (
    Metric("duration", "duration", "s", fmt=".3f"),
    Metric("severity", "stick-slip severity (max-min)/(2 mean)", "-", fmt=".3f"),
    Metric("stick_fraction", "stick time fraction", "%", 100.0, ".1f"),
    Metric("stick_time", "total stick duration", "s", fmt=".3f"),
    Metric("stick_cycles", "stick-slip cycles", "-"),
    Metric("period_spectral", "stick-slip period (spectral peak)", "s", fmt=".3f"),
    Metric("period_cycle", "stick-slip period (cycle-to-cycle mean)", "s", fmt=".3f"),
    Metric("period_cycle_std", "  cycle-to-cycle std", "s", fmt=".3f"),
    Metric("peak_ratio", "peak bit speed / mean drive speed", "-", fmt=".3f"),
    Metric("bit_speed_mean", "bit speed mean", "rpm", RPM_PER_RAD_S, ".2f"),
    Metric("bit_speed_max", "bit speed max", "rpm", RPM_PER_RAD_S, ".2f"),
    Metric("drive_speed_mean", "drive speed mean", "rpm", RPM_PER_RAD_S, ".2f"),
    Metric("wob_mean", "WOB mean", "kN", 1e-3, ".3f"),
    Metric("wob_peak", "WOB peak", "kN", 1e-3, ".3f"),
    Metric("tob_mean", "TOB mean", "kN·m", 1e-3, ".4f"),
    Metric("tob_peak", "TOB peak", "kN·m", 1e-3, ".4f"),
    Metric("surface_torque_mean", "surface torque mean", "kN·m", 1e-3, ".4f"),
    Metric("surface_torque_peak", "surface torque peak", "kN·m", 1e-3, ".4f"),
    Metric("rop_mean", "ROP mean", "m/h", M_H_PER_M_S, ".3f"),
    Metric("rop_peak", "ROP peak", "m/h", M_H_PER_M_S, ".3f"),
    Metric("mse", "mechanical specific energy", "MPa", 1e-6, ".2f"),
    Metric("peak_radial", "lateral: peak radial displacement (all stations)", "mm", 1e3, ".3f"),
    Metric("peak_contact_force", "lateral: peak contact force (all stations)", "kN", 1e-3, ".3f"),
    Metric("contact_fraction", "lateral: time in contact (any station)", "%", 100.0, ".1f"),
)
BY_KEY = {metric.key: metric for metric in METRICS}
#: Metrics computed per rolling window (a subset: counts and lateral peaks are whole-run).
WINDOW_KEYS = (
    "severity", "stick_fraction", "stick_time", "period_spectral", "peak_ratio", "bit_speed_mean",
    "wob_mean", "tob_mean", "surface_torque_mean", "rop_mean", "mse",
)  # fmt: skip
STATION_FIELDS = (
    ("axial_position", "position", "m", 1.0, ".1f"),
    ("peak_radial", "peak radial", "mm", 1e3, ".3f"),
    ("peak_contact_force", "peak contact", "kN", 1e-3, ".3f"),
    ("contact_fraction", "in contact", "%", 100.0, ".1f"),
    ("whirl", "whirl", "", 1.0, ""),
    ("whirl_revolutions", "orbit revs", "-", 1.0, ".1f"),
    ("whirl_ratio", "whirl/drive", "-", 1.0, ".2f"),
)


@dataclass
class Analysis:
    """Everything computed for one run."""

    run: RunData
    whole: dict[str, Any]
    stations: list[dict[str, Any]]
    windows: list[dict[str, Any]]
    window: float  # window length [s]
    step: float  # window step [s]
    min_stick: float


def _nanmean(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.mean(x)) if x.size else math.nan


def _nanmax(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else math.nan


def _peak(x: np.ndarray) -> float:
    """Largest magnitude, sign kept (a peak TOB of a backward-spinning bit is negative)."""
    x = x[np.isfinite(x)]
    return float(x[np.argmax(np.abs(x))]) if x.size else math.nan


def release_speed(run: RunData) -> float:
    """Bit speed a slip must reach to end a stick-slip cycle: half the mean drive speed (or,
    without one, half the mean bit speed), and at least twice the stick threshold."""
    drive = _nanmean(run.drive_speed)
    ref = drive if math.isfinite(drive) and drive > 0 else float(np.mean(run.bit_speed))
    return max(0.5 * ref, 2.0 * run.threshold)


def span_metrics(run: RunData, lo: int = 0, hi: int | None = None, min_stick: float = DEFAULT_MIN_STICK,
                 keys: tuple[str, ...] | None = None) -> dict[str, Any]:
    """The torsional/drilling metrics of samples ``lo:hi`` of ``run``."""
    sl = slice(lo, hi)
    t, om = run.time[sl], run.bit_speed[sl]
    drive = run.drive_speed[sl]
    thr = run.threshold
    out: dict[str, Any] = {}
    want = set(keys) if keys is not None else None

    def need(key: str) -> bool:
        return want is None or key in want

    out["duration"] = float(t[-1] - t[0]) if t.size > 1 else 0.0
    if need("severity"):
        out["severity"] = m.severity(om)
    if need("stick_fraction") or need("stick_time"):
        out["stick_time"] = m.stick_time(t, om, thr)
        out["stick_fraction"] = out["stick_time"] / out["duration"] if out["duration"] > 0 else math.nan
    if need("stick_cycles") or need("period_cycle"):
        release = release_speed(run)
        onsets = m.cycle_onsets(t, om, thr, release, min_stick)
        periods = np.diff(onsets)
        out["stick_cycles"] = int(onsets.size)
        out["period_cycle"] = float(np.mean(periods)) if periods.size else math.nan
        out["period_cycle_std"] = float(np.std(periods)) if periods.size > 1 else math.nan
    if need("period_spectral"):
        out["period_spectral"] = m.spectral_period(t, om)
    if need("peak_ratio"):
        out["peak_ratio"] = m.peak_ratio(om, drive) if np.all(np.isfinite(drive)) else math.nan
    out["bit_speed_mean"] = float(np.mean(om))
    if need("bit_speed_max"):
        out["bit_speed_max"] = float(np.max(om))
        out["drive_speed_mean"] = _nanmean(drive)
    for name in ("wob", "tob", "surface_torque", "rop"):
        values = getattr(run, name)[sl]
        out[f"{name}_mean"] = _nanmean(values)
        if need(f"{name}_peak"):
            out[f"{name}_peak"] = _peak(values)
    if need("mse"):
        out["mse"] = m.mechanical_specific_energy(run.wob[sl], run.tob[sl], om, run.rop[sl], run.bit_radius)
    if want is not None:
        out = {k: v for k, v in out.items() if k in want or k == "duration"}
    return out


def station_metrics(run: RunData) -> list[dict[str, Any]]:
    """Per lateral station: peak radial displacement, peak contact force, contact fraction, whirl."""
    lat = run.lateral
    if lat is None or lat.n_stations == 0:
        return []
    drive = _nanmean(run.drive_speed)
    rows = []
    for j in range(lat.n_stations):
        w = m.whirl(lat.time, lat.y[:, j], lat.z[:, j], drive)
        rows.append({
            "station": j,
            "axial_position": float(lat.axial_position[j]) if lat.axial_position.size > j else math.nan,
            "peak_radial": _nanmax(lat.radial[:, j]),
            "peak_contact_force": _nanmax(lat.contact_force[:, j]),
            "contact_fraction": m.contact_fraction(lat.contact_force[:, j]),
            "whirl": w.direction,
            "whirl_revolutions": w.revolutions,
            "whirl_ratio": w.ratio,
        })
    return rows


def rolling(run: RunData, window: float, step: float | None = None,
            min_stick: float = DEFAULT_MIN_STICK) -> list[dict[str, Any]]:
    """Metrics of :data:`WINDOW_KEYS` in windows [start, start + window) every ``step`` seconds.

    A run shorter than one window gives one window, the whole run.
    """
    step = window / 2.0 if step is None else step
    if window <= 0 or step <= 0:
        raise ValueError("window and step must be positive")
    t = run.time
    t0, t1 = float(t[0]), float(t[-1])
    starts = [t0] if t1 - t0 <= window else list(np.arange(t0, t1 - window + 1e-9 * window, step))
    rows = []
    for start in starts:
        end = min(start + window, t1)
        lo = int(np.searchsorted(t, start, "left"))
        hi = int(np.searchsorted(t, end, "right"))
        if hi - lo < 4:
            continue
        row = {"start": float(start), "end": float(end)}
        row.update(span_metrics(run, lo, hi, min_stick, WINDOW_KEYS))
        rows.append(row)
    return rows


def analyze(run: RunData, window: float = 10.0, step: float | None = None,
            min_stick: float = DEFAULT_MIN_STICK) -> Analysis:
    """Whole-run metrics, per-station lateral metrics and rolling windows of ``run``."""
    whole = span_metrics(run, min_stick=min_stick)
    stations = station_metrics(run)
    if stations:
        whole["peak_radial"] = _nanmax(np.array([s["peak_radial"] for s in stations]))
        whole["peak_contact_force"] = _nanmax(np.array([s["peak_contact_force"] for s in stations]))
        force = run.lateral.contact_force if run.lateral is not None else np.zeros((0, 0))
        whole["contact_fraction"] = float(np.mean(np.nanmax(np.nan_to_num(force, nan=0.0), axis=1) > 0))
    else:
        whole.update(peak_radial=math.nan, peak_contact_force=math.nan, contact_fraction=math.nan)
    whole = {metric.key: whole.get(metric.key, math.nan) for metric in METRICS}
    step = window / 2.0 if step is None else step
    return Analysis(run, whole, stations, rolling(run, window, step, min_stick), window, step, min_stick)
