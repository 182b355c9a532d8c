"""The node's ``diagnostics`` message: timing, solver health, inputs, watchdog.

One ``DiagnosticStatus`` named ``<node>: simulator``; level WARN while steps are late, the
simulation lags the wall clock, commands are refused or lost or the watchdog is tripped, ERROR
while the solver is failing (the node then keeps publishing the last good state) and once the
recording has stopped on a write error (disk full). Late steps, refusals and losses warn for
:data:`RECENT_S` wall seconds after the last one, not for the rest of the run: the totals stay
in the values (``late_steps``, ``commands_refused``, ``commands_lost``), the level says what is
happening now.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from builtin_interfaces.msg import Time


RECENT_S = 10.0  # wall seconds an event keeps the level at WARN


@dataclass
class Recent:
    """Counts of an event that grew within the last ``window`` wall seconds (the rest is history)."""

    window: float = RECENT_S
    _last_total: int = 0
    _last_change: float = field(default=-float("inf"))
    _at_change: int = 0  # total before the current burst

    def update(self, total: int, now: float | None = None) -> int:
        """New total; returns how many happened in the burst that ended less than ``window`` ago."""
        now = time.monotonic() if now is None else now
        if total != self._last_total:
            if now - self._last_change > self.window:
                self._at_change = self._last_total
            self._last_total, self._last_change = total, now
        return total - self._at_change if now - self._last_change <= self.window else 0


@dataclass
class Health:
    mode: str
    sim_time: float
    rtf_window: float
    rtf_overall: float
    step_p50_ms: float
    step_p99_ms: float
    step_max_ms: float
    steps: int
    late_steps: int
    lag_s: float  # realtime: how far behind the wall clock (NaN in other modes)
    refactorisations: int
    substeps: int
    solver_errors: int
    solver_failing: bool
    last_error: str
    commands_received: int
    commands_refused: int
    last_refusal: str
    parameter_rejections: int
    watchdog: str
    recording: str
    recording_error: str = ""  # why the recording stopped ("" while it records or is off)
    commands_lost: int = 0  # sequence gaps: sent by a controller, never taken
    commands_lost_dds: int = 0  # the middleware's message_lost count
    recent_late_steps: int = 0  # within RECENT_S (what the level reflects)
    recent_refused: int = 0
    recent_lost: int = 0
    live_view: str = "off"  # the live Foxglove server's URL (foxglove_port), or off
    live_refused: int = 0  # client input the live server refused before it became a command (bad CDR, channel)


def status(name: str, h: Health, lag_warn_s: float) -> DiagnosticStatus:
    level, message = DiagnosticStatus.OK, "running"
    late_per_10k = 1e4 * h.late_steps / h.steps if h.steps else 0.0
    warnings = []
    if h.recent_late_steps:
        warnings.append(f"{h.recent_late_steps} late steps in the last {RECENT_S:g} s")
    if h.lag_s == h.lag_s and h.lag_s > lag_warn_s:
        warnings.append(f"{h.lag_s:.2f} s behind real time")
    if h.recent_refused:
        warnings.append(f"{h.recent_refused} commands refused in the last {RECENT_S:g} s")
    if h.recent_lost:
        warnings.append(f"{h.recent_lost} commands lost in the last {RECENT_S:g} s")
    if h.watchdog.startswith("TRIPPED"):
        warnings.append(f"watchdog {h.watchdog}")
    if warnings:
        level, message = DiagnosticStatus.WARN, "; ".join(warnings)
    errors = []
    if h.recording_error:
        errors.append(h.recording_error)
    if h.solver_failing:
        errors.append(f"solver failing: {h.last_error}")
    if errors:
        level, message = DiagnosticStatus.ERROR, "; ".join(errors)
    values = {
        "mode": h.mode,
        "sim_time_s": f"{h.sim_time:.6f}",
        "real_time_factor": f"{h.rtf_window:.3f}",
        "real_time_factor_overall": f"{h.rtf_overall:.3f}",
        "step_time_p50_ms": f"{h.step_p50_ms:.4f}",
        "step_time_p99_ms": f"{h.step_p99_ms:.4f}",
        "step_time_max_ms": f"{h.step_max_ms:.4f}",
        "steps": str(h.steps),
        "late_steps": str(h.late_steps),
        "late_steps_per_10000": f"{late_per_10k:.2f}",
        "lag_s": f"{h.lag_s:.4f}",
        "refactorisations": str(h.refactorisations),
        "substeps": str(h.substeps),
        "solver_errors": str(h.solver_errors),
        "last_error": h.last_error,
        "commands_received": str(h.commands_received),
        "commands_refused": str(h.commands_refused),
        "last_refusal": h.last_refusal,
        "commands_lost": str(h.commands_lost),
        "commands_lost_dds": str(h.commands_lost_dds),
        "parameter_rejections": str(h.parameter_rejections),
        "watchdog": h.watchdog,
        "recording": h.recording,
        "recording_error": h.recording_error,
        "live_view": h.live_view,
        "live_refused": str(h.live_refused),
    }
    return DiagnosticStatus(level=level, name=f"{name}: simulator", message=message, hardware_id="drill_sim",
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def array(stamp: Time, *statuses: DiagnosticStatus) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
