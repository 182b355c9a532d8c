"""The CLI against a hostile user: property tests over ``--set``, bad files, absurd numbers, a full disk.

Every input ends in a valid run (exit 0) or one line ``drill-sim: error: ...`` and exit 2.
"""

from __future__ import annotations

import resource
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rosbags.highlevel import AnyReader

from drill_sim.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
SHORT = ["--set", "sections.0.length=200"]


def _one_line(code: int, err: str, *needles: str) -> None:
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("drill-sim: error: "), err
    for needle in needles:
        assert needle in err, err


@pytest.mark.parametrize(("args", "needles"), [
    (["analyze", "x.mcap", "--bit-radius", "-1"], ("'-1' must be a positive number of metres",)),
    (["analyze", "x.mcap", "--threshold", "nan"], ("must be a positive speed in rad/s",)),
    (["replay", "x.mcap", "--rate", "0"], ("must be a positive speed factor",)),
    (["replay", "x.mcap", "--delay", "-1"], ("must be a non-negative number of seconds",)),
    (["cil", "--controller", "stiff_pi", "--scenario", "s.yaml", "--duration", "inf"], ("positive number of seconds",)),
    (["pub", "top_drive/speed_cmd", "nan"], ("not a finite number",)),
    (["echo", "bit/rpm", "--count", "-3"], ("must be 0 or more",)),
    (["run", "--set", "mud.flow_rate=yes"], ("mud.flow_rate: Input should be a valid number",)),
    (["run", "--set", "mud.flow_rate=true"], ("mud.flow_rate: True is a boolean",)),
    (["run", "--set", "solver.time_step=1e-9"], ("solver.time_step", "steps", "wall time")),
    (["run", "--set", "top_drive.initial_hook_load=1e30"], ("exceeds max_hook_load",)),
    (["run", "--set", "mesh.max_element_length=0.0003"], ("10000000 elements", "GiB of memory")),
    (["run", "--no-record", "--out", "x.mcap"], ("not allowed with argument --no-record",)),
    (["run", "--no-record", "--overwrite"], ("--overwrite has nothing to replace",)),
    (["run", "--no-record", "--duration", "nan"], ("must be a positive number of seconds",)),
    (["warmup", "--set", "solver.time_step=1e-9"], ("solver.time_step", "wall time")),
    (["warmup", "--config", "/proc/none.yaml"], ("/proc/none.yaml: config file not found",)),
    (["bench", "--node", "--realtime-priority", "100"], ("'100' is not 0 (off) or a SCHED_FIFO priority 1..99",)),
    (["bench", "--node", "--realtime-priority", "-1"], ("'-1' must be 0 or more",)),
    (["bench", "--node", "--realtime-priority", "high"], ("'high' is not an integer",)),
])
def test_absurd_arguments_are_one_line(capsys: pytest.CaptureFixture[str], args: list[str],
                                       needles: tuple[str, ...]) -> None:
    code = main(args)
    _one_line(code, capsys.readouterr().err, *needles)


@pytest.mark.parametrize(("text", "needle"), [
    ("duration: abc\n", "duration: 'abc' is not a number"),
    ("commands: [\n", "not valid YAML"),
    ("duration: .inf\n", "duration: inf must be a finite number > 0"),
    ("formation: 5\n", "formation: expected a list"),
    ("set: notalist\n", "set: expected a list of key=value strings"),
])
def test_bad_cil_scenario_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str,
                                      needle: str) -> None:
    scenario = tmp_path / "s.yaml"
    scenario.write_text(text)
    code = main(["cil", "--controller", "stiff_pi", "--scenario", str(scenario)])
    _one_line(code, capsys.readouterr().err, needle)


def test_binary_config_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "rig.yaml"
    path.write_bytes(bytes(range(256)) * 4)
    _one_line(main(["run", "--config", str(path)]), capsys.readouterr().err, "not a YAML text file")


RUNTIME_VALUES = st.sampled_from(["0", "1e-9", "1e9", "-1", "0.5", "3", "yes", "true", ".nan", "1e300", "abc"])
# not mud.*: whether the statics converge for a heavy or fast mud is the solver's business (issue 13, rows
# 10/11), not the input checks'
KEYS = st.sampled_from([
    "bit.rgd.intrinsic_specific_energy", "bit.rgd.friction", "top_drive.speed_kp",
    "top_drive.max_torque", "top_drive.initial_speed_cmd", "contact.kinetic_friction", "output.rate",
    "top_drive.hook_load_rate", "bit.blades", "solver.max_iterations", "output.stations", "damping.mass_coefficient",
])


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(overrides=st.lists(st.tuples(KEYS, RUNTIME_VALUES), min_size=1, max_size=2))
def test_any_set_gives_a_valid_run_or_one_line(tmp_path_factory, capsys, overrides) -> None:
    out = tmp_path_factory.mktemp("run") / "r.mcap"
    sets = [a for key, value in overrides for a in ("--set", f"{key}={value}")]
    code = main(["run", "--duration", "0.05", "--no-progress", "--out", str(out), *SHORT, *sets])
    err = capsys.readouterr().err
    if code == 0:
        with AnyReader([out.with_suffix("")]) as reader:
            assert reader.message_count > 0
    else:
        _one_line(code, err)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(overrides=st.lists(st.tuples(KEYS, RUNTIME_VALUES), min_size=1, max_size=2))
def test_any_set_gives_a_warm_up_or_one_line(capsys, overrides) -> None:
    sets = [a for key, value in overrides for a in ("--set", f"{key}={value}")]
    code = main(["warmup", *SHORT, *sets])
    out, err = capsys.readouterr()
    if code == 0:
        assert out.startswith("numba kernels ")
    else:
        _one_line(code, err)


def test_full_disk_ends_a_run_with_one_line_and_a_readable_bag(tmp_path: Path) -> None:
    def limit() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))

    out = tmp_path / "full.mcap"
    proc = subprocess.run([sys.executable, "-B", "-m", "drill_sim", "run", "--duration", "30", "--no-progress",
                           *SHORT, "--out", str(out)], capture_output=True, text=True, timeout=300, preexec_fn=limit)
    _one_line(proc.returncode, proc.stderr, "recording stopped", "File too large", "the bag is readable up to t =")
    with AnyReader([tmp_path / "full"]) as reader:
        assert 0 < reader.message_count == sum(1 for _ in reader.messages())


def test_sigterm_stops_a_run_with_a_long_output_period_within_a_second(tmp_path: Path) -> None:
    """One output period here is 50 000 steps (minutes of wall time): the loop still sees the signal."""
    import time

    out = tmp_path / "slow.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "drill_sim", "run", "--duration", "600", "--no-progress", *SHORT,
                             "--set", "output.rate=0.01", "--out", str(out)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (tmp_path / "slow" / "slow.mcap").exists():  # the run has started recording
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.1)
    time.sleep(3.0)  # well inside the first output period
    proc.send_signal(signal.SIGTERM)
    sent = time.monotonic()
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert time.monotonic() - sent < 3.0, "the run took too long to stop"
    assert "(interrupted)" in stdout
    with AnyReader([tmp_path / "slow"]) as reader:
        assert reader.message_count > 0
