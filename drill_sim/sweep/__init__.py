"""Sweeps: many simulator runs on Dask, one table of inputs and metrics, resumable.

* :mod:`.spec`: the YAML spec (base rig, axes, sampling, metrics, bags, plots), validated;
* :mod:`.sampling`: grid, random and Latin-hypercube designs from a seed;
* :mod:`.case`: one case on a worker (:func:`~.case.run_case`), never raising;
* :mod:`.store`: one JSON file per finished case, merged into ``results.parquet``;
* :mod:`.runner`: the Dask client (local cluster or a scheduler address), progress, resume;
* :mod:`.plot`: stick-slip maps and box plots of a table;
* :mod:`.bench`: ``drill-sim bench --sweep``.

``drill-sim sweep SPEC.yaml`` is the command; this package is also the engine of studies
that run many cases.
"""

from __future__ import annotations

from .case import Case, run_case
from .runner import SweepError, SweepResult, run
from .spec import SpecError, Sweep, load

__all__ = ["Case", "SpecError", "Sweep", "SweepError", "SweepResult", "load", "run", "run_case"]
