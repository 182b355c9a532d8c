"""A recording cut short (no footer, no metadata.yaml) is repaired by recover()."""

from __future__ import annotations

import os
import shutil
import signal
from pathlib import Path

import numpy as np
import pytest
from io_samples import FLUSHED, check_prefix, run_until_ready
from rigs import make_outputs
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from drill_sim.io import BagError, BagRecorder, read_bag, read_config
from drill_sim.io.recover import main as recover_main
from drill_sim.io.recover import recover

CHUNKS = 6
PER_CHUNK = 20


def _chunked_bag(path: Path) -> Path:
    """A bag of CHUNKS flushed chunks, PER_CHUNK samples each; returns the .mcap file."""
    with BagRecorder(path, flush_interval_s=1e9) as rec:
        rec.write_config("x: 1\n")
        for c in range(CHUNKS):
            for k in range(PER_CHUNK):
                rec.write_outputs(make_outputs(c * PER_CHUNK + k))
            rec.flush()
    return rec.paths.mcap


def _cut_copy(src: Path, dest_dir: Path, fraction: float) -> Path:
    dest_dir.mkdir()
    data = src.read_bytes()
    dest = dest_dir / src.name
    dest.write_bytes(data[: int(len(data) * fraction)])
    return dest


def test_truncated_file_is_repaired(tmp_path: Path) -> None:
    src = _chunked_bag(tmp_path / "full")
    cut = _cut_copy(src, tmp_path / "cut", 0.55)
    with pytest.raises(BagError, match="truncated"):
        read_bag(cut.parent)
    res = recover(cut.parent)
    assert res.truncated and res.dropped == 0
    assert (cut.parent / "metadata.yaml").is_file()
    data = read_bag(cut.parent)
    n = len(data["drill/state"])
    # whole chunks only: some but not all, a multiple of the chunk size, from t = 0 on
    assert 0 < n < CHUNKS * PER_CHUNK and n % PER_CHUNK == 0
    expected = [make_outputs(i).wob for i in range(n)]
    np.testing.assert_array_equal(data["drill/state"]["wob"], expected)
    assert len(data["drill_sim/config"]) == 1
    for name in ("bit/rpm", "lateral/state", "bit/wrench"):
        assert len(data[name]) == n
    with AnyReader([cut.parent]) as reader:
        assert reader.message_count == res.messages
    with open(cut, "rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None and summary.statistics.message_count == res.messages


@pytest.mark.slow
def test_cut_at_every_point_recovers_a_prefix(tmp_path: Path) -> None:
    src = _chunked_bag(tmp_path / "full")
    counts = []
    for i, fraction in enumerate(np.linspace(0.1, 0.99, 9)):
        cut = _cut_copy(src, tmp_path / f"cut{i}", float(fraction))
        recover(cut, keep_original=True)
        assert (cut.parent / f"{cut.name}.truncated").exists()
        counts.append(len(read_bag(cut.parent)["drill/state"]))
    assert counts == sorted(counts) and counts[-1] >= (CHUNKS - 1) * PER_CHUNK


def test_complete_bag_only_gets_metadata(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = _chunked_bag(tmp_path / "full")
    (src.parent / "metadata.yaml").unlink()
    before = src.read_bytes()
    assert recover_main([str(src.parent)]) == 0
    assert "metadata.yaml rewritten" in capsys.readouterr().out
    assert src.read_bytes() == before
    assert len(read_bag(src.parent)["drill/state"]) == CHUNKS * PER_CHUNK


def test_recover_errors(tmp_path: Path) -> None:
    with pytest.raises(BagError, match="no such recording"):
        recover(tmp_path / "nothing")
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "empty.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="empty file"):
        recover(tmp_path / "empty")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap at all")
    with pytest.raises(BagError, match="not an MCAP"):
        recover(tmp_path / "junk.mcap")
    shutil.rmtree(tmp_path / "empty")


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="POSIX only")
def test_sigkill_keeps_what_was_flushed(tmp_path: Path) -> None:
    out = tmp_path / "kill.mcap"
    proc = run_until_ready(out, "kill")
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=20)
    directory = out.with_suffix("")
    assert not (directory / "metadata.yaml").exists()
    with pytest.raises(BagError, match="truncated"):
        read_bag(out)
    res = recover(out)
    assert res.truncated
    n = check_prefix(out, FLUSHED)
    assert n > FLUSHED  # the 50 ms flushes after READY made it too
    assert read_config(out) == "mode: kill\n"
