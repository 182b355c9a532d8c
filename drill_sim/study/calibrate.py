"""``drill-sim study paper --calibrate``: fit the parameters the paper does not give to its figures.

The paper gives its field and lab pipes, the similarity ratios, the drive speeds, the loads
and the results; it gives no wall friction, bit wear, mud, damping or drive parameters. This
module fits a few of those (:data:`PARAMETERS`, 2-4 per rig, each with bounds a rig of that
kind can physically have) so that the rig's study sweeps come closest to the issue 9 targets
of :data:`.reference.CHECKS`; everything else stays as the stock config has it.

Procedure, for each rig:

1. The parameters map to the unit cube, linearly or (for a bound ratio of 10 or more) in
   log, and back to values rounded to :data:`SIGNIFICANT` figures (so an evaluation is named
   by the config values it ran with, and a re-run finds it).
2. One evaluation runs the rig's two sweeps of the study (field: Figs 6-7 speeds and Fig 8
   loads, 12 cases; lab: Figs 12-13 and 14-15, 6 cases) with :func:`.paper.prepare`,
   :func:`.paper.run_cases` and :func:`.paper.collect`, ``duration`` simulated seconds per
   case (default :data:`DEFAULT_DURATION`, scored over the second half as the study), on one
   Dask client kept for the whole calibration; then every check of the rig is scored by
   :func:`.paper.evaluate`, the study's own scoring.
3. The objective (:func:`objective`) is the mean over the rig's issue 9 target checks of the
   mean squared normalised residual of the check's points (:func:`residuals`): 0 on the
   paper's value, 1 at the edge of the tolerance, so a passing check costs < 1 per point.
   One-sided checks (trends, ``at_least``, ``fading``) cost 0 when they pass and 1 plus the
   size of the miss when they fail; a point with no value (a diverged case) costs
   :data:`MISSING` (3, squared 9).
4. :func:`scipy.optimize.minimize` with ``method="Nelder-Mead"`` and ``bounds`` on the unit
   cube, from the config's value (or :attr:`Parameter.start` when that is outside the
   bounds, as the field's Stribeck speed of 0 is), initial simplex steps of
   :data:`SIMPLEX_STEP`, ``xatol`` :data:`X_TOLERANCE`: derivative-free, so the noise of a
   finite record does not mislead a gradient, and it spends its first ``n + 1`` evaluations
   exploring each parameter. A hard ``budget`` of distinct evaluations ends it; the result is
   the evaluation that passes the most targets, the lowest objective among those
   (:func:`best_of`): the objective is a smooth surrogate that Nelder-Mead can follow, but a
   target is what the study judges, and the surrogate may rate a near miss on two targets
   below a clear miss on one.

Each evaluation's cases are kept in ``OUT/calibration/<rig>/<values>/`` (a study directory of
that rig alone: its sweeps' specs, tables and bags) and its result appended to
``OUT/calibration/<rig>/evaluations-<setting>.jsonl`` (one file per config, overrides,
duration and objective constants), so an interrupted calibration re-run with the same command
replays the evaluations done (the optimiser is deterministic) and resumes the case that was
running; a larger ``budget`` goes on from where a smaller one stopped. The result is a full
rig config per rig (:func:`fitted_config_text`): the stock config with the fitted values, its
header stating the parameters, their bounds, the objective, every residual, the evaluation
count, the command and the date.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from drill_sim.config import ConfigError, apply_overrides, from_mapping, read_yaml
from drill_sim.errors import DrillSimError

from . import paper
from .paper import CheckResult, Options, StudyError
from .reference import BY_SWEEP, CHECKS, Check

#: [s] simulated per case of an evaluation, by rig (the study's 60 s would cost 1.5-3x). The field
#: string winds up for ~15 s at 17.9 rpm before its bit first slips, so 40 s leaves the scored
#: second half a few stick-slip periods; the lab rig's oscillation (~15 Hz) settles in a second.
DEFAULT_DURATION = {"field": 40.0, "lab": 20.0}
DEFAULT_BUDGET = 6  # distinct evaluations per rig
SIGNIFICANT = 3  # significant figures of a fitted value
SIMPLEX_STEP = 0.3  # initial simplex edge in the unit cube
X_TOLERANCE = 0.02  # Nelder-Mead's xatol in the unit cube: 2 % of a parameter's range
MISSING = 3.0  # the residual of a point without a value
#: A trend step against the paper of this fraction of the sweep's mean adds 1 to its residual:
#: 0.5 weighs a step back of half the mean (r = 2) like a value 40 % off a ±20 % tolerance, so
#: a noisy trend does not outweigh values an order of magnitude off the paper.
TREND_SCALE = 0.5
FITTED_CONFIGS = {"field": "paper_field.yaml", "lab": "paper_lab.yaml"}


class CalibrationError(StudyError):
    """A calibration that cannot start (bad bounds, an unknown parameter, a budget of 0)."""


@dataclass(frozen=True)
class Parameter:
    """One fitted value: its dotted config key, its bounds and why a rig can have them."""

    key: str
    low: float
    high: float
    why: str = ""
    start: float | None = None  # where the fit starts when the config's value is outside the bounds

    @property
    def log(self) -> bool:
        return self.low > 0 and self.high / self.low >= 10.0

    def value(self, u: float) -> float:
        """The config value at ``u`` in [0, 1], rounded to :data:`SIGNIFICANT` figures."""
        u = min(1.0, max(0.0, float(u)))
        raw = (math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low))) if self.log
               else self.low + u * (self.high - self.low))
        return min(self.high, max(self.low, _round(raw)))

    def unit(self, value: float) -> float:
        """``value`` in the unit cube, clipped into the bounds."""
        value = min(self.high, max(self.low, float(value)))
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def text(self) -> str:
        return f"{self.key} in [{self.low:g}, {self.high:g}]{' (log)' if self.log else ''}"


def _round(value: float) -> float:
    if value == 0 or not math.isfinite(value):
        return value
    return float(f"{value:.{SIGNIFICANT}g}")


#: The fitted parameters of each rig and their bounds. Chosen because they move the targets
#: (the README's study: the wall's Stribeck speed moved Figs 6-7 into the paper's band; the
#: bit law governs the lab rig) and because the paper gives none of them:
PARAMETERS: dict[str, tuple[Parameter, ...]] = {
    "field": (
        Parameter("contact.stribeck_speed", 0.02, 0.5,
                  "v_s [m/s], the wall friction's Stribeck speed: 0.02-0.5 m/s is the range reported for "
                  "lubricated steel on steel or rock (mixed lubrication); it sets how much of the static "
                  "friction a slow slip keeps, so the peak ratio at low drive speed (Fig 7). The stock 0 "
                  "(no weakening) is outside: the fit starts from the README's chosen 0.1 m/s", start=0.1),
        Parameter("bit.rgd.wear_flat_length", 0.002, 0.012,
                  "ℓ [m], the bit's total wear-flat length: 2 mm (a sharp PDC bit) to 12 mm (a worn one); "
                  "it sets the share of the WOB the flats carry as friction, so how stick time grows with "
                  "load (Fig 8)"),
    ),
    "lab": (
        Parameter("bit.velocity_weakening.kinetic_friction", 0.2, 0.7,
                  "μ_kb [-], the end piece's friction on the loading plate when sliding fast, under "
                  "μ_sb = 0.8: 0.2-0.7 spans lubricated (the rig runs in water) to dry steel"),
        Parameter("bit.velocity_weakening.stribeck_speed", 0.3, 10.0,
                  "Ω_s [rad/s], the speed over which that friction falls: 0.3-10 rad/s (0.03-1 of the "
                  "100 rpm drive) brackets the similar 2.8 rad/s of the field rig's 1 rad/s"),
        Parameter("damping.stiffness_coefficient", 3e-5, 1e-3,
                  "Θ₂ [s], the polymer pipe's material damping: a loss factor η = 0.005-0.1 (polymers are "
                  "10-100x lossier than steel) at the first torsional mode (≈ 15 Hz) is Θ₂ = η/ω ≈ "
                  "5e-5-1e-3 s; the stock 7.1e-5 is the steel value scaled by similarity"),
    ),
}


def rig_checks(rig: str, targets_only: bool = False) -> list[Check]:
    return [c for c in CHECKS if BY_SWEEP[c.sweep].rig == rig and (c.target or not targets_only)]


# ------------------------------------------------------------------------------ parameters


def parse_parameter(text: str) -> Parameter:
    """``KEY=LOW:HIGH`` (as ``--field-fit`` / ``--lab-fit`` give it) as a :class:`Parameter`."""
    key, sep, bounds = text.partition("=")
    low_text, colon, high_text = bounds.partition(":")
    if not sep or not colon or not key.strip():
        raise CalibrationError(f"fit {text!r}: expected KEY=LOW:HIGH, e.g. contact.stribeck_speed=0.02:0.5")
    try:
        low, high = float(low_text), float(high_text)
    except ValueError:
        raise CalibrationError(f"fit {text!r}: the bounds must be numbers") from None
    if not (math.isfinite(low) and math.isfinite(high)) or low >= high:
        raise CalibrationError(f"fit {text!r}: the bounds must be finite with LOW < HIGH")
    return Parameter(key.strip(), low, high, "given on the command line")


def check_parameters(rig: str, parameters: Sequence[Parameter], base: dict[str, Any]) -> None:
    """Each parameter a numeric value of the rig's config, both bounds valid there; one line if not."""
    from drill_sim.config import flat, from_mapping as validated

    if not parameters:
        raise CalibrationError(f"{rig} rig: no parameters to fit")
    if len(parameters) > 4:
        raise CalibrationError(f"{rig} rig: {len(parameters)} parameters to fit; at most 4 (each costs evaluations)")
    keys = [p.key for p in parameters]
    if len(set(keys)) != len(keys):
        raise CalibrationError(f"{rig} rig: a parameter is fitted twice ({', '.join(keys)})")
    known = flat(validated(base, f"{rig} rig"))
    for p in parameters:
        value = known.get(p.key)
        if p.key not in known:
            raise CalibrationError(f"{rig} rig: fit {p.key}: unknown parameter (see drill-sim params)")
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise CalibrationError(f"{rig} rig: fit {p.key}: not a number ({value!r}); only numeric values are fitted")
        for bound in (p.low, p.high):
            try:
                validated(apply_overrides(base, [f"{p.key}={bound!r}"]), f"{rig} rig")
            except ConfigError as err:
                raise CalibrationError(f"{rig} rig: fit {p.text()}: the bound {bound:g} is not a valid value "
                                       f"({str(err).removeprefix(f'{rig} rig: ')})") from None


