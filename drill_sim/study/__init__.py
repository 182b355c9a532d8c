"""Studies: published results re-run on drill_sim and scored point by point.

* :mod:`.reference`: the paper's sweeps, numbers and statements, in one table by figure;
* :mod:`.paper`: ``drill-sim study paper``, its sweeps on the sweep engine (:mod:`drill_sim.sweep`)
  and the scoring of every check;
* :mod:`.report`: the figures, ``report.html``, ``study.json`` and the text table;
* :mod:`.calibrate`: ``--calibrate``, the uncertain parameters of each rig fitted to the paper's
  figures with scipy.optimize over the study's own sweeps and scoring.
"""

from __future__ import annotations

from .paper import Options, StudyError, StudyResult, run
from .reference import CHECKS, SWEEPS

__all__ = ["CHECKS", "SWEEPS", "Options", "StudyError", "StudyResult", "run"]
