"""drill-sim study paper --calibrate: the parameter mapping, the objective, the optimiser loop, the configs.

The optimiser loop runs on a mocked runner (a known function of the fitted values scored by the
study's own checks), so its budget, cache and result are checked in milliseconds; one real
evaluation of the field rig (its string shortened to 500 m, 0.3 s per case, one worker) checks the
wiring to the study's sweeps and that the config written loads as ``drill-sim run --config`` loads it.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from drill_sim import config as config_mod
from drill_sim.study import calibrate, paper
from drill_sim.study.calibrate import MISSING, Parameter, Request, objective, residuals
from drill_sim.study.paper import Options, Point, SweepResult, evaluate
from drill_sim.study.reference import BY_SWEEP, CHECKS
from drill_sim.units import RPM_PER_RAD_S


# ------------------------------------------------------------------------------ the mapping


def test_a_parameter_maps_the_unit_cube_onto_its_bounds_linearly_or_in_log() -> None:
    linear = Parameter("contact.kinetic_friction", 0.15, 0.30)
    assert not linear.log
    assert [linear.value(u) for u in (0.0, 0.5, 1.0)] == [0.15, 0.225, 0.3]
    assert linear.value(-3.0) == 0.15 and linear.value(7.0) == 0.3  # clipped, never outside
    assert linear.unit(0.225) == pytest.approx(0.5) and linear.unit(9.0) == 1.0
    log = Parameter("contact.stribeck_speed", 0.02, 0.5)
    assert log.log  # a ratio of 25
    assert log.value(0.5) == pytest.approx(0.1, rel=1e-2)  # the geometric mean sqrt(0.02 * 0.5)
    assert log.unit(0.1) == pytest.approx(0.5, abs=1e-9)
    for u in (0.0, 0.13, 0.77, 1.0):  # rounded to 3 significant figures, and back within a rounding
        v = log.value(u)
        assert v == float(f"{v:.3g}") and abs(log.unit(v) - u) < 2e-3


def test_every_default_parameter_is_a_valid_numeric_key_of_its_stock_rig_with_valid_bounds() -> None:
    for rig, parameters in calibrate.PARAMETERS.items():
        assert 2 <= len(parameters) <= 4
        base = config_mod.read_yaml(paper.config_path(Options(out=Path(".")), rig), config_mod.ConfigError)
        calibrate.check_parameters(rig, parameters, base)  # raises on an unknown key or a bound the config refuses
        for p in parameters:
            assert p.low < p.high and p.why, p


# ------------------------------------------------------------------------------ the objective


def _points(values: list[float | None], metric: str) -> list[Point]:
    return [Point(i, f"p{i}", {}, "ok" if v is not None else "diverged", None if v is not None else "boom",
                  {} if v is None else {metric: v, "stick_fraction": v}, None) for i, v in enumerate(values)]


def _result(key: str, values: list[float | None], metric: str):
    check = next(c for c in CHECKS if c.key == key)
    return evaluate(check, SweepResult(BY_SWEEP[check.sweep], Path("s"), Path("t"), Path("c"), _points(values, metric)))


def test_residuals_are_zero_on_the_paper_and_one_at_the_tolerance() -> None:
    exact = _result("fig7_peak_ratio", [4.8, 4.0, 3.7, 2.6, 2.43, 2.4], "peak_ratio")
    assert residuals(exact) == pytest.approx([0.0] * 6) and objective([exact]) == 0.0
    edge = _result("fig7_peak_ratio", [4.8 * 1.15, 4.0 * 0.85, 3.7, 2.6, 2.43, None], "peak_ratio")
    assert residuals(edge) == pytest.approx([1.0, -1.0, 0.0, 0.0, 0.0, MISSING])
    assert objective([edge]) == pytest.approx((1 + 1 + MISSING**2) / 6)
    # two checks weigh the same whatever their point counts
    assert objective([exact, edge]) == pytest.approx(objective([edge]) / 2)


def test_a_broken_trend_costs_at_least_one_and_more_the_further_it_goes() -> None:
    rising = _result("fig8_stick_rises", [1, 2, 3, 4, 5, 6], "stick_time")
    assert rising.passed and residuals(rising) == [0.0] * 5
    flat_step = _result("fig8_stick_rises", [1, 2, 2, 4, 5, 6], "stick_time")
    assert residuals(flat_step)[1] == pytest.approx(1.0) and not flat_step.passed
    small, large = (_result("fig8_stick_rises", [1, 2, 2 - d, 4, 5, 6], "stick_time") for d in (0.1, 1.0))
    assert residuals(small)[1] == pytest.approx(1.0 + 0.1 / (19.9 / 6) / calibrate.TREND_SCALE)  # 0.1 of the mean
    assert residuals(small)[1] < residuals(large)[1]
    assert residuals(_result("fig8_stick_rises", [1, None, 3, 4, 5, 6], "stick_time")) == [MISSING]


def test_flat_bound_and_fading_checks_have_residuals_of_their_own() -> None:
    flat = _result("fig8_peak_flat", [v / RPM_PER_RAD_S for v in (80, 100, 120, 100, 100, 100)], "bit_speed_max")
    assert residuals(flat) == pytest.approx([-1.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # +-20 % of the mean 100 rpm
    fades = _result("fig12_fades", [2.0, 1.5, 0.4], "severity")
    assert residuals(fades) == [0.0]
    stays = _result("fig12_fades", [2.0, 1.5, 1.5], "severity")
    assert residuals(stays) == pytest.approx([1.5])
    sticks = _result("fig12_real_sticks", [0.0, 0.0, 0.0], "severity")  # no bag: no stick phases, no value
    assert residuals(sticks) == [MISSING]


# ------------------------------------------------------------------------------ the optimiser, mocked


def _field_model(values: dict[str, float]) -> list:
    """A rig whose peak ratios hit the paper at v_s = 0.15 and whose stick time rises only for l > 4 mm."""
    v_s, flats = values["contact.stribeck_speed"], values["bit.rgd.wear_flat_length"]
    paper_ratio = next(c for c in CHECKS if c.key == "fig7_peak_ratio").paper
    ratios = [r * (1.0 + 4.0 * (v_s - 0.15)) for r in paper_ratio]
    speed = _points(ratios, "peak_ratio")
    for p, ratio, rpm in zip(speed, ratios, BY_SWEEP["field_speed"].values):
        p.metrics["bit_speed_max"] = ratio * rpm / RPM_PER_RAD_S
    load = _points([1.0 + i * (flats - 0.004) * 1e3 for i in range(6)], "stick_time")
    for p in load:
        p.metrics["bit_speed_max"] = 10.0
        p.metrics["period_spectral"] = 5.0 - p.index * 0.1
    sweeps = {"field_speed": SweepResult(BY_SWEEP["field_speed"], Path("s"), Path("t"), Path("c"), speed),
              "field_load": SweepResult(BY_SWEEP["field_load"], Path("s"), Path("t"), Path("c"), load)}
    return [evaluate(c, sweeps[c.sweep]) for c in calibrate.rig_checks("field")]


def test_the_fit_improves_on_the_start_within_its_budget_and_a_rerun_replays_its_cache(tmp_path: Path) -> None:
    calls: list[dict[str, float]] = []

    def runner(rig: str, values: dict[str, float], duration: float):
        assert rig == "field" and duration == 40.0
        calls.append(dict(values))
        return _field_model(values), 0, False

    lines: list[str] = []
    request = Request(rigs=("field",), budget=12, write_configs=tmp_path / "config", command="drill-sim study paper --calibrate field")
    result = calibrate.run(Options(out=tmp_path / "out"), request, log=lines.append, runner=runner)
    rig = result.rigs[0]
    assert len(calls) == 12 == len(rig.evaluations) == len({tuple(c.items()) for c in calls})  # the hard budget
    assert calls[0] == {"contact.stribeck_speed": 0.1, "bit.rgd.wear_flat_length": 0.006}  # the stated start
    start = rig.evaluations[0].objective
    assert rig.best is not None and rig.best.objective < start / 4
    assert abs(rig.best.values["contact.stribeck_speed"] - 0.15) < 0.03
    assert sum(" evaluation " in line and "-> objective" in line for line in lines) == 12
    # the config: the stock rig plus the fitted values, loadable, its header the fit's record
    written = tmp_path / "config" / "paper_field.yaml"
    assert written.read_text() == (tmp_path / "out" / "calibration" / "paper_field.yaml").read_text()
    loaded = config_mod.load(written)
    assert loaded.contact.stribeck_speed == rig.best.values["contact.stribeck_speed"]
    assert loaded.bit.rgd.wear_flat_length == rig.best.values["bit.rgd.wear_flat_length"]
    assert loaded.sections == config_mod.load(paper.config_path(Options(out=tmp_path), "field")).sections
    header = written.read_text().split("\n\n", 1)[0]
    for needle in ("contact.stribeck_speed = ", "bounds [0.02, 0.5], log", "Objective ", "fig7_peak_ratio (target)",
                   "residuals", "Evaluations: 12 of a budget of 12", "Command: drill-sim study paper --calibrate field",
                   "Date: "):
        assert needle in header, needle
    # a re-run (after an interruption) replays the cache: the same result without one new run
    calls.clear()
    again = calibrate.run(Options(out=tmp_path / "out"), request, log=lines.append, runner=runner)
    assert calls == [] and again.rigs[0].best is not None
    assert again.rigs[0].best.values == rig.best.values and all(e.cached for e in again.rigs[0].evaluations)


def test_an_interrupted_evaluation_stops_the_fit_and_writes_no_config(tmp_path: Path) -> None:
    def runner(rig: str, values: dict[str, float], duration: float):
        return _field_model(values), 0, True

    result = calibrate.run(Options(out=tmp_path), Request(rigs=("field",), budget=3), log=lambda _: None, runner=runner)
    assert result.interrupted and result.rigs == []
    assert not (tmp_path / "calibration" / "paper_field.yaml").exists()


# ------------------------------------------------------------------------------ hostile input


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--calibrate", "--budget", "0"], "--budget: '0' must be at least 1"),
        (["--calibrate", "--calibrate-duration", "nan"], "must be a positive number of seconds"),
        (["--calibrate", "moon"], "invalid choice: 'moon'"),
        (["--budget", "3"], "--budget needs --calibrate"),
        (["--field-fit", "contact.stribeck_speed=0.02:0.5"], "--field-fit needs --calibrate"),
        (["--calibrate", "--field-fit", "contact.stribek_speed=0.02:0.5"],
         "field rig: fit contact.stribek_speed: unknown parameter"),
        (["--calibrate", "--field-fit", "contact.stribeck_speed=0.5:0.02"], "the bounds must be finite with LOW < HIGH"),
        (["--calibrate", "--field-fit", "contact.stribeck_speed=0.1:inf"], "the bounds must be finite with LOW < HIGH"),
        (["--calibrate", "--field-fit", "contact.stribeck_speed=a:b"], "the bounds must be numbers"),
        (["--calibrate", "--field-fit", "contact.stribeck_speed"], "expected KEY=LOW:HIGH"),
        (["--calibrate", "--field-fit", "contact.kinetic_friction=0.1:0.5"],
         "the bound 0.5 is not a valid value (contact: static_friction 0.35 must be >= kinetic_friction 0.5)"),
        (["--calibrate", "--field-fit", "contact.stribeck_speed=-1:0.5"], "the bound -1 is not a valid value"),
        (["--calibrate", "--field-fit", "bit.law=0:1"], "fit bit.law: not a number ('rgd')"),
        (["--calibrate", "--field-fit", "contact"], "expected KEY=LOW:HIGH"),
        (["--calibrate", "--field-fit", "contact=0:1"], "fit contact: unknown parameter"),
        (["--calibrate", "field", "--lab-fit", "damping.mass_coefficient=0:1"],
         "--lab-fit given but --calibrate field does not fit the lab rig"),
        (["--calibrate", "--field-fit", "damping.mass_coefficient=0:1", "--field-fit", "damping.mass_coefficient=0:2"],
         "a parameter is fitted twice"),
        (["--calibrate", *sum((["--lab-fit", f"{k}=0.1:0.2"] for k in (
            "damping.mass_coefficient", "damping.stiffness_coefficient", "bit.mass", "bit.inertia",
            "mud.density")), [])], "5 parameters to fit; at most 4"),
        (["--calibrate", "--field-set", "contact.kinetic_friction=5"], "field rig (default.yaml)"),
        (["--calibrate", "--lab-config", "/no/such.yaml"], "--lab-config /no/such.yaml: file not found"),
    ],
)
def test_bad_calibration_options_are_one_line_and_exit_2(tmp_path: Path, capsys, args: list[str], needle: str) -> None:
    from drill_sim.cli.main import main

    assert main(["study", "paper", *args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drill-sim: error: "), err
    assert needle in err, err
    assert not (tmp_path / "out" / "calibration" / "field").exists()  # refused before any evaluation


def test_a_budget_of_zero_is_refused_by_the_api_too(tmp_path: Path) -> None:
    with pytest.raises(calibrate.CalibrationError, match="--budget 0: at least 1 evaluation"):
        calibrate.run(Options(out=tmp_path), Request(rigs=("lab",), budget=0), runner=lambda *a: ([], 0, False))
    with pytest.raises(calibrate.CalibrationError, match="positive number of seconds"):
        calibrate.run(Options(out=tmp_path), Request(rigs=("lab",), duration=-math.inf),
                      runner=lambda *a: ([], 0, False))


# ------------------------------------------------------------------------------ one real evaluation


def test_one_real_evaluation_runs_the_rigs_sweeps_and_writes_a_config_that_loads(tmp_path: Path) -> None:
    out = tmp_path / "study"
    lines: list[str] = []
    options = Options(out=out, workers=1, overrides={"field": ("sections.0.length=200",)})
    result = calibrate.run(options, Request(rigs=("field",), budget=1, duration=0.3), log=lines.append)
    assert not result.interrupted
    assert any("calibrate field: evaluation 1/1: contact.stribeck_speed=0.1 bit.rgd.wear_flat_length=0.006 -> "
               "objective " in line for line in lines), lines
    [evaluation] = [d for d in (out / "calibration" / "field").iterdir() if d.is_dir()]
    assert sorted(d.name for d in (evaluation / "sweeps").iterdir()) == ["field_load", "field_speed"]  # the rig's sweeps
    [rig] = result.rigs
    assert rig.best is not None and rig.best.failed_cases == 0 and math.isfinite(rig.best.objective)
    assert set(rig.best.checks) == {c.key for c in calibrate.rig_checks("field")}
    ratios = rig.best.checks["fig7_peak_ratio"]["ours"]
    assert len(ratios) == 6 and all(r is not None and r > 0 for r in ratios)  # scored on the real cases
    fitted = out / "calibration" / "paper_field.yaml"
    assert rig.config_path == fitted and f"--field-config {fitted}" in calibrate.text(result)
    text = fitted.read_text()
    assert "Also set (--field-set): sections.0.length=200" in text
    assert re.search(r"; [0-4] of 4 targets pass at 0.3 s per case", text), text
    loaded = config_mod.load(fitted)  # what drill-sim run --config does with it
    assert loaded.sections[0].length == 200 and loaded.contact.stribeck_speed == 0.1


def test_the_result_is_the_evaluation_passing_most_targets_then_the_lowest_objective() -> None:
    from types import SimpleNamespace

    near_misses = SimpleNamespace(targets_passed=(2, 4), objective=0.23)  # the surrogate's favourite
    clear = SimpleNamespace(targets_passed=(3, 4), objective=0.34)
    worse = SimpleNamespace(targets_passed=(3, 4), objective=0.50)
    assert calibrate.best_of([near_misses, worse, clear]) is clear
    assert calibrate.best_of([near_misses]) is near_misses
    assert calibrate.best_of([]) is None
