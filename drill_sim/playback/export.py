"""``drill-sim bag export``: one CSV or Parquet file per topic, for notebooks; or a LAS log.

Each CSV/Parquet file has ``time`` [s] (the bag's log time) and one column per field; lateral
station fields become ``radial_0 .. radial_<n-1>`` etc. The config topic is also written as
``config.yaml``. Parquet needs ``pyarrow`` (``pip install drill_sim[export]``), imported only
when asked for. ``las`` writes one LAS 2.0 time log for drilling software
(:mod:`drill_sim.playback.las`).

An output that cannot be written is a one-line :class:`~drill_sim.errors.ExportError`.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from drill_sim.errors import ExportError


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
    """Write the topics of the recording at ``path`` into directory ``out``; returns the files.

    ``fmt`` is ``csv``, ``parquet`` or ``las`` (one log file: ``out`` may then name it,
    ``*.las``; ``topics`` does not apply).
    """
    if fmt not in FORMATS:
        raise ValueError(fmt)
    if fmt == "las":
        if topics:
            raise ExportError("--topics does not apply to --las (the log holds the drill/state channels)")
        from drill_sim.playback.las import write_las

        return [write_las(path, out)]
    pa, pq = _pyarrow() if fmt == "parquet" else (None, None)
    from drill_sim.io.reader import read_bag

    series = read_bag(path, topics)
    try:
        return _write_tables(series, Path(out), fmt, pa, pq)
    except OSError as err:
        where = err.filename or out
        raise ExportError(f"{where}: cannot write the export ({err.strerror or err})") from None


FORMATS = ("csv", "parquet", "las")


def _pyarrow() -> tuple[Any, Any]:
    """pyarrow and pyarrow.parquet, imported only when Parquet is asked for (a 40 MB wheel)."""
    try:
        import pyarrow
        import pyarrow.parquet
    except ImportError:
        raise ExportError("--parquet needs pyarrow: pip install 'drill_sim[export]' (or use --csv)") from None
    return pyarrow, pyarrow.parquet


def _write_tables(series: dict[str, Any], directory: Path, fmt: str, pa: Any, pq: Any) -> list[Path]:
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
