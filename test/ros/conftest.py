"""Fixtures for the ROS node tests: a fresh domain, the node process, the controller."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # for the test process's own context

from rosharness import SIM_NODE, Controller, NodeProcess, free_domain  # noqa: E402

if not SIM_NODE.exists():
    if os.environ.get("CI"):
        raise RuntimeError(f"{SIM_NODE} not installed; the test setup (pip install -e .) should have made it")
    pytest.skip(f"{SIM_NODE} not installed (pip install -e .)", allow_module_level=True)


@pytest.fixture
def domain() -> int:
    return free_domain()


@pytest.fixture
def start_node(tmp_path: Path, domain: int) -> Iterator[Callable[..., NodeProcess]]:
    """``start_node(params, overrides=None, name='node')``; every node is killed at teardown."""
    started: list[NodeProcess] = []

    def start(params: dict[str, str], overrides: list[str] | None = None, name: str = "node") -> NodeProcess:
        node = NodeProcess(tmp_path, domain, params, overrides, name)
        started.append(node)
        return node

    yield start
    for node in started:
        node.stop()


@pytest.fixture
def controller_for(domain: int) -> Iterator[Callable[[NodeProcess], Controller]]:
    made: list[Controller] = []

    def make(node: NodeProcess) -> Controller:
        c = Controller(domain, node.log)
        made.append(c)
        return c

    yield make
    for c in made:
        c.close()
