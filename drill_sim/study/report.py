"""The study's report: PNG figures redrawn from our runs, one HTML page, one JSON file, a text table.

Layout of ``OUT/``::

    report.html       every figure beside the paper's numbers and statements, pass/fail per point
    study.json        every point: inputs, our value, the paper's value, tolerance, pass/fail
    checks.md         the checks as a Markdown table (the README's)
    figures/          <sweep>_bit_speed.png (the bit speed of every case, as the paper's time
                      figures) and <sweep>_checks.png (each checked quantity against the input)
    sweeps/<sweep>/   the sweep engine's own output: spec.yaml, cases/, results.parquet, bags/

Our values in the checks are in the units the paper writes (rpm, s, ratios); the sweeps'
metrics in ``study.json`` are SI, as ``drill-sim analyze --json``.
"""

from __future__ import annotations

import html
import json
import math
import re
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from drill_sim.errors import DrillSimError
from drill_sim.sweep.case import json_safe
from drill_sim.tables import format_table
from drill_sim.units import RPM_PER_RAD_S

from . import reference
from .paper import MIN_STICK, CheckResult, StudyResult, SweepResult
from .reference import LAB_RECORD_LENGTH, QUANTITIES

PAPER = "Dynamic Model and Quantitative Analysis of Stick-Slip Vibration in Horizontal Well"
PASS_COLOUR, FAIL_COLOUR = "#1a7f37", "#cf222e"
#: Scored metrics shown in each sweep's table: key, label, unit, scale SI -> display.
TABLE_METRICS = (
    ("peak_ratio", "peak/drive", "-", 1.0),
    ("bit_speed_max", "peak bit speed", "rpm", RPM_PER_RAD_S),
    ("drive_speed_mean", "drive speed", "rpm", RPM_PER_RAD_S),
    ("severity", "severity", "-", 1.0),
    ("stick_time", "stick time", "s", 1.0),
    ("stick_fraction", "stick fraction", "%", 100.0),
    ("stick_cycles", "cycles", "-", 1.0),
    ("period_spectral", "period", "s", 1.0),
    ("wob_mean", "WOB mean", "kN", 1e-3),
    ("rop_mean", "ROP mean", "m/h", 3600.0),
)


def write(result: StudyResult) -> dict[str, Path]:
    """Write the figures, ``report.html`` and ``study.json`` into the study's directory."""
    out = result.options.out
    figures = write_figures(result, out / "figures")
    json_path, html_path = out / "study.json", out / "report.html"
    json_path.write_text(json.dumps(as_dict(result), indent=1, allow_nan=False) + "\n")
    html_path.write_text(to_html(result, figures, out))
    (out / "checks.md").write_text(markdown_table(result) + "\n")
    return {"html": html_path, "json": json_path, "figures": out / "figures"}


# ----------------------------------------------------------------------------------- JSON


def summary(result: StudyResult) -> dict[str, int]:
    targets = [c for c in result.checks if c.check.target]
    return {"checks": len(result.checks), "passed": sum(c.passed for c in result.checks),
            "targets": len(targets), "targets_passed": sum(c.passed for c in targets),
            "points": sum(len(c.rows) for c in result.checks),
            "points_passed": sum(r["pass"] for c in result.checks for r in c.rows)}


def where(path: str | Path | None, out: Path) -> str | None:
    """A path as the report shows it: relative to the study directory, ``config/<name>`` for a stock config."""
    if path is None:
        return None
    p = Path(path)
    if p.is_relative_to(out):
        return str(p.relative_to(out))
    try:
        from drill_sim.io.resources import config_dir

        stock = config_dir().resolve()
    except DrillSimError:
        return str(p)
    return f"config/{p.relative_to(stock)}" if p.is_relative_to(stock) else str(p)


