"""The design of a sweep: which input values each case gets (pure, no simulator).

Two kinds of axis make up a design:

* **grid axes**: an axis with ``values`` (any type: numbers, controller names, schedule
  files), or, under ``method: grid``, a numeric ``range`` with ``count`` points (linear or
  log spaced, ends included). Grid axes are crossed: every combination is a design point,
  the first axis varying slowest.
* **sampled axes**: under ``method: random`` or ``lhs``, every numeric ``range`` axis. They are
  drawn together, ``samples`` points in the unit hypercube (plain uniform for ``random``, a
  Latin hypercube for ``lhs``: each axis's range cut into ``samples`` equal strata with one
  point in each), scaled to the ranges (a ``log`` axis is uniform in its logarithm).

The design is the grid crossed with the samples: every grid point sees the *same* samples
(common random numbers), so three controllers scored over 50 friction/rock samples are
compared on identical rigs. ``repeats: R`` generates the design R times; repeat r draws its
samples with seed ``seed + r`` (replicated Latin hypercube, for the spread of a statistic),
while a grid-only design repeats identically (the simulator is deterministic: identical
metrics, useful only for wall-time spread).

The same axes, method, samples, seed and repeats give the same design, point for point, on
any machine with the same numpy/scipy (``numpy.random.default_rng`` and ``scipy.stats.qmc``
are seeded explicitly and nothing else is random).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

GRID, RANDOM, LHS = "grid", "random", "lhs"
METHODS = (GRID, RANDOM, LHS)


@dataclass(frozen=True)
class AxisDesign:
    """One axis as the design sees it: explicit values, or a numeric range."""

    key: str
    values: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    count: int | None = None  # grid points across [low, high]
    log: bool = False

    @property
    def bounds(self) -> tuple[float, float]:
        """``(low, high)`` of a range axis."""
        if self.low is None or self.high is None:
            raise ValueError(f"axis {self.key}: no range")
        return self.low, self.high

    @property
    def sampled(self) -> bool:
        """A range without a count: drawn, not gridded."""
        return self.values is None and self.count is None

    def grid_values(self) -> tuple[Any, ...]:
        if self.values is not None:
            return self.values
        assert self.low is not None and self.high is not None and self.count is not None
        unit = np.array([0.5]) if self.count == 1 else np.linspace(0.0, 1.0, self.count)
        # 12 significant digits: 240000, not 239999.99999999997, in the table and the case id
        return tuple(float(f"{v:.12g}") for v in _scale(unit, self.low, self.high, self.log))


@dataclass(frozen=True)
class Point:
    """One design point: the repeat it belongs to and each axis's value."""

    repeat: int
    values: dict[str, Any]


def _scale(unit: np.ndarray, low: float, high: float, log: bool) -> list[float]:
    """Map [0, 1] onto [low, high], uniformly or uniformly in log; ends exact."""
    if log:
        x = np.exp(math.log(low) + unit * (math.log(high) - math.log(low)))
    else:
        x = low + unit * (high - low)
    x = np.where(unit == 0.0, low, np.where(unit == 1.0, high, x))
    return [float(v) for v in x]


def unit_samples(method: str, count: int, dimensions: int, seed: int) -> np.ndarray:
    """``count`` points in [0, 1)^dimensions: uniform (``random``) or a Latin hypercube (``lhs``)."""
    if method == RANDOM:
        return np.random.default_rng(seed).random((count, dimensions))
    if method == LHS:
        from scipy.stats import qmc

        try:
            engine = qmc.LatinHypercube(d=dimensions, rng=np.random.default_rng(seed))
        except TypeError:  # scipy < 1.15 calls it seed
            engine = qmc.LatinHypercube(d=dimensions, seed=np.random.default_rng(seed))
        return engine.random(count)
    raise ValueError(f"unit_samples: method {method!r} draws nothing (use {RANDOM} or {LHS})")


def design(axes: Sequence[AxisDesign], method: str = GRID, samples: int | None = None, seed: int = 0,
           repeats: int = 1) -> list[Point]:
    """Every design point, in a fixed order: repeat, then grid point (first axis slowest), then sample."""
    if method not in METHODS:
        raise ValueError(f"method {method!r} is not one of {', '.join(METHODS)}")
    grid_axes = [a for a in axes if not a.sampled]
    drawn = [a for a in axes if a.sampled]
    if drawn and method == GRID:
        raise ValueError(f"axis {drawn[0].key}: a range needs a count under grid sampling")
    if drawn and not samples:
        raise ValueError("sampled axes need sampling.samples")
    grid = list(itertools.product(*(a.grid_values() for a in grid_axes)))
    points: list[Point] = []
    for repeat in range(repeats):
        draws: list[dict[str, Any]] = [{}]
        if drawn:
            unit = unit_samples(method, samples or 0, len(drawn), seed + repeat)
            draws = [{a.key: _scale(unit[i : i + 1, j], a.bounds[0], a.bounds[1], a.log)[0] for j, a in enumerate(drawn)}
                     for i in range(unit.shape[0])]
        for combo in grid:
            fixed = dict(zip((a.key for a in grid_axes), combo))
            for draw in draws:
                values = {**fixed, **draw}
                points.append(Point(repeat, {a.key: values[a.key] for a in axes}))  # the spec's axis order
    return points
