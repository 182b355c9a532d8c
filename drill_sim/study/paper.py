"""``drill-sim study paper``: the paper's sweeps on the sweep engine, scored against its numbers.

The four sweeps of :data:`.reference.SWEEPS` (field rig: Figs 6-7 drive speeds, Fig 8 axial
loads; lab rig: Figs 12-13 drive speeds, Figs 14-15 loads) are written as ordinary sweep specs
into ``OUT/sweeps/<key>/spec.yaml`` (``drill-sim sweep`` runs any of them alone), loaded and
validated by :func:`drill_sim.sweep.spec.load`, and run together on one Dask client of
:mod:`drill_sim.sweep.runner` (a local cluster of ``workers`` processes, or ``scheduler``):
every case is a :class:`~drill_sim.sweep.case.Case`, scored by the function behind
``drill-sim analyze``, stored by :class:`~drill_sim.sweep.store.Store` as it finishes, and a
re-run resumes. Every case keeps its bag, so the figures redraw the bit speed itself and the
stick phases are measured on the recorded signal.

Each case runs ``duration`` simulated seconds (default 60) from the static equilibrium on
bottom and is scored over the second half, as the paper's figures are read; then every
check of :data:`.reference.CHECKS` is evaluated on the scored values (:func:`evaluate`).
"""

from __future__ import annotations

import contextlib
import math
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from drill_sim.errors import DrillSimError

from .reference import CHECKS, LAB_RECORD_LENGTH, QUANTITIES, SWEEPS, Check, SweepDef

DEFAULT_DURATION = 60.0  # s simulated per case
STOCK_CONFIGS = {"field": "default.yaml", "lab": "lab_scale.yaml"}
MIN_STICK = 0.02  # s: stick phases shorter than this are a slip grazing the threshold (as drill-sim analyze)


class StudyError(DrillSimError):
    """A study that cannot start (a missing config, a bad override)."""


@dataclass(frozen=True)
class Options:
    out: Path
    duration: float = DEFAULT_DURATION
    configs: dict[str, str | None] = field(default_factory=dict)  # rig -> config file (None: the stock one)
    overrides: dict[str, tuple[str, ...]] = field(default_factory=dict)  # rig -> --set overrides
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = True

    @property
    def score_from(self) -> float:
        return self.duration / 2.0


@dataclass
class Prepared:
    """One sweep of the study, ready to run: its definition, the loaded spec and its store."""

    definition: SweepDef
    sweep: Any  # drill_sim.sweep.spec.Sweep
    store: Any  # drill_sim.sweep.store.Store
    config_path: Path


@dataclass
class Point:
    """One case of a sweep, as the study reads it."""

    index: int
    label: str  # the input as the paper writes it ("35.7 rpm")
    inputs: dict[str, Any]
    status: str  # ok | diverged | error | lost | not run
    error: str | None
    metrics: dict[str, Any]
    bag: str | None
    stick_phases: np.ndarray | None = None  # (n, 2) scored stick phases [s]
    series: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # time, bit speed, drive speed [s, rad/s]

    def value(self, quantity: str) -> float | None:
        """The quantity in display units (None if the case has none)."""
        if self.status != "ok":
            return None
        if quantity == "stick_time_record":
            raw = self.metrics.get("stick_fraction")
            raw = None if raw is None else raw * LAB_RECORD_LENGTH
        elif quantity == "stick_phase_median":
            phases = self.stick_phases
            if phases is None:
                return None
            raw = float(np.median(phases[:, 1] - phases[:, 0])) if len(phases) else 0.0
        else:
            raw = self.metrics.get(quantity)
        if raw is None or not math.isfinite(raw):
            return None
        return float(raw) * QUANTITIES[quantity][2]


@dataclass
class SweepResult:
    definition: SweepDef
    spec_path: Path
    table: Path
    config_path: Path
    points: list[Point]


@dataclass
class CheckResult:
    check: Check
    criterion: str
    rows: list[dict[str, Any]]  # inputs, ours, paper, tolerance, pass, note

    @property
    def passed(self) -> bool:
        return bool(self.rows) and all(r["pass"] for r in self.rows)


