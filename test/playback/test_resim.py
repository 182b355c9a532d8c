"""``drill-sim resim``: re-driving a recording's commands reproduces it exactly, or reports what differs."""

from __future__ import annotations

import json

from drill_sim.cli.main import main
from drill_sim.playback import resim


def test_resim_of_an_unchanged_model_reproduces_the_recording(recorded, capsys) -> None:
    bag, run, _ = recorded
    result = resim.resim(bag)
    assert result.samples == len(run.samples)
    assert result.ok(0.0)  # deterministic: identical to the last bit
    assert all(e.max_abs == 0.0 for e in result.errors)
    assert main(["resim", str(bag), "--no-progress"]) == 0
    assert "reproduces the recording" in capsys.readouterr().out


def test_resim_reports_a_changed_parameter(recorded, capsys) -> None:
    bag, _, _ = recorded
    assert main(["resim", str(bag), "--no-progress", "--set", "bit.inertia=5", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert not doc["ok"] and max(e["relative"] for e in doc["errors"]) > 1e-6
