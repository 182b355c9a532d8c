"""Analyses as text: terminal tables, JSON, CSV (long format), one-page HTML."""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from drill_sim.tables import format_table

from .compare import compare, unique_names
from .windows import BY_KEY, METRICS, STATION_FIELDS, WINDOW_KEYS, Analysis

DEFINITIONS = {
    "severity": "(max - min) / (2 mean) of the bit speed samples",
    "stuck": "|bit speed| < threshold (recorded output.stick_speed unless --threshold); linear between samples",
    "stick_cycles": "stick onsets after the record start that follow a slip reaching half the mean drive speed "
                    "(at least 2x threshold); stick phases shorter than min_stick ignored",
    "period_spectral": "1 / dominant spectral peak of the detrended bit speed",
    "period_cycle": "mean time between successive stick onsets",
    "peak_ratio": "max bit speed / mean top-drive speed",
    "mse": "Teale: mean WOB / A + mean(bit speed * TOB) / (A mean ROP), A = pi bit_radius^2",
    "peaks": "largest magnitude, sign kept",
    "whirl": "net winding of the station orbit about its mean; forward = with the drilling rotation "
             "(+x, from +y to +z); undetermined below 2 revolutions or 10 um orbit radius",
    "units": "JSON and CSV values are SI (s, rad/s, N, N*m, m/s, Pa, m; fractions 0..1)",
}


def _fmt(value: Any, scale: float, fmt: str) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    return format(float(value) * scale, fmt) if fmt else str(value)


# ------------------------------------------------------------------------------ text


def text(analyses: list[Analysis], max_windows: int = 12) -> str:
    """The terminal report: one run in detail, or several side by side with differences."""
    if len(analyses) > 1:
        return text_compare(analyses)
    a = analyses[0]
    parts = [f"{a.run.name}: {len(a.run)} samples over {a.run.duration:.3f} s, "
             f"stick threshold {a.run.threshold:g} rad/s, min stick {a.min_stick:g} s"]
    rows = [(m.label, m.show(a.whole.get(m.key)), m.unit) for m in METRICS]
    parts.append(format_table(("metric", "value", "unit"), rows, right=(1,)))
    if a.stations:
        header = ("station", *(f"{label} [{unit}]" if unit else label for _, label, unit, _, _ in STATION_FIELDS))
        srows = [(str(s["station"]), *(_fmt(s[k], sc, f) for k, _, _, sc, f in STATION_FIELDS)) for s in a.stations]
        parts.append(format_table(header, srows, right=tuple(range(0, len(header)))))
    if a.windows:
        keys = ("severity", "stick_fraction", "period_spectral", "bit_speed_mean", "wob_mean", "tob_mean", "mse")
        header = ("window [s]", *(f"{BY_KEY[k].label.split(' (')[0]} [{BY_KEY[k].unit}]" for k in keys))
        shown = a.windows if len(a.windows) <= max_windows else _spread(a.windows, max_windows)
        wrows = [(f"{r['start']:.1f}-{r['end']:.1f}", *(BY_KEY[k].show(r.get(k)) for k in keys)) for r in shown]
        title = f"rolling windows of {a.window:g} s every {a.step:g} s"
        if len(shown) < len(a.windows):
            title += f" ({len(shown)} of {len(a.windows)} shown; all in --json/--csv)"
        parts.append(title + "\n" + format_table(header, wrows, right=tuple(range(1, len(header)))))
    if a.run.notes:
        parts.append("\n".join(f"note: {n}" for n in a.run.notes))
    return "\n\n".join(parts)


def _spread(rows: list[Any], n: int) -> list[Any]:
    idx = sorted({round(i * (len(rows) - 1) / (n - 1)) for i in range(n)})
    return [rows[i] for i in idx]


def text_compare(analyses: list[Analysis]) -> str:
    names = unique_names(analyses)
    header = ["metric", "unit", *names]
    for name in names[1:]:
        header += [f"Δ {name}", "Δ %"]
    rows = []
    for row in compare(analyses):
        m = row.metric
        cells = [m.label, m.unit, *(m.show(v) for v in row.values)]
        for d, p in zip(row.deltas, row.percents):
            cells += [_fmt(d, m.scale, "+" + m.fmt.lstrip("+")) if math.isfinite(d) else "-",
                      f"{p:+.1f}" if math.isfinite(p) else "-"]
        rows.append(cells)
    parts = [f"reference: {names[0]}; Δ = run − reference",
             format_table(header, rows, right=tuple(range(2, len(header))))]
    for name, a in zip(names, analyses):
        parts.extend(f"note ({name}): {n}" for n in a.run.notes)
    return "\n".join(parts[:1]) + "\n\n" + "\n".join(parts[1:])


# ------------------------------------------------------------------------------ JSON / CSV


def _clean(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_clean(v) for v in value]
    if hasattr(value, "item"):  # numpy scalar
        return _clean(value.item())
    return value