# ------------------------------------------------------------------------------- objective


def residuals(result: CheckResult) -> list[float]:
    """The check's points as normalised residuals: |r| <= 1 passes a two-sided point, 0 a one-sided one."""
    check = result.check
    out: list[float] = []
    for row in result.rows:
        ours, tolerance = row["ours"], check.tolerance
        if check.kind in ("match", "flat"):
            if ours is None or tolerance is None:
                out.append(MISSING)
                continue
            reference = row["paper"] if check.kind == "match" else _mean_of(result)
            out.append((ours / reference - 1.0) / tolerance if reference else MISSING)
        elif check.kind in ("falling", "rising"):
            values = list(ours)
            if None in values:
                out.append(MISSING)
                continue
            sign = -1.0 if check.kind == "falling" else 1.0
            scale = float(np.mean(np.abs(values))) or 1.0
            for a, b in zip(values, values[1:]):
                step = sign * (b - a) / scale
                out.append(0.0 if step > 0 else 1.0 + abs(step) / TREND_SCALE)
        elif check.kind == "at_least":
            if ours is None or not tolerance:
                out.append(MISSING)
            else:
                out.append(0.0 if ours >= tolerance else 1.0 + (tolerance - ours) / tolerance)
        elif check.kind == "fading":
            if ours is None or not tolerance:
                out.append(MISSING)
            else:
                out.append(0.0 if row["pass"] else 1.0 + max(0.0, ours - tolerance) / tolerance)
        else:  # pragma: no cover (Kind is a closed Literal)
            raise ValueError(f"unknown check kind {check.kind}")
    return out


