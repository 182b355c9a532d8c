"""The drill-sim subcommands end to end, and user errors: one line `drill-sim: error: ...`, exit 2."""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
from rigs import ROOT

from drill_sim.cli.main import main
from drill_sim.config import load
from drill_sim.io import OUTPUT_TOPICS, read_bag
from drill_sim.physics.modal import modal_analysis

SHORT = ("--config", str(ROOT / "config/default.yaml"), "--set", "sections.0.length=200")


def drill_sim(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "drill_sim", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120)


def _assert_one_line_error(proc: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("drill-sim: error: ")
    assert "Traceback" not in proc.stderr
    for needle in needles:
        assert needle in lines[0]


def _error(capsys: pytest.CaptureFixture[str], *args: str) -> subprocess.CompletedProcess[str]:
    """``drill-sim ARGS`` in this process, as the completed process it would be."""
    code = main(list(args))
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(["drill-sim", *args], code, out, err)


# ------------------------------------------------------------------------------------ commands


@pytest.mark.slow
def test_run_writes_a_bag_and_prints_the_summary(tmp_path: Path) -> None:
    out = tmp_path / "short.mcap"
    schedule = ROOT / "config/schedules/wob_step.yaml"
    proc = drill_sim("run", *SHORT, "--duration", "0.5", "--schedule", str(schedule), "--out", str(out),
                     "--no-progress")
    assert proc.returncode == 0, proc.stderr
    text = proc.stdout
    for label in ("simulated time", "wall time", "real-time factor", "bit speed min/mean/max", "rpm",
                  "stick time", "output"):
        assert label in text
    assert "0.500 s" in text and str(tmp_path / "short") in text and "51 at 100 Hz" in text
    bag = read_bag(out)
    for topic in OUTPUT_TOPICS:
        assert len(bag[topic.name]) == 51
    assert bag["top_drive/speed_cmd"].value.tolist() == [6.0]
    speed = bag["drill/state"]["bit_speed"]
    assert f"{speed.min():.3f} / {speed.mean():.3f} / {speed.max():.3f} rad/s" in text  # the recorded samples

    again = drill_sim("run", *SHORT, "--duration", "0.1", "--out", str(out), "--no-progress")
    assert again.returncode == 2 and "exists and is not empty" in again.stderr

    recovered = drill_sim("bag", "recover", str(out))
    assert recovered.returncode == 0, recovered.stderr
    assert "was complete" in recovered.stdout


@pytest.mark.slow
def test_run_default_output_name(tmp_path: Path) -> None:
    proc = drill_sim("run", *SHORT, "--duration", "0.05", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    bags = list((tmp_path / "runs").iterdir())
    assert len(bags) == 1 and bags[0].name.startswith("default-") and bags[0].name.endswith("Z")


def test_modes_json_and_table_report_the_library_modes(capsys: pytest.CaptureFixture[str]) -> None:
    expected = modal_analysis(load(SHORT[1], [SHORT[3]]), count=1)
    assert main(["modes", *SHORT, "--count", "1", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)
    assert [(m["kind"], m["frequency_hz"]) for m in modes] == [(m.kind, pytest.approx(m.frequency)) for m in expected]
    assert {m["kind"] for m in modes} == {"axial", "torsional", "lateral"}
    for m in modes:
        assert abs(sum(m["energy_fractions"].values()) - 1.0) < 1e-6
    assert main(["modes", *SHORT, "--count", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "blade-pass rpm" in lines[0] and len(lines) == 2 + 3
    assert [(line.split()[1], line.split()[2]) for line in lines[2:]] == [(m.kind, f"{m.frequency:.4g}") for m in expected]


def test_params_markdown(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params", "--markdown"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| key | symbol | unit | default | meaning |"
    assert any(line.startswith("| `material.youngs_modulus` | E | Pa | 2.1e+11 |") for line in lines)
    assert all(line.count("|") - line.count("\\|") == 6 for line in lines)
    assert main(["params"]) == 0
    assert "top_drive.initial_speed_cmd" in capsys.readouterr().out


@pytest.mark.slow  # matplotlib figures
def test_analyze_table_json_csv_plots_and_report(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    plots, html = tmp_path / "plots", tmp_path / "r.html"
    assert main(["analyze", str(bag), "--window", "1", "--plot", str(plots), "--report", str(html),
                 "--json", str(tmp_path / "m.json"), "--csv", str(tmp_path / "m.csv")]) == 0
    out = capsys.readouterr().out
    assert "stick-slip severity" in out and "rolling windows of 1 s" in out and "whirl" in out
    assert {p.name for p in plots.glob("*.png")} == {"speeds.png", "wob_tob.png", "surface_torque.png",
                                                      "spectrogram.png", "orbits.png"}
    page = html.read_text()
    assert page.count("data:image/png;base64,") == 5 and "stick-slip severity" in page
    doc = json.loads((tmp_path / "m.json").read_text())
    assert doc["runs"][0]["whole"]["duration"] == pytest.approx(3.0)
    rows = list(csv.DictReader(io.StringIO((tmp_path / "m.csv").read_text())))
    assert {r["scope"] for r in rows} == {"whole", "station", "window"}
    assert main(["analyze", str(bag), "--json"]) == 0  # JSON on stdout, nothing else
    assert json.loads(capsys.readouterr().out)["definitions"]["severity"].startswith("(max - min)")


@pytest.mark.slow  # matplotlib figures
def test_analyze_two_bags_side_by_side(recorded, tmp_path, capsys) -> None:
    bag, _, _ = recorded
    assert main(["analyze", str(bag), str(bag), "--json", "--window", "1"]) == 0
    doc = json.loads(capsys.readouterr().out)
    names = [r["name"] for r in doc["runs"]]
    assert names == ["short", "short#2"]
    sev = next(r for r in doc["comparison"] if r["metric"] == "wob_mean")
    assert sev["delta_vs_first"]["short#2"] == 0.0
    assert main(["analyze", str(bag), str(bag), "--plot", str(tmp_path / "p")]) == 0
    assert "Δ short#2" in capsys.readouterr().out
    assert (tmp_path / "p" / "short#2" / "speeds.png").is_file()


# ------------------------------------------------------------------------------------ user errors


@pytest.mark.parametrize(
    ("yaml_text", "needles"),
    [
        ("top_drive:\n  inertai: 3\n", ("top_drive.inertai", "unknown key")),
        ("sections:\n  - {length: 10, outer_diameter: 0.1, inner_diameter: 0.1}\n",
         ("sections[0]", "inner_diameter")),
        ("sections:\n  - {length: 10, outer_diameter: 0.3, inner_diameter: 0.1}\n",
         ("sections[0].outer_diameter", "hole_diameter")),
        ("well: [1, 2\n", ("not valid YAML",)),
    ],
)
def test_bad_config_file(tmp_path: Path, capsys, yaml_text: str, needles: tuple[str, ...]) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    _assert_one_line_error(_error(capsys, "run", "--config", str(path), "--no-progress"), str(path), *needles)


def test_missing_config_file(tmp_path: Path) -> None:
    """In a real process too: exit status 2 and one line, no traceback."""
    _assert_one_line_error(drill_sim("run", "--config", str(tmp_path / "nope.yaml")), "nope.yaml", "not found")


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ("top_drive.inertia", ("top_drive.inertia", "key=value")),
        ("top_drive.intertia=3", ("top_drive.intertia", "unknown key")),
        ("bit.blades=many", ("bit.blades",)),
        ("sections.7.length=3", ("sections.7.length", "not an index")),
    ],
)
def test_bad_set(capsys, override: str, needles: tuple[str, ...]) -> None:
    _assert_one_line_error(_error(capsys, "modes", "--set", override), *needles)


def test_bad_schedule(tmp_path: Path, capsys) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("commands:\n  - {time: 0, top_drive_speed: 3}\n  - {time: 1, top_drive_speeed: 4}\n")
    _assert_one_line_error(
        _error(capsys, "run", "--schedule", str(path), "--out", str(tmp_path / "x.mcap")),
        "commands[1].top_drive_speeed", "unknown key",
    )
    assert not (tmp_path / "x").exists()  # refused before anything was recorded


def test_a_bad_scenario_is_refused_before_any_process_starts(tmp_path: Path, capsys) -> None:
    path = tmp_path / "scenario.yaml"
    path.write_text("duration: -5\n")
    _assert_one_line_error(_error(capsys, "cil", "--controller", "stiff_pi", "--scenario", str(path)),
                           "duration", "must be a finite number > 0")


def test_usage_errors_are_one_line_too(capsys) -> None:
    _assert_one_line_error(drill_sim("run", "--duration", "-3"), "--duration")  # a real process
    _assert_one_line_error(_error(capsys, "frobnicate"), "invalid choice")


def test_recover_of_a_missing_bag(tmp_path: Path, capsys) -> None:
    _assert_one_line_error(_error(capsys, "bag", "recover", str(tmp_path / "none.mcap")), "no such recording")


# ------------------------------------------------------------------------------------ live view


@pytest.mark.slow
def test_run_live_serves_foxglove_and_takes_a_client_command(tmp_path: Path) -> None:
    import signal
    import socket
    import time

    from foxglove_client import FoxgloveClient

    from drill_sim.io import topics as t
    from drill_sim.io.messages import deserialize, float64_msg, serialize

    with socket.socket() as probe:  # a free port (the OS may hand it out again, rarely)
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    out = tmp_path / "live.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "drill_sim", "run", *SHORT, "--duration", "600", "--out", str(out),
                             "--no-progress", "--live", str(port)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 180  # a kernel not yet compiled is compiled first, longer on a busy machine
        while True:
            try:
                client = FoxgloveClient(f"ws://localhost:{port}", timeout=2)
                break
            except OSError:
                assert proc.poll() is None and time.monotonic() < deadline, "the live server did not come up"
                time.sleep(0.2)
        client.subscribe("/drill/state")
        state = deserialize(client.next_message("/drill/state")[1], t.DRILL_STATE)
        assert state.top_drive_speed_cmd != 3.25
        channel = client.advertise("/top_drive/speed_cmd")
        client.publish(channel, serialize(float64_msg(3.25), t.FLOAT64))
        client.publish(channel, serialize(float64_msg(-1.0), t.FLOAT64))  # refused by the simulator's limits
        client.until(lambda: any(deserialize(p, t.DRILL_STATE).top_drive_speed_cmd == 3.25
                                 for _, p in client.received("/drill/state")), "the rig to take the client's command")
        client.until(lambda: any("live server" in s["message"] for s in client.statuses), "the refusal's status")
        client.close()
    finally:
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    assert f"live: Foxglove WebSocket at ws://localhost:{port}" in stderr and "(interrupted)" in stdout
    assert "live: 2 client commands, 1 client inputs refused (last: " in stderr
    assert "value -1.0" in stderr  # the refusal, logged with its value
    assert read_bag(out)["top_drive/speed_cmd"].value.tolist()[-2:] == [3.25, -1.0]  # recorded as received


def test_bad_live_port_and_a_port_in_use(tmp_path: Path, capsys) -> None:
    import socket

    _assert_one_line_error(_error(capsys, "run", "--live", "http"), "--live", "'http' is not a port number")
    _assert_one_line_error(_error(capsys, "run", "--live", "70000"), "--live", "not a port in 0..65535")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        _assert_one_line_error(
            _error(capsys, "run", *SHORT, "--live", str(port), "--out", str(tmp_path / "x.mcap"), "--no-progress"),
            f"cannot start the live Foxglove server on 127.0.0.1:{port}", "Address already in use")
    assert not list(tmp_path.rglob("*.mcap"))  # refused before the bag was opened


def test_a_schedule_the_run_refuses_also_stops_the_live_server(tmp_path: Path, capsys) -> None:
    import socket

    schedule = tmp_path / "s.yaml"
    schedule.write_text("commands:\n  - {time: 0, hook_load: 4000000}\n")  # within the rating, beyond this string's weight
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = _error(capsys, "run", *SHORT, "--schedule", str(schedule), "--live", str(port), "--out",
                  str(tmp_path / "x.mcap"), "--no-progress")
    assert proc.returncode == 2
    served, error = proc.stderr.splitlines()  # where it served, then why the run did not start
    assert served == f"live: Foxglove WebSocket at ws://localhost:{port}"
    assert error.startswith("drill-sim: error: ") and "commands[0].hook_load" in error and "above" in error
    with socket.socket() as again:  # the port is free: the server was stopped, not left serving
        again.bind(("127.0.0.1", port))


def test_warmup_says_what_it_compiled_or_loaded(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["warmup", "--config", str(ROOT / "config/default.yaml")]) == 0
    out, err = capsys.readouterr()
    line = out.strip()
    assert line.startswith("numba kernels ") and ("loaded from the cache" in line or "compiled and cached" in line)
    assert ("compiled" in line) == ("compiling the numba kernels" in err)  # announced exactly when it compiles


def test_warmup_refuses_a_bad_rig_before_compiling_anything(capsys: pytest.CaptureFixture[str]) -> None:
    _assert_one_line_error(_error(capsys, "warmup", "--set", "mesh.max_element_length=-1"), "mesh.max_element_length")
    _assert_one_line_error(_error(capsys, "warmup", "now"), "unrecognized arguments: now")


def test_run_no_record_prints_the_summary_and_writes_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", *SHORT, "--duration", "0.2", "--no-record", "--no-progress"]) == 0
    out, _ = capsys.readouterr()
    assert "21 at 100 Hz" in out and "real-time factor" in out
    assert [line.split()[-1] for line in out.splitlines() if line.startswith("output")] == ["-"]
    assert list(tmp_path.iterdir()) == []  # no runs/ directory, no bag


def test_run_no_record_with_a_recording_option_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _assert_one_line_error(_error(capsys, "run", "--no-record", "--out", str(tmp_path / "x.mcap")),
                           "--out", "not allowed with argument --no-record")
    _assert_one_line_error(_error(capsys, "run", "--no-record", "--overwrite"), "--overwrite has nothing to replace")
    assert list(tmp_path.iterdir()) == []
