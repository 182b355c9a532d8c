"""``drill-sim bag export``: one CSV or Parquet file per topic, for notebooks.

Each file has ``time`` [s] (the bag's log time) and one column per field; lateral station
fields become ``radial_0 .. radial_<n-1>`` etc. The config topic is also written as
``config.yaml``. Parquet needs ``pyarrow`` (``pip install drill_sim[export]``), imported only
when asked for.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from drill_sim.io.errors import BagError


def _columns(series: Any) -> dict[str, np.ndarray]:
    cols: dict[str, np.ndarray] = {"time": series.time}
    for name, values in series.fields.items():
        values = np.asarray(values)
        if values.ndim == 2:
            for j in range(values.shape[1]):
                cols[f"{name}_{j}"] = values[:, j]
        else:
            cols[name] = values
    return cols


def export(path: str | os.PathLike[str], out: str | os.PathLike[str], fmt: str = "csv",
           topics: Iterable[str] | None = None, progress: bool = False) -> list[Path]:
    """Write the topics of the recording at ``path`` into directory ``out``; returns the files."""
    if fmt not in ("csv", "parquet"):
        raise ValueError(fmt)
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise BagError("--parquet needs pyarrow: pip install 'drill_sim[export]' (or use --csv)") from None
    from drill_sim.io.reader import read_bag

    series = read_bag(path, topics)
    directory = Path(out)
    directory.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name, s in sorted(series.items()):
        stem = name.replace("/", "__")
        cols = _columns(s)
        if s.msgtype.endswith("/String") and len(s):
            cfg = directory / f"{stem}.yaml"
            cfg.write_text(str(s.value[0]), encoding="utf-8")
            written.append(cfg)
        if fmt == "csv":
            file = directory / f"{stem}.csv"
            with open(file, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f, lineterminator="\n")
                keys = list(cols)
                w.writerow(keys)
                w.writerows(zip(*(cols[k].tolist() for k in keys)))
        else:
            file = directory / f"{stem}.parquet"
            table = pa.table({k: (v.tolist() if v.dtype == object else v) for k, v in cols.items()})
            pq.write_table(table, file)
        written.append(file)
    return written
