"""Slow: ``colcon build`` of a ROS 2 workspace holding drill_sim and drill_sim_msgs.

The workspace is laid in tmp_path: ``src/drill_sim`` is a copy of this checkout's sources
(without msg_defs' package files, so drill_sim_msgs is found once), ``src/drill_sim_msgs`` a
copy of ``msg_defs``. The ROS 2 underlay is the venv running the test (PyPI wheels), so this
exercises the ament_cmake path of msg_defs/CMakeLists.txt and the ament_python install of
drill_sim. Needs colcon (``pip install colcon-common-extensions``) and the build dependencies
that scripts/install_msgs.sh installs; without them it skips on a developer's machine and
fails under CI. Takes about 1.5 minutes on 2 cores.
"""

from __future__ import annotations

import os
import select
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
#: Wall seconds for the installed node to start the rig: its numba cache is cold (a new install path).
STARTUP_TIMEOUT = 180.0
REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)
COLCON = VENV / "bin" / "colcon"

# Top-level entries of the checkout that are not part of the drill_sim package sources.
_SKIP_TOP = {".venv", ".git", ".ci", ".pytest_cache", "build", "install", "log", "runs", "test",
             "scripts"}


def _missing() -> str | None:
    if not COLCON.exists():
        return f"no colcon in {VENV} (pip install colcon-common-extensions)"
    if not (VENV / "share" / "rosidl_default_generators").is_dir():
        return f"no rosidl_default_generators in {VENV} (scripts/install_msgs.sh installs it)"
    return None


def _ignore(directory: str, names: list[str]) -> set[str]:
    here = Path(directory)
    skipped = {n for n in names if n == "__pycache__" or n.endswith(".egg-info")}
    if here == REPO:
        skipped |= _SKIP_TOP & set(names)
    elif here == REPO / "msg_defs":  # drill_sim's setup.py needs msg_defs/msg only
        skipped |= {n for n in names if n != "msg"}
    return skipped


def test_colcon_build_installs_both_packages(tmp_path: Path):
    why = _missing()
    if why:
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)

    src = tmp_path / "src"
    shutil.copytree(REPO, src / "drill_sim", ignore=_ignore, symlinks=True)
    shutil.copytree(REPO / "msg_defs", src / "drill_sim_msgs",
                    ignore=shutil.ignore_patterns("build", "__pycache__"))

    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("COLCON", "AMENT_", "ROS_")) and k != "PYTHONPATH"}
    env.update(
        PATH=f"{VENV / 'bin'}{os.pathsep}{env.get('PATH', '')}",
        VIRTUAL_ENV=str(VENV),
        AMENT_PREFIX_PATH=str(VENV),
        CMAKE_PREFIX_PATH=str(VENV),
        COLCON_HOME=str(tmp_path / "colcon_home"),  # no user defaults/mixins
        PYTHONDONTWRITEBYTECODE="1",
    )
    cmd = [
        str(COLCON), "--log-base", "log", "build",
        "--base-paths", "src",
        "--event-handlers", "console_direct-", "summary+",
        "--cmake-args", f"-DPython3_EXECUTABLE={VENV / 'bin' / 'python'}",
        "-DCMAKE_BUILD_TYPE=Release", "-DBUILD_TESTING=OFF",
    ]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        logs = "\n".join(f"--- {p}\n{p.read_text(errors='replace')[-4000:]}"
                         for p in sorted((tmp_path / "log").glob("latest_build/*/stderr.log")))
        pytest.fail(f"colcon build failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n"
                    f"{proc.stderr[-4000:]}\n{logs}")

    install = tmp_path / "install"
    sim_node = install / "drill_sim" / "lib" / "drill_sim" / "sim_node"
    assert sim_node.is_file(), sorted(str(p) for p in (install / "drill_sim").rglob("*"))[:50]
    assert os.access(sim_node, os.X_OK)
    assert (install / "drill_sim" / "share" / "ament_index" / "resource_index" / "packages"
            / "drill_sim").is_file()
    assert (install / "drill_sim" / "share" / "drill_sim" / "package.xml").is_file()

    msgs = install / "drill_sim_msgs"
    assert (msgs / "share" / "ament_index" / "resource_index" / "packages" / "drill_sim_msgs").is_file()
    assert (msgs / "share" / "drill_sim_msgs" / "srv" / "Step.srv").is_file()
    assert list(msgs.glob("lib/python3*/site-packages/drill_sim_msgs/srv/_step.py"))
    assert (msgs / "lib" / "libdrill_sim_msgs__rosidl_typesupport_c.so").is_file()

    # the installed executable runs: it starts the rig and stops cleanly on SIGTERM (in this venv
    # the editable checkout's package may shadow the install's; the entry point is the same)
    site = sorted((install / "drill_sim").glob("lib/python3*/site-packages"))
    run_env = dict(env, PYTHONPATH=os.pathsep.join(str(p) for p in site),
                   AMENT_PREFIX_PATH=f"{install / 'drill_sim'}{os.pathsep}{install / 'drill_sim_msgs'}{os.pathsep}{VENV}",
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    node = subprocess.Popen(
        [str(sim_node), "--ros-args", "-p", "mode:=lockstep", "-p", "record:=none",
         "-p", "set:=['sections.0.length=200']"],
        cwd=tmp_path, env=run_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        started = _read_until(node, "lockstep mode", STARTUP_TIMEOUT)  # it got as far as starting the rig
        assert node.poll() is None and "lockstep mode" in started, started[-3000:]
        node.send_signal(signal.SIGTERM)
        output = started + node.communicate(timeout=30)[0]
    finally:
        if node.poll() is None:
            node.kill()
    assert node.returncode == 0, output[-3000:]
    assert "stopping on signal 15" in output, output[-3000:]


def _read_until(proc: subprocess.Popen[str], marker: str, timeout: float) -> str:
    """The process's output up to the line holding ``marker`` (or its exit, or the timeout)."""
    assert proc.stdout is not None
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        ready, _, _ = select.select([proc.stdout], [], [], 0.5)
        if ready:
            line = proc.stdout.readline()
            lines.append(line)
            if marker in line or not line:
                break
    return "".join(lines)
