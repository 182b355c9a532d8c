"""The node's ``diagnostics`` status: level and message from its health figures, every figure as a value."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from drill_sim.ros.diagnostics import Health, status

pytestmark = pytest.mark.ros

HEALTHY = Health(
    mode="realtime", sim_time=12.5, rtf_window=1.0, rtf_overall=0.999, step_p50_ms=0.2, step_p99_ms=1.6,
    step_max_ms=2.4, steps=20_000, late_steps=0, lag_s=0.003, refactorisations=3, substeps=0, solver_errors=0,
    solver_failing=False, last_error="", commands_received=40, commands_refused=0, last_refusal="",
    parameter_rejections=0, watchdog="ok", recording="off",
)


def _values(s: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in s.values}


def test_a_healthy_node_is_ok_and_reports_every_figure() -> None:
    s = status("/rig1/sim_node", HEALTHY, lag_warn_s=0.25)
    assert s.level == DiagnosticStatus.OK and s.message == "running"
    assert s.name == "/rig1/sim_node: simulator" and s.hardware_id == "drill_sim"
    values = _values(s)
    assert values["late_steps_per_10000"] == "0.00" and values["sim_time_s"] == "12.500000"
    assert values["watchdog"] == "ok" and values["steps"] == "20000"


def test_each_trouble_warns_and_all_of_it_is_named() -> None:
    troubled = replace(HEALTHY, late_steps=50, recent_late_steps=50, lag_s=0.4, commands_refused=3, recent_refused=3,
                       watchdog="TRIPPED (ramp_down)")
    s = status("sim_node", troubled, lag_warn_s=0.25)
    assert s.level == DiagnosticStatus.WARN
    assert s.message == ("50 late steps in the last 10 s; 0.40 s behind real time; 3 commands refused in the last "
                         "10 s; watchdog TRIPPED (ramp_down)")
    assert _values(s)["late_steps_per_10000"] == "25.00"
    long_ago = status("sim_node", replace(troubled, recent_late_steps=0, recent_refused=0, lag_s=0.0,
                                          watchdog="off"), lag_warn_s=0.25)
    assert long_ago.level == DiagnosticStatus.OK  # totals stay in the values; only recent trouble warns
    behind_but_not_late = status("sim_node", replace(HEALTHY, lag_s=0.2), lag_warn_s=0.25)
    assert behind_but_not_late.level == DiagnosticStatus.OK  # within the warning lag


def test_a_failing_solver_is_an_error_over_any_warning() -> None:
    s = status("sim_node", replace(HEALTHY, late_steps=5, solver_failing=True, solver_errors=2,
                                   last_error="Newton iteration did not converge at t = 3.1 s"), lag_warn_s=0.25)
    assert s.level == DiagnosticStatus.ERROR
    assert s.message == "solver failing: Newton iteration did not converge at t = 3.1 s"


def test_modes_without_a_wall_clock_lag_never_warn_about_it() -> None:
    s = status("sim_node", replace(HEALTHY, mode="lockstep", lag_s=math.nan, steps=0), lag_warn_s=0.25)
    assert s.level == DiagnosticStatus.OK and _values(s)["lag_s"] == "nan"
    assert _values(s)["late_steps_per_10000"] == "0.00"  # no steps yet: no division by zero
