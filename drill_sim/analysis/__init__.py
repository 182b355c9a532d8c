"""What a run did: metrics as pure functions of arrays, rolling windows, reports, comparisons, plots.

| module | holds |
| --- | --- |
| :mod:`.metrics` | stick time, severity, periods, cycles, MSE, whirl: pure functions of sampled arrays |
| :mod:`.rundata` | :class:`RunData`: one run's signals from a bag (ours or foreign), samples or arrays |
| :mod:`.windows` | :func:`analyze`: whole-run, per-station and rolling-window metrics (:data:`METRICS`) |
| :mod:`.compare` | several runs side by side |
| :mod:`.report` | text, JSON, CSV and HTML |
| :mod:`.plots` | PNG figures (matplotlib, imported when called) |

Attributes load on first use (:mod:`drill_sim._lazy`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from .plots import write_figures
    from .report import to_csv, to_html, to_json
    from .rundata import Lateral, RunData, from_arrays, from_bag, from_samples, from_series
    from .windows import METRICS, Analysis, Metric, analyze

__all__ = [
    "METRICS",
    "Analysis",
    "Lateral",
    "Metric",
    "RunData",
    "analyze",
    "from_arrays",
    "from_bag",
    "from_samples",
    "from_series",
    "to_csv",
    "to_html",
    "to_json",
    "write_figures",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "METRICS": ".windows",
    "Analysis": ".windows",
    "Lateral": ".rundata",
    "Metric": ".windows",
    "RunData": ".rundata",
    "analyze": ".windows",
    "from_arrays": ".rundata",
    "from_bag": ".rundata",
    "from_samples": ".rundata",
    "from_series": ".rundata",
    "to_csv": ".report",
    "to_html": ".report",
    "to_json": ".report",
    "write_figures": ".plots",
})
