"""User errors: one line `drill-sim: error: ...` on stderr naming the key, exit code 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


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
def test_bad_config_file(tmp_path: Path, yaml_text: str, needles: tuple[str, ...]) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml_text)
    _assert_one_line_error(drill_sim("run", "--config", str(path), "--no-progress"), str(path), *needles)


def test_missing_config_file(tmp_path: Path) -> None:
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
def test_bad_set(override: str, needles: tuple[str, ...]) -> None:
    _assert_one_line_error(drill_sim("modes", "--set", override), *needles)


def test_bad_schedule(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("commands:\n  - {time: 0, top_drive_speed: 3}\n  - {time: 1, top_drive_speeed: 4}\n")
    _assert_one_line_error(
        drill_sim("run", "--schedule", str(path), "--out", str(tmp_path / "x.mcap")),
        "commands[1].top_drive_speeed", "unknown key",
    )
    assert not (tmp_path / "x").exists()  # refused before anything was recorded


def test_usage_errors_are_one_line_too() -> None:
    _assert_one_line_error(drill_sim("run", "--duration", "-3"), "--duration")
    _assert_one_line_error(drill_sim("frobnicate"), "invalid choice")


def test_recover_of_a_missing_bag(tmp_path: Path) -> None:
    _assert_one_line_error(drill_sim("bag", "recover", str(tmp_path / "none.mcap")), "no such recording")


def test_bad_live_port_and_a_port_in_use(tmp_path: Path) -> None:
    import socket

    _assert_one_line_error(drill_sim("run", "--live", "http"), "--live", "'http' is not a port number")
    _assert_one_line_error(drill_sim("run", "--live", "70000"), "--live", "not a port in 0..65535")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        _assert_one_line_error(
            drill_sim("run", "--set", "sections.0.length=200", "--live", str(port), "--out", str(tmp_path / "x.mcap"),
                      "--no-progress"),
            f"cannot start the live Foxglove server on 127.0.0.1:{port}", "Address already in use")
    assert not (tmp_path / "x").exists()  # refused before anything was recorded
