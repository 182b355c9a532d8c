"""The ``drill-sim`` command: run, warmup, sweep, study, modes, params, analyze, replay, resim, bag recover/export.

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
import signal
import sys
from collections.abc import Sequence
from datetime import datetime, UTC
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from drill_sim.errors import DrillSimError, SolverError
from drill_sim.tables import format_table

if TYPE_CHECKING:
    from drill_sim.config import Config
    from drill_sim.stepping.run import RunResult

PROG = "drill-sim"
EXIT_USER_ERROR = 2


class UsageError(DrillSimError):
    """A command line argparse refuses, reported like every other user error (one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix(PROG).strip()
        where = f"{command}: " if command else ""
        raise UsageError(f"{where}{message} (see {self.prog} --help)")


def _number(what: str, positive: bool = True):
    """An argparse type: a finite number > 0 (or >= 0), refused as "must be a positive <what>"."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(f"{text!r} must be a {'positive' if positive else 'non-negative'} {what}")
        return value

    parse.__name__ = what  # argparse names the type by it in its own messages
    return parse


_positive_seconds = _number("number of seconds")
_non_negative_seconds = _number("number of seconds", positive=False)


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _non_negative_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be 0 or more")
    return value


def _add_dask_engine(parser: argparse.ArgumentParser) -> None:
    """``--workers N`` or ``--scheduler ADDRESS``: where a sweep's or a study's cases run."""
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=_positive_int, metavar="N",
                        help="local cluster of N worker processes (default: one per core)")
    engine.add_argument("--scheduler", metavar="ADDRESS",
                        help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (dask scheduler, dask-jobqueue, "
                             "Kubernetes; its workers need drill_sim)")


def _realtime_priority(text: str) -> int:
    from drill_sim.stepping.timing import REALTIME_PRIORITY_RANGE

    value = _non_negative_int(text)
    low, high = REALTIME_PRIORITY_RANGE
    if value and not low <= value <= high:
        raise argparse.ArgumentTypeError(f"{text!r} is not 0 (off) or a SCHED_FIFO priority {low}..{high}")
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
    target = run.add_mutually_exclusive_group()
    target.add_argument("--out", metavar="PATH",
                        help="recording path (default runs/<config-stem>-<UTC timestamp>.mcap)")
    target.add_argument("--no-record", dest="record", action="store_false",
                        help="record nothing: only the summary (for sweeps and timing)")
    run.add_argument("--overwrite", action="store_true", help="replace an existing recording at --out")
    run.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    run.add_argument("--live", nargs="?", type=_port, const=8765, default=0, metavar="PORT",
                     help="also serve the run to Foxglove (connection \"Foxglove WebSocket\", ws://localhost:PORT; "
                          "default port 8765; 0: off)")
    run.add_argument("--live-host", default="127.0.0.1", metavar="HOST",
                     help="address the live server binds to (default 127.0.0.1: this machine only)")
    run.set_defaults(handler=_cmd_run)

    sweep = sub.add_parser("sweep", help="many runs on Dask (a local cluster or --scheduler) into one table; resumable")
    sweep.add_argument("spec", metavar="SPEC.yaml", help="sweep spec (config/sweeps/)")
    sweep.add_argument("--out", metavar="DIR", help="results directory (default sweeps/<spec stem>); re-running resumes it")
    _add_dask_engine(sweep)
    sweep.add_argument("--csv", action="store_true", help="also write results.csv beside results.parquet")
    sweep.add_argument("--plot", action="store_true", help="draw the spec's figures (maps, box plots) into OUT/figures")
    sweep.add_argument("--dry-run", action="store_true", help="check the spec and count the cases; run nothing")
    sweep.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar or lines")
    sweep.set_defaults(handler=_cmd_sweep)

    study = sub.add_parser("study", help="re-run a published study's sweeps on Dask and score them point by point "
                                         "(HTML report, PNG figures, JSON)")
    study.add_argument("name", choices=["paper"], help="paper: the stick-slip paper's Figs 6-8 and 12-15")
    study.add_argument("--out", metavar="DIR", help="study directory (default studies/<name>); re-running resumes it")
    _add_dask_engine(study)
    study.add_argument("--duration", type=_positive_seconds, default=60.0, metavar="S",
                       help="simulated seconds per case, the second half scored (default 60)")
    for rig, stock in (("field", "default.yaml"), ("lab", "lab_scale.yaml")):
        study.add_argument(f"--{rig}-config", metavar="FILE", help=f"the {rig} rig's config (default config/{stock})")
        study.add_argument(f"--{rig}-set", metavar="KEY=VALUE", action="append", default=[],
                           help=f"override one value of the {rig} rig's config (repeatable)")
    study.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar or lines")
    fit = study.add_argument_group(
        "calibration", "fit the parameters the paper does not give to its figures (drill_sim/study/calibrate.py): "
        "per rig, Nelder-Mead on the unit cube of the fitted parameters, each evaluation the rig's study sweeps "
        "scored against the issue 9 targets; writes OUT/calibration/paper_<rig>.yaml, a full rig config whose "
        "header holds the fit, its residuals and this command; a re-run resumes from the evaluations done")
    fit.add_argument("--calibrate", nargs="?", const="both", choices=["field", "lab", "both"], metavar="RIG",
                     help="calibrate RIG (field, lab or both, the default) instead of running the study")
    fit.add_argument("--budget", type=_positive_int, metavar="N",
                     help="distinct evaluations per rig (default 6); the best one seen is the result")
    fit.add_argument("--calibrate-duration", type=_positive_seconds, metavar="S",
                     help="simulated seconds per case of an evaluation (default 40 field, 20 lab)")
    for rig, example in (("field", "contact.stribeck_speed=0.02:0.5"),
                         ("lab", "bit.velocity_weakening.stribeck_speed=0.3:10")):
        fit.add_argument(f"--{rig}-fit", metavar="KEY=LOW:HIGH", action="append", default=[],
                         help=f"fit this {rig} value within its bounds, e.g. {example} (repeatable, at most 4; "
                              f"default: the {rig} PARAMETERS of drill_sim/study/calibrate.py)")
    fit.add_argument("--write-configs", metavar="DIR",
                     help="also write paper_field.yaml / paper_lab.yaml into DIR (e.g. config)")
    study.set_defaults(handler=_cmd_study)

    warmup = sub.add_parser("warmup", help="compile the numba kernels into numba's cache now (the install command "
                                           "runs it), so the first run or sim_node starts at once")
    _config_arguments(warmup)
    warmup.set_defaults(handler=_cmd_warmup)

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
    bench.add_argument("--terms", action="store_true",
                       help="only the cost of issue 9's physics terms (Stribeck wall, Bingham and power-law mud) against "
                            "the rig with them off, at its drive speed and 9 rad/s, --seconds each")
    bench.add_argument("--sweep", action="store_true",
                       help="only the sweep engine: cases per minute on 1 and 2 workers, scheduling overhead per case")
    bench.add_argument("--sweep-cases", type=_positive_int, default=3, metavar="N",
                       help="cases per worker in the scaling runs (default 3)")
    bench.add_argument("--node", action="store_true",
                       help="also the ROS 2 node: realtime beside drill-sim echo drill/state and a 100 Hz stiff_pi node "
                            "(late steps, lag p99, catch-up after a 0.5 s stall), fast-mode overhead")
    bench.add_argument("--realtime-seconds", type=_positive_seconds, default=60.0, metavar="S",
                       help="wall seconds of the realtime node run (default 60; the target is stated for 600)")
    bench.add_argument("--realtime-priority", type=_realtime_priority, default=0, metavar="P",
                       help="SCHED_FIFO priority 1..99 of the realtime node's loop (its realtime_priority parameter; "
                            "default 0: the default scheduler)")
    bench.add_argument("--fast-seconds", type=_positive_seconds, default=20.0, metavar="S",
                       help="simulated seconds of the fast-mode and headless comparison (default 20)")
    bench.add_argument("--live", action="store_true",
                       help="also the live Foxglove server's cost with nobody connected (fast node, headless run)")
    bench.add_argument("--live-seconds", type=_positive_seconds, default=10.0, metavar="S",
                       help="simulated seconds of each run of the --live comparison (default 10)")
    bench.add_argument("--soak", type=_number("number of minutes"), metavar="MINUTES",
                       help="instead: a fast sim_node under random valid command streams for MINUTES; RSS, errors, "
                            "lost commands and the bag read back are reported")
    bench.add_argument("--seed", type=_non_negative_int, help="--soak: random seed (default: a fresh one, printed)")
    bench.set_defaults(handler=_cmd_bench)

    pub = sub.add_parser("pub", help="send a command to a running sim_node (no ROS install needed)")
    pub.add_argument("topic", help="top_drive/speed_cmd [rad/s], top_drive/torque_cmd [N·m] or hook_load_cmd [N]")
    pub.add_argument("value", type=_finite, help="the command value, SI (rad/s, N·m or N)")
    pub.add_argument("--ns", default="/", help="the node's namespace (default /)")
    pub.add_argument("--repeat", type=_positive_int, default=1, help="publish N times at 10 Hz (default 1)")
    pub.add_argument("--wait", type=_positive_seconds, default=10.0, metavar="S",
                     help="longest wait for a subscriber to match (default 10 s); none: exit 2")
    pub.set_defaults(handler=_cmd_pub)
    echo = sub.add_parser("echo", help="print a running sim_node's output topic (Float64 topics, drill/state)")
    echo.add_argument("topic", help="e.g. bit/rpm, bit/wob, drill/state")
    echo.add_argument("--ns", default="/", help="the node's namespace (default /)")
    echo.add_argument("--count", type=_non_negative_int, default=0, help="stop after N messages (default: until Ctrl-C)")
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
    analyze.add_argument("--threshold", type=_number("speed in rad/s"), metavar="RAD_S",
                         help="stick speed threshold [rad/s] (default: the recorded output.stick_speed, else 0.1)")
    analyze.add_argument("--min-stick", type=_non_negative_seconds, default=0.02, metavar="S",
                         help="stick phases shorter than this are not counted as cycles (default 0.02 s)")
    analyze.add_argument("--bit-radius", type=_number("number of metres"), metavar="M", help="bit radius for MSE when no config was recorded")
    analyze.add_argument("--map", dest="topic_map", action="append", default=[], metavar="ROLE=TOPIC",
                         help="read a signal from another topic, e.g. --map bit_rpm=/rig/bit_rpm (roles: "
                              "state, lateral, bit_rpm, wob, tob, wrench, top_drive_speed, top_drive_torque, hook_load, config)")
    analyze.add_argument("--topic-map", dest="topic_map_file", metavar="FILE", help="YAML mapping role: topic")
    analyze.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    analyze.set_defaults(handler=_cmd_analyze)

    replay = sub.add_parser("replay", help="republish a recording on ROS 2 with its timing and /clock")
    replay.add_argument("path", metavar="BAG", help="bag directory or .mcap")
    replay.add_argument("--rate", type=_number("speed factor"), default=1.0, metavar="X", help="speed factor (default 1: real time)")
    replay.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    replay.add_argument("--no-clock", dest="clock", action="store_false", help="do not publish /clock")
    replay.add_argument("--delay", type=_non_negative_seconds, default=1.0, metavar="S",
                        help="wait before the first message so subscribers discover the publishers (default 1 s)")
    replay.add_argument("--wait-subscribers", type=_non_negative_seconds, default=0.0, metavar="S",
                        help="first wait up to S seconds until every topic has a subscriber (default 0: do not wait)")
    replay.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    replay.set_defaults(handler=_cmd_replay)

    resim = sub.add_parser("resim", help="re-simulate a recording's commands and report the differences")
    resim.add_argument("path", metavar="BAG", help="bag directory or .mcap")
    resim.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                       help="override one value of the recorded config (repeatable)")
    resim.add_argument("--tolerance", type=_number("relative error", positive=False), default=1e-6, metavar="REL",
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
    cil.add_argument("--duration", type=_positive_seconds, metavar="S", help="simulated seconds (default: the scenario's)")
    cil.add_argument("--baseline", default="stiff_pi", metavar="NAME|none",
                     help="controller scored alongside (default stiff_pi; none: skip)")
    cil.add_argument("--out", metavar="DIR", help="bag directory of the controller's run (default: a temporary one)")
    cil.add_argument("--rate", type=_number("rate in Hz"), default=100.0, metavar="HZ", help="control rate (default 100)")
    cil.add_argument("--watchdog-timeout", type=_non_negative_seconds, default=0.5, metavar="S",
                     help="sim_node watchdog.timeout, simulated s (default 0.5)")
    cil.add_argument("--watchdog-action", default="ramp_down", choices=("hold", "ramp_down"))
    cil.add_argument("--json", action="store_true", help="print the results as JSON")
    cil.set_defaults(handler=_cmd_cil)
    return parser


# ---------------------------------------------------------------------------------- commands


def _load_config(args: argparse.Namespace) -> Config:  # import deferred: keeps --help fast
    from drill_sim.config import load

    return load(args.config, args.overrides)


def _default_out(config_path: str | None) -> Path:
    stem = Path(config_path).stem if config_path else "default"
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    return Path("runs") / f"{stem}-{stamp}.mcap"


def _cmd_run(args: argparse.Namespace) -> int:
    from drill_sim.stepping.schedule import Schedule

    config = _load_config(args)  # user errors first, before the heavy imports
    schedule = Schedule.load(args.schedule) if args.schedule else Schedule()
    schedule.check_against(config)
    if args.overwrite and not args.record:
        raise UsageError("run: --overwrite has nothing to replace with --no-record (see drill-sim run --help)")

    from drill_sim.io.sink import BagSink
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.simulator import Simulator
    from drill_sim.stepping.warmup import warm_up

    sink: BagSink | None = None
    if args.record:
        from drill_sim.io.recorder import BagRecorder

        recorder = BagRecorder(Path(args.out) if args.out else _default_out(args.config), overwrite=args.overwrite)
        recorder.preflight(hint="; pass --overwrite or another --out")  # an unwritable --out fails before the run
        sink = BagSink(recorder)
    warm_up(on_compile=_say)  # compiling (a first run after an install) is not on the run's clock
    sim = Simulator(config)
    live = None
    if args.live:  # binds now: a port in use fails before the bag is opened
        from drill_sim.io.live import LiveSink

        live = LiveSink(sim, args.live, args.live_host, inner=sink,
                        warn=lambda text: print(f"{PROG}: warning: {text}", file=sys.stderr))
        print(f"live: Foxglove WebSocket at {live.server.url}", file=sys.stderr)
    try:
        result = run_headless(sim, args.duration, schedule, sink if live is None else live, progress=args.progress)
    except SolverError as err:
        if sink is None:
            raise
        raise _WithRecording(err, sink.directory) from None
    finally:
        if live is not None:  # the run closes its sink, but not if it refused the schedule before starting
            live.close()
    if live is not None:
        server = live.server
        print(f"live: {server.commands_received} client commands, {server.refused} client inputs refused"
              + (f" (last: {server.last_refusal})" if server.refused else ""), file=sys.stderr)
    print(format_summary(result, config.output.stick_speed, sink.directory if sink is not None else None))
    return 128 + result.stop_signal if result.stop_signal is not None else 0


def _say(message: str) -> None:
    """A progress line on stderr (stdout keeps the command's result)."""
    print(f"{PROG}: {message}", file=sys.stderr, flush=True)


def _cmd_warmup(args: argparse.Namespace) -> int:
    config = _load_config(args) if args.config or args.overrides else None  # user errors before numba

    from drill_sim.stepping.warmup import warm_up

    print(warm_up(config, on_compile=_say).describe())
    return 0


class _WithRecording(DrillSimError):
    """A run error, with where the (valid, partial) recording is."""

    def __init__(self, err: DrillSimError, path: Path) -> None:
        super().__init__(f"{err}; the recording up to the failure is in {path}")


def format_summary(result: RunResult, stick_speed: float, output: Path | None) -> str:
    """A run's figures as an aligned two-column table: timing, bit speed, stick time, samples."""
    from drill_sim.analysis import metrics
    from drill_sim.units import rad_s_to_rpm

    s = result.samples
    speeds = (float(s.bit_speed.min()), float(s.bit_speed.mean()), float(s.bit_speed.max()))
    stick = metrics.stick_time(s.time, s.bit_speed, stick_speed)
    fraction = metrics.stick_fraction(s.time, s.bit_speed, stick_speed)
    rows = [
        ("simulated time", f"{result.simulated_time:.3f} s" + ("  (interrupted)" if result.interrupted else "")),
        ("wall time", f"{result.wall_time:.3f} s"),
        ("real-time factor", f"{result.real_time_factor:.2f}"),
        ("bit speed min/mean/max", " / ".join(f"{v:.3f}" for v in speeds) + " rad/s"),
        ("", " / ".join(f"{rad_s_to_rpm(v):.1f}" for v in speeds) + " rpm"),
        ("stick time", f"{stick:.3f} s ({100.0 * fraction:.1f} %)"),
        ("samples", f"{len(s)} at {result.output_rate:g} Hz"),
        ("output", str(output) if output is not None else "-"),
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
    print(format_table(header, rows, right=(0, 2, 3, 4)))
    return 0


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
        print(format_table(header, rows))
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
    meta = (f"wrote {result.metadata}" if result.metadata is not None else
            f"no metadata.yaml written: {result.mcap.parent} is not its bag directory (a bag is a directory "
            f"holding {result.mcap.stem}.mcap and metadata.yaml)")
    if result.truncated:
        print(f"recovered {result.mcap}: kept {result.messages} messages, dropped {result.dropped}; {meta}")
    else:
        verb = "rewrote" if result.metadata is not None else ""
        print(f"{result.mcap} was complete ({result.messages} messages); " + (f"{verb} {result.metadata}" if verb else meta))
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
    from drill_sim.ros.player import replay
    from drill_sim.shutdown import stop_on_signals

    with stop_on_signals() as stop:
        stats = replay(args.path, args.rate, args.topics, args.clock, args.delay,
                       should_stop=lambda: stop.requested, progress=args.progress and sys.stderr.isatty(),
                       wait_subscribers=args.wait_subscribers)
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
    from drill_sim.cil import Scenario, format_results

    scenario = Scenario.load(args.scenario)  # a bad scenario fails before ROS is imported

    from drill_sim.ros.cil import run

    kwargs = dict(duration=args.duration, rate=args.rate, watchdog_timeout=args.watchdog_timeout,
                  watchdog_action=args.watchdog_action)
    results = []
    if args.baseline != "none" and args.baseline != args.controller:
        results.append(run(args.baseline, scenario, **kwargs))
    results.append(run(args.controller, scenario, out=args.out, **kwargs))
    if args.json:
        print(json.dumps([{"controller": r.controller, "bag": str(r.bag), "duration": r.duration, "scores": r.scores,
                           "failure": r.failure, "watchdog": r.watchdog[-1:]} for r in results], indent=2))
    else:
        print(f"scenario {scenario.path}: {results[-1].duration:g} s simulated")
        print(format_results(results))
        print(f"bag: {results[-1].bag}")
    return 1 if results[-1].failure else 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from drill_sim.sweep import spec as sweep_spec

    sweep = sweep_spec.load(args.spec)  # every spec error before Dask starts
    out = Path(args.out) if args.out else Path("sweeps") / Path(args.spec).stem
    if args.dry_run:
        from drill_sim.sweep.store import Store

        cases = sweep.cases()
        todo = Store(out).pending(sweep.cases(Store(out).bag_dir), sweep.spec.keep_bags)
        print(f"{args.spec}: {len(cases)} cases ({', '.join(sweep.axis_keys) or 'no axes'}; "
              f"{sweep.spec.sampling.method} sampling, {sweep.spec.repeats} repeat(s)), "
              f"{sweep.duration:g} s each scored from {sweep.score_from:g} s; {len(todo)} to run in {out}")
        return 0
    from drill_sim.sweep import runner

    result = runner.run(sweep, out, args.workers, args.scheduler, csv=args.csv, progress=args.progress)
    state = "interrupted" if result.interrupted else "done"
    print(f"sweep {args.spec}: {state}: {result.done} of {result.total} cases finished "
          f"({result.ran} this run, {result.skipped} from earlier), {result.failed} failed"
          + (f", {result.lost} lost (re-run to retry)" if result.lost else "") + f"; {result.wall_time:.1f} s")
    print(f"table: {result.table}" + (f" and {result.out / 'results.csv'}" if args.csv else ""))
    if args.plot:
        from drill_sim.sweep.plot import write_figures

        figures = write_figures(sweep, result.table, result.out / "figures")
        print(f"figures: {', '.join(str(f) for f in figures) or 'none (no case finished ok, or no plots and no 2-D grid)'}")
    if result.interrupted:
        print(f"re-run the same command to finish the other {result.total - result.done} cases")
        return 130
    return 0


def _cmd_study(args: argparse.Namespace) -> int:
    from drill_sim.study import paper, report

    out = Path(args.out) if args.out else Path("studies") / args.name
    options = paper.Options(out=out.resolve(), duration=args.duration,
                            configs={"field": args.field_config, "lab": args.lab_config},
                            overrides={"field": tuple(args.field_set), "lab": tuple(args.lab_set)},
                            workers=args.workers, scheduler=args.scheduler, progress=args.progress)
    if args.calibrate is not None:
        return _cmd_calibrate(args, options)
    for flag, value in (("--budget", args.budget), ("--calibrate-duration", args.calibrate_duration),
                        ("--field-fit", args.field_fit), ("--lab-fit", args.lab_fit),
                        ("--write-configs", args.write_configs)):
        if value:
            raise UsageError(f"study: {flag} needs --calibrate")
    result = paper.run(options)
    paths = report.write(result)
    print(report.text(result))
    print(f"report: {paths['html']}\njson: {paths['json']}\nfigures: {paths['figures']}")
    if result.interrupted:
        print("interrupted: re-run the same command to finish the other cases")
        return 130
    return 0


def _cmd_calibrate(args: argparse.Namespace, options: Any) -> int:
    import shlex

    from drill_sim.study import calibrate

    rigs = ("field", "lab") if args.calibrate == "both" else (args.calibrate,)
    given = {"field": tuple(calibrate.parse_parameter(t) for t in args.field_fit),
             "lab": tuple(calibrate.parse_parameter(t) for t in args.lab_fit)}
    for rig, parameters in given.items():
        if parameters and rig not in rigs:
            raise UsageError(f"study: --{rig}-fit given but --calibrate {args.calibrate} does not fit the {rig} rig")
    words = ["drill-sim", "study", args.name, "--calibrate", args.calibrate]
    for flag, value in (("--budget", args.budget), ("--calibrate-duration", args.calibrate_duration),
                        ("--field-config", args.field_config), ("--lab-config", args.lab_config),
                        ("--workers", args.workers), ("--scheduler", args.scheduler),
                        ("--write-configs", args.write_configs), ("--out", args.out)):
        if value is not None:
            words += [flag, f"{value:g}" if isinstance(value, float) else str(value)]
    for flag, values in (("--field-set", args.field_set), ("--lab-set", args.lab_set),
                         ("--field-fit", args.field_fit), ("--lab-fit", args.lab_fit)):
        for value in values:
            words += [flag, value]
    request = calibrate.Request(
        rigs=rigs, budget=args.budget or calibrate.DEFAULT_BUDGET, duration=args.calibrate_duration,
        parameters={rig: p for rig, p in given.items() if p},
        write_configs=Path(args.write_configs) if args.write_configs else None, command=shlex.join(words))
    result = calibrate.run(options, request)
    print(calibrate.text(result))
    if result.interrupted:
        print("interrupted: re-run the same command to resume (the evaluations done are kept)")
        return 130
    return 0


def _cmd_pub(args: argparse.Namespace) -> int:
    from drill_sim.ros import tools

    _known_topic(args.topic)
    matched = tools.publish(args.topic, args.value, args.ns, args.repeat, wait=args.wait)
    print(f"published {args.topic} = {args.value:g} {args.repeat} time(s) to {matched} subscriber(s)")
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
        raise UsageError(str(err).strip("'\"")) from None


def _cmd_bench(args: argparse.Namespace) -> int:
    from drill_sim import bench

    if args.config is not None:
        _load_config(argparse.Namespace(config=args.config, overrides=[]))  # a bad file fails in one line
    if args.soak is not None:
        from drill_sim.ros import soak

        result = soak.soak(args.soak, args.config, args.seed)
        print(soak.report(result))
        if args.json:
            Path(args.json).write_text(soak.as_json(result))
        return 0 if result.exit_code == 0 else 1
    if args.terms:
        figures = bench.run_terms(args.config, args.seconds)
        print(bench.report_terms(figures))
        if args.json:
            Path(args.json).write_text(json.dumps(figures, indent=2))
        return 0
    if args.sweep:
        from drill_sim.sweep import bench as sweep_bench

        figures = sweep_bench.run(args.config, cases_per_worker=args.sweep_cases)
        print(sweep_bench.report(figures))
        if args.json:
            Path(args.json).write_text(json.dumps(figures, indent=2))
        return 0
    figures = bench.run(args.config, args.seconds, tuple(args.elements),
                        args.realtime_seconds if args.node else None, args.fast_seconds,
                        args.live_seconds if args.live else None, args.realtime_priority)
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
    if hasattr(signal, "SIGXFSZ"):  # a file-size limit (ulimit -f) then fails a write like a full disk
        try:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        except ValueError:  # not the main thread (an embedding caller): leave signals alone
            pass
    try:
        args = parser.parse_args(argv)
        return int(args.handler(args))
    except DrillSimError as err:
        return _fail(str(err) or type(err).__name__)
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `drill-sim params | head`
        return 0


if __name__ == "__main__":
    sys.exit(main())
