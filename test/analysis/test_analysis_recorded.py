"""A recorded run: metrics from the bag equal those of the in-memory run; CLI outputs; resim; export."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from drill_sim.analysis import rundata, windows
from drill_sim.cli.main import main
from drill_sim.playback import resim


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == pytest.approx(b, rel=1e-12, abs=1e-12)


def test_bag_metrics_equal_in_memory_metrics(recorded) -> None:
    bag, summary, cfg = recorded
    from_bag = windows.analyze(rundata.from_bag(bag), window=1.0)
    in_memory = windows.analyze(rundata.from_summary(summary, cfg), window=1.0)
    lateral = {"peak_radial", "peak_contact_force", "contact_fraction"}  # Samples hold no lateral data
    for key, value in in_memory.whole.items():
        if key not in lateral:
            assert _same(from_bag.whole[key], value), key
    assert len(from_bag.windows) == len(in_memory.windows) == 5
    for wb, wm in zip(from_bag.windows, in_memory.windows):
        assert all(_same(wb[k], wm[k]) for k in wm), (wb, wm)
    assert len(from_bag.stations) == cfg.output.stations
    assert np.isfinite(from_bag.whole["mse"])  # bit radius from the recorded config
    assert from_bag.run.threshold == cfg.output.stick_speed


def test_cli_table_json_csv_plots_and_report(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    plots, html = tmp_path / "plots", tmp_path / "r.html"
    assert main(["analyze", str(bag), "--window", "1", "--plot", str(plots), "--report", str(html),
                 "--json", str(tmp_path / "m.json"), "--csv", str(tmp_path / "m.csv")]) == 0
    out = capsys.readouterr().out
    assert "stick-slip severity" in out and "rolling windows of 1 s" in out and "whirl" in out
    assert {p.name for p in plots.glob("*.png")} == {"speeds.png", "wob_tob.png", "surface_torque.png",
                                                      "spectrogram.png", "orbits.png"}
    page = html.read_text()
    assert page.count("data:image/png;base64,") == 5 and "stick-slip severity" in page
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["runs"][0]["whole"]["duration"] == pytest.approx(3.0)
    rows = list(csv.DictReader(io.StringIO((tmp_path / "m.csv").read_text())))
    assert {r["scope"] for r in rows} == {"whole", "station", "window"}
    assert main(["analyze", str(bag), "--json"]) == 0  # JSON on stdout, nothing else
    assert json.loads(capsys.readouterr().out)["definitions"]["severity"].startswith("(max - min)")


def test_two_bags_side_by_side(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    assert main(["analyze", str(bag), str(bag), "--json", "--window", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    names = [r["name"] for r in doc["runs"]]
    assert names == ["short", "short#2"]
    sev = next(r for r in doc["comparison"] if r["metric"] == "wob_mean")
    assert sev["delta_vs_first"]["short#2"] == 0.0
    assert main(["analyze", str(bag), str(bag), "--plot", str(tmp_path / "p")]) == 0
    assert "Δ short#2" in capsys.readouterr().out
    assert (tmp_path / "p" / "short#2" / "speeds.png").is_file()


def test_resim_of_an_unchanged_model_reproduces_the_recording(recorded, capsys) -> None:
    bag, summary, _ = recorded
    result = resim.resim(bag)
    assert result.samples == len(summary.samples)
    assert result.ok(0.0)  # deterministic: identical to the last bit
    assert all(e.max_abs == 0.0 for e in result.errors)
    assert main(["resim", str(bag), "--no-progress"]) == 0
    assert "reproduces the recording" in capsys.readouterr().out


def test_resim_reports_a_changed_parameter(recorded, capsys) -> None:
    bag, _, _ = recorded
    assert main(["resim", str(bag), "--no-progress", "--set", "bit.inertia=5", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert not doc["ok"] and max(e["relative"] for e in doc["errors"]) > 1e-6


def test_bag_export_csv_and_parquet(recorded, tmp_path, capsys) -> None:
    bag, summary, _ = recorded
    assert main(["bag", "export", str(bag), "--csv", "--out", str(tmp_path / "csv")]) == 0
    rows = list(csv.DictReader(open(tmp_path / "csv" / "drill__state.csv")))
    assert len(rows) == len(summary.samples) and float(rows[-1]["time"]) == pytest.approx(3.0)
    header = open(tmp_path / "csv" / "lateral__state.csv").readline()
    assert "radial_0" in header and "contact_force_4" in header
    assert (tmp_path / "csv" / "drill_sim__config.yaml").is_file()
    import pyarrow  # noqa: F401  (in the test extra)
    import pyarrow.parquet as pq

    assert main(["bag", "export", str(bag), "--parquet", "--out", str(tmp_path / "pq")]) == 0
    table = pq.read_table(tmp_path / "pq" / "drill__state.parquet")
    np.testing.assert_array_equal(table.column("bit_speed").to_numpy(), summary.samples.bit_speed)
