"""The ``drill-sim`` command: run, modes, params, bag recover.

User errors (a bad config, ``--set``, schedule, recording path) are one line on stderr,
``drill-sim: error: <message>``, and exit code 2, never a traceback: the message already names
the key or entry, and a traceback would bury it. Anything else is a bug and keeps its
traceback. A run stopped by SIGINT/SIGTERM prints its partial summary and exits with
128 + the signal number, as a shell expects.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import NoReturn

from drill_sim.errors import DrillSimError, SolverError
from drill_sim.io.errors import BagError

PROG = "drill-sim"
EXIT_USER_ERROR = 2


class _UserError(Exception):
    """An argparse usage error, reported like the others (one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix(PROG).strip()
        where = f"{command}: " if command else ""
        raise _UserError(f"{where}{message} (see {self.prog} --help)")


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive number of seconds")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be at least 1")
    return value


def _config_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="FILE", help="rig configuration YAML (default: built-in defaults)")
    parser.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                        help="override one config value, e.g. --set top_drive.initial_speed_cmd=6 (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog=PROG, description="Real-time finite-element drillstring simulator.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    run = sub.add_parser("run", help="simulate headless and record the run as an MCAP bag")
    _config_arguments(run)
    run.add_argument("--duration", type=_positive_seconds, default=60.0, metavar="S",
                     help="simulated seconds (default 60)")
    run.add_argument("--schedule", metavar="FILE", help="command schedule (.yaml or .csv)")
    run.add_argument("--out", metavar="PATH",
                     help="recording path (default runs/<config-stem>-<UTC timestamp>.mcap)")
    run.add_argument("--overwrite", action="store_true", help="replace an existing recording at --out")
    run.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    run.set_defaults(handler=_cmd_run)

    modes = sub.add_parser("modes", help="natural frequencies and critical rotary speeds")
    _config_arguments(modes)
    modes.add_argument("--count", type=_positive_int, default=10, metavar="N", help="lowest N modes of each kind: axial, torsional, lateral (default 10)")
    modes.add_argument("--json", action="store_true", help="print JSON instead of a table")
    modes.set_defaults(handler=_cmd_modes)

    params = sub.add_parser("params", help="the parameter table (key, symbol, unit, default, meaning)")
    params.add_argument("--markdown", action="store_true", help="as a Markdown table (for the README)")
    params.set_defaults(handler=_cmd_params)

    bench = sub.add_parser("bench", help="speed figures of the headless simulator on this machine")
    bench.add_argument("--config", metavar="FILE", help="rig configuration YAML (default: built-in defaults)")
    bench.add_argument("--seconds", type=_positive_seconds, default=10.0, metavar="S",
                       help="simulated seconds per case (default 10)")
    bench.add_argument("--elements", type=_positive_int, nargs="*", default=[100, 300, 1000, 3000], metavar="N",
                       help="element counts of the scaling study (default 100 300 1000 3000)")
    bench.add_argument("--json", metavar="FILE", help="also write the figures as JSON (for tracking)")
    bench.set_defaults(handler=_cmd_bench)

    bag = sub.add_parser("bag", help="recording utilities")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, parser_class=_Parser, metavar="ACTION")
    recover = bag_sub.add_parser("recover", help="repair a recording cut short by a crash or kill -9")
    recover.add_argument("path", help="bag directory, its .mcap, or the --out path of the run")
    recover.add_argument("--keep-original", action="store_true", help="keep the cut file as *.mcap.truncated")
    recover.set_defaults(handler=_cmd_recover)
    return parser


# ---------------------------------------------------------------------------------- commands


def _load_config(args: argparse.Namespace):  # -> Config (import deferred: keeps --help fast)
    from drill_sim.config import load

    return load(args.config, args.overrides)


def _default_out(config_path: str | None) -> Path:
    stem = Path(config_path).stem if config_path else "default"
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"{stem}-{stamp}.mcap"


def _cmd_run(args: argparse.Namespace) -> int:
    from drill_sim.stepping.schedule import Schedule

    config = _load_config(args)  # user errors first, before the heavy imports
    schedule = Schedule.load(args.schedule) if args.schedule else Schedule()
    schedule.check_against(config)
    out = Path(args.out) if args.out else _default_out(args.config)

    from drill_sim.io.recorder import BagRecorder
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.simulator import Simulator

    recorder = BagRecorder(out, overwrite=args.overwrite)
    if recorder.paths.directory.exists() and any(recorder.paths.directory.iterdir()) and not args.overwrite:
        raise BagError(f"{recorder.paths.directory} exists and is not empty; pass --overwrite or another --out")
    sim = Simulator(config)
    try:
        summary = run_headless(sim, args.duration, schedule, recorder, progress=args.progress)
    except SolverError as err:
        raise _WithRecording(err, recorder.paths.directory) from None
    print(format_summary(summary))
    return 128 + summary.stop_signal if summary.stop_signal is not None else 0


