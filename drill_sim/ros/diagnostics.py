"""The node's ``diagnostics`` message: timing, solver health, inputs, watchdog.

One ``DiagnosticStatus`` named ``<node>: simulator``; level WARN when steps are late, the
simulation lags the wall clock, commands were refused or the watchdog tripped, ERROR while
the solver is failing (the node then keeps publishing the last good state).
"""

from __future__ import annotations

from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from builtin_interfaces.msg import Time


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


def status(name: str, h: Health, lag_warn_s: float) -> DiagnosticStatus:
    level, message = DiagnosticStatus.OK, "running"
    late_per_10k = 1e4 * h.late_steps / h.steps if h.steps else 0.0
    warnings = []
    if h.late_steps:
        warnings.append(f"{h.late_steps} late steps")
    if h.lag_s == h.lag_s and h.lag_s > lag_warn_s:
        warnings.append(f"{h.lag_s:.2f} s behind real time")
    if h.commands_refused:
        warnings.append(f"{h.commands_refused} commands refused")
    if h.watchdog.startswith("TRIPPED"):
        warnings.append(f"watchdog {h.watchdog}")
    if warnings:
        level, message = DiagnosticStatus.WARN, "; ".join(warnings)
    if h.solver_failing:
        level, message = DiagnosticStatus.ERROR, f"solver failing: {h.last_error}"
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
        "parameter_rejections": str(h.parameter_rejections),
        "watchdog": h.watchdog,
        "recording": h.recording,
    }
    return DiagnosticStatus(level=level, name=f"{name}: simulator", message=message, hardware_id="drill_sim",
                            values=[KeyValue(key=k, value=v) for k, v in values.items()])


def array(stamp: Time, *statuses: DiagnosticStatus) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg
