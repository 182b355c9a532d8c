"""Sweeps on real Dask: a LocalCluster, `dask scheduler` + `dask worker` processes, a killed worker.

Everything listens on 127.0.0.1 only. Cases are short (the default rig with a 500 m string, a
few simulated seconds) so the file runs in well under two minutes on two cores.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from drill_sim.sweep import runner, spec
from drill_sim.sweep.store import read_table

ROOT = Path(__file__).resolve().parents[2]
SHORT = ["sections.0.length=200"]
VARYING = ("wall_time", "worker", "bag")  # differ from run to run by nature; everything else must not
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep)}


def grid_spec(path: Path, rpms: list[float], duration: float, diverging: bool) -> Path:
    axes = [{"key": "drive_rpm", "values": rpms}]
    settings = SHORT
    if diverging:  # two Newton iterations cannot reach 1e-9 (thirty can): every such case fails on its first step
        settings = [*SHORT, "solver.tolerance=1e-9"]
        axes.append({"key": "solver.max_iterations", "values": [30, 2]})
    path.write_text(yaml.safe_dump({
        "base": {"config": "default.yaml", "set": settings}, "duration": duration, "score_from": duration / 4,
        "axes": axes, "metrics": ["severity", "stick_fraction", "bit_speed_mean", "wob_mean", "peak_radial"],
    }))
    return path


def comparable(table: dict) -> dict:
    return {k: v for k, v in table.items() if k not in VARYING}


@pytest.fixture(scope="module")
def local_result(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, runner.SweepResult]:
    """The small grid on a real LocalCluster of two worker processes."""
    tmp = tmp_path_factory.mktemp("local")
    path = grid_spec(tmp / "grid.yaml", [30, 90], 2.0, diverging=True)
    result = runner.run(spec.load(path), tmp / "out", workers=2, progress=False, log=lambda _: None)
    return path, result


def test_local_cluster_runs_the_grid_and_a_diverging_case_is_an_error_row(local_result) -> None:
    path, result = local_result
    assert (result.total, result.done, result.ran, result.failed, result.lost) == (4, 4, 4, 2, 0)
    assert not result.interrupted and result.dashboard and result.dashboard.startswith("http://127.0.0.1:")
    table = read_table(result.table)
    assert table["index"] == [0, 1, 2, 3] and table["drive_rpm"] == [30.0, 30.0, 90.0, 90.0]
    assert table["solver.max_iterations"] == [30.0, 2.0, 30.0, 2.0]
    assert table["status"] == ["ok", "diverged", "ok", "diverged"]
    for i in (1, 3):
        assert "did not converge at t = 0.000" in table["error"][i] and table["severity"][i] is None
    for i in (0, 2):
        assert table["error"][i] is None and table["severity"][i] > 0 and table["wall_time"][i] > 0
    assert table["bit_speed_mean"][2] > table["bit_speed_mean"][0]  # 90 rpm turns faster than 30 (rad/s in the table)
    assert len({w for w in table["worker"]}) == 2  # both workers took cases
    # the same spec again: nothing to run, the same table
    again = runner.run(spec.load(path), result.out, workers=2, progress=False, log=lambda _: None)
    assert (again.ran, again.skipped, again.done) == (0, 4, 4)
    assert read_table(again.table) == table


DASK = str(Path(sys.executable).parent / "dask")


def start_worker(address: str, name: str, log) -> subprocess.Popen:  # noqa: ANN001
    """One `dask worker` process without a nanny (so a SIGKILL loses it for good), on 127.0.0.1."""
    return subprocess.Popen([DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                             "--host", "127.0.0.1", "--name", name], env=ENV, stdout=log, stderr=log)


def wait_for_workers(address: str, count: int) -> None:
    from distributed import Client

    with Client(address, timeout="60s", set_as_default=False) as c:
        c.wait_for_workers(count, timeout=120)


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, object]]:
    """`dask scheduler` and two `dask worker` processes on 127.0.0.1, shared by the tests below."""
    tmp = tmp_path_factory.mktemp("dask")
    info = tmp / "scheduler.json"
    procs: list[subprocess.Popen] = []
    log = open(tmp / "dask.log", "wb")  # noqa: SIM115
    try:
        procs.append(subprocess.Popen([DASK, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                       "--scheduler-file", str(info)], env=ENV, stdout=log, stderr=log))
        deadline = time.monotonic() + 60
        while not info.is_file() or not info.read_text().strip():
            assert time.monotonic() < deadline, (tmp / "dask.log").read_text()
            time.sleep(0.2)
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        procs += [start_worker(address, f"w{k}", log) for k in range(2)]
        wait_for_workers(address, 2)
        yield address, log
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.terminate()
        for proc in procs:
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5)
        log.close()


def sweep_cli(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "drill_sim", "sweep", *args, "--no-progress"], env=ENV, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def test_scheduler_and_two_worker_processes_give_the_same_table(local_result, dask_cluster, tmp_path: Path) -> None:
    path, local = local_result
    address, _ = dask_cluster
    proc = sweep_cli(str(path), "--scheduler", address, "--out", str(tmp_path / "out"))
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    assert "4 of 4 cases finished" in out and "2 failed" in out
    remote = read_table(tmp_path / "out" / "results.parquet")
    assert comparable(remote) == comparable(read_table(local.table))
    assert all(w.startswith("tcp://127.0.0.1:") for w in remote["worker"])


def test_a_killed_worker_loses_no_finished_row_and_the_rerun_completes_the_rest(dask_cluster, tmp_path: Path) -> None:
    address, log = dask_cluster
    rpms = [20.0, 35.0, 50.0, 65.0, 80.0, 95.0, 110.0, 125.0]
    path = grid_spec(tmp_path / "long.yaml", rpms, 12.0, diverging=False)  # long enough that Ctrl-C lands mid-sweep on a quiet machine
    cases = tmp_path / "out" / "cases"

    def finished() -> dict[str, str]:
        return {p.name: p.read_text() for p in cases.glob("*.json")} if cases.is_dir() else {}

    def wait_for(count: int, proc: subprocess.Popen) -> None:
        deadline = time.monotonic() + 180
        while len(finished()) < count:
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the sweep made no progress"
            time.sleep(0.05)

    victim = start_worker(address, "victim", log)  # a third worker, to be killed mid-case
    try:
        wait_for_workers(address, 3)
        proc = sweep_cli(str(path), "--scheduler", address, "--out", str(tmp_path / "out"))
        wait_for(1, proc)
        victim.send_signal(signal.SIGKILL)  # its case goes to another worker
        victim.wait(10)
        wait_for(2, proc)
        proc.send_signal(signal.SIGINT)  # Ctrl-C of the client
        out, err = proc.communicate(timeout=60)
    finally:
        if victim.poll() is None:
            victim.kill()
            victim.wait(5)
    assert proc.returncode == 130, err
    assert "interrupted" in out and "re-run the same command" in out
    kept = finished()
    assert 2 <= len(kept) < 8
    table = read_table(tmp_path / "out" / "results.parquet")
    assert len(table["index"]) == len(kept) and set(table["status"]) == {"ok"}

    proc = sweep_cli(str(path), "--scheduler", address, "--out", str(tmp_path / "out"))
    out, err = proc.communicate(timeout=240)
    assert proc.returncode == 0, err
    assert f"8 of 8 cases finished ({8 - len(kept)} this run, {len(kept)} from earlier), 0 failed" in out
    after = finished()
    assert len(after) == 8 and all(after[name] == text for name, text in kept.items())  # not re-run
    table = read_table(tmp_path / "out" / "results.parquet")
    assert table["index"] == list(range(8)) and set(table["status"]) == {"ok"}
    assert table["drive_rpm"] == rpms
