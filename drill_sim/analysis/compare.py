"""Several runs side by side: each metric per run, and each run's difference from the first.

The first run is the reference (controller A); for each later run the difference is
``run − reference`` in display units and, where the reference is non-zero, in percent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from .windows import METRICS, Analysis, Metric


@dataclass(frozen=True)
class Row:
    metric: Metric
    values: list[Any]  # SI, one per run
    deltas: list[float]  # SI, run k − run 0, for k >= 1
    percents: list[float]  # 100 (run k − run 0) / |run 0|

    def as_dict(self, names: list[str]) -> dict[str, Any]:
        return {
            "metric": self.metric.key,
            "unit": "SI",
            "values": dict(zip(names, [_json(v) for v in self.values])),
            "delta_vs_first": dict(zip(names[1:], [_json(v) for v in self.deltas])),
            "percent_vs_first": dict(zip(names[1:], [_json(v) for v in self.percents])),
        }


def _json(value: Any) -> Any:
    return None if isinstance(value, float) and not math.isfinite(value) else value


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(float(value))


def compare(analyses: list[Analysis]) -> list[Row]:
    """One :class:`Row` per metric of :data:`~.windows.METRICS`."""
    rows = []
    for metric in METRICS:
        values = [a.whole.get(metric.key, math.nan) for a in analyses]
        ref = values[0]
        deltas, percents = [], []
        for v in values[1:]:
            if _finite(v) and _finite(ref):
                d = float(v) - float(ref)
                deltas.append(d)
                percents.append(100.0 * d / abs(float(ref)) if float(ref) != 0 else math.nan)
            else:
                deltas.append(math.nan)
                percents.append(math.nan)
        rows.append(Row(metric, values, deltas, percents))
    return rows


def unique_names(analyses: list[Analysis]) -> list[str]:
    """Run names, made unique (``a``, ``a#2``) when two bags share a name."""
    seen: dict[str, int] = {}
    names = []
    for a in analyses:
        n = seen.get(a.run.name, 0) + 1
        seen[a.run.name] = n
        names.append(a.run.name if n == 1 else f"{a.run.name}#{n}")
    return names
