"""A short recorded run (500 m string, 3 simulated s, a speed ramp) shared by the analysis tests."""

from __future__ import annotations

from pathlib import Path

import pytest

from drill_sim import config
from drill_sim.io.recorder import BagRecorder
from drill_sim.stepping.run import run_headless
from drill_sim.stepping.schedule import Schedule
from drill_sim.stepping.simulator import Simulator

SHORT = ["sections.0.length=200"]
ENTRIES = [{"time": 0.0, "top_drive_speed": 4.0}, {"time": 1.0, "top_drive_speed": 8.0, "ramp": True},
           {"time": 2.0, "top_drive_speed": 6.0}]


@pytest.fixture(scope="session")
def recorded(tmp_path_factory: pytest.TempPathFactory):
    """(bag directory, RunSummary, Config) of one recorded headless run."""
    cfg = config.load(None, SHORT)
    out = tmp_path_factory.mktemp("rec") / "short.mcap"
    recorder = BagRecorder(out)
    summary = run_headless(Simulator(cfg), 3.0, Schedule.from_entries(ENTRIES), recorder, progress=False)
    return Path(recorder.directory), summary, cfg