def _mean_of(result: CheckResult) -> float | None:
    values = [r["ours"] for r in result.rows]
    return None if None in values or not values else float(np.mean(values))


def best_of(evaluations: list[Evaluation] | tuple[Evaluation, ...]) -> Evaluation | None:
    """The evaluation passing the most targets; among those, the lowest objective (None when there is none)."""
    return min(evaluations, key=lambda e: (-e.targets_passed[0], e.objective)) if evaluations else None


def objective(results: Sequence[CheckResult]) -> float:
    """The mean over ``results`` of each check's mean squared residual (:func:`residuals`)."""
    costs = [float(np.mean(np.square(r))) for r in (residuals(c) for c in results) if r]
    return float(np.mean(costs)) if costs else math.inf


def summary(results: Sequence[CheckResult]) -> dict[str, Any]:
    """Per check: pass, residuals, ours and the paper's (what the log and the config header show)."""
    return {c.check.key: {"pass": c.passed, "target": c.check.target, "residuals": [round(r, 4) for r in residuals(c)],
                          "ours": [r["ours"] for r in c.rows], "paper": [r["paper"] for r in c.rows]}
            for c in results}


# ------------------------------------------------------------------------------ evaluating


@dataclass
class Evaluation:
    values: dict[str, float]  # config key -> value
    objective: float
    checks: dict[str, Any]  # summary() of every check of the rig
    wall_time: float
    failed_cases: int
    cached: bool = False

    @property
    def targets_passed(self) -> tuple[int, int]:
        targets = [c for c in self.checks.values() if c["target"]]
        return sum(c["pass"] for c in targets), len(targets)


