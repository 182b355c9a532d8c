"""Figures of a sweep table (``drill-sim sweep --plot``): stick-slip maps and box plots.

* **map** (``{kind: map, x: drive_rpm, y: wob, metrics: [...], boundary: {metric, level}}``):
  one heatmap per metric over two grid axes, each cell the mean of the ``ok`` cases that
  share its (x, y) (other axes and repeats averaged; the count is in the title when more than
  one), with its value written in. Cells without an ``ok`` case (diverged, error, not run)
  are grey. The stability boundary is the contour of ``boundary.metric`` at ``level`` (by
  default severity = 1: the bit speed swinging from 0 to twice its mean, the onset of full
  stick-slip), drawn on every panel: the operating points below/left of it drill smoothly.
* **box** (``{kind: box, by: controller, metrics: [...]}``): the distribution of each metric
  over the ``ok`` cases of each value of ``by`` (e.g. controllers over friction and rock
  samples), with the case count and the failures under each label.

Without ``plots`` in the spec: a map of the first two numeric grid axes, else box plots by
the first categorical axis. Matplotlib's Agg backend: no display needed.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .spec import AXIS_DISPLAY, Boundary, BoxPlot, MapPlot, Sweep
from .store import read_table

OK = "ok"


def write_figures(sweep: Sweep, table_path: Path, out_dir: Path) -> list[Path]:
    """Draw the spec's plots from the table into ``out_dir``; returns the PNG paths."""
    import matplotlib

    matplotlib.use("Agg")
    table = read_table(table_path)
    if OK not in table.get("status", []):
        return []  # nothing finished yet
    plots = sweep.spec.plots or default_plots(sweep)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, plot in enumerate(plots):
        name = f"{sweep.path.stem}-{i}-" + (f"{plot.kind}-{plot.x}-{plot.y}" if isinstance(plot, MapPlot)
                                            else f"{plot.kind}-{plot.by}")
        path = out_dir / f"{name.replace('.', '_')}.png"
        title = plot.title or sweep.path.stem
        if isinstance(plot, MapPlot):
            stick_map(table, plot, path, title)
        else:
            box_plot(table, plot, path, title)
        paths.append(path)
    return paths


def default_plots(sweep: Sweep) -> list[MapPlot | BoxPlot]:
    numeric = [a.key for a in sweep.spec.axes
               if (a.values is not None and all(_is_number(v) for v in a.values)) or a.count is not None]
    categorical = [a.key for a in sweep.spec.axes if a.values is not None and not all(_is_number(v) for v in a.values)]
    metrics: list[str] = [m for m in ("severity", "stick_fraction") if m in sweep.metrics] or [sweep.metrics[0]]
    if len(numeric) >= 2:
        boundary = Boundary(metric="severity", level=1.0) if "severity" in sweep.metrics else None
        return [MapPlot(kind="map", x=numeric[0], y=numeric[1], metrics=metrics, boundary=boundary)]
    if categorical:
        return [BoxPlot(kind="box", by=categorical[0], metrics=metrics)]
    return []


def _axis_label(key: str) -> tuple[str, float]:
    label, unit, scale = AXIS_DISPLAY.get(key, (key, "", 1.0))
    return (f"{label} [{unit}]" if unit else label), scale


def _metric_label(name: str) -> tuple[str, float]:
    from drill_sim.analysis.windows import BY_KEY

    metric = BY_KEY[name]
    return (f"{metric.label.strip()} [{metric.unit}]" if metric.unit not in ("", "-") else metric.label.strip()), metric.scale


def _edges(centres: np.ndarray) -> np.ndarray:
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[centres[0] - (mid[0] - centres[0])], mid, [centres[-1] + (centres[-1] - mid[-1])]])


