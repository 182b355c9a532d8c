"""The ``drill-sim`` command: run, modes, params, analyze, replay, resim, bag recover/export.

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


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port in 0..65535")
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
    run.add_argument("--live", nargs="?", type=_port, const=8765, default=0, metavar="PORT",
                     help="also serve the run to Foxglove (connection \"Foxglove WebSocket\", ws://localhost:PORT; "
                          "default port 8765; 0: off)")
    run.add_argument("--live-host", default="127.0.0.1", metavar="HOST",
                     help="address the live server binds to (default 127.0.0.1: this machine only)")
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
    bench.add_argument("--node", action="store_true", help="also the ROS 2 node: realtime late steps, fast-mode overhead")
    bench.add_argument("--realtime-seconds", type=_positive_seconds, default=60.0, metavar="S",
                       help="wall seconds of the realtime node run (default 60; the target is stated for 600)")
    bench.add_argument("--fast-seconds", type=_positive_seconds, default=20.0, metavar="S",
                       help="simulated seconds of the fast-mode and headless comparison (default 20)")
    bench.add_argument("--live", action="store_true",
                       help="also the live Foxglove server's cost with nobody connected (fast node, headless run)")
    bench.add_argument("--live-seconds", type=_positive_seconds, default=10.0, metavar="S",
                       help="simulated seconds of each run of the --live comparison (default 10)")
    bench.set_defaults(handler=_cmd_bench)

    pub = sub.add_parser("pub", help="send a command to a running sim_node (no ROS install needed)")
    pub.add_argument("topic", help="top_drive/speed_cmd [rad/s], top_drive/torque_cmd [N·m] or hook_load_cmd [N]")
    pub.add_argument("value", type=float)
    pub.add_argument("--ns", default="/", help="the node's namespace (default /)")
    pub.add_argument("--repeat", type=_positive_int, default=1, help="publish N times at 10 Hz (default 1)")
    pub.set_defaults(handler=_cmd_pub)
    echo = sub.add_parser("echo", help="print a running sim_node's output topic (Float64 topics, drill/state)")
    echo.add_argument("topic", help="e.g. bit/rpm, bit/wob, drill/state")
    echo.add_argument("--ns", default="/", help="the node's namespace (default /)")
    echo.add_argument("--count", type=int, default=0, help="stop after N messages (default: until Ctrl-C)")
    echo.set_defaults(handler=_cmd_echo)

    bag = sub.add_parser("bag", help="recording utilities")
    bag_sub = bag.add_subparsers(dest="bag_command", required=True, parser_class=_Parser, metavar="ACTION")
    recover = bag_sub.add_parser("recover", help="repair a recording cut short by a crash or kill -9")
    recover.add_argument("path", help="bag directory, its .mcap, or the --out path of the run")
    recover.add_argument("--keep-original", action="store_true", help="keep the cut file as *.mcap.truncated")
    recover.set_defaults(handler=_cmd_recover)
    export = bag_sub.add_parser("export", help="write a recording as CSV or Parquet files (one per topic) or a LAS log")
    export.add_argument("path", help="bag directory or its .mcap")
    kind = export.add_mutually_exclusive_group(required=True)
    kind.add_argument("--csv", dest="format", action="store_const", const="csv", help="CSV files")
    kind.add_argument("--parquet", dest="format", action="store_const", const="parquet",
                      help="Parquet files (needs pyarrow: pip install 'drill_sim[export]')")
    kind.add_argument("--las", dest="format", action="store_const", const="las",
                      help="one LAS 2.0 time log of the drilling channels (mnemonics in the README)")
    export.add_argument("--out", metavar="PATH",
                        help="output directory (default <bag>-export beside the bag); with --las a .las file "
                             "or a directory (default <bag>.las beside the bag)")
    export.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics (CSV, Parquet)")
    export.set_defaults(handler=_cmd_export)

    analyze = sub.add_parser("analyze", help="stick-slip, drilling and lateral metrics of recordings (several: side by side)")
    analyze.add_argument("bags", nargs="+", metavar="BAG", help="bag directories or .mcap files")
    analyze.add_argument("--json", nargs="?", const="-", metavar="FILE", help="JSON to FILE (or stdout)")
    analyze.add_argument("--csv", nargs="?", const="-", metavar="FILE", help="CSV (long format) to FILE (or stdout)")
    analyze.add_argument("--plot", metavar="DIR", help="write PNG figures into DIR (one subdirectory per bag if several)")
    analyze.add_argument("--report", metavar="FILE.html", help="one HTML page with the table(s) and every figure")
    analyze.add_argument("--window", type=_positive_seconds, default=10.0, metavar="S", help="rolling window length (default 10 s)")
    analyze.add_argument("--step", type=_positive_seconds, metavar="S", help="rolling window step (default window/2)")
    analyze.add_argument("--threshold", type=_positive_seconds, metavar="RAD_S",
                         help="stick speed threshold [rad/s] (default: the recorded output.stick_speed, else 0.1)")
    analyze.add_argument("--min-stick", type=float, default=0.02, metavar="S",
                         help="stick phases shorter than this are not counted as cycles (default 0.02 s)")
    analyze.add_argument("--bit-radius", type=_positive_seconds, metavar="M", help="bit radius for MSE when no config was recorded")
    analyze.add_argument("--map", dest="topic_map", action="append", default=[], metavar="ROLE=TOPIC",
                         help="read a signal from another topic, e.g. --map bit_rpm=/rig/bit_rpm (roles: "
                              "state, lateral, bit_rpm, wob, tob, wrench, top_drive_speed, top_drive_torque, hook_load, config)")
    analyze.add_argument("--topic-map", dest="topic_map_file", metavar="FILE", help="YAML mapping role: topic")
    analyze.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    analyze.set_defaults(handler=_cmd_analyze)

    replay = sub.add_parser("replay", help="republish a recording on ROS 2 with its timing and /clock")
    replay.add_argument("path", metavar="BAG", help="bag directory or .mcap")
    replay.add_argument("--rate", type=_positive_seconds, default=1.0, metavar="X", help="speed factor (default 1: real time)")
    replay.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    replay.add_argument("--no-clock", dest="clock", action="store_false", help="do not publish /clock")
    replay.add_argument("--delay", type=float, default=1.0, metavar="S",
                        help="wait before the first message so subscribers discover the publishers (default 1 s)")
    replay.add_argument("--wait-subscribers", type=float, default=0.0, metavar="S",
                        help="first wait up to S seconds until every topic has a subscriber (default 0: do not wait)")
    replay.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    replay.set_defaults(handler=_cmd_replay)

    resim = sub.add_parser("resim", help="re-simulate a recording's commands and report the differences")
    resim.add_argument("path", metavar="BAG", help="bag directory or .mcap")
    resim.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                       help="override one value of the recorded config (repeatable)")
    resim.add_argument("--tolerance", type=float, default=1e-6, metavar="REL",
                       help="largest error allowed, relative to each field's peak (default 1e-6); exit 1 beyond")
    resim.add_argument("--out", metavar="PATH", help="also record the new run here")
    resim.add_argument("--overwrite", action="store_true", help="replace an existing recording at --out")
    resim.add_argument("--json", action="store_true", help="print the errors as JSON")
    resim.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    resim.set_defaults(handler=_cmd_resim)

    cil = sub.add_parser("cil", help="controller in the loop: run a controller on a scenario against sim_node (lockstep), "
                                     "score it next to the stiff-PI baseline")
    cil.add_argument("--controller", required=True, metavar="NAME|COMMAND",
                     help="stiff_pi, soft_torque, soft_speed, ztorque, or any command line starting a ROS 2 controller")
    cil.add_argument("--scenario", required=True, metavar="FILE", help="scenario YAML (config/scenarios/)")
    cil.add_argument("--duration", type=float, metavar="S", help="simulated seconds (default: the scenario's)")
    cil.add_argument("--baseline", default="stiff_pi", metavar="NAME|none",
                     help="controller scored alongside (default stiff_pi; none: skip)")
    cil.add_argument("--out", metavar="DIR", help="bag directory of the controller's run (default: a temporary one)")
    cil.add_argument("--rate", type=float, default=100.0, metavar="HZ", help="control rate (default 100)")
    cil.add_argument("--watchdog-timeout", type=float, default=0.5, metavar="S",
                     help="sim_node watchdog.timeout, simulated s (default 0.5)")
    cil.add_argument("--watchdog-action", default="ramp_down", choices=("hold", "ramp_down"))
    cil.add_argument("--json", action="store_true", help="print the results as JSON")
    cil.set_defaults(handler=_cmd_cil)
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
    live = None
    if args.live:
        from drill_sim.io.live import HeadlessLive

        live = HeadlessLive(sim, args.live, args.live_host, recorder=recorder,
                            warn=lambda text: print(f"{PROG}: warning: {text}", file=sys.stderr))
        print(f"live: Foxglove WebSocket at {live.server.url}", file=sys.stderr)
    try:
        summary = run_headless(sim, args.duration, schedule, recorder, progress=args.progress, live=live)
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


def _write_text(target: str, text: str) -> None:
    if target == "-":
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
    else:
        Path(target).parent.mkdir(parents=True, exist_ok=True)
        Path(target).write_text(text if text.endswith("\n") else text + "\n", encoding="utf-8")


def _cmd_analyze(args: argparse.Namespace) -> int:
    from drill_sim.analysis import report, rundata, windows

    topic_map = rundata.parse_topic_map(args.topic_map, args.topic_map_file)
    progress = args.progress and sys.stderr.isatty()
    analyses = []
    for bag in args.bags:
        run = rundata.from_bag(bag, topic_map, threshold=args.threshold, bit_radius=args.bit_radius, progress=progress)
        analyses.append(windows.analyze(run, args.window, args.step, args.min_stick))
    figures: dict[str, list[Path]] = {}
    if args.plot or args.report:
        import tempfile

        from drill_sim.analysis.compare import unique_names
        from drill_sim.analysis.plots import write_figures

        names = unique_names(analyses)
        base = Path(args.plot) if args.plot else Path(tempfile.mkdtemp(prefix="drill-sim-plots-"))
        for name, a in zip(names, analyses):
            figures[name] = write_figures(a.run, base / name if len(analyses) > 1 else base)
    if args.report:
        _write_text(args.report, report.to_html(analyses, figures))
        if not args.plot:
            import shutil

            shutil.rmtree(next(iter(figures.values()))[0].parent if len(analyses) == 1 else base, ignore_errors=True)
    to_stdout = args.json == "-" or args.csv == "-"
    if args.json:
        _write_text(args.json, report.to_json(analyses))
    if args.csv:
        _write_text(args.csv, report.to_csv(analyses))
    if not to_stdout:
        print(report.text(analyses))
        if args.plot:
            print(f"\nfigures: {sum(len(v) for v in figures.values())} PNG files in {args.plot}")
        if args.report:
            print(f"report: {args.report}")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from drill_sim.io.reader import resolve_bag
    from drill_sim.playback.export import export

    bag = resolve_bag(args.path)
    directory = bag if bag.is_dir() else bag.parent
    default = directory.with_name(directory.name + (".las" if args.format == "las" else "-export"))
    out = Path(args.out) if args.out else default
    files = export(bag, out, args.format, args.topics)
    print(f"wrote {files[0]}" if args.format == "las" else f"wrote {len(files)} files to {out}")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    from drill_sim.playback.replay import replay

    stop = {"flag": False}
    import signal

    def handler(signum, frame):  # noqa: ANN001
        if stop["flag"]:
            raise KeyboardInterrupt
        stop["flag"] = True

    previous = signal.signal(signal.SIGINT, handler)
    previous_term = signal.signal(signal.SIGTERM, handler)
    try:
        stats = replay(args.path, args.rate, args.topics, args.clock, args.delay,
                       should_stop=lambda: stop["flag"], progress=args.progress and sys.stderr.isatty(),
                       wait_subscribers=args.wait_subscribers)
    finally:
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
    print(f"replayed {stats.published} messages on {len(stats.topics)} topics in {stats.duration:.3f} s "
          f"(worst lateness {1e3 * stats.lateness_max:.1f} ms)" + ("; stopped early" if stats.stopped else ""))
    return 130 if stats.stopped else 0


def _cmd_resim(args: argparse.Namespace) -> int:
    from drill_sim.playback.resim import format_result, resim

    result = resim(args.path, args.overrides, args.out, progress=args.progress, overwrite=args.overwrite)
    if args.json:
        print(json.dumps({
            "ok": result.ok(args.tolerance), "tolerance": args.tolerance, "duration": result.duration,
            "samples": result.samples, "notes": result.notes,
            "errors": [{"field": e.field, "max_abs": e.max_abs, "rms": e.rms, "peak": e.scale,
                        "relative": e.relative if math.isfinite(e.relative) else None} for e in result.errors],
        }, indent=2))
    else:
        print(format_result(result, args.tolerance))
    return 0 if result.ok(args.tolerance) else 1


def _cmd_cil(args: argparse.Namespace) -> int:
    import json

    from drill_sim.ros import cil

    kwargs = dict(duration=args.duration, rate=args.rate, watchdog_timeout=args.watchdog_timeout,
                  watchdog_action=args.watchdog_action)
    scenario = cil.Scenario.load(args.scenario)
    results = []
    if args.baseline != "none" and args.baseline != args.controller:
        results.append(cil.run(args.baseline, scenario, **kwargs))
    results.append(cil.run(args.controller, scenario, out=args.out, **kwargs))
    if args.json:
        print(json.dumps([{"controller": r.controller, "bag": str(r.bag), "duration": r.duration, "scores": r.scores,
                           "failure": r.failure, "watchdog": r.watchdog[-1:]} for r in results], indent=2))
    else:
        print(f"scenario {scenario.path}: {results[-1].duration:g} s simulated")
        print(cil.table(results))
        print(f"bag: {results[-1].bag}")
    return 1 if results[-1].failure else 0


def _cmd_pub(args: argparse.Namespace) -> int:
    from drill_sim.ros import tools

    _known_topic(args.topic)
    tools.publish(args.topic, args.value, args.ns, args.repeat)
    return 0


def _cmd_echo(args: argparse.Namespace) -> int:
    from drill_sim.ros import tools

    _known_topic(args.topic)
    tools.echo(args.topic, args.ns, args.count)
    return 0


def _known_topic(name: str) -> None:
    from drill_sim.io import topics

    try:
        topics.topic(name)
    except KeyError as err:
        raise _UserError(str(err).strip("'\"")) from None


def _cmd_bench(args: argparse.Namespace) -> int:
    import json

    from drill_sim import bench

    if args.config is not None:
        _load_config(argparse.Namespace(config=args.config, overrides=[]))  # a bad file fails in one line
    figures = bench.run(args.config, args.seconds, tuple(args.elements),
                        args.realtime_seconds if args.node else None, args.fast_seconds,
                        args.live_seconds if args.live else None)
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