@dataclass
class StudyResult:
    options: Options
    sweeps: list[SweepResult]
    checks: list[CheckResult]
    interrupted: bool
    ran: int
    wall_time: float


# ---------------------------------------------------------------------------------- setup


def config_path(options: Options, rig: str) -> Path:
    """The config file of ``rig``: the one given, else the stock one."""
    given = options.configs.get(rig)
    if given is not None:
        path = Path(given)
        if not path.is_file():
            raise StudyError(f"--{rig}-config {given}: file not found")
        return path.resolve()
    from drill_sim.io.resources import config_dir

    return (config_dir() / STOCK_CONFIGS[rig]).resolve()


def spec_data(definition: SweepDef, options: Options, config: Path) -> dict[str, Any]:
    """The sweep spec (as ``drill-sim sweep`` reads it) of one of the paper's sweeps."""
    axes: list[dict[str, Any]] = []
    if definition.drive_rpm is not None:
        axes.append({"key": "drive_rpm", "values": [definition.drive_rpm]})
    axes.append({"key": definition.axis, "values": list(definition.values)})
    return {
        "description": f"drill-sim study paper: {definition.figures}, {definition.title} "
                       f"({', '.join(definition.label(i) for i in range(len(definition.values)))})",
        "base": {"config": str(config), "set": list(options.overrides.get(definition.rig, ()))},
        "duration": options.duration,
        "score_from": options.score_from,
        "axes": axes,
        "keep_bags": "all",
    }


def prepare(options: Options, rigs: tuple[str, ...] = ("field", "lab")) -> list[Prepared]:
    """Write and load the sweep specs of ``rigs`` (default all four); every problem is one line before anything runs."""
    from drill_sim.sweep import spec as sweep_spec
    from drill_sim.sweep.store import Store

    paths = {rig: config_path(options, rig) for rig in STOCK_CONFIGS if rig in rigs}
    prepared = []
    for definition in SWEEPS:
        if definition.rig not in rigs:
            continue
        directory = options.out / "sweeps" / definition.key
        text = yaml.safe_dump(spec_data(definition, options, paths[definition.rig]), sort_keys=False)
        path = directory / "spec.yaml"
        try:
            directory.mkdir(parents=True, exist_ok=True)
            if not path.is_file() or path.read_text() != text:
                path.write_text(text)
        except OSError as err:
            raise StudyError(f"--out {options.out}: cannot write {path} ({err.strerror or err})") from None
        try:
            sweep = sweep_spec.load(path)
        except sweep_spec.SpecError as err:
            message = str(err).removeprefix(f"{path}: ").removeprefix("base: ")
            message = message.replace(f"{paths[definition.rig]} with --set: ", f"--{definition.rig}-set: ")
            raise StudyError(f"{definition.rig} rig ({paths[definition.rig].name}, {definition.figures}): "
                             f"{message}") from None
        prepared.append(Prepared(definition, sweep, Store(directory), paths[definition.rig]))
    return prepared


# ------------------------------------------------------------------------------------ run


