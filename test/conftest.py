"""Shared builders for physics tests: configs of simple strings with known closed-form answers."""

from __future__ import annotations

from typing import Any

import pytest

from drill_sim import config


def uniform_string(length: float, od: float = 0.127, id_: float = 0.076, element: float = 10.0,
                   **sections: Any) -> config.Config:
    """One uniform section, no mud, no gravity, no axial load, bare bit: the textbook rod/beam.

    Keyword arguments are config sections to merge, e.g. ``bit={"inertia": 50.0}``.
    """
    data: dict[str, Any] = {
        "sections": [{"name": "pipe", "length": length, "outer_diameter": od, "inner_diameter": id_}],
        "mesh": {"max_element_length": element},
        "well": {"vertical_length": 0.0, "gravity": 0.0},
        "mud": {"density": 0.0, "flow_rate": 0.0},
        "bit": {"mass": 0.0, "inertia": 0.0},
        "top_drive": {"initial_hook_load": 0.0},
    }
    for key, value in sections.items():
        data[key] = {**data.get(key, {}), **value}
    return config.from_mapping(data, "test")


@pytest.fixture
def make_uniform_string():
    return uniform_string