def as_dict(result: StudyResult) -> dict[str, Any]:
    o = result.options
    return json_safe({
        "study": "paper",
        "paper": PAPER,
        "generated": datetime.now(UTC).isoformat(timespec="seconds"),
        "interrupted": result.interrupted,
        "options": {"duration": o.duration, "score_from": o.score_from, "lab_record_length": LAB_RECORD_LENGTH,
                    "configs": {s.definition.rig: where(s.config_path, o.out) for s in result.sweeps},
                    "overrides": {rig: list(v) for rig, v in o.overrides.items() if v}},
        "summary": summary(result),
        "checks": [{
            "key": c.check.key, "figure": c.check.figure, "sweep": c.check.sweep, "quantity": c.check.quantity,
            "label": QUANTITIES[c.check.quantity][0], "unit": QUANTITIES[c.check.quantity][1],
            "kind": c.check.kind, "statement": c.check.statement, "source": c.check.source,
            "issue_target": c.check.target, "criterion": c.criterion, "pass": c.passed, "points": c.rows,
        } for c in result.checks],
        "sweeps": [{
            "key": s.definition.key, "figures": s.definition.figures, "rig": s.definition.rig,
            "title": s.definition.title, "axis": s.definition.axis, "source": s.definition.source,
            "spec": where(s.spec_path, o.out), "table": where(s.table, o.out), "config": where(s.config_path, o.out),
            "points": [{
                "index": p.index, "input": p.label, "inputs": p.inputs, "status": p.status, "error": p.error,
                "bag": where(p.bag, o.out), "metrics": p.metrics,
                "stick_phases": None if p.stick_phases is None else {
                    "count": len(p.stick_phases),
                    "median": float(np.median(np.diff(p.stick_phases, axis=1))) if len(p.stick_phases) else None,
                    "longest": float(np.max(np.diff(p.stick_phases, axis=1))) if len(p.stick_phases) else None},
            } for p in s.points],
        } for s in result.sweeps],
    })


# ---------------------------------------------------------------------------------- text


def _show(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list):
        return ", ".join(_show(v) for v in value)
    return str(value)


def _ours_and_paper(c: CheckResult) -> tuple[Any, Any]:
    """Our values and the paper's, one per point (a trend row holds its list already)."""
    ours = c.rows[0]["ours"] if len(c.rows) == 1 else [r["ours"] for r in c.rows]
    papers = [r["paper"] for r in c.rows]
    paper = papers[0] if len(set(map(str, papers))) == 1 else papers
    return ours, paper


def text(result: StudyResult) -> str:
    """The checks as a terminal table: one line per check, points passed, result."""
    rows = []
    for c in result.checks:
        ours, paper = _ours_and_paper(c)
        rows.append((c.check.figure, c.check.key + (" *" if c.check.target else ""), _show(ours), _show(paper),
                     f"{sum(r['pass'] for r in c.rows)}/{len(c.rows)}", "pass" if c.passed else "FAIL"))
    s = summary(result)
    return (format_table(("figure", "check (* issue 9 target)", "ours", "paper", "points", "result"), rows)
            + f"\n{s['passed']} of {s['checks']} checks pass ({s['targets_passed']} of {s['targets']} issue targets; "
              f"{s['points_passed']} of {s['points']} points)")