def run_cases(prepared: list[Prepared], options: Options, log: Callable[[str], None],
              on: Any = None) -> tuple[int, bool]:
    """Run every pending case of the study on one Dask client; returns (cases run, interrupted).

    The cases of all four sweeps go to the same pool (a case shared by two sweeps runs once
    and is stored in both); each row is stored as it arrives, so an interrupted study resumes.
    ``on``: a client to run on (the calibration's, kept over its evaluations); by default a
    new one of ``options.workers`` / ``options.scheduler`` for this call.
    """
    from drill_sim.shutdown import sigterm_as_interrupt
    from drill_sim.sweep import runner
    from drill_sim.sweep.case import FINAL, OK

    cases: dict[str, Any] = {}  # case id -> Case
    stores: dict[str, list[Any]] = {}  # case id -> the stores of the sweeps that hold it
    total = done = failed = 0
    for p in prepared:
        rows = p.store.rows()
        every = p.sweep.cases(p.store.bag_dir)
        total += len(every)
        for case in every:
            row = rows.get(case.case_id)
            if row is not None and row.get("status") in FINAL:
                done += 1
                failed += row["status"] != OK
        for case in p.store.pending(every, p.sweep.spec.keep_bags):
            cases.setdefault(case.case_id, case)
            stores.setdefault(case.case_id, []).append(p.store)
    ran, interrupted = 0, False
    if cases:
        log(f"study: {len(cases)} of {total} cases to run ({done} done earlier), "
            f"{options.duration:g} s each, scored from {options.score_from:g} s")
        try:
            with _client(on, options) as c, sigterm_as_interrupt():
                if on is None:
                    link = runner.dashboard_link(c)
                    log(f"study: on {options.scheduler or 'a local cluster'} "
                        f"({sum(c.nthreads().values())} worker threads){'; dashboard ' + link if link else ''}")
                bar = runner.Progress(total, done, failed, options.progress, log)

                def keep(case: Any, row: dict[str, Any]) -> None:
                    nonlocal ran
                    for store in stores[case.case_id]:
                        store.write(row)
                    ran += 1
                    bar.update(row)

                try:
                    todo = list(cases.values())
                    for _ in range(2):  # a second pass for lost cases, as drill-sim sweep
                        runner.execute(c, todo, keep)
                        todo = [case for p in prepared
                                for case in p.store.pending(p.sweep.cases(p.store.bag_dir), p.sweep.spec.keep_bags)
                                if case.case_id in cases]
                        todo = list({case.case_id: case for case in todo}.values())
                        if not todo:
                            break
                finally:
                    bar.close()
        except KeyboardInterrupt:
            interrupted = True
    for p in prepared:
        p.store.merge(p.sweep.cases(p.store.bag_dir), p.sweep.axis_keys, p.sweep.metrics)
    return ran, interrupted


@contextlib.contextmanager
def _client(given: Any, options: Options) -> Iterator[Any]:
    from drill_sim.sweep import runner

    if given is not None:
        yield given
        return
    with runner.client(options.workers, options.scheduler) as c:
        yield c


def collect(prepared: list[Prepared]) -> list[SweepResult]:
    """Every point of every sweep, with its bag's bit speed and scored stick phases."""
    results = []
    for p in prepared:
        rows = p.store.rows()
        points = []
        for case in p.sweep.cases(p.store.bag_dir):
            i = case.index
            row = rows.get(case.case_id) or {"status": "not run", "error": None, "metrics": {}, "bag": None}
            point = Point(i, p.definition.label(i), dict(case.inputs), row["status"], row.get("error"),
                          dict(row.get("metrics") or {}), row.get("bag"))
            if point.status == "ok":
                _read_bag(point, p.sweep.score_from)
            points.append(point)
        results.append(SweepResult(p.definition, p.sweep.path, p.store.table_path, p.config_path, points))
    return results


def _read_bag(point: Point, score_from: float) -> None:
    from drill_sim.analysis.metrics import stick_intervals
    from drill_sim.analysis.rundata import from_bag

    if not point.bag or not Path(point.bag).is_dir():
        point.error = "its bag is missing (the stick phases and the time series need it)"
        return
    try:
        run = from_bag(point.bag)
    except DrillSimError as err:
        point.error = f"its bag cannot be read: {err}"
        return
    point.series = (run.time, run.bit_speed, run.drive_speed)
    scored = run.time >= score_from - 1e-9
    point.stick_phases = stick_intervals(run.time[scored], run.bit_speed[scored], run.threshold, MIN_STICK)


# ------------------------------------------------------------------------------- scoring


