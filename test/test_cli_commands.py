"""The drill-sim subcommands end to end (subprocess), on a short string."""

from __future__ import annotations

import json
from pathlib import Path

from test_cli_errors import ROOT, drill_sim

from drill_sim.io import OUTPUT_TOPICS, read_bag

SHORT = ("--config", str(ROOT / "config/default.yaml"), "--set", "sections.0.length=200")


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
    assert "0.500 s" in text and str(tmp_path / "short") in text
    bag = read_bag(out)
    for topic in OUTPUT_TOPICS:
        assert len(bag[topic.name]) == 51
    assert bag["top_drive/speed_cmd"].value.tolist() == [6.0]

    again = drill_sim("run", *SHORT, "--duration", "0.1", "--out", str(out), "--no-progress")
    assert again.returncode == 2 and "exists and is not empty" in again.stderr

    recovered = drill_sim("bag", "recover", str(out))
    assert recovered.returncode == 0, recovered.stderr
    assert "was complete" in recovered.stdout


def test_run_default_output_name(tmp_path: Path) -> None:
    proc = drill_sim("run", *SHORT, "--duration", "0.05", "--no-progress", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    bags = list((tmp_path / "runs").iterdir())
    assert len(bags) == 1 and bags[0].name.startswith("default-") and bags[0].name.endswith("Z")


def test_modes_json_and_table() -> None:
    proc = drill_sim("modes", *SHORT, "--count", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    modes = json.loads(proc.stdout)
    assert {m["kind"] for m in modes} == {"axial", "torsional", "lateral"}
    frequencies = [m["frequency_hz"] for m in modes]
    assert frequencies == sorted(frequencies) and frequencies[0] > 0
    for m in modes:
        assert abs(m["critical_rpm"] - 60 * m["frequency_hz"]) < 1e-9 * m["critical_rpm"]
        assert abs(sum(m["energy_fractions"].values()) - 1.0) < 1e-6
    table = drill_sim("modes", *SHORT, "--count", "1")
    assert table.returncode == 0 and "blade-pass rpm" in table.stdout
    assert len(table.stdout.splitlines()) == 2 + 3


def test_params_markdown() -> None:
    proc = drill_sim("params", "--markdown")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "| key | symbol | unit | default | meaning |"
    assert any(line.startswith("| `material.youngs_modulus` | E | Pa | 2.1e+11 |") for line in lines)
    assert all(line.count("|") - line.count("\\|") == 6 for line in lines)
    plain = drill_sim("params")
    assert plain.returncode == 0 and "top_drive.initial_speed_cmd" in plain.stdout


def test_run_live_serves_foxglove_and_takes_a_client_command(tmp_path: Path) -> None:
    import signal
    import socket
    import subprocess
    import sys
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
        deadline = time.monotonic() + 60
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
        client.until(lambda: any(deserialize(p, t.DRILL_STATE).top_drive_speed_cmd == 3.25
                                 for _, p in client.received("/drill/state")), "the rig to take the client's command")
        client.close()
    finally:
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    assert f"live: Foxglove WebSocket at ws://localhost:{port}" in stderr and "(interrupted)" in stdout
    assert read_bag(out)["top_drive/speed_cmd"].value.tolist()[-1] == 3.25  # recorded as received
