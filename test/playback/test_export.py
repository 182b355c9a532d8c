"""``drill-sim bag export``: one CSV or Parquet file per topic, holding what the recording holds."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from drill_sim.cli.main import main


def test_bag_export_csv_and_parquet(recorded, tmp_path, capsys) -> None:
    bag, result, _ = recorded
    assert main(["bag", "export", str(bag), "--csv", "--out", str(tmp_path / "csv")]) == 0
    with open(tmp_path / "csv" / "drill__state.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(result.samples) and float(rows[-1]["time"]) == pytest.approx(3.0)
    for name in ("wob", "bit_speed", "regime"):  # the values themselves, to the last bit
        np.testing.assert_array_equal([float(r[name]) for r in rows], result.samples[name], err_msg=name)
    with open(tmp_path / "csv" / "lateral__state.csv") as f:
        header = f.readline()
    assert "radial_0" in header and "contact_force_4" in header
    assert (tmp_path / "csv" / "drill_sim__config.yaml").is_file()
    import pyarrow  # noqa: F401  (in the test extra)
    import pyarrow.parquet as pq

    assert main(["bag", "export", str(bag), "--parquet", "--out", str(tmp_path / "pq")]) == 0
    table = pq.read_table(tmp_path / "pq" / "drill__state.parquet")
    np.testing.assert_array_equal(table.column("bit_speed").to_numpy(), result.samples.bit_speed)