def markdown_table(result: StudyResult) -> str:
    """The checks as a Markdown table (the README's)."""
    lines = ["| figure | check | criterion | ours | paper | result |", "| --- | --- | --- | --- | --- | --- |"]
    for c in result.checks:
        unit = QUANTITIES[c.check.quantity][1]
        ours, paper = _ours_and_paper(c)
        marks = " ".join("✓" if r["pass"] else "✗" for r in c.rows)
        lines.append(f"| {c.check.figure} | {c.check.key}{' (target)' if c.check.target else ''} | {c.criterion} | "
                     f"{_show(ours)}{'' if unit == '-' else ' ' + unit} | {_show(paper)} | "
                     f"{'pass' if c.passed else 'FAIL'} {marks} |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------- figures


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def write_figures(result: StudyResult, directory: Path, dpi: int = 100) -> dict[str, list[Path]]:
    """Per sweep: the bit speed of every case, and each checked quantity against the input."""
    directory.mkdir(parents=True, exist_ok=True)
    out: dict[str, list[Path]] = {}
    for sweep in result.sweeps:
        checks = [c for c in result.checks if c.check.sweep == sweep.definition.key]
        paths = [_series_figure(sweep, checks, directory / f"{sweep.definition.key}_bit_speed.png", dpi, result),
                 _checks_figure(sweep, checks, directory / f"{sweep.definition.key}_checks.png", dpi)]
        out[sweep.definition.key] = [p for p in paths if p is not None]
    return out


def _series_figure(sweep: SweepResult, checks: list[CheckResult], path: Path, dpi: int,
                   result: StudyResult) -> Path:
    plt = _pyplot()
    n = len(sweep.points)
    cols = 2 if n > 3 else 1
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols if cols > 1 else 9.0, 2.3 * rows + 0.8),
                             squeeze=False, sharex=True)
    score_from = result.options.score_from
    for k, point in enumerate(sweep.points):
        ax = axes[k // cols][k % cols]
        letter = "abcdefghij"[k]
        if point.series is None:
            ax.text(0.5, 0.5, f"{point.status}: {point.error or 'no record'}"[:90], ha="center", va="center",
                    transform=ax.transAxes, fontsize=8, wrap=True)
        else:
            t, bit, drive = point.series
            ax.axvspan(score_from, t[-1], color="#f0f0f0", zorder=0, label="scored")
            ax.plot(t, drive * RPM_PER_RAD_S, color="#888", lw=0.8, label="top drive")
            ax.plot(t, bit * RPM_PER_RAD_S, color="#0550ae", lw=0.7, label="bit")
            if point.stick_phases is not None:
                for a, b in point.stick_phases:
                    ax.axvspan(a, b, color="#cf222e", alpha=0.15, lw=0)
            period = point.metrics.get("period_spectral")
            if period and t[-1] - t[0] > ZOOM_PERIODS * period:  # too fast to read at full scale: a zoom
                _zoom(ax, t, bit, drive, t[-1] - min(ZOOM_PERIODS / 2.0 * period, (t[-1] - t[0]) / 4.0))
        verdicts = []
        for c in checks:
            for r in c.rows:
                if r["input"] == point.label and r["ours"] is not None:
                    unit = QUANTITIES[c.check.quantity][1]
                    verdicts.append(f"{QUANTITIES[c.check.quantity][0].split(' (')[0]} {r['ours']:.3g}"
                                    f"{'' if unit == '-' else ' ' + unit}"
                                    + (f" (paper {r['paper']:g})" if isinstance(r["paper"], float) else "")
                                    + (" ✓" if r["pass"] else " ✗"))
        ax.set_title(f"({letter}) {point.label}" + (": " + "; ".join(verdicts) if verdicts else ""), fontsize=8.5)
        ax.set_ylabel("rpm", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        if k == 0 and point.series is not None:
            ax.legend(fontsize=7, loc="upper right")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=8)
    fig.suptitle(f"{sweep.definition.figures} redrawn: bit speed, {sweep.definition.title}\n"
                 f"(scored window grey, its stick phases of >= {MIN_STICK:g} s red; ✓/✗: the check at this point)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


ZOOM_PERIODS = 20.0  # a bit speed with more periods than this in the record gets a zoom of its last few


def _zoom(ax: Any, t: np.ndarray, bit: np.ndarray, drive: np.ndarray, start: float) -> None:
    """An inset of the record's end from ``start``, for a bit speed too fast to read at full scale."""
    inset = ax.inset_axes((0.58, 0.08, 0.4, 0.55))
    keep = t >= start
    inset.plot(t[keep], drive[keep] * RPM_PER_RAD_S, color="#888", lw=0.8)
    inset.plot(t[keep], bit[keep] * RPM_PER_RAD_S, color="#0550ae", lw=0.8)
    inset.set_title(f"last {t[-1] - start:.2g} s", fontsize=6.5, pad=2)
    inset.tick_params(labelsize=6)
    inset.grid(alpha=0.3)
    inset.set_facecolor("white")


def _checks_figure(sweep: SweepResult, checks: list[CheckResult], path: Path, dpi: int) -> Path | None:
    quantities = list(dict.fromkeys(c.check.quantity for c in checks))
    if not quantities:
        return None
    plt = _pyplot()
    d = sweep.definition
    x = np.array(d.paper_values)
    cols = 2 if len(quantities) == 4 else len(quantities)
    rows = math.ceil(len(quantities) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.8 * cols, 3.9 * rows), squeeze=False)
    for ax, quantity in zip(axes.flat, quantities):
        label, unit, _ = QUANTITIES[quantity]
        ours = np.array([np.nan if (v := p.value(quantity)) is None else v for p in sweep.points])
        ax.plot(x, ours, color="#0550ae", lw=1, zorder=2)
        titles = []
        passes = np.ones(len(x), dtype=bool)
        scored = np.zeros(len(x), dtype=bool)  # a point no check of this panel scores is drawn grey
        for c in (c for c in checks if c.check.quantity == quantity):
            titles.append(f"{c.check.figure} {c.check.key}: {'pass' if c.passed else 'FAIL'}")
            check = c.check
            tol = check.tolerance or 0.0
            if check.kind == "match":
                paper = np.array(check.paper)
                ax.plot(x, paper, "ks--", ms=5, lw=0.8, label="paper", zorder=3)
                ax.fill_between(x, paper * (1 - tol), paper * (1 + tol), color="k",
                                alpha=0.08, label=f"paper ±{check.tolerance:.0%}")
            elif check.kind == "flat" and np.isfinite(ours).any():
                mean = float(np.nanmean(ours))
                ax.axhspan(mean * (1 - tol), mean * (1 + tol), color="k", alpha=0.08,
                           label=f"our mean ±{check.tolerance:.0%} (paper: unchanged)")
            elif check.kind in ("at_least", "fading"):
                ax.axhline(tol, color="k", ls=":", lw=1, label=f"bound {tol:g}")
            indices = check.points if check.points is not None else range(len(x))
            if check.kind in ("falling", "rising"):
                scored[:] = True
                passes &= c.passed
            else:
                for i, r in zip(indices, c.rows):
                    scored[i] = True
                    passes[i] &= r["pass"]
        if quantity == "bit_speed_max" and d.key == "field_speed":  # the paper's peaks: its ratios times the drive
            ratios = next(c.paper for c in reference.CHECKS if c.key == "fig7_peak_ratio")
            ax.plot(x, np.array(ratios) * x, "ks--", ms=5, lw=0.8, label="paper (ratio × drive)", zorder=3)
        for colour, mask, marker, what in ((PASS_COLOUR, scored & passes, "o", "pass"),
                                           (FAIL_COLOUR, scored & ~passes, "X", "fail"),
                                           ("#888", ~scored, "o", "not scored here")):
            ax.scatter(x[mask], ours[mask], color=colour, marker=marker, s=40, zorder=4,
                       label=f"ours, {what}" if mask.any() else None)
        ax.set_xlabel(f"{d.axis_word} [{d.paper_unit}]", fontsize=8)
        ax.set_ylabel(f"{label}" + ("" if unit == "-" else f" [{unit}]"), fontsize=8)
        ax.set_title("\n".join(titles), fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6.5)
    fig.suptitle(f"{d.figures}: {d.title}, ours against the paper", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------- HTML


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], classes: Sequence[str] | None = None) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join(f"<tr class='{classes[i] if classes else ''}'>" + "".join(f"<td>{html.escape(c)}</td>" for c in r)
                  + "</tr>" for i, r in enumerate(rows))
    return f"<table><tr>{th}</tr>{trs}</table>"


