"""Config input as a hostile user writes it: property tests over values, ``--set`` strings and files.

What must hold for every input: either a valid :class:`Config` (finite numbers, a time step and
mesh inside the bounds) or one :class:`ConfigError` line that names the key; never another
exception.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from drill_sim import config
from drill_sim.errors import ConfigError

KEYS = sorted(config.flat(config.Config()))
SCALAR_TEXT = st.sampled_from([
    "yes", "no", "on", "off", "true", "false", "True", "~", "null", ".inf", "-.inf", ".nan", "nan", "inf", "1e30",
    "-1e30", "1e-320", "5e-324", "0", "-0", "1e9", "4294967295", "[1, 2]", "{a: 1}", "abc", "", "'3'", "1:30",
    "0x10", "1e3", "2.5", "!!binary aGVsbG8=", "&a 1", "*a", "'", "[",
])
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10**30, max_value=10**30),
    st.booleans(),
    st.none(),
    st.text(max_size=8),
    st.lists(st.integers(), max_size=3),
)


def _check(make) -> config.Config | None:
    try:
        cfg = make()
    except ConfigError as err:
        text = str(err)
        assert text and "\n" not in text, repr(text)
        return None
    for key, value in config.flat(cfg).items():
        if isinstance(value, float):
            assert math.isfinite(value), key
    assert cfg.element_count <= config.MAX_ELEMENTS
    assert cfg.solver.time_step >= config.MIN_TIME_STEP
    assert cfg.top_drive.initial_hook_load <= cfg.top_drive.max_hook_load
    return cfg


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(key=st.sampled_from(KEYS), text=SCALAR_TEXT)
def test_set_of_any_key_to_hostile_text_is_a_config_or_one_line(key: str, text: str) -> None:
    cfg = _check(lambda: config.load(None, [f"{key}={text}"]))
    if cfg is None:
        return
    value = config.flat(cfg).get(key)
    assert not isinstance(value, bool) or text in ("true", "false", "True"), (key, text, value)


@settings(max_examples=200, deadline=None)
@given(key=st.sampled_from(KEYS), value=VALUES)
def test_mapping_value_of_any_type_is_a_config_or_one_line(key: str, value: object) -> None:
    """What ``ros2 param set`` and a Python caller hand :func:`config.with_overrides`."""
    cfg = _check(lambda: config.with_overrides(config.Config(), {key: value}))
    if cfg is not None and isinstance(value, bool):
        default = config.flat(config.Config())[key]
        assert isinstance(default, bool) or not isinstance(config.flat(cfg)[key], int | float), (key, value)


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_any_set_string_is_a_config_or_one_line(item: str) -> None:
    _check(lambda: config.load(None, [item]))


DOCUMENTS = st.recursive(
    st.one_of(st.none(), st.booleans(), st.floats(), st.integers(), st.text(max_size=6)),
    lambda children: st.one_of(st.lists(children, max_size=3),
                               st.dictionaries(st.sampled_from(["mud", "solver", "time_step", "sections", "length",
                                                                "top_drive", "x", "0"]), children, max_size=3)),
    max_leaves=8,
)


@settings(max_examples=200, deadline=None)
@given(DOCUMENTS)
def test_any_yaml_document_is_a_config_or_one_line(tmp_path_factory, document: object) -> None:
    path = tmp_path_factory.mktemp("cfg") / "rig.yaml"
    path.write_text(yaml.safe_dump(document))
    _check(lambda: config.load(path))


@pytest.mark.parametrize(("overrides", "message"), [
    (["mud.flow_rate=yes"], r"mud\.flow_rate: Input should be a valid number"),
    (["mud.flow_rate=true"], r"mud\.flow_rate: True is a boolean, not a number"),
    (["bit.blades=on"], r"bit\.blades: Input should be a valid integer"),
    (["top_drive.initial_hook_load=.inf"], r"top_drive\.initial_hook_load: Input should be a finite number"),
    (["top_drive.initial_hook_load=1e30"], r"initial_hook_load 1e\+30 N exceeds max_hook_load"),
    (["solver.time_step=1e-9"], r"solver\.time_step: 1e-09 s is below the 1e-05 s minimum: one simulated second "
                                r"would take 1e\+09 steps, about .* h of wall time"),
    (["mesh.max_element_length=0.0003"], r"gives 10000000 elements, more than the 20000 allowed: about .* GiB of "
                                         r"memory"),
    (["mesh.max_element_length=0.03"], r"gives 100000 elements"),
    (["output.rate=1e-320"], r"output\.rate: Input should be greater than or equal to 0\.01"),
])
def test_issue_13_config_rows_are_refused_with_the_reason(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        config.load(None, overrides)
    assert "\n" not in str(err.value)


def test_yaml_1_2_scalars_in_files(tmp_path: Path) -> None:
    path = tmp_path / "rig.yaml"
    path.write_text("sections:\n- {name: on, length: 1e3, outer_diameter: 0.127, inner_diameter: 0.076}\n")
    cfg = config.load(path)
    assert cfg.sections[0].name == "on" and cfg.sections[0].length == 1000.0


@pytest.mark.parametrize("content", [bytes(range(256)), b"\x89PNG\r\n\x1a\n\x00\x00", b"mud:\x00 {}"])
def test_a_binary_config_file_is_one_line(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / "rig.yaml"
    path.write_bytes(content)
    with pytest.raises(ConfigError, match="not a YAML text file|not valid YAML") as err:
        config.load(path)
    assert "\n" not in str(err.value)


def test_a_directory_as_config_file_is_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        config.load(tmp_path)


def test_element_count_matches_the_mesh() -> None:
    from drill_sim.physics.model import build_model

    for overrides in ([], ["mesh.max_element_length=7.3"],
                      ["sections.2.stabilisers=[{distance_from_bit: 33.3, diameter: 0.2}]"]):
        cfg = config.load(None, overrides)
        assert cfg.element_count == build_model(cfg).element_length.size, overrides
