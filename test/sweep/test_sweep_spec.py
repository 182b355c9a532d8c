"""Sweep specs, designs and single cases, without Dask: hostile specs get one line naming the key."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from drill_sim.analysis.rundata import from_bag
from drill_sim.analysis.windows import analyze
from drill_sim.sweep import sampling, spec
from drill_sim.sweep.case import DIVERGED, OK, controller_gains, run_case
from drill_sim.sweep.spec import SpecError

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["sections.0.length=200"]  # the default rig with a 500 m string


def write_spec(tmp_path: Path, data: dict | str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


def base_spec(**top) -> dict:
    data = {"base": {"config": "default.yaml", "set": SHORT}, "duration": 1.0,
            "axes": [{"key": "drive_rpm", "values": [30, 60]}]}
    data.update(top)
    return data


@pytest.mark.parametrize(
    ("data", "needles"),
    [
        (base_spec(axes=[{"key": "drive_rpm", "valuez": [1]}]), ("axes[0].valuez", "unknown key")),
        (base_spec(durashun=3), ("durashun", "unknown key")),
        (base_spec(duration="fast"), ("duration", "number")),
        (base_spec(repeats=0), ("repeats", "greater than or equal to 1")),
        (base_spec(axes=[{"key": "drive_rpm", "values": []}]), ("axes[0]", "empty axis")),
        (base_spec(axes=[{"key": "drive_rpm", "range": [150, 15], "count": 3}]), ("axes[0]", "low < high")),
        (base_spec(axes=[{"key": "drive_rpm", "range": [15, 150]}]), ("axes[0].count", "grid")),
        (base_spec(sampling={"method": "sobol"}), ("sampling.method", "grid")),
        (base_spec(sampling={"method": "lhs", "samples": 4}), ("sampling.method", "range axis")),
        (base_spec(sampling={"method": "lhs"}, axes=[{"key": "wob", "range": [1e4, 2e4]}]), ("sampling.samples",)),
        (base_spec(axes=[{"key": "top_drive.inertai", "values": [1.0]}]), ("axes[0].key", "top_drive.inertai", "not a config key")),
        (base_spec(axes=[{"key": "drive_rpm", "values": [30, 9000]}]), ("axes[0]", "max_speed")),
        (base_spec(axes=[{"key": "controller", "values": ["stiff_pi", "magic"]}]), ("axes[0].values", "magic")),
        (base_spec(axes=[{"key": "controller", "values": ["stiff_pi", "soft_torque"]},
                         {"key": "controller.kp_factor", "values": [0.5]}]), ("controller.kp_factor", "stiff_pi")),
        (base_spec(metrics=["severity", "wobble"]), ("metrics", "wobble")),
        (base_spec(score_from=5.0), ("score_from", "before the end")),
        (base_spec(axes=[{"key": "contact.kinetic_friction", "values": [0.2, 0.5]}]),
         ("case 1", "contact.kinetic_friction=0.5", "static_friction")),
        (base_spec(axes=[{"key": "bit.blades", "values": ["many"]}]), ("case 0", "bit.blades")),
        (base_spec(base={"config": "nope.yaml"}), ("base.config", "nope.yaml", "not found")),
        (base_spec(axes=[{"key": "schedule", "values": ["none", "missing.csv"]}]), ("axes[0].values[1]", "missing.csv")),
        (base_spec(keep_bags=[7]), ("keep_bags", "case 7")),
        (base_spec(plots=[{"kind": "map", "x": "drive_rpm", "y": "wob"}]), ("plots[0].y", "wob", "not an axis")),
        ({"axes": 3}, ("axes", "valid list")),
        ("axes: [1, 2\n", ("not valid YAML",)),
        ("- just a list\n", ("a sweep spec is a mapping",)),
    ],
)
def test_hostile_specs_are_refused_with_one_line_naming_the_key(tmp_path: Path, data, needles) -> None:
    path = write_spec(tmp_path, data)
    with pytest.raises(SpecError) as err:
        spec.load(path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(path)), message
    for needle in needles:
        assert needle in message, message


def test_missing_spec_file(tmp_path: Path) -> None:
    with pytest.raises(SpecError, match="nope.yaml: sweep spec not found"):
        spec.load(tmp_path / "nope.yaml")


def test_cli_reports_a_bad_spec_in_one_line_and_exit_2(tmp_path: Path) -> None:
    path = write_spec(tmp_path, base_spec(axes=[{"key": "drive_rpm", "values": []}]))
    proc = subprocess.run([sys.executable, "-m", "drill_sim", "sweep", str(path), "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("drill-sim: error: ")
    assert "axes[0]" in proc.stderr and "empty axis" in proc.stderr
    assert not (tmp_path / "out").exists()  # refused before anything started


def test_stock_specs_are_valid() -> None:
    for path in sorted((ROOT / "config/sweeps").glob("*.yaml")):
        sweep = spec.load(path)
        assert sweep.cases(), path


# ------------------------------------------------------------------------------ designs


def test_grid_crosses_the_axes_first_slowest() -> None:
    axes = [sampling.AxisDesign("a", values=(1, 2)), sampling.AxisDesign("b", low=10.0, high=30.0, count=3)]
    points = sampling.design(axes)
    assert [(p.values["a"], p.values["b"]) for p in points] == [
        (1, 10.0), (1, 20.0), (1, 30.0), (2, 10.0), (2, 20.0), (2, 30.0)]
    log = sampling.AxisDesign("c", low=1.0, high=100.0, count=3, log=True).grid_values()
    assert log[0] == 1.0 and log[1] == pytest.approx(10.0) and log[2] == 100.0


def test_latin_hypercube_is_stratified_seeded_and_shared_by_the_grid() -> None:
    axes = [sampling.AxisDesign("controller", values=("x", "y")),
            sampling.AxisDesign("mu", low=0.1, high=0.3), sampling.AxisDesign("e", low=1e7, high=1e9, log=True)]
    points = sampling.design(axes, "lhs", samples=20, seed=3)
    again = sampling.design(axes, "lhs", samples=20, seed=3)
    other = sampling.design(axes, "lhs", samples=20, seed=4)
    assert [p.values for p in points] == [p.values for p in again]
    assert [p.values for p in points] != [p.values for p in other]
    x = [p.values for p in points if p.values["controller"] == "x"]
    y = [p.values for p in points if p.values["controller"] == "y"]
    assert [(v["mu"], v["e"]) for v in x] == [(v["mu"], v["e"]) for v in y]  # common samples
    strata = np.floor((np.array([v["mu"] for v in x]) - 0.1) / 0.2 * 20).astype(int)
    assert sorted(strata) == list(range(20))  # one sample in each twentieth of the range
    log_strata = np.floor(np.log(np.array([v["e"] for v in x]) / 1e7) / math.log(100.0) * 20).astype(int)
    assert sorted(log_strata) == list(range(20))
    replicated = sampling.design(axes, "lhs", samples=20, seed=3, repeats=2)
    assert len(replicated) == 80 and replicated[0].values != replicated[40].values  # repeat 1: seed 4
    assert [p.values for p in replicated[40:]] == [p.values for p in other]


def test_random_sampling_stays_in_range() -> None:
    points = sampling.design([sampling.AxisDesign("mu", low=0.1, high=0.3)], "random", samples=200, seed=0)
    mu = np.array([p.values["mu"] for p in points])
    assert mu.min() >= 0.1 and mu.max() < 0.3 and np.ptp(mu) > 0.15


def test_case_ids_are_stable_and_follow_the_inputs(tmp_path: Path) -> None:
    sweep = spec.load(write_spec(tmp_path, base_spec(axes=[{"key": "drive_rpm", "values": [30, 60]}])))
    ids = [c.case_id for c in sweep.cases()]
    assert len(set(ids)) == 2 and ids == [c.case_id for c in spec.load(sweep.path).cases()]
    wider = spec.load(write_spec(tmp_path, base_spec(axes=[{"key": "drive_rpm", "values": [15, 30, 60]}]), "b.yaml"))
    assert [c.case_id for c in wider.cases()][1:] == ids  # an added value leaves the other cases' ids alone


def test_controller_gains_come_from_the_controllers() -> None:
    assert controller_gains("stiff_pi") == ("kp", "ki")
    assert "kp_factor" in controller_gains("soft_torque") and "stick_slip_frequency" in controller_gains("soft_torque")
    assert {"gain", "max_correction"} <= set(controller_gains("ztorque"))


# ------------------------------------------------------------------------------ one case, in process


def test_a_controlled_case_scores_like_drill_sim_analyze_on_its_bag(tmp_path: Path) -> None:
    """A controller case with a bag, a static-WOB axis and a formation change (the scenario's)."""
    scenario = write_spec(tmp_path, {
        "config": str(ROOT / "config/default.yaml"), "set": SHORT, "duration": 2.0, "score_from": 0.0,
        "commands": [{"time": 0, "top_drive_speed": 4.0}, {"time": 1.0, "hook_load": 960000.0}],
        "formation": [{"time": 1.2, "set": {"bit.rgd.intrinsic_specific_energy": 1.6e8}}],
    }, "scenario.yaml")
    sweep = spec.load(write_spec(tmp_path, {
        "base": {"scenario": scenario.name, "controller": "soft_torque", "gains": {"kp_factor": 2.0}},
        "axes": [{"key": "wob", "values": [90e3]}], "keep_bags": "all",
    }))
    case = sweep.cases(tmp_path / "bags")[0]
    assert case.duration == 2.0 and case.formation and case.gains == {"kp_factor": 2.0}
    row = run_case(case)
    assert row["status"] == OK, row["error"]
    bag = Path(row["bag"])
    whole = analyze(from_bag(bag)).whole
    for key, value in row["metrics"].items():
        expected = whole[key]
        if value is None:
            assert expected is None or not math.isfinite(expected), key
        else:
            assert value == pytest.approx(expected, rel=1e-9, abs=1e-12), key
    assert row["metrics"]["wob_mean"] > 0 and 3.5 < row["metrics"]["drive_speed_mean"] < 4.5  # rad/s, SI
    assert row["inputs"] == {"wob": 90e3}


def test_the_wob_axis_sets_the_static_weight_on_bit(tmp_path: Path) -> None:
    from drill_sim.config import from_mapping
    from drill_sim.sweep.case import static_wob_rig

    sweep = spec.load(write_spec(tmp_path, base_spec(axes=[{"key": "wob", "values": [40e3, 120e3]}])))
    for case in sweep.cases():
        sim = static_wob_rig(from_mapping(case.config), case.wob)
        assert sim.equilibrium.wob == pytest.approx(case.wob, rel=1e-6)
    with pytest.raises(Exception, match="wob: 1e\\+07 N is more than the string"):
        static_wob_rig(from_mapping(sweep.cases()[0].config), 1e7)


def test_a_diverging_case_is_a_row_with_its_error(tmp_path: Path) -> None:
    # two Newton iterations cannot reach a relative residual of 1e-9: the first step fails
    diverging = base_spec(base={"config": "default.yaml", "set": [*SHORT, "solver.tolerance=1e-9"]},
                          axes=[{"key": "solver.max_iterations", "values": [2]}])
    sweep = spec.load(write_spec(tmp_path, diverging))
    row = run_case(sweep.cases()[0])
    assert row["status"] == DIVERGED and "did not converge" in row["error"] and row["metrics"] == {}
    assert row["wall_time"] > 0


def test_an_axis_the_schedule_overrides_from_the_start_is_refused(tmp_path: Path) -> None:
    write_spec(tmp_path, "commands:\n  - {time: 0, top_drive_rpm: 40}\n", "drive.yaml")
    path = write_spec(tmp_path, base_spec(base={"config": "default.yaml", "set": SHORT, "schedule": "drive.yaml"}))
    with pytest.raises(SpecError, match=r"case 0: drive_rpm would have no effect: .*drive.yaml sets top_drive_speed"):
        spec.load(path)


def test_a_control_rate_off_the_time_step_is_refused(tmp_path: Path) -> None:
    path = write_spec(tmp_path, base_spec(base={"config": "default.yaml", "set": SHORT, "controller": "stiff_pi",
                                                "control_rate": 300.0}))
    with pytest.raises(SpecError, match=r"base.control_rate: 300 Hz is not a whole number of time steps of 0.002 s"):
        spec.load(path)


def test_the_store_keeps_rows_and_knows_what_is_left(tmp_path: Path) -> None:
    """Part files -> pending cases (lost ones again; bags for failed ones with keep_bags: failed) -> table."""
    from drill_sim.sweep.store import Store, read_table

    sweep = spec.load(write_spec(tmp_path, base_spec(
        axes=[{"key": "drive_rpm", "values": [30, 60, 90]}], keep_bags="failed", metrics=["severity", "stick_cycles"])))
    store = Store(tmp_path / "out")
    cases = sweep.cases(store.bag_dir)
    assert all(c.bag is None for c in cases)
    store.write({"case_id": cases[0].case_id, "status": "ok", "metrics": {"severity": 1.5, "stick_cycles": 3}})
    store.write({"case_id": cases[1].case_id, "status": "diverged", "error": "Newton ...", "metrics": {}})
    store.write({"case_id": cases[2].case_id, "status": "lost", "error": "KilledWorker: ...", "metrics": {}})
    (store.cases_dir / "garbage.json").write_text("{not json")  # a torn file counts as not run
    todo = store.pending(cases, sweep.spec.keep_bags)
    assert [c.index for c in todo] == [1, 2]
    assert todo[0].bag == str(store.bag_dir / cases[1].case_id) and todo[1].bag is None
    assert store.merge(cases, sweep.axis_keys, sweep.metrics, csv=True) == 3
    table = read_table(store.table_path)
    assert table["status"] == ["ok", "diverged", "lost"] and table["drive_rpm"] == [30.0, 60.0, 90.0]
    assert table["severity"] == [1.5, None, None] and table["stick_cycles"] == [3, None, None]
    assert store.csv_path.read_text().splitlines()[0].startswith('"index","repeat","case_id","drive_rpm","status"')


@pytest.mark.parametrize(("args", "needle"), [
    (["--workers", "0"], "--workers"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "not allowed with argument"),
])
def test_bad_sweep_arguments_are_one_line(tmp_path: Path, args: list[str], needle: str) -> None:
    proc = subprocess.run([sys.executable, "-m", "drill_sim", "sweep", str(tmp_path / "s.yaml"), *args],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and needle in proc.stderr, proc.stderr