def evaluate(check: Check, sweep: SweepResult) -> CheckResult:
    """Score ``check`` on the points of its sweep: one row per point, or one per trend."""
    label, unit, _ = QUANTITIES[check.quantity]
    definition = sweep.definition
    indices = check.points if check.points is not None else tuple(range(len(sweep.points)))
    points = [sweep.points[i] for i in indices]
    values = [p.value(check.quantity) for p in points]
    unit_text = "" if unit == "-" else f" {unit}"
    rows: list[dict[str, Any]] = []

    def row(p: Point | list[Point], ours: Any, paper: Any, tolerance: Any, passed: bool, note: str = "") -> None:
        rows.append({
            "input": [q.label for q in p] if isinstance(p, list) else p.label,
            "inputs": [q.inputs for q in p] if isinstance(p, list) else p.inputs,
            "ours": ours, "paper": paper, "tolerance": tolerance, "pass": bool(passed),
            "note": note or (_missing(p) if isinstance(p, Point) and ours is None else ""),
        })

    if check.kind == "match":
        criterion = f"{label} within ±{check.tolerance:.0%} of the paper's value"
        for i, p, ours in zip(indices, points, values):
            paper = check.paper[i]
            ok = ours is not None and abs(ours / paper - 1.0) <= (check.tolerance or 0.0)
            row(p, ours, paper, check.tolerance, ok,
                "" if ours is None else f"{ours / paper - 1.0:+.1%} from the paper")
    elif check.kind in ("falling", "rising"):
        sign = -1.0 if check.kind == "falling" else 1.0
        criterion = f"{label} {check.kind} strictly from each {definition.axis_word} to the next"
        steps = [(a, b) for a, b in zip(values, values[1:])]
        ok = all(a is not None and b is not None and sign * (b - a) > 0 for a, b in steps)
        broken = [f"{points[k].label} -> {points[k + 1].label}" for k, (a, b) in enumerate(steps)
                  if a is None or b is None or sign * (b - a) <= 0]
        if None in values:
            note = "missing: " + "; ".join(_missing(p) for p, v in zip(points, values) if v is None)
        else:
            note = "" if ok else f"not {check.kind} at " + ", ".join(broken)
        row(points, values, check.kind, None, ok, note)
    elif check.kind == "flat":
        present = [v for v in values if v is not None]
        mean = float(np.mean(present)) if present else None
        criterion = (f"{label} within ±{check.tolerance:.0%} of its mean over the sweep"
                     + (f" ({mean:.4g}{unit_text})" if mean is not None else ""))
        for p, ours in zip(points, values):
            ok = ours is not None and mean is not None and None not in values \
                and abs(ours / mean - 1.0) <= (check.tolerance or 0.0)
            row(p, ours, "about unchanged", check.tolerance, ok,
                "" if ours is None or mean is None else f"{ours / mean - 1.0:+.1%} from the mean")
    elif check.kind == "at_least":
        criterion = f"{label} >= {check.tolerance:g}{unit_text}"
        for p, ours in zip(points, values):
            count = None if p.stick_phases is None else len(p.stick_phases)
            row(p, ours, f">= {check.tolerance:g}{unit_text}", check.tolerance,
                ours is not None and ours >= (check.tolerance or 0.0),
                "" if ours is None else f"{count} stick phases of >= {MIN_STICK:g} s scored")
    elif check.kind == "fading":
        first = sweep.points[0]
        reference = first.value(check.quantity)
        criterion = f"{label} below {check.tolerance:g} and below its value at {first.label}"
        for p, ours in zip(points, values):
            ok = ours is not None and reference is not None and ours < (check.tolerance or 0.0) and ours < reference
            row(p, ours, f"< {check.tolerance:g} and < the value at {first.label}", check.tolerance, ok,
                "" if ours is None or reference is None else f"{first.label}: {reference:.4g}")
    else:  # pragma: no cover (Kind is a closed Literal)
        raise ValueError(f"unknown check kind {check.kind}")
    return CheckResult(check, criterion, rows)


def _missing(p: Point) -> str:
    if p.status == "ok":
        return f"{p.label}: {p.error or 'no value (the metric is undefined on this record)'}"
    return f"{p.label}: {p.status}" + (f" ({p.error})" if p.error else "")


def run(options: Options, log: Callable[[str], None] | None = None) -> StudyResult:
    """Run (or resume) the study into ``options.out`` and score it; the report is :mod:`.report`'s."""
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    start = time.perf_counter()
    prepared = prepare(options)
    ran, interrupted = run_cases(prepared, options, log)
    sweeps = collect(prepared)
    by_key = {s.definition.key: s for s in sweeps}
    checks = [evaluate(check, by_key[check.sweep]) for check in CHECKS]
    return StudyResult(options, sweeps, checks, interrupted, ran, time.perf_counter() - start)


__all__ = ["CheckResult", "Options", "StudyError", "StudyResult", "evaluate", "run"]
