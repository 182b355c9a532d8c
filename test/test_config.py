"""Config loading: typed, validated, one-line errors that name the key."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from pydantic import BaseModel
from rigs import ROOT

from drill_sim import config
from drill_sim.errors import ConfigError


def test_stock_configs_load() -> None:
    default = config.load(ROOT / "config/default.yaml")
    assert default.top_drive.initial_speed_cmd == 3.0
    assert default.sections[0].outer_diameter == 0.127 and default.sections[0].inner_diameter == 0.076
    lab = config.load(ROOT / "config/lab_scale.yaml")
    assert lab.material.youngs_modulus == 2.3e9 and lab.sections[0].outer_diameter == 0.014
    # the paper scales every length by c_l = 1/10, the string's and the mesh's included (§4.1)
    assert lab.string_length == pytest.approx(default.string_length / 10)
    assert lab.mesh.max_element_length == pytest.approx(default.mesh.max_element_length / 10)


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


#: The units a parameter may be given in: SI (and "-" for a dimensionless number).
SI_UNITS = {"-", "1/s", "Hz", "N", "N/m", "N/m²", "N/s", "N·m", "N·m/rad", "N·m·s/rad", "N·s/m²", "Pa", "Pa·s", "Pa·sⁿ", "kg",
            "kg/m³", "kg·m²", "m", "m/(N·rev)", "m/s", "m/s²", "m³/s", "rad/s", "s"}


def _leaf_types(model: type[BaseModel], prefix: str = "") -> dict[str, object]:
    """Every parameter key of the table (``sections[].length``) and its Python type."""
    leaves: dict[str, object] = {}
    for name, field in model.model_fields.items():
        kind = field.annotation
        if name == "sections":
            leaves.update(_leaf_types(config.PipeSection, "sections[]."))
        elif name == "stabilisers":
            leaves.update(_leaf_types(config.Stabiliser, f"{prefix}stabilisers[]."))
        elif isinstance(kind, type) and issubclass(kind, BaseModel):
            leaves.update(_leaf_types(kind, f"{prefix}{name}."))
        else:
            leaves[f"{prefix}{name}"] = kind
    return leaves


def test_every_parameter_is_documented_with_an_si_unit_a_symbol_and_a_meaning() -> None:
    rows = {key: (symbol, unit, meaning) for key, symbol, unit, _default, meaning in config.parameter_table()}
    kinds = _leaf_types(config.Config)
    assert sorted(rows) == sorted(kinds)  # every parameter is in the table, once
    for key, (symbol, unit, meaning) in rows.items():
        assert unit in SI_UNITS, f"{key}: unit {unit!r} is not SI"
        assert len(meaning.split()) >= 2, f"{key}: meaning {meaning!r} explains nothing"
        if kinds[key] in (float, float | None):  # a physical quantity (None: unset): a symbol to find it in the formulas
            assert symbol not in ("", "-"), f"{key}: a quantity needs a symbol"
        else:  # a label, a choice or a count
            assert unit == "-", f"{key}: {kinds[key]} with unit {unit!r}"
            if kinds[key] is not int:
                assert symbol == "-", f"{key}: a label or choice has no symbol, got {symbol!r}"


def test_readme_parameter_table_is_the_generated_one() -> None:
    """The README's table comes from `drill-sim params --markdown`; this keeps it current."""
    import subprocess
    import sys

    table = subprocess.run([sys.executable, "-m", "drill_sim", "params", "--markdown"], capture_output=True,
                           text=True, check=True).stdout
    readme = (ROOT / "README.md").read_text()
    assert table.strip() in readme, "regenerate the README table with: drill-sim params --markdown"


@pytest.mark.parametrize(("text", "value"), [("1e5", 1e5), ("2.0e6", 2e6), ("1.5E-3", 1.5e-3), (".5e1", 5.0),
                                             ("-3.e2", -300.0), ("2.0e+6", 2e6)])
def test_scientific_notation_is_a_number_in_configs_overrides_and_schedules(tmp_path: Path, text: str,
                                                                           value: float) -> None:
    """YAML 1.2 floats: PyYAML (YAML 1.1) reads 1e5 and 2.0e6 as strings, which a user never means."""
    from drill_sim.stepping.schedule import Schedule

    assert config.parse_yaml(text) == value
    magnitude = text.lstrip("-")
    assert config.load(None, [f"top_drive.hook_load_rate={magnitude}"]).top_drive.hook_load_rate == abs(value)
    schedule = tmp_path / "s.yaml"
    schedule.write_text(f"commands:\n  - {{time: 0, top_drive_torque: {text}}}\n")
    assert Schedule.load(schedule).setpoints[0].value == value