@dataclass
class RigResult:
    rig: str
    parameters: tuple[Parameter, ...]
    start: dict[str, float]
    evaluations: list[Evaluation]
    best: Evaluation | None
    duration: float = 0.0  # s per case
    config_text: str | None = None
    config_path: Path | None = None


@dataclass
class CalibrationResult:
    rigs: list[RigResult]
    interrupted: bool
    wall_time: float
    budget: int
    out: Path


#: One evaluation: (rig, values, seconds per case) -> (every check of the rig scored, cases failed, interrupted).
Runner = Callable[[str, dict[str, float], float], tuple[list[CheckResult], int, bool]]


class _Interrupted(DrillSimError):
    """An evaluation was interrupted (Ctrl-C, SIGTERM): the fit stops, a re-run resumes it."""


class _BudgetSpent(DrillSimError):
    """The budget of distinct evaluations is spent: ends the optimiser from inside its objective."""


def evaluation_name(values: dict[str, float]) -> str:
    """A readable, unique directory name for an evaluation's values."""
    text = "_".join(f"{key.rsplit('.', 1)[-1]}={value:g}" for key, value in values.items())
    digest = hashlib.sha1(json.dumps(values, sort_keys=True).encode()).hexdigest()[:8]
    return f"{text[:120]}-{digest}"


def study_runner(options: Options, base_overrides: dict[str, tuple[str, ...]], client: Any,
                 log: Callable[[str], None]) -> Runner:
    """An evaluation by the study's own machinery: the rig's sweeps with ``values`` set, scored."""

    def run(rig: str, values: dict[str, float], duration: float) -> tuple[list[CheckResult], int, bool]:
        sets = tuple(base_overrides.get(rig, ())) + tuple(f"{k}={v!r}" for k, v in values.items())
        eval_options = Options(out=options.out / "calibration" / rig / evaluation_name(values),
                               duration=duration, configs=dict(options.configs),
                               overrides={rig: sets}, workers=options.workers, scheduler=options.scheduler,
                               progress=False)
        prepared = paper.prepare(eval_options, rigs=(rig,))
        _, interrupted = paper.run_cases(prepared, eval_options, lambda _text: None, on=client)
        sweeps = {s.definition.key: s for s in paper.collect(prepared)}
        failed = sum(p.status != "ok" for s in sweeps.values() for p in s.points)
        return [paper.evaluate(c, sweeps[c.sweep]) for c in rig_checks(rig)], failed, interrupted

    return run


