"""Slow: the README's colcon build, ``scripts/colcon_build.sh VENV``, from a copy of the checkout.

The checkout is copied into tmp_path and built there exactly as the README says:
``scripts/colcon_build.sh VENV``, which runs ``colcon build --paths . msg_defs`` in the
repository root with AMENT_PREFIX_PATH/CMAKE_PREFIX_PATH pointing at the venv. The test's
environment has no AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH, COLCON_* or ROS_* variables (as in a
fresh shell with only the venv), so the build works only if the script sets them. The ROS 2
underlay is the venv running the test (PyPI wheels): this exercises the ament_cmake path of
msg_defs/CMakeLists.txt and the ament_python install of drill_sim. Needs colcon (``pip install
colcon-common-extensions``) and the build dependencies that scripts/install_msgs.sh installs;
without them it skips on a developer's machine and fails under CI. Takes about 40 s on 2 cores
(the build; the install loads the kernels the suite compiled).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]
REPO = Path(__file__).resolve().parents[2]
VENV = Path(sys.prefix)
COLCON = VENV / "bin" / "colcon"

SCRIPT = Path("scripts") / "colcon_build.sh"
STARTUP_S = 300.0  # longest wait for the installed sim_node to start the rig

# Top-level entries of the checkout that a build does not need (or that an earlier build left).
_SKIP_TOP = {".venv", ".git", ".ci", ".pytest_cache", "build", "install", "log", "runs", "test"}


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
    elif here == REPO / "msg_defs":
        skipped |= {"build"} & set(names)  # a pip build's leftovers
    return skipped


def _clean_env(tmp_path: Path) -> dict[str, str]:
    """The caller's environment without anything ROS, colcon or CMake prefixes would read."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("COLCON", "AMENT_", "ROS_")) and k not in ("PYTHONPATH", "CMAKE_PREFIX_PATH")}
    env.update(COLCON_HOME=str(tmp_path / "colcon_home"), PYTHONDONTWRITEBYTECODE="1")  # no user defaults/mixins
    return env


def _give_the_install_the_checkouts_kernels(installed: Path) -> None:
    """Copy the kernels the suite compiled into the install's cache: the sources are the same.

    The cache is keyed by the package's sources, not their path (drill_sim._jit), so the install
    loads them instead of spending one to two minutes compiling its copy; test_jit checks that a
    copy does load them. The wait below still allows for a compilation.
    """
    from drill_sim import _jit

    assert _jit.fingerprint(installed) == _jit.fingerprint(), "the install's kernel sources differ from the checkout's"
    source, target = Path(_jit.CACHE_DIR), _jit.cache_dir(installed)
    if source.is_dir() and source != target:
        shutil.copytree(source, target, dirs_exist_ok=True)


def test_colcon_script_refuses_a_venv_without_colcon(tmp_path: Path):
    fake = tmp_path / "venv"
    (fake / "bin").mkdir(parents=True)
    (fake / "bin" / "python").symlink_to(sys.executable)
    proc = subprocess.run(["bash", str(REPO / SCRIPT), str(fake)], env=_clean_env(tmp_path), check=False,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "no colcon in" in proc.stderr
    proc = subprocess.run(["bash", str(REPO / SCRIPT), str(tmp_path / "missing")], env=_clean_env(tmp_path),
                          check=False, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "no venv at" in proc.stderr


def test_colcon_build_installs_both_packages(tmp_path: Path):
    why = _missing()
    if why:
        if os.environ.get("CI"):
            pytest.fail(why)
        pytest.skip(why)

    repo = tmp_path / "repo"
    shutil.copytree(REPO, repo, ignore=_ignore, symlinks=True)
    env = _clean_env(tmp_path)
    assert not any(k.startswith("AMENT_") or k == "CMAKE_PREFIX_PATH" for k in env)
    cmd = ["bash", str(repo / SCRIPT), str(VENV), "--event-handlers", "console_direct-", "summary+"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, check=False, capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        logs = "\n".join(f"--- {p}\n{p.read_text(errors='replace')[-4000:]}"
                         for p in sorted((repo / "log").glob("latest_build/*/stderr.log")))
        pytest.fail(f"scripts/colcon_build.sh failed ({proc.returncode}):\n{proc.stdout[-4000:]}\n"
                    f"{proc.stderr[-4000:]}\n{logs}")

    install = repo / "install"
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
    _give_the_install_the_checkouts_kernels(site[0] / "drill_sim")
    run_env = dict(env, PYTHONPATH=os.pathsep.join(str(p) for p in site),
                   AMENT_PREFIX_PATH=f"{install / 'drill_sim'}{os.pathsep}{install / 'drill_sim_msgs'}{os.pathsep}{VENV}",
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(150 + os.getpid() % 50))
    node = subprocess.Popen(
        [str(sim_node), "--ros-args", "-p", "mode:=lockstep", "-p", "record:=none",
         "-p", "set:=['sections.0.length=200']"],
        cwd=tmp_path, env=run_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(node.stdout), daemon=True)
    reader.start()
    try:
        # wait for the rig to start, not a fixed time: a kernel the suite did not compile yet is
        # compiled first (20 s on an idle machine, far longer on a busy one)
        deadline = time.monotonic() + STARTUP_S
        while not any("lockstep mode" in line for line in lines) and node.poll() is None:
            assert time.monotonic() < deadline, f"sim_node not started after {STARTUP_S} s:\n{''.join(lines)[-3000:]}"
            time.sleep(0.5)
        assert node.poll() is None, "".join(lines)[-3000:]
        node.send_signal(signal.SIGTERM)
        node.wait(timeout=60)
        reader.join(timeout=10)
    finally:
        if node.poll() is None:
            node.kill()
    output = "".join(lines)
    assert node.returncode == 0, output[-3000:]
    assert "stopping on signal 15" in output, output[-3000:]