class _WithRecording(DrillSimError):
    """A run error, with where the (valid, partial) recording is."""

    def __init__(self, err: DrillSimError, path: Path) -> None:
        super().__init__(f"{err}; the recording up to the failure is in {path}")


def format_summary(summary) -> str:  # summary: RunSummary
    """The run summary as an aligned two-column table."""
    s = summary
    rows = [
        ("simulated time", f"{s.simulated_time:.3f} s" + ("  (interrupted)" if s.interrupted else "")),
        ("wall time", f"{s.wall_time:.3f} s"),
        ("real-time factor", f"{s.real_time_factor:.2f}"),
        ("bit speed min/mean/max", f"{s.bit_speed_min:.3f} / {s.bit_speed_mean:.3f} / {s.bit_speed_max:.3f} rad/s"),
        ("", f"{s.bit_rpm_min:.1f} / {s.bit_rpm_mean:.1f} / {s.bit_rpm_max:.1f} rpm"),
        ("stick time", f"{s.stick_time:.3f} s ({100.0 * s.stick_fraction:.1f} %)"),
        ("samples", f"{s.n_samples} at {s.output_rate:g} Hz"),
        ("output", str(s.output) if s.output is not None else "-"),
    ]
    width = max(len(label) for label, _ in rows)
    return "\n".join(f"{label:<{width}}  {value}" for label, value in rows)


def _cmd_modes(args: argparse.Namespace) -> int:
    config = _load_config(args)  # user errors first, before the heavy imports

    from drill_sim.physics.modal import modal_analysis

    modes = modal_analysis(config, count=args.count)
    if args.json:
        data = [
            {
                "index": i + 1,
                "kind": m.kind,
                "frequency_hz": float(m.frequency),
                "critical_rpm": float(m.critical_rpm),
                "blade_pass_rpm": float(m.blade_pass_rpm),
                "energy_fractions": {k: float(v) for k, v in m.energy_fractions.items()},
            }
            for i, m in enumerate(modes)
        ]
        print(json.dumps(data, indent=2))
        return 0
    header = ("#", "kind", "f [Hz]", "1x rpm", "blade-pass rpm", "energy axial/torsional/lateral")
    rows = [
        (
            str(i + 1), m.kind, f"{m.frequency:.4g}", f"{m.critical_rpm:.1f}", f"{m.blade_pass_rpm:.1f}",
            " / ".join(f"{m.energy_fractions.get(k, 0.0):.2f}" for k in ("axial", "torsional", "lateral")),
        )
        for i, m in enumerate(modes)
    ]
    print(_table(header, rows, right=(0, 2, 3, 4)))
    return 0


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], right: Sequence[int] = ()) -> str:
    widths = [max(len(r[c]) for r in (header, *rows)) for c in range(len(header))]

    def line(cells: Sequence[str]) -> str:
        return "  ".join(
            (cell.rjust(w) if c in right else cell.ljust(w)) for c, (cell, w) in enumerate(zip(cells, widths))
        ).rstrip()

    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


def _cmd_params(args: argparse.Namespace) -> int:
    from drill_sim.config import parameter_table

    rows = [(key, symbol, unit, _number_text(default), meaning) for key, symbol, unit, default, meaning in parameter_table()]
    header = ("key", "symbol", "unit", "default", "meaning")
    if args.markdown:
        def cell(text: str) -> str:
            return text.replace("|", "\\|")

        lines = ["| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
        for row in rows:
            cells = [f"`{cell(row[0])}`", *(cell(v) for v in row[1:])]
            lines.append("| " + " | ".join(cells) + " |")
        print("\n".join(lines))
    else:
        print(_table(header, rows))
    return 0


def _number_text(default: str) -> str:
    """``210000000000.0`` -> ``2.1e+11``, ``7850.0`` -> ``7850``: defaults as a reader writes them."""
    try:
        return format(float(default), "g")
    except ValueError:
        return default


def _cmd_recover(args: argparse.Namespace) -> int:
    from drill_sim.io.recover import recover

    result = recover(args.path, keep_original=args.keep_original)
    if result.truncated:
        print(f"recovered {result.mcap}: kept {result.messages} messages, dropped {result.dropped}; "
              f"wrote {result.directory / 'metadata.yaml'}")
    else:
        print(f"{result.mcap} was complete ({result.messages} messages); rewrote {result.directory / 'metadata.yaml'}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from drill_sim import bench

    if args.config is not None:
        _load_config(argparse.Namespace(config=args.config, overrides=[]))  # a bad file fails in one line
    figures = bench.run(args.config, args.seconds, tuple(args.elements))
    print(bench.report(figures))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


# ---------------------------------------------------------------------------------- entry


def _fail(message: str) -> int:
    print(f"{PROG}: error: {' '.join(message.split())}", file=sys.stderr)
    return EXIT_USER_ERROR


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``drill-sim`` and ``python -m drill_sim``; returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        return int(args.handler(args))
    except _UserError as err:
        return _fail(str(err))
    except (DrillSimError, BagError) as err:
        return _fail(str(err) or type(err).__name__)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `drill-sim params | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