def calibrate_rig(rig: str, parameters: Sequence[Parameter], start: dict[str, float], budget: int,
                  duration: float, runner: Runner, cache: Path | None, log: Callable[[str], None]) -> RigResult:
    """Minimise :func:`objective` over ``parameters`` from ``start`` with at most ``budget`` distinct evaluations."""
    from scipy.optimize import minimize

    done = _read_cache(cache)
    evaluations: list[Evaluation] = []
    seen: dict[str, Evaluation] = {}
    targets = {c.key for c in rig_checks(rig, targets_only=True)}

    def f(u: np.ndarray) -> float:
        values = {p.key: p.value(x) for p, x in zip(parameters, u)}
        name = json.dumps(values, sort_keys=True)
        if name in seen:  # a point the simplex came back to (values are rounded): free, not counted
            return seen[name].objective
        if len(seen) >= budget:
            raise _BudgetSpent
        if name in done:
            evaluation = done[name]
        else:
            start_time = time.perf_counter()
            results, failed, interrupted = runner(rig, values, duration)
            if interrupted:
                raise _Interrupted
            target_results = [c for c in results if c.check.key in targets]
            evaluation = Evaluation(values, objective(target_results), summary(results),
                                    time.perf_counter() - start_time, failed)
            _append_cache(cache, name, evaluation)
        seen[name] = evaluation
        evaluations.append(evaluation)
        passed, total = evaluation.targets_passed
        log(f"calibrate {rig}: evaluation {len(seen)}/{budget}: "
            + " ".join(f"{k}={v:g}" for k, v in values.items())
            + f" -> objective {evaluation.objective:.4g}, {passed}/{total} targets pass"
            + (f", {evaluation.failed_cases} cases failed" if evaluation.failed_cases else "")
            + (" (cached)" if evaluation.cached else f" ({evaluation.wall_time:.0f} s)"))
        return evaluation.objective

    x0 = np.array([p.unit(start[p.key]) for p in parameters])
    simplex = [x0]
    for i in range(len(parameters)):
        vertex = x0.copy()
        vertex[i] = x0[i] + SIMPLEX_STEP if x0[i] + SIMPLEX_STEP <= 1.0 else x0[i] - SIMPLEX_STEP
        simplex.append(vertex)
    try:
        minimize(f, x0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(parameters),
                 options={"initial_simplex": np.array(simplex), "xatol": X_TOLERANCE, "fatol": 1e-3,
                          "maxfev": 20 * budget, "maxiter": 20 * budget})
    except _BudgetSpent:
        pass
    best = best_of(evaluations)
    return RigResult(rig, tuple(parameters), dict(start), evaluations, best, duration)


def _read_cache(path: Path | None) -> dict[str, Evaluation]:
    if path is None or not path.is_file():
        return {}
    out: dict[str, Evaluation] = {}
    for line in path.read_text().splitlines():
        try:
            data = json.loads(line)
            out[data["name"]] = Evaluation(data["values"], float(data["objective"]), data["checks"],
                                           float(data["wall_time"]), int(data["failed_cases"]), cached=True)
        except (ValueError, KeyError, TypeError):
            continue  # a line cut by an interruption: that evaluation runs again
    return out


def _append_cache(path: Path | None, name: str, e: Evaluation) -> None:
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as fh:
        fh.write(json.dumps({"name": name, "values": e.values, "objective": e.objective, "checks": e.checks,
                             "wall_time": e.wall_time, "failed_cases": e.failed_cases}) + "\n")


# ------------------------------------------------------------------------------- the configs


