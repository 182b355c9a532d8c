"""Figures of a run as PNG files (matplotlib, Agg backend: no display needed).

:func:`write_figures` writes, into one directory:

* ``speeds.png``: top-drive (surface) and bit rpm against time, stick intervals shaded;
* ``wob_tob.png``: WOB and TOB;
* ``surface_torque.png``;
* ``spectrogram.png``: spectrogram of the bit speed (stick-slip shows as a line at 1/period);
* ``orbits.png``: lateral orbit (z, y) of each station, when lateral data was recorded.

A figure whose signals were not recorded is skipped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drill_sim.units import rad_s_to_rpm

from . import metrics as m
from .rundata import RunData


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _finite(x: np.ndarray) -> bool:
    return x.size > 0 and bool(np.any(np.isfinite(x)))


def write_figures(run: RunData, directory: str | Path, dpi: int = 110) -> list[Path]:
    """Write the figures of ``run`` into ``directory``; returns the files written."""
    plt = _pyplot()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    t = run.time

    def save(fig, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=dpi)
        plt.close(fig)
        written.append(path)

    fig, ax = plt.subplots(figsize=(10, 4))
    if _finite(run.drive_speed):
        ax.plot(t, rad_s_to_rpm(run.drive_speed), label="surface (top drive)", lw=1.0)
    ax.plot(t, rad_s_to_rpm(run.bit_speed), label="bit", lw=1.0)
    for start, end in m.stick_intervals(t, run.bit_speed, run.threshold):
        ax.axvspan(start, end, color="tab:red", alpha=0.15, lw=0)
    ax.set(xlabel="time [s]", ylabel="speed [rpm]", title=f"{run.name}: surface vs bit speed (stick shaded)")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    save(fig, "speeds.png")

    if _finite(run.wob) or _finite(run.tob):
        fig, ax = plt.subplots(figsize=(10, 4))
        if _finite(run.wob):
            ax.plot(t, run.wob * 1e-3, color="tab:blue", lw=1.0, label="WOB")
        ax.set(xlabel="time [s]", ylabel="WOB [kN]", title=f"{run.name}: WOB and TOB")
        ax2 = ax.twinx()
        if _finite(run.tob):
            ax2.plot(t, run.tob * 1e-3, color="tab:orange", lw=1.0, label="TOB")
        ax2.set_ylabel("TOB [kN·m]")
        handles = ax.get_legend_handles_labels()[0] + ax2.get_legend_handles_labels()[0]
        ax.legend(handles, [h.get_label() for h in handles], loc="upper right")
        ax.grid(alpha=0.3)
        save(fig, "wob_tob.png")

    if _finite(run.surface_torque):
        fig, ax = plt.subplots(figsize=(10, 3.5))
        ax.plot(t, run.surface_torque * 1e-3, lw=1.0)
        ax.set(xlabel="time [s]", ylabel="torque [kN·m]", title=f"{run.name}: surface torque")
        ax.grid(alpha=0.3)
        save(fig, "surface_torque.png")

    if t.size >= 16:
        dt = float(np.median(np.diff(t)))
        grid = t[0] + dt * np.arange(int((t[-1] - t[0]) / dt) + 1)
        x = np.interp(grid, t, run.bit_speed)
        nfft = int(min(2 ** math.floor(math.log2(max(16, x.size // 4))), 4096))
        fig, ax = plt.subplots(figsize=(10, 4))
        ax.specgram(x - np.mean(x), NFFT=nfft, Fs=1.0 / dt, noverlap=nfft * 3 // 4, cmap="viridis", xextent=(grid[0], grid[-1]))
        ax.set_ylim(0, min(0.5 / dt, 5.0))
        ax.set(xlabel="time [s]", ylabel="frequency [Hz]", title=f"{run.name}: spectrogram of bit speed")
        save(fig, "spectrogram.png")

    lat = run.lateral
    if lat is not None and lat.n_stations:
        n = lat.n_stations
        cols = min(n, 5)
        rows = math.ceil(n / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.8 * rows), squeeze=False)
        for j in range(rows * cols):
            ax = axes[j // cols][j % cols]
            if j >= n:
                ax.axis("off")
                continue
            ax.plot(lat.z[:, j] * 1e3, lat.y[:, j] * 1e3, lw=0.6)
            pos = lat.axial_position[j] if lat.axial_position.size > j else math.nan
            ax.set_title(f"station {j} ({pos:.0f} m)", fontsize=9)
            ax.set_aspect("equal", adjustable="datalim")
            ax.set_xlabel("z [mm]", fontsize=8)
            ax.set_ylabel("y [mm]", fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(alpha=0.3)
        fig.suptitle(f"{run.name}: lateral orbits")
        save(fig, "orbits.png")
    return written
