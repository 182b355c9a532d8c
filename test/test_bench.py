"""drill-sim bench --terms: the cost of issue 9's physics terms, measured against the rig with them off."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rigs import SHORT

from drill_sim import bench, config
from drill_sim.cli.main import main


def test_each_case_turns_on_its_term_and_only_it() -> None:
    base = config.load(None, SHORT)
    for name, case in bench.TERM_CASES:
        cfg = config.with_overrides(base, bench._term_overrides(base, case))
        assert (cfg.contact.stribeck_speed > 0) == ("Stribeck" in name)
        rheology = "bingham" if "Bingham" in name else "power_law" if "power-law" in name else "none"
        assert cfg.mud.rheology.value == rheology


def test_a_config_with_its_own_stribeck_speed_is_measured_with_it() -> None:
    base = config.load(None, [*SHORT, "contact.stribeck_speed=0.263"])
    on = config.with_overrides(base, bench._term_overrides(base, ("contact.stribeck_speed",)))
    off = config.with_overrides(base, bench._term_overrides(base, ()))
    assert on.contact.stribeck_speed == 0.263 and off.contact.stribeck_speed == 0.0


def test_terms_are_measured_at_the_rigs_speed_and_at_9_rad_s() -> None:
    base = config.load(None, [*SHORT, "top_drive.initial_speed_cmd=3.0"])
    figures = bench.measure_terms(base, seconds=0.05, repeats=1)
    assert [(f.drive_speed, f.case) for f in figures] == [(w, name) for w in (3.0, 9.0) for name, _ in bench.TERM_CASES]
    for speed in (3.0, 9.0):
        row = [f for f in figures if f.drive_speed == speed]
        assert row[0].relative_rtf == 1.0
        for f in row:
            assert f.relative_rtf == pytest.approx(row[0].step_us / f.step_us)
            assert f.real_time_factor == pytest.approx(1e6 * base.solver.time_step / f.step_us)
            assert f.iterations_per_step >= 1.0 and f.refactorisations >= 0


def test_bench_terms_prints_the_table_and_writes_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "terms.json"
    assert main(["bench", "--terms", "--seconds", "0.02", "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    figures = json.loads(out.read_text())["terms"]
    assert [f["case"] for f in figures] == [name for name, _ in bench.TERM_CASES]  # built-in rig: 9 rad/s only
    for f in figures:
        assert f"{f['case']:<20}" in printed


def test_bench_terms_refuses_a_zero_duration(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "--terms", "--seconds", "0"]) != 0
    err = capsys.readouterr().err
    assert "--seconds" in err and len(err.strip().splitlines()) == 1
