"""Where a sweep's results live: one small JSON file per finished case, merged into one table.

Layout of ``OUT/``::

    cases/<case_id>.json   one per finished case, written atomically (temporary file + rename)
                           the moment its result arrives: a Ctrl-C, a lost worker or a killed
                           client loses no finished case
    results.parquet        the table: one row per case of the spec, in design order
    results.csv            the same, with --csv
    bags/<case_id>/        recordings of the cases the spec keeps (keep_bags)
    figures/               drill-sim sweep --plot

The table is rebuilt from ``cases/`` at the end of every run, including an interrupted one,
so it always shows everything finished so far. Its columns: ``index``, ``repeat``,
``case_id``, one column per axis (named by the axis key, values as given: ``drive_rpm`` in
rev/min, ``wob`` in N, config keys in SI), ``status`` (ok | diverged | error | lost; not yet
run: absent), ``error`` (the one-line message), ``wall_time`` [s] (the case on its worker),
``worker``, ``bag``, then the spec's metrics (SI, as ``drill-sim analyze --json``).
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from .case import FINAL, OK, Case

INPUT_COLUMNS = ("index", "repeat", "case_id")
STATUS_COLUMNS = ("status", "error", "wall_time", "worker", "bag")
INTEGER_METRICS = ("stick_cycles",)


class Store:
    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.cases_dir = self.out / "cases"
        self.table_path = self.out / "results.parquet"
        self.csv_path = self.out / "results.csv"
        self.bag_dir = self.out / "bags"
        self.figure_dir = self.out / "figures"

    def rows(self) -> dict[str, dict[str, Any]]:
        """Every finished case on disk, by case id (an unreadable part file counts as not run)."""
        rows = {}
        if self.cases_dir.is_dir():
            for path in self.cases_dir.glob("*.json"):
                try:
                    row = json.loads(path.read_text())
                except (OSError, ValueError):
                    continue
                if isinstance(row, dict) and row.get("case_id") == path.stem:
                    rows[path.stem] = row
        return rows

    def write(self, row: dict[str, Any]) -> None:
        """Store one finished case atomically."""
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=self.cases_dir, prefix=".", suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump(row, f, allow_nan=False)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.cases_dir / f"{row['case_id']}.json")

    def pending(self, cases: Iterable[Case], keep_bags: Any) -> list[Case]:
        """The cases still to run: not done, lost, or missing a bag the spec keeps.

        With ``keep_bags: failed`` a case that failed without a bag is run again with one (the
        simulator is deterministic, so the bag shows the same failure).
        """
        from dataclasses import replace

        rows = self.rows()
        todo = []
        for case in cases:
            row = rows.get(case.case_id)
            if row is None or row.get("status") not in FINAL:
                todo.append(case)
            elif case.bag is not None and not _bag_exists(row):
                todo.append(case)
            elif keep_bags == "failed" and row["status"] != OK and not _bag_exists(row):
                todo.append(replace(case, bag=str(self.bag_dir / case.case_id)))
        return todo

    def merge(self, cases: list[Case], axis_keys: tuple[str, ...], metrics: tuple[str, ...], csv: bool = False) -> int:
        """Write the table of ``cases`` from the part files; returns the number of rows."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        rows = self.rows()
        found = [(case, rows[case.case_id]) for case in cases if case.case_id in rows]
        columns: dict[str, pa.Array] = {
            "index": pa.array([c.index for c, _ in found], pa.int64()),
            "repeat": pa.array([c.repeat for c, _ in found], pa.int64()),
            "case_id": pa.array([c.case_id for c, _ in found], pa.string()),
        }
        for key in axis_keys:
            kind = _input_type([c.inputs.get(key) for c in cases])
            values = [c.inputs.get(key) for c, _ in found]
            if kind == pa.string():
                values = [None if v is None else str(v) for v in values]
            columns[key] = pa.array(values, kind)
        columns["status"] = pa.array([r.get("status") for _, r in found], pa.string())
        columns["error"] = pa.array([r.get("error") for _, r in found], pa.string())
        columns["wall_time"] = pa.array([r.get("wall_time") for _, r in found], pa.float64())
        columns["worker"] = pa.array([r.get("worker") for _, r in found], pa.string())
        columns["bag"] = pa.array([r.get("bag") for _, r in found], pa.string())
        for name in metrics:
            kind = pa.int64() if name in INTEGER_METRICS else pa.float64()
            columns[name] = pa.array([(r.get("metrics") or {}).get(name) for _, r in found], kind)
        table = pa.table(columns)
        self.out.mkdir(parents=True, exist_ok=True)
        _atomic(self.table_path, lambda p: pq.write_table(table, p))
        if csv:
            import pyarrow.csv as pacsv

            _atomic(self.csv_path, lambda p: pacsv.write_csv(table, p))
        return table.num_rows


def read_table(path: Path) -> dict[str, list[Any]]:
    """The table as plain columns (name -> list; missing values None)."""
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pydict()


def _input_type(values: list[Any]):  # -> pa.DataType
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.bool_()
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.float64()
    return pa.string()


def _bag_exists(row: dict[str, Any]) -> bool:
    bag = row.get("bag")
    return isinstance(bag, str) and bool(bag) and Path(bag).is_dir() and any(Path(bag).glob("*.mcap"))


def _atomic(path: Path, write) -> None:  # noqa: ANN001
    tmp = path.with_name(f".{path.name}.tmp")
    write(str(tmp))
    os.replace(tmp, path)
