"""Config loading: typed, validated, one-line errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from drill_sim import config
from drill_sim.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def test_stock_configs_load() -> None:
    default = config.load(ROOT / "config/default.yaml")
    assert default.top_drive.initial_speed_cmd == 3.0
    assert default.sections[0].outer_diameter == 0.127 and default.sections[0].inner_diameter == 0.076
    lab = config.load(ROOT / "config/lab_scale.yaml")
    assert lab.material.youngs_modulus == 2.3e9 and lab.sections[0].outer_diameter == 0.014


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["top_drive.inertai=3"], r"top_drive\.inertai: unknown key"),
        (["mesh.max_element_length=abc"], r"mesh\.max_element_length: Input should be a valid number"),
        (["sections.0.length=-3"], r"sections\[0\]\.length: Input should be greater than 0"),
        (["sections.0.inner_diameter=0.2"], r"sections\[0\]: inner_diameter 0\.2 m must be smaller"),
        (["well.hole_diameter=0.1"], r"outer_diameter 0\.127 m does not fit the hole_diameter"),
        (["contact.static_friction=0.1"], r"static_friction 0\.1 must be >= kinetic_friction"),
        (["bit.law=roller_cone"], r"bit\.law: Input should be 'rgd' or 'velocity_weakening'"),
        (["sections.7.length=3"], r"'7' is not an index of a list of 3"),
        (["top_drive"], r"expected key=value"),
    ],
)
def test_bad_values_are_refused_with_one_line_naming_the_key(overrides: list[str], message: str) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        config.load(None, overrides)
    assert "\n" not in str(err.value)


def test_missing_file_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="config file not found"):
        config.load(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("mud: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML at line"):
        config.load(bad)


def test_overrides_are_yaml_typed_and_survive_a_dump_round_trip() -> None:
    cfg = config.load(None, ["top_drive.mode=torque", "output.stations=7", "sections.0.length=2500"])
    assert cfg.top_drive.mode is config.DriveMode.TORQUE and cfg.output.stations == 7
    assert config.from_mapping(yaml.safe_load(config.dump(cfg))) == cfg


def test_every_parameter_is_documented_with_unit_and_meaning() -> None:
    rows = config.parameter_table()
    assert len(rows) > 50
    for key, symbol, unit, _default, meaning in rows:
        assert unit and meaning and symbol, key


def test_readme_parameter_table_is_the_generated_one() -> None:
    """The README's table comes from `drill-sim params --markdown`; this keeps it current."""
    import subprocess
    import sys

    table = subprocess.run([sys.executable, "-m", "drill_sim", "params", "--markdown"], capture_output=True,
                           text=True, check=True).stdout
    readme = (ROOT / "README.md").read_text()
    assert table.strip() in readme, "regenerate the README table with: drill-sim params --markdown"
