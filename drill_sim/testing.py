"""Controllers in the loop for a user's own CI (pytest).

::

    from drill_sim.testing import cil_run  # noqa: F401  (the fixture)

    def test_my_controller(cil_run):
        result = cil_run("python -m my_pkg.my_controller", "config/scenarios/stick_slip.yaml", duration=20)
        assert result.failure is None
        assert result.stick_slip_severity < 0.3

``cil_run(controller, scenario, **kwargs)`` is :func:`drill_sim.ros.cil.run` with a fresh ROS
domain per call and the bags under pytest's ``tmp_path``; the controller is one of ours by name
or any command line. Plain :func:`run` is the same without pytest.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from drill_sim.ros.cil import CilResult, Scenario, run, table

__all__ = ["CilResult", "Scenario", "cil_run", "run", "table"]


@pytest.fixture
def cil_run(tmp_path: Path):
    count = [0]

    def go(controller, scenario, **kwargs) -> CilResult:
        count[0] += 1
        kwargs.setdefault("out", tmp_path / f"cil-{count[0]}")
        return run(controller, scenario, **kwargs)

    return go
