"""Controllers in the loop for a user's own CI: the ``cil_run`` pytest fixture.

Registered as a pytest plugin (entry point ``pytest11``), so once drill_sim is installed a test
just asks for it::

    def test_my_controller(cil_run):
        result = cil_run("python -m my_pkg.my_controller", "config/scenarios/stick_slip.yaml", duration=20)
        assert result.failure is None
        assert result.stick_slip_severity < 0.3

``cil_run(controller, scenario, **kwargs)`` is :func:`drill_sim.ros.cil.run` (a fresh ROS
domain per call) with the bags under pytest's ``tmp_path``; the controller is one of ours by
name or any command line. The plugin itself imports no ROS: that happens at the first call.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

if TYPE_CHECKING:
    from drill_sim.cil import CilResult, Scenario

__all__ = ["cil_run"]


@pytest.fixture
def cil_run(tmp_path: Path) -> Callable[..., CilResult]:
    """``cil_run(controller, scenario, **kwargs) -> CilResult``; each run's bag in ``tmp_path/cil-<n>``."""
    count = 0

    def go(controller: str | list[str], scenario: str | os.PathLike[str] | Scenario, **kwargs: Any) -> CilResult:
        from drill_sim.ros.cil import run

        nonlocal count
        count += 1
        kwargs.setdefault("out", tmp_path / f"cil-{count}")
        return run(controller, scenario, **kwargs)

    return go
