"""Recording faults, injected: a full disk (a file-size limit in a child), unwritable paths, kill -9
at random moments, recovery without room for a copy."""

from __future__ import annotations

import os
import random
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from io_samples import make_outputs
from rosbags.highlevel import AnyReader

from drill_sim.io import BagError, BagRecorder, read_bag
from drill_sim.io.recover import TAIL, last_intact_offset, recover

HERE = Path(__file__).resolve().parent


def _limited(limit: int):
    def setup() -> None:  # in the child, before exec: a write past `limit` fails with EFBIG
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return setup


def _messages(bag: Path) -> int:
    with AnyReader([bag]) as reader:
        count = sum(1 for _ in reader.messages())
        assert count == reader.message_count
    return count


@pytest.mark.parametrize("limit", [40_000, 300_000])
def test_full_disk_stops_the_recording_once_and_leaves_a_readable_bag_in_place(tmp_path: Path, limit: int) -> None:
    bag = tmp_path / "run.mcap"
    proc = subprocess.run([sys.executable, str(HERE / "io_child_full.py"), str(bag), str(limit)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    failure = lines["FAILURE"]
    assert "File too large" in failure and "the bag is readable up to t = " in failure, failure
    written, dropped, reports = (int(v) for v in lines["ALIVE"].split())
    assert reports == 1 and dropped >= 400  # every later message counted, one report
    directory = tmp_path / "run"
    assert sorted(p.name for p in directory.iterdir()) == ["metadata.yaml", "run.mcap"]  # no .tmp left
    assert (directory / "run.mcap").stat().st_size <= limit
    kept = _messages(directory)  # in place: no copy, no recover needed
    state = read_bag(directory)["drill/state"]
    assert 0 < len(state) < written and kept > len(state)
    assert list(state["wob"]) == [make_outputs(i).wob for i in range(len(state))]  # a prefix, in order
    assert f"t = {state.time_ns[-1] * 1e-9:.3f} s" in failure


def test_recover_finishes_in_place_when_there_is_no_room_for_a_copy(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "src.mcap", flush_interval_s=1e9) as rec:
        for chunk in range(5):
            for k in range(20):
                rec.write_outputs(make_outputs(chunk * 20 + k))
            rec.flush()
    data = rec.paths.mcap.read_bytes()
    cut_dir = tmp_path / "cut"
    cut_dir.mkdir()
    cut = cut_dir / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.4)])
    offset = last_intact_offset(cut)
    code = ("import sys; from drill_sim.io.recover import main; sys.exit(main([sys.argv[1]]))")
    env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
    proc = subprocess.run([sys.executable, "-c", code, str(cut_dir)], capture_output=True, text=True, timeout=60,
                          preexec_fn=_limited(offset + len(TAIL) + 200), env=env)  # no room for the rewrite
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "finished in place" in proc.stdout
    assert cut.stat().st_size == offset + len(TAIL)
    assert 0 < len(read_bag(cut_dir)["drill/state"]) < 100
    assert not list(cut_dir.glob("*.recovering")) and not list(cut_dir.glob("*.tmp"))


@pytest.mark.parametrize("out", ["/proc/x/run.mcap", "{tmp}/a-file/sub/run.mcap"])
def test_unwritable_path_is_refused_before_anything_runs(tmp_path: Path, out: str) -> None:
    (tmp_path / "a-file").write_text("not a directory")
    target = out.format(tmp=tmp_path)
    with pytest.raises(BagError, match=r"cannot record to .*run\.mcap: ") as err:
        BagRecorder(target).preflight()
    assert "\n" not in str(err.value)
    with pytest.raises(BagError, match="cannot record to"):
        BagRecorder(target).open()
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "drill_sim", "run", "--duration", "1", "--no-progress",
                           "--set", "sections.0.length=200", "--out", target], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1, proc.stderr
    assert proc.stderr.startswith("drill-sim: error: cannot record to")
    assert time.perf_counter() - started < 30  # refused before the statics and the run


def test_kill_9_at_random_moments_then_recover(tmp_path: Path) -> None:
    seed = random.SystemRandom().randrange(2**32)
    rng = random.Random(seed)
    for k in range(5):
        bag = tmp_path / f"k{k}.mcap"
        proc = subprocess.Popen([sys.executable, str(HERE / "io_child_writer.py"), str(bag), "kill"],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        time.sleep(rng.uniform(0.0, 3.0))
        proc.kill()
        proc.wait(10)
        directory = tmp_path / f"k{k}"
        mcap = directory / f"k{k}.mcap"
        if not mcap.exists() or mcap.stat().st_size == 0:
            continue  # killed before the file existed or held a byte: nothing to recover
        try:
            result = recover(directory)
        except BagError as err:  # only a file cut inside its very header may be refused, in one line
            assert "not an MCAP" in str(err) and "\n" not in str(err), (seed, str(err))
            assert mcap.stat().st_size < 200, seed
            continue
        assert result.metadata == directory / "metadata.yaml", seed
        if result.messages == 0:
            continue  # killed before the first flush of a message: a valid, empty bag
        state = read_bag(directory)["drill/state"]
        assert list(state["wob"]) == [make_outputs(i).wob for i in range(len(state))], seed


def test_lone_mcap_is_repaired_without_writing_beside_it(tmp_path: Path) -> None:
    with BagRecorder(tmp_path / "src.mcap", flush_interval_s=1e9) as rec:
        for k in range(30):
            rec.write_outputs(make_outputs(k))
            rec.flush()
    downloads = tmp_path / "downloads"
    downloads.mkdir()
    lone = downloads / "somebodys.mcap"
    data = rec.paths.mcap.read_bytes()
    lone.write_bytes(data[: len(data) // 2])
    result = recover(lone)
    assert result.truncated and result.metadata is None
    assert sorted(p.name for p in downloads.iterdir()) == ["somebodys.mcap"]
    from mcap.reader import make_reader

    with open(lone, "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == result.messages > 0