def grid_means(table: dict[str, list[Any]], x: str, y: str, metric: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(x values, y values, Z[y, x] mean of the ok cases or NaN, most cases in one cell)."""
    xs = np.array(sorted({v for v in table[x] if v is not None}), dtype=float)
    ys = np.array(sorted({v for v in table[y] if v is not None}), dtype=float)
    cells: dict[tuple[int, int], list[float]] = defaultdict(list)
    counts: dict[tuple[int, int], int] = defaultdict(int)
    for xv, yv, status, value in zip(table[x], table[y], table["status"], table[metric]):
        if xv is None or yv is None:
            continue
        cell = (int(np.searchsorted(ys, yv)), int(np.searchsorted(xs, xv)))
        counts[cell] += 1
        if status == OK and value is not None and math.isfinite(value):
            cells[cell].append(float(value))
    z = np.full((ys.size, xs.size), np.nan)
    for (j, i), values in cells.items():
        z[j, i] = float(np.mean(values))
    return xs, ys, z, max(counts.values(), default=0)


def stick_map(table: dict[str, list[Any]], plot: MapPlot, path: Path, title: str) -> None:
    import matplotlib.pyplot as plt

    x_label, x_scale = _axis_label(plot.x)
    y_label, y_scale = _axis_label(plot.y)
    n = len(plot.metrics)
    fig, axes = plt.subplots(1, n, figsize=(6.2 * n, 5.0), squeeze=False, constrained_layout=True)
    boundary = None
    wanted = plot.boundary
    if wanted is not None:
        xs, ys, zb, _ = grid_means(table, plot.x, plot.y, wanted.metric)
        boundary = (xs * x_scale, ys * y_scale, zb)
    per_cell = 0
    grey = False
    for ax, metric in zip(axes[0], plot.metrics):
        xs, ys, z, per_cell = grid_means(table, plot.x, plot.y, metric)
        grey = grey or bool(np.isnan(z).any())
        label, scale = _metric_label(metric)
        ax.set_facecolor("0.8")  # cells with no ok case
        cmap = plt.get_cmap("magma_r").copy()
        shown = np.ma.masked_invalid(z * scale)
        top, capped = color_top(shown.compressed())
        mesh = ax.pcolormesh(_edges(xs * x_scale), _edges(ys * y_scale), shown, cmap=cmap, shading="flat",
                             vmin=0.0 if np.nanmin(z, initial=0.0) >= 0 else None, vmax=top)
        fig.colorbar(mesh, ax=ax, label=label, extend="max" if capped else "neither")
        if z.size <= 200:
            top = top if top is not None else (np.nanmax(shown) if shown.count() else 1.0)
            for j, yv in enumerate(ys * y_scale):
                for i, xv in enumerate(xs * x_scale):
                    if np.isfinite(z[j, i]):
                        colour = "white" if z[j, i] * scale > 0.55 * top else "black"
                        ax.text(xv, yv, format(z[j, i] * scale, ".2g"), ha="center", va="center", fontsize=7,
                                color=colour)
        if wanted is not None and boundary is not None and boundary[2].shape[0] >= 2 and boundary[2].shape[1] >= 2 \
                and np.isfinite(boundary[2]).sum() >= 4:
            bx, by, bz = boundary
            filled = np.where(np.isfinite(bz), bz, np.nanmax(bz))  # a failed cell counts as unstable
            lines = ax.contour(bx, by, filled, levels=[wanted.level], colors="#2fd0ff", linewidths=2.5)
            if lines.allsegs and any(len(s) for s in lines.allsegs[0]):
                ax.plot([], [], color="#2fd0ff", lw=2.5,
                        label=f"stability boundary: {wanted.metric} = {wanted.level:g}")
                ax.legend(loc="upper right", fontsize=8, framealpha=0.85)
        ax.set_xlabel(x_label)
        ax.set_ylabel(y_label)
        ax.set_title(label, fontsize=10)
    suffix = f" (mean of {per_cell} cases per cell)" if per_cell > 1 else ""
    fig.suptitle(title + suffix + ("; grey: no converged case" if grey else ""), fontsize=11)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def color_top(values: np.ndarray) -> tuple[float | None, bool]:
    """Top of the colour scale: the largest value, unless a few cells dwarf the rest (severity 38 at
    15 rpm against 1.2 elsewhere), then the 90th percentile, so the rest of the map stays readable
    (the capped cells show the darkest colour and their value)."""
    if values.size < 5:
        return None, False
    top, p90 = float(np.max(values)), float(np.percentile(values, 90))
    if p90 > 0 and top > 3.0 * p90:
        return p90, True
    return None, False


def box_plot(table: dict[str, list[Any]], plot: BoxPlot, path: Path, title: str) -> None:
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(str(v) for v in table[plot.by] if v is not None))
    by_label, _ = _axis_label(plot.by)
    n = len(plot.metrics)
    fig, axes = plt.subplots(1, n, figsize=(1.6 * max(3, len(groups)) * n + 1.0, 4.8), squeeze=False,
                             constrained_layout=True)
    for ax, metric in zip(axes[0], plot.metrics):
        label, scale = _metric_label(metric)
        data, names = [], []
        for group in groups:
            rows = [i for i, v in enumerate(table[plot.by]) if str(v) == group]
            values = [table[metric][i] * scale for i in rows
                      if table["status"][i] == OK and table[metric][i] is not None and math.isfinite(table[metric][i])]
            failed = sum(table["status"][i] != OK for i in rows)
            data.append(values)
            names.append(f"{group}\nn={len(values)}" + (f", {failed} failed" if failed else ""))
        ax.boxplot(data, showmeans=True, meanprops={"marker": "D", "markerfacecolor": "white", "markersize": 5})
        ax.set_xticks(range(1, len(names) + 1), names)
        for k, values in enumerate(data, start=1):  # every case as a dot beside its box
            jitter = np.linspace(-0.12, 0.12, len(values)) if len(values) > 1 else np.zeros(len(values))
            ax.scatter(k + 0.3 + jitter, values, s=6, alpha=0.5, color="tab:blue")
        ax.set_ylabel(label)
        ax.set_xlabel(by_label)
        ax.grid(axis="y", alpha=0.3)
    fig.suptitle(title, fontsize=11)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)
