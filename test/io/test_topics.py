"""Topic names: relative, unique, resolved into a namespace as ROS does."""

from __future__ import annotations

import pytest

from drill_sim.io import topics
from drill_sim.io.topics import qualify


def test_names_are_relative_unique_and_resolve_like_ros() -> None:
    assert qualify("bit/rpm") == "/bit/rpm"
    assert qualify("bit/rpm", "rig1") == "/rig1/bit/rpm"
    assert qualify("bit/rpm", "/rig1/") == "/rig1/bit/rpm"
    assert qualify("/abs/name", "rig1") == "/abs/name"
    assert all(not t.name.startswith("/") for t in topics.ALL_TOPICS)
    assert len({t.name for t in topics.ALL_TOPICS}) == len(topics.ALL_TOPICS)


def test_look_up_by_relative_or_qualified_name() -> None:
    assert topics.topic("/bit/rpm") is topics.topic("bit/rpm") is topics.BIT_RPM
    assert {t.direction for t in topics.INPUT_TOPICS} == {topics.Direction.INPUT}
    with pytest.raises(KeyError, match="unknown drill_sim topic 'bit/rmp'"):
        topics.topic("bit/rmp")