def fitted_config_text(rig: str, config: Path, overrides: Sequence[str], result: RigResult,
                       budget: int, command: str) -> str:
    """The rig's full config: ``config`` with ``overrides`` and the fitted values, its header the fit's record."""
    assert result.best is not None
    best, duration = result.best, result.duration
    data = read_yaml(config, ConfigError) or {}
    sets = list(overrides) + [f"{k}={v!r}" for k, v in best.values.items()]
    data = apply_overrides(data, sets)
    from_mapping(data, f"fitted {rig} config")  # it loads, or this is a bug
    passed, total = best.targets_passed
    lines = [
        f"# The paper's {rig} rig, calibrated: {config.name} with the values below fitted to the paper's figures",
        "# by `drill-sim study paper --calibrate` (drill_sim/study/calibrate.py states the procedure).",
        f"# Command: {command}",
        f"# Date: {_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
        f"# Evaluations: {len(result.evaluations)} of a budget of {budget}, each the rig's study sweeps at "
        f"{duration:g} s per case (scored from {duration / 2:g} s)",
        "#",
        f"# Fitted (why these bounds: PARAMETERS in drill_sim/study/calibrate.py, or --{rig}-fit in the command):",
    ]
    for p in result.parameters:
        lines.append(f"#   {p.key} = {best.values[p.key]:g}   (start {result.start[p.key]:g}, "
                     f"bounds [{p.low:g}, {p.high:g}]{', log' if p.log else ''})")
    if overrides:
        lines.append(f"# Also set (--{rig}-set): {', '.join(overrides)}")
    lines += [
        "# Physical (not fitted): every other value, as the stock config has it.",
        "#",
        f"# Objective {best.objective:.4g} (mean over the targets of the mean squared residual; 1 = at the "
        f"tolerance); {passed} of {total} targets pass at {duration:g} s per case.",
        "# Residuals per check (0 = the paper's value, |r| <= 1 within its tolerance; a trend or bound: 0 passes):",
    ]
    for key, c in best.checks.items():
        ours = ", ".join(_show(v) for v in c["ours"])
        lines.append(f"#   {key}{' (target)' if c['target'] else ''}: {'pass' if c['pass'] else 'FAIL'}; "
                     f"residuals {', '.join(f'{r:.3g}' for r in c['residuals'])}; ours {ours}")
    lines += ["", yaml.safe_dump(data, sort_keys=False, allow_unicode=True)]
    return "\n".join(lines)