def _verdict(passed: bool) -> str:
    return "pass" if passed else "FAIL"


def to_html(result: StudyResult, figures: dict[str, list[Path]], out: Path) -> str:
    o = result.options
    s = summary(result)
    title = "drill-sim study paper"
    body = [f"<h1>{title}</h1>",
            f"<p>The numerical sweeps and the lab sweeps of <i>{html.escape(PAPER)}</i>, run on drill_sim's "
            f"sweep engine: {o.duration:g} s simulated per case from the static equilibrium on bottom, scored over "
            f"{o.score_from:g}-{o.duration:g} s. <b>{s['passed']} of {s['checks']} checks pass</b> "
            f"({s['targets_passed']} of {s['targets']} issue 9 targets; {s['points_passed']} of {s['points']} "
            f"points).{' <b>The run was interrupted: cases not run count as failed.</b>' if result.interrupted else ''}"
            "</p>",
            "<p>Rigs: " + "; ".join(f"{html.escape(sw.definition.rig)} <code>{html.escape(str(where(sw.config_path, out)))}</code>"
                                    for sw in {sw.definition.rig: sw for sw in result.sweeps}.values())
            + "".join(f"; {rig} overrides <code>{html.escape(' '.join(v))}</code>" for rig, v in o.overrides.items() if v)
            + f". The lab stick durations are compared per {LAB_RECORD_LENGTH:g} s of record (stick fraction × "
              f"{LAB_RECORD_LENGTH:g} s): the paper does not state its record length.</p>",
            "<h2>Checks</h2>"]
    body.append(_table(("figure", "check", "criterion", "points passed", "result", "issue 9 target"),
                       [(c.check.figure, c.check.key, c.criterion, f"{sum(r['pass'] for r in c.rows)}/{len(c.rows)}",
                         _verdict(c.passed), "yes" if c.check.target else "") for c in result.checks],
                       ["pass" if c.passed else "fail" for c in result.checks]))
    plain = re.sub(r":\w+:`([^`]+)`", r"\1", reference.__doc__ or "").replace("``", "")  # reST roles, as text
    body.append("<h2>What the paper gives and what the study assumes</h2><pre>" + html.escape(plain) + "</pre>")
    for sweep in result.sweeps:
        d = sweep.definition
        body.append(f"<h2>{html.escape(d.figures)}: {html.escape(d.title)}</h2>")
        body.append(f"<p>Inputs: {html.escape(', '.join(d.label(i) for i in range(len(d.values))))} "
                    f"({html.escape(d.source)}). Spec <code>{html.escape(str(where(sweep.spec_path, out)))}</code> "
                    f"(<code>drill-sim sweep</code> runs it alone), table "
                    f"<code>{html.escape(str(where(sweep.table, out)))}</code>.</p>")
        for png in figures.get(d.key, []):
            rel = png.relative_to(out) if png.is_relative_to(out) else png
            body.append(f"<figure><img alt='{html.escape(png.stem)}' src='{html.escape(str(rel))}'></figure>")
        for c in (c for c in result.checks if c.check.sweep == d.key):
            unit = QUANTITIES[c.check.quantity][1]
            body.append(f"<h3>{html.escape(c.check.figure)} · {html.escape(c.check.key)}: {_verdict(c.passed)}</h3>")
            body.append(f"<blockquote>“{html.escape(c.check.statement)}” ({html.escape(c.check.source)})"
                        "</blockquote>")
            body.append(f"<p>Criterion: {html.escape(c.criterion)}.</p>")
            body.append(_table(("input", f"ours [{unit}]", "paper", "tolerance", "result", "note"),
                               [(_show(r["input"]), _show(r["ours"]), _show(r["paper"]), _show(r["tolerance"]),
                                 _verdict(r["pass"]), r["note"]) for r in c.rows],
                               ["pass" if r["pass"] else "fail" for r in c.rows]))
        head = ["input", "status", *(f"{lbl} [{u}]" if u != "-" else lbl for _, lbl, u, _ in TABLE_METRICS),
                "stick phases", "error"]
        rows = []
        for p in sweep.points:
            cells = [p.label, p.status]
            for key, _, _, scale in TABLE_METRICS:
                v = p.metrics.get(key)
                cells.append("-" if v is None else (str(v) if isinstance(v, int) else f"{v * scale:.4g}"))
            phases = p.stick_phases
            cells.append("-" if phases is None else f"{len(phases)}, median "
                         + (f"{float(np.median(np.diff(phases, axis=1))):.3g} s" if len(phases) else "-"))
            cells.append(p.error or "")
            rows.append(cells)
        body.append("<h3>Every case (scored window)</h3>" + _table(head, rows))
    style = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:0 1em}table{border-collapse:collapse;"
             "margin:0.5em 0}td,th{border:1px solid #ccc;padding:2px 6px;font-size:90%}img{max-width:100%}"
             "tr.pass td{background:#eaf6ec}tr.fail td{background:#fbeaea}blockquote{color:#444;"
             "border-left:3px solid #ccc;margin:0.5em 0;padding-left:0.8em}pre{white-space:pre-wrap;font-size:85%}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{title}</title><style>{style}</style></head>"
            f"<body>{''.join(body)}</body></html>\n")
