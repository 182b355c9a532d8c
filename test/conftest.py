"""Shared fixtures: simple strings with closed-form answers (:mod:`rigs`), and one recorded run."""

from __future__ import annotations

from pathlib import Path

import pytest
from rigs import RECORDED_SCHEDULE, SHORT, uniform_string

from drill_sim import config
from drill_sim.stepping.run import RunResult


@pytest.hookimpl(tryfirst=True)  # before pytest-xdist reads the groups
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every ROS test in one pytest-xdist group, so that they run one after another on one worker.

    scripts/test.sh runs the suite on one worker per core (``-n auto --dist loadgroup``). ROS tests pick
    random DDS domains from one range and several time a node against the wall clock; side by
    side with each other they could meet on a domain or miss a deadline, beside a numerical test
    they only share the cores. Without xdist the mark does nothing.
    """
    for item in items:
        if item.get_closest_marker("ros"):
            item.add_marker(pytest.mark.xdist_group("ros"))


@pytest.fixture
def make_uniform_string():
    return uniform_string


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, RunResult, config.Config]:
    """(bag directory, RunResult, Config) of one recorded headless run: 3 s on the short string."""
    from drill_sim.io.recorder import BagRecorder
    from drill_sim.io.sink import BagSink
    from drill_sim.stepping.run import run_headless
    from drill_sim.stepping.schedule import Schedule
    from drill_sim.stepping.simulator import Simulator

    cfg = config.load(None, SHORT)
    sink = BagSink(BagRecorder(tmp_path_factory.mktemp("rec") / "short.mcap"))
    result = run_headless(Simulator(cfg), 3.0, Schedule.from_entries(RECORDED_SCHEDULE), sink, progress=False)
    return sink.directory, result, cfg