def _show(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    if value is None:
        return "none"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


# ------------------------------------------------------------------------------------ run


@dataclass(frozen=True)
class Request:
    rigs: tuple[str, ...]
    budget: int = DEFAULT_BUDGET
    duration: float | None = None  # None: DEFAULT_DURATION of each rig
    parameters: dict[str, tuple[Parameter, ...]] = field(default_factory=dict)  # rig -> given (else PARAMETERS)
    write_configs: Path | None = None  # also write the fitted configs here (e.g. config/)
    command: str = "drill-sim study paper --calibrate"


def run(options: Options, request: Request, log: Callable[[str], None] | None = None,
        runner: Runner | None = None) -> CalibrationResult:
    """Calibrate ``request.rigs`` into ``options.out / "calibration"``; every bad input is one line first.

    ``runner``: how an evaluation runs (default :func:`study_runner` on one Dask client of
    ``options.workers`` / ``options.scheduler``); the tests give one of their own.
    """
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    if request.budget < 1:
        raise CalibrationError(f"--budget {request.budget}: at least 1 evaluation per rig")
    if request.duration is not None and not (math.isfinite(request.duration) and request.duration > 0):
        raise CalibrationError(f"--calibrate-duration {request.duration}: must be a positive number of seconds")
    start_time = time.perf_counter()
    plans = []
    for rig in request.rigs:
        parameters = request.parameters.get(rig) or PARAMETERS[rig]
        config = paper.config_path(options, rig)
        data = read_yaml(config, StudyError) or {}
        if not isinstance(data, dict):
            raise CalibrationError(f"{config}: the top level must be a mapping of sections")
        try:
            base = apply_overrides(data, list(options.overrides.get(rig, ())))
            known = _flat_of(base, rig)
        except ConfigError as err:
            raise CalibrationError(f"{rig} rig ({config.name}): {err}") from None
        check_parameters(rig, parameters, base)
        start = {p.key: float(known[p.key]) if p.start is None or p.low <= known[p.key] <= p.high else p.start
                 for p in parameters}
        duration = request.duration or DEFAULT_DURATION[rig]
        plans.append((rig, tuple(parameters), config, start, duration))
    paper.prepare(Options(out=options.out / "calibration" / "check", configs=options.configs,
                          overrides=options.overrides), rigs=request.rigs)  # the study's own refusals first
    result = CalibrationResult([], False, 0.0, request.budget, options.out)
    with _client_if(runner is None, options) as client:
        run_evaluation = runner or study_runner(options, options.overrides, client, log)
        for rig, parameters, config, start, duration in plans:
            log(f"calibrate {rig}: {', '.join(p.text() for p in parameters)}; budget {request.budget} "
                f"evaluations of {duration:g} s per case")
            cache = options.out / "calibration" / rig / f"evaluations-{_setting(config, options, rig, duration)}.jsonl"
            try:
                rig_result = calibrate_rig(rig, parameters, start, request.budget, duration, run_evaluation, cache, log)
            except _Interrupted:
                result.interrupted = True
                break
            if rig_result.best is not None:
                rig_result.config_text = fitted_config_text(rig, config, options.overrides.get(rig, ()), rig_result,
                                                            request.budget, request.command)
                target = options.out / "calibration" / FITTED_CONFIGS[rig]
                _write(target, rig_result.config_text)
                rig_result.config_path = target
                if request.write_configs is not None:
                    rig_result.config_path = request.write_configs / FITTED_CONFIGS[rig]
                    _write(rig_result.config_path, rig_result.config_text)
            result.rigs.append(rig_result)
    result.wall_time = time.perf_counter() - start_time
    return result


def _flat_of(data: dict[str, Any], rig: str) -> dict[str, Any]:
    from drill_sim.config import flat

    return flat(from_mapping(data, f"{rig} rig"))


def _setting(config: Path, options: Options, rig: str, duration: float) -> str:
    """What an evaluation's result depends on besides its values: the config, the overrides, the duration."""
    setting = json.dumps([config.read_text(errors="replace"), list(options.overrides.get(rig, ())), duration,
                          MISSING, TREND_SCALE])
    return hashlib.sha1(setting.encode()).hexdigest()[:10]


def _write(path: Path, text: str) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as err:
        raise CalibrationError(f"{path}: cannot write ({err.strerror or err})") from None


class _NoClient:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: Any) -> None:
        return None


def _client_if(needed: bool, options: Options) -> Any:
    if not needed:
        return _NoClient()
    from drill_sim.sweep import runner

    return runner.client(options.workers, options.scheduler)


def text(result: CalibrationResult) -> str:
    """The terminal summary: per rig the fitted values, the objective and the targets passed."""
    lines = []
    for r in result.rigs:
        if r.best is None:
            lines.append(f"{r.rig}: no evaluation finished")
            continue
        passed, total = r.best.targets_passed
        lines.append(f"{r.rig}: best of {len(r.evaluations)} evaluations: objective {r.best.objective:.4g}, "
                     f"{passed}/{total} targets pass at {r.duration:g} s per case; "
                     + ", ".join(f"{k}={v:g}" for k, v in r.best.values.items()))
        if r.config_path is not None:
            lines.append(f"  config: {r.config_path}")
    written = {r.rig: r.config_path for r in result.rigs if r.config_path is not None}
    if written:
        args = " ".join(f"--{rig}-config {path}" for rig, path in written.items())
        lines.append(f"next: drill-sim study paper {args}   (the full study with the fitted configs)")
    return "\n".join(lines)


__all__ = ["PARAMETERS", "CalibrationError", "CalibrationResult", "Parameter", "Request", "objective",
           "parse_parameter", "residuals", "run", "text"]
