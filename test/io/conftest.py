"""Fixtures for the io tests: synthetic Outputs built directly, no physics involved."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from io_samples import make_outputs

from drill_sim.outputs import Outputs


@pytest.fixture
def outputs_factory() -> Callable[..., Outputs]:
    return make_outputs
