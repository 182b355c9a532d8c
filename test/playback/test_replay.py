"""Replay without ROS: which topics a recording offers with which QoS, and when each message is due."""

from __future__ import annotations

import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from drill_sim.io import BagError
from drill_sim.playback.replay import Pacer, Recording


class FakeWall:
    """A wall clock that moves only when the pacer sleeps."""

    def __init__(self) -> None:
        self.now = 100.0
        self.sleeps: list[float] = []

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.sleeps.append(seconds)
        self.now += seconds


def test_messages_are_released_at_their_log_time_over_the_rate() -> None:
    wall = FakeWall()
    pacer = Pacer(2.0, clock=wall.clock, sleep=wall.sleep)
    messages = [("/a", 5_000_000_000, b"0"), ("/a", 5_100_000_000, b"1"), ("/b", 6_000_000_000, b"2")]
    released = []
    for message in pacer.paced(messages):
        released.append((message[2], wall.now))
    assert released == [(b"0", 100.0), (b"1", pytest.approx(100.05)), (b"2", pytest.approx(100.5))]
    assert max(wall.sleeps) <= Pacer.POLL_S + 1e-12  # it looks at should_stop at least every 50 ms
    assert pacer.lateness_max == pytest.approx(0.0, abs=1e-9) and not pacer.stopped
    assert pacer.elapsed == pytest.approx(0.5)


def test_a_stop_ends_the_stream_while_waiting() -> None:
    wall = FakeWall()
    pacer = Pacer(1.0, should_stop=lambda: wall.now > 100.2, clock=wall.clock, sleep=wall.sleep)
    released = list(pacer.paced([("/a", 0, b"0"), ("/a", 1_000_000_000, b"1")]))
    assert released == [("/a", 0, b"0")] and pacer.stopped
    assert wall.now < 100.3  # it did not sleep through to the second message


def test_a_late_consumer_is_measured() -> None:
    wall = FakeWall()
    pacer = Pacer(1.0, clock=wall.clock, sleep=wall.sleep)
    for _ in pacer.paced([("/a", 0, b"0"), ("/a", 100_000_000, b"1")]):
        wall.now += 0.3  # publishing takes 0.3 s: the second message is 0.2 s late
    assert pacer.lateness_max == pytest.approx(0.2)


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan")])
def test_a_rate_that_is_no_speed_is_refused(rate: float) -> None:
    with pytest.raises(BagError, match="--rate .*: must be positive"):
        Pacer(rate)


def test_topics_carry_the_recorded_qos(recorded) -> None:
    bag, result, _ = recorded
    with Recording(bag) as recording:
        found = {t.name: t for t in recording.topics()}
        assert found["/drill_sim/config"].latched and found["/drill_sim/config"].count == 1
        state = found["/drill/state"]
        assert state.reliable and state.latched and state.count == len(result.samples)  # transient-local, as offered
        only = recording.topics(["drill/state", "/bit/rpm"])
        assert {t.name for t in only} == {"/drill/state", "/bit/rpm"}
        times = [time for _, time, _ in recording.messages(only)]
        assert len(times) == 2 * len(result.samples) and times == sorted(times)
        with pytest.raises(BagError, match="topics not in recording: no/such"):
            recording.topics(["no/such"])


def test_a_bag_without_topics_is_refused(tmp_path) -> None:
    with Writer(tmp_path / "empty", version=9, storage_plugin=StoragePlugin.MCAP):
        pass
    with pytest.raises(BagError, match="empty: recording holds no topics"):
        Recording(tmp_path / "empty")
