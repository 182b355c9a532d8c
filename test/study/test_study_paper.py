"""drill-sim study paper: the reference table, the scoring of each check kind, one tiny real study.

The end-to-end test runs the whole study on a real one-worker LocalCluster with 0.3 s per case,
the field string shortened to 500 m and the lab rig made to fail (two Newton iterations cannot
reach 1e-12), so it checks the report of good and of failed cases in one short run.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drill_sim.study import paper, reference
from drill_sim.study.paper import CheckResult, Point, SweepResult, evaluate
from drill_sim.study.reference import BY_SWEEP, CHECKS, SWEEPS, Check

ROOT = Path(__file__).resolve().parents[2]
FIELD_SHORT = ["--field-set", "sections.0.length=200"]
LAB_DIVERGING = ["--lab-set", "solver.tolerance=1e-12", "--lab-set", "solver.max_iterations=2"]


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "drill_sim", "study", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


# ------------------------------------------------------------------------ the reference table


def test_the_papers_numbers_are_one_table_with_their_figures() -> None:
    assert [s.key for s in SWEEPS] == ["field_speed", "field_load", "lab_speed", "lab_load"]
    assert BY_SWEEP["field_speed"].paper_values == (17.9, 35.7, 53.6, 74.4, 89.3, 107.1)
    assert BY_SWEEP["field_load"].values == pytest.approx((44.5e3, 98e3, 133.5e3, 178e3, 222.5e3, 267e3))
    assert BY_SWEEP["field_load"].drive_rpm == 35.7 and BY_SWEEP["lab_load"].drive_rpm == 100.0
    assert BY_SWEEP["lab_load"].values == pytest.approx((4.903325, 14.709975, 24.516625))
    by_key = {c.key: c for c in CHECKS}
    assert len(by_key) == len(CHECKS)
    assert by_key["fig7_peak_ratio"].paper == (4.8, 4.0, 3.7, 2.6, 2.43, 2.4)
    assert by_key["fig7_peak_ratio"].tolerance == 0.15
    assert by_key["fig15_stick_time"].paper == (11.5, 13.6, 14.3) and by_key["fig15_stick_time"].tolerance == 0.20
    assert by_key["fig8_peak_flat"].tolerance == 0.20
    assert by_key["fig12_real_sticks"].tolerance == 0.2 and by_key["fig12_real_sticks"].points == (0,)
    for check in CHECKS:
        sweep = BY_SWEEP[check.sweep]
        assert check.figure.startswith("Fig ") and check.figure.split()[1] in sweep.figures.replace("-", " ")
        assert check.quantity in reference.QUANTITIES and check.statement and check.source
        if check.kind == "match":
            assert len(check.paper) == len(sweep.values), check.key
        if check.points is not None:
            assert all(0 <= i < len(sweep.values) for i in check.points)
    # issue 9's targets, each present
    assert {c.key for c in CHECKS if c.target} == {
        "fig7_peak_ratio", "fig7_ratio_falls", "fig8_peak_flat", "fig8_stick_rises", "fig12_real_sticks",
        "fig12_fades", "fig15_stick_time", "fig15_stick_rises"}


# ------------------------------------------------------------------------ scoring, each kind


def points(values: list[float | None], metric: str = "peak_ratio", labels: list[str] | None = None) -> list[Point]:
    out = []
    for i, v in enumerate(values):
        label = labels[i] if labels else f"p{i}"
        if v is None:
            out.append(Point(i, label, {"drive_rpm": float(i)}, "diverged", "did not converge at t = 0.1", {}, None))
        else:
            out.append(Point(i, label, {"drive_rpm": float(i)}, "ok", None, {metric: v, "stick_fraction": v}, None))
    return out


def sweep_of(key: str, pts: list[Point]) -> SweepResult:
    return SweepResult(BY_SWEEP[key], Path("spec.yaml"), Path("results.parquet"), Path("rig.yaml"), pts)


def check(key: str) -> Check:
    return next(c for c in CHECKS if c.key == key)


def test_match_passes_within_the_tolerance_and_fails_outside_it() -> None:
    # 4.8 * 1.15 = 5.52 passes, 4.0 * 0.84 = 3.36 fails, a diverged case fails with its error
    result = evaluate(check("fig7_peak_ratio"), sweep_of("field_speed", points([5.52, 3.36, 3.7, None, 2.43, 2.4])))
    assert [r["pass"] for r in result.rows] == [True, False, True, False, True, True]
    assert not result.passed
    assert result.rows[0]["paper"] == 4.8 and result.rows[0]["tolerance"] == 0.15 and result.rows[0]["ours"] == 5.52
    assert "diverged" in result.rows[3]["note"] and "did not converge" in result.rows[3]["note"]
    exact = evaluate(check("fig7_peak_ratio"), sweep_of("field_speed", points([4.8, 4.0, 3.7, 2.6, 2.43, 2.4])))
    assert exact.passed and len(exact.rows) == 6


def test_a_trend_passes_only_when_strictly_monotone() -> None:
    falling = check("fig7_ratio_falls")
    assert evaluate(falling, sweep_of("field_speed", points([5, 4, 3, 2.5, 2.4, 2.3]))).passed
    flat_step = evaluate(falling, sweep_of("field_speed", points([5, 4, 4, 2.5, 2.4, 2.3])))
    assert not flat_step.passed and "p1 -> p2" in flat_step.rows[0]["note"]
    rising = evaluate(falling, sweep_of("field_speed", points([1, 2, 3, 4, 5, 6])))
    assert not rising.passed and len(rising.rows) == 1 and rising.rows[0]["ours"] == [1, 2, 3, 4, 5, 6]
    missing = evaluate(falling, sweep_of("field_speed", points([5, 4, None, 2.5, 2.4, 2.3])))
    assert not missing.passed and "diverged" in missing.rows[0]["note"]


def test_flat_is_within_the_tolerance_of_the_sweeps_mean() -> None:
    rad_s = 60.0 / (2 * np.pi)  # the check reads bit_speed_max in rpm
    ok = evaluate(check("fig8_peak_flat"), sweep_of("field_load", points([v / rad_s for v in (90, 100, 110, 100, 95, 105)],
                                                                         "bit_speed_max")))
    assert ok.passed and ok.rows[1]["ours"] == pytest.approx(100.0)
    doubled = evaluate(check("fig8_peak_flat"), sweep_of("field_load", points([5.8, 7, 8, 10, 12, 13.2], "bit_speed_max")))
    assert [r["pass"] for r in doubled.rows] == [False, False, True, True, False, False]  # mean 9.33


def test_at_least_reads_the_stick_phases_of_the_bag() -> None:
    pts = points([0.0, 0.0, 0.0], "severity")
    pts[0].stick_phases = np.array([[30.0, 30.5], [32.0, 32.3], [34.0, 34.1]])  # median 0.3 s
    result = evaluate(check("fig12_real_sticks"), sweep_of("lab_speed", pts))
    assert result.passed and result.rows[0]["ours"] == pytest.approx(0.3) and "3 stick phases" in result.rows[0]["note"]
    pts[0].stick_phases = np.array([[30.0, 30.05], [31.0, 31.5], [32.0, 32.1]])  # median 0.1 s
    assert not evaluate(check("fig12_real_sticks"), sweep_of("lab_speed", pts)).passed
    pts[0].stick_phases = None  # the bag could not be read
    assert not evaluate(check("fig12_real_sticks"), sweep_of("lab_speed", pts)).passed


def test_fading_needs_a_severity_below_one_and_below_the_first_speeds() -> None:
    fading = check("fig12_fades")
    assert evaluate(fading, sweep_of("lab_speed", points([2.0, 1.5, 0.4], "severity"))).passed
    assert not evaluate(fading, sweep_of("lab_speed", points([2.0, 1.5, 1.1], "severity"))).passed
    assert not evaluate(fading, sweep_of("lab_speed", points([0.3, 0.5, 0.4], "severity"))).passed
    assert not evaluate(fading, sweep_of("lab_speed", points([None, 1.5, 0.4], "severity"))).passed


def test_lab_stick_time_is_compared_per_stated_record_length() -> None:
    # stick fraction 0.4 over any scored window is 0.4 x 30 s = 12 s of a 30 s record
    result = evaluate(check("fig15_stick_time"), sweep_of("lab_load", points([0.4, 0.45, 0.5], "stick_fraction")))
    assert [r["ours"] for r in result.rows] == pytest.approx([12.0, 13.5, 15.0])
    assert result.passed and reference.LAB_RECORD_LENGTH == 30.0


def test_an_interrupted_study_reports_the_cases_not_run_as_failed(tmp_path: Path) -> None:
    from drill_sim.study import report

    options = paper.Options(out=tmp_path / "paper", duration=0.3, overrides={"field": ("sections.0.length=200",)})
    prepared = paper.prepare(options)  # the specs written and validated; nothing run (as after an early Ctrl-C)
    sweeps = paper.collect(prepared)
    assert [p.status for s in sweeps for p in s.points] == ["not run"] * 18
    checks = [evaluate(c, next(s for s in sweeps if s.definition.key == c.sweep)) for c in CHECKS]
    assert not any(c.passed for c in checks)
    assert all(r["ours"] is None for r in checks[0].rows) and "not run" in checks[0].rows[0]["note"]
    result = paper.StudyResult(options, sweeps, checks, interrupted=True, ran=0, wall_time=0.0)
    paths = report.write(result)
    data = json.loads(paths["json"].read_text())
    assert data["interrupted"] and data["summary"]["passed"] == 0
    assert "interrupted" in paths["html"].read_text()


# ------------------------------------------------------------------------ the command, for real


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("study") / "paper"
    proc = cli("paper", "--out", str(out), "--duration", "0.3", "--workers", "1", "--no-progress",
               *FIELD_SHORT, *LAB_DIVERGING)
    return out, proc


def test_the_study_writes_a_report_and_json_with_every_point(tiny_study) -> None:
    out, proc = tiny_study
    assert proc.returncode == 0, proc.stderr
    data = json.loads((out / "study.json").read_text())
    assert data["options"]["duration"] == 0.3 and data["options"]["score_from"] == 0.15
    assert data["options"]["configs"] == {"field": "config/default.yaml", "lab": "config/lab_scale.yaml"}
    assert [s["key"] for s in data["sweeps"]] == ["field_speed", "field_load", "lab_speed", "lab_load"]
    assert [len(s["points"]) for s in data["sweeps"]] == [6, 6, 3, 3]
    for s in data["sweeps"]:
        for p in s["points"]:
            if s["rig"] == "field":  # the short string runs; its bag is kept and read
                assert p["status"] == "ok" and p["metrics"]["peak_ratio"] is not None, p
                assert (out / p["bag"]).is_dir() and p["stick_phases"] is not None
            else:  # the lab rig made to diverge: a failed case is a point with its error, not a crash
                assert p["status"] in ("diverged", "error") and p["error"] and p["bag"], p
    assert data["sweeps"][1]["points"][0]["inputs"] == {"drive_rpm": 35.7, "wob": 44500.0}
    assert [c["key"] for c in data["checks"]] == [c.key for c in CHECKS]
    rows = 0
    for c in data["checks"]:
        assert isinstance(c["pass"], bool) and c["figure"] and c["statement"] and c["criterion"]
        for r in c["points"]:
            assert set(r) >= {"input", "inputs", "ours", "paper", "tolerance", "pass"}
            assert isinstance(r["pass"], bool)
            rows += 1
        if c["sweep"].startswith("lab"):  # nothing to score on a diverged rig: every lab check fails
            assert not c["pass"] and all(r["ours"] is None or r["ours"] == [None] * 3 for r in c["points"])
    by_key = {c["key"]: c for c in data["checks"]}
    assert len(by_key["fig7_peak_ratio"]["points"]) == 6 and by_key["fig7_peak_ratio"]["points"][0]["paper"] == 4.8
    assert [r["input"] for r in by_key["fig7_peak_ratio"]["points"]][0] == "17.9 rpm"
    assert by_key["fig7_peak_ratio"]["points"][0]["ours"] == pytest.approx(
        data["sweeps"][0]["points"][0]["metrics"]["peak_ratio"])
    assert data["summary"]["points"] == rows and data["summary"]["checks"] == len(CHECKS)
    # the report: every check, every figure, and the summary line the terminal printed
    page = (out / "report.html").read_text()
    for c in CHECKS:
        assert c.key in page
    pngs = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert pngs == sorted(f"{s.key}_{kind}.png" for s in SWEEPS for kind in ("bit_speed", "checks"))
    for name in pngs:
        assert f"src='figures/{name}'" in page and (out / "figures" / name).stat().st_size > 10_000
    assert f"{data['summary']['passed']} of {len(CHECKS)} checks pass" in proc.stdout
    assert "fig15_stick_time" in proc.stdout and "report: " in proc.stdout
    table = (out / "checks.md").read_text().splitlines()
    assert len(table) == 2 + len(CHECKS) and [line.split(" | ")[1].split()[0] for line in table[2:]] == [c.key for c in CHECKS]
    # each sweep is an ordinary sweep spec, beside its table
    for s in data["sweeps"]:
        assert (out / s["spec"]).is_file() and (out / s["table"]).is_file()


def test_a_rerun_resumes_without_running_a_case(tiny_study) -> None:
    out, proc = tiny_study
    assert proc.returncode == 0, proc.stderr
    options = paper.Options(out=out, duration=0.3, overrides={"field": ("sections.0.length=200",),
                                                             "lab": ("solver.tolerance=1e-12", "solver.max_iterations=2")},
                            workers=1, progress=False)
    result = paper.run(options, log=lambda _: None)
    assert result.ran == 0 and not result.interrupted
    assert [len(s.points) for s in result.sweeps] == [6, 6, 3, 3]
    before = json.loads((out / "study.json").read_text())
    assert [isinstance(c, CheckResult) for c in result.checks] == [True] * len(CHECKS)
    assert [c.passed for c in result.checks] == [c["pass"] for c in before["checks"]]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["nope"], "invalid choice: 'nope'"),
        (["paper", "--duration", "-1"], "must be a positive number of seconds"),
        (["paper", "--duration", "nan"], "must be a positive number of seconds"),
        (["paper", "--duration", "inf"], "must be a positive number of seconds"),
        (["paper", "--workers", "0"], "must be at least 1"),
        (["paper", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
        (["paper", "--field-config", "/no/such/rig.yaml"], "--field-config /no/such/rig.yaml: file not found"),
        (["paper", "--lab-set", "top_drive.inertai=1"], "lab rig (lab_scale.yaml, Figs 12-13): --lab-set: top_drive.inertai: unknown key"),
        (["paper", "--field-set", "contact.kinetic_friction=5"], "field rig (default.yaml, Figs 6-7)"),
        (["paper", "--field-set", "sections.0.length=-1e9"], "--field-set: sections[0].length: Input should be greater than 0"),
    ],
)
def test_bad_study_options_are_one_line_and_exit_2(tmp_path: Path, capsys, args: list[str], needle: str) -> None:
    from drill_sim.cli.main import main

    assert main(["study", *args, "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drill-sim: error: "), err
    assert needle in err, err
    assert not (tmp_path / "out" / "study.json").exists()  # refused before anything ran


def test_the_command_exits_2_on_a_bad_option_in_a_real_process(tmp_path: Path) -> None:
    proc = cli("paper", "--duration", "0", "--out", str(tmp_path / "out"), timeout=120)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert "drill-sim: error: study: argument --duration: '0' must be a positive number of seconds" in proc.stderr