def as_dict(analyses: list[Analysis]) -> dict[str, Any]:
    names = unique_names(analyses)
    doc: dict[str, Any] = {"definitions": DEFINITIONS, "runs": []}
    for name, a in zip(names, analyses):
        doc["runs"].append({
            "name": name,
            "samples": len(a.run),
            "threshold": a.run.threshold,
            "min_stick": a.min_stick,
            "bit_radius": a.run.bit_radius,
            "sources": a.run.sources,
            "notes": a.run.notes,
            "whole": a.whole,
            "stations": a.stations,
            "window": a.window,
            "step": a.step,
            "windows": a.windows,
        })
    if len(analyses) > 1:
        doc["comparison"] = [row.as_dict(names) for row in compare(analyses)]
    return _clean(doc)


def to_json(analyses: list[Analysis]) -> str:
    return json.dumps(as_dict(analyses), indent=2, allow_nan=False)


CSV_HEADER = ("run", "scope", "start", "end", "station", "metric", "value")


def to_csv(analyses: list[Analysis]) -> str:
    """Long format, one value per line: run, scope (whole/window/station), start, end, station,
    metric, value (SI). ``pandas.read_csv(...).pivot_table`` gives any wide view."""
    buf = io.StringIO()
    out = csv.writer(buf, lineterminator="\n")
    out.writerow(CSV_HEADER)

    def cell(v: Any) -> Any:
        return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v

    for name, a in zip(unique_names(analyses), analyses):
        t0, t1 = float(a.run.time[0]), float(a.run.time[-1])
        for key, value in a.whole.items():
            out.writerow((name, "whole", t0, t1, "", key, cell(value)))
        for s in a.stations:
            for key, value in s.items():
                if key != "station":
                    out.writerow((name, "station", t0, t1, s["station"], key, cell(value)))
        for r in a.windows:
            for key in ("duration", *WINDOW_KEYS):
                if key in r:
                    out.writerow((name, "window", r["start"], r["end"], "", key, cell(r[key])))
    return buf.getvalue()


# ------------------------------------------------------------------------------ HTML


def to_html(analyses: list[Analysis], figures: dict[str, list[Path]]) -> str:
    """One self-contained page: the table(s) and every figure (PNG embedded as data URI)."""
    names = unique_names(analyses)
    title = "drill-sim analysis: " + ", ".join(names)
    body = [f"<h1>{html.escape(title)}</h1>"]
    if len(analyses) > 1:
        body.append("<h2>Side by side</h2>")
        body.append(f"<p>Reference: {html.escape(names[0])}; Δ = run − reference.</p>")
        head = ["metric", "unit", *names]
        for n in names[1:]:
            head += [f"Δ {n}", "Δ %"]
        rows = []
        for row in compare(analyses):
            m = row.metric
            cells = [m.label, m.unit, *(m.show(v) for v in row.values)]
            for d, p in zip(row.deltas, row.percents):
                cells += [_fmt(d, m.scale, m.fmt), f"{p:+.1f}" if math.isfinite(p) else "-"]
            rows.append(cells)
        body.append(_html_table(head, rows))
    for name, a in zip(names, analyses):
        body.append(f"<h2>{html.escape(name)}</h2>")
        body.append(f"<p>{len(a.run)} samples over {a.run.duration:.3f} s; stick threshold "
                    f"{a.run.threshold:g} rad/s.</p>")
        body.append(_html_table(("metric", "value", "unit"),
                                [(m.label, m.show(a.whole.get(m.key)), m.unit) for m in METRICS]))
        if a.stations:
            station_head = ("station", *(f"{lbl} [{u}]" if u else lbl for _, lbl, u, _, _ in STATION_FIELDS))
            body.append(_html_table(station_head, [(str(s["station"]), *(_fmt(s[k], sc, f) for k, _, _, sc, f in STATION_FIELDS))
                                           for s in a.stations]))
        for note in a.run.notes:
            body.append(f"<p class='note'>note: {html.escape(note)}</p>")
        for png in figures.get(name, []):
            data = base64.b64encode(Path(png).read_bytes()).decode("ascii")
            body.append(f"<figure><img alt='{html.escape(png.stem)}' src='data:image/png;base64,{data}'>"
                        f"<figcaption>{html.escape(png.stem)}</figcaption></figure>")
    body.append("<h2>Definitions</h2><ul>"
                + "".join(f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in DEFINITIONS.items())
                + "</ul>")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}td:first-child,th:first-child"
             "{text-align:left}img{max-width:100%}.note{color:#a50}")
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")


def _html_table(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    th = "".join(f"<th>{html.escape(h)}</th>" for h in head)
    trs = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{trs}</table>"


__all__ = ["DEFINITIONS", "as_dict", "text", "to_csv", "to_html", "to_json"]
