"""``drill-sim bag export --las``: a recording as a LAS 2.0 time log, for drilling software.

LAS (Log ASCII Standard, Canadian Well Logging Society) is what drilling and petrophysics tools
import. The log is indexed by ``TIME`` (simulated seconds, LAS 2.0 allows a time index) and
carries the surface and downhole drilling channels of ``drill/state`` in drillers' metric units
(kN, kN.m, m/h, rpm, m) with the mnemonics of :data:`CURVES`. ``~Well`` holds STRT/STOP/STEP,
NULL and the well identification; ``~Parameter`` every key of the run's configuration (its
dotted name with ``_`` for ``.``, its unit, its value, its meaning); ``~Other`` the
configuration as YAML (flow style, see :func:`_flow_yaml`), so ``drill-sim run --config`` can
reproduce the run.

The file is plain ASCII. Written with ``lasio`` and read back by it; the round trip is tested.
"""

from __future__ import annotations

import math
import os
import re
import unicodedata
from datetime import UTC, datetime
from importlib import metadata
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import yaml

from drill_sim.errors import ExportError
from drill_sim.io import topics as t
from drill_sim.io.errors import BagError

NULL = -999.25  # the LAS convention for a missing value
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


class Curve(NamedTuple):
    """One LAS channel: ``value = scale · DrillState.<source>``."""

    mnemonic: str
    unit: str  # as written in the LAS file
    description: str
    source: str  # DrillState field
    scale: float
    fmt: str  # numeric format in the ~ASCII section


#: The index and the channels, in file order (README "LAS export" lists this table).
CURVES: tuple[Curve, ...] = (
    Curve("TIME", "s", "simulated time since the start of the run", "time", 1.0, "%.4f"),
    Curve("RPM", "rpm", "surface rotary speed (top drive)", "top_drive_speed", RPM_PER_RAD_S, "%.4f"),
    Curve("BRPM", "rpm", "bit rotary speed (downhole)", "bit_rpm", 1.0, "%.4f"),
    Curve("WOB", "kN", "weight on bit at the bit (bit-rock force, compression positive)", "wob", 1e-3, "%.4f"),
    Curve("TQA", "kN.m", "surface torque (string torque below the top drive)", "surface_torque", 1e-3, "%.5f"),
    Curve("TOB", "kN.m", "torque on bit (resisting rotation positive)", "tob", 1e-3, "%.5f"),
    Curve("HKLD", "kN", "hook load", "hook_load", 1e-3, "%.4f"),
    Curve("ROP", "m/h", "rate of penetration", "rop", 3600.0, "%.4f"),
    Curve("DBTM", "m", "bit depth, measured along the hole", "bit_depth", 1.0, "%.5f"),
    Curve("STICK", "", "bit stick flag (1 while |bit speed| < output.stick_speed)", "stuck", 1.0, "%d"),
)


def markdown_table() -> str:
    """The mnemonic table of the README (kept equal to :data:`CURVES` by a test)."""
    lines = ["| mnemonic | unit | description | from `drill/state` |", "| --- | --- | --- | --- |"]
    for c in CURVES:
        source = "log time" if c.source == "time" else f"`{c.source}`{_factor_text(c.scale)}"
        description = c.description.replace("|", "\\|")
        lines.append(f"| `{c.mnemonic}` | {c.unit or '–'} | {description} | {source} |")
    return "\n".join(lines)


def _factor_text(scale: float) -> str:
    if scale == 1.0:
        return ""
    if scale == RPM_PER_RAD_S:
        return " × 60/2π"
    return f" / {1.0 / scale:g}" if scale < 1.0 else f" × {scale:g}"


def write_las(path: str | os.PathLike[str], out: str | os.PathLike[str]) -> Path:
    """Write the recording at ``path`` as one LAS file; ``out`` is the file (``*.las``) or a
    directory that receives ``<bag name>.las``. Returns the file written.

    One-line :class:`~drill_sim.io.errors.BagError` for a recording it cannot use,
    :class:`~drill_sim.errors.ExportError` for an output it cannot write.
    """
    import lasio

    from drill_sim.io.reader import read_bag, resolve_bag

    bag = resolve_bag(path)
    name = (bag if bag.is_dir() else bag.parent).name
    series = read_bag(bag)
    state = _state_series(series, bag)
    time = state.time
    keep = np.concatenate([[True], np.diff(time) > 0])  # a repeated stamp cannot index a log
    columns = {c.mnemonic: (time if c.source == "time" else np.asarray(state[c.source], dtype=np.float64)) * c.scale
               for c in CURVES}
    columns = {k: v[keep] for k, v in columns.items()}
    if columns["TIME"].size < 2:
        raise BagError(f"{bag}: fewer than two drill/state samples; nothing to log")

    las = lasio.LASFile()
    index = columns["TIME"]
    steps = np.diff(index)
    uniform = np.allclose(steps, steps[0], rtol=1e-6, atol=1e-9)
    _well(las, name, bag, index)
    configs = _configs(series)
    config = _mapping(configs[0]) if configs else None
    if config is not None:
        _parameters(las, config, len(set(configs)))
        las.other = _flow_yaml(config)
    for c in CURVES:
        las.append_curve(c.mnemonic, columns[c.mnemonic], unit=c.unit, descr=_ascii(c.description))

    target = Path(out)
    if target.suffix.lower() != ".las":
        target = target / f"{name}.las"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with open(target, "w", encoding="ascii", errors="replace", newline="\n") as f:
            las.write(f, version=2, wrap=False, STRT=float(index[0]), STOP=float(index[-1]),
                      STEP=float(steps[0]) if uniform else 0.0, fmt="%.4f",
                      column_fmt={i: c.fmt for i, c in enumerate(CURVES)})
    except OSError as err:
        raise ExportError(f"{target}: cannot write the LAS file ({err.strerror or err})") from None
    return target


def _state_series(series: dict[str, Any], bag: Path) -> Any:
    """The DrillState series: ``drill/state``, or the one ``<ns>/drill/state`` of a namespaced rig."""
    name = t.DRILL_STATE_TOPIC.name
    hits = [k for k, s in series.items()
            if (k == name or k.endswith("/" + name)) and s.msgtype == t.DRILL_STATE]
    if len(hits) != 1:
        found = ", ".join(sorted(series)) or "none"
        what = "no" if not hits else f"{len(hits)}"
        raise BagError(f"{bag}: {what} {name} ({t.DRILL_STATE}) topics; a LAS log needs exactly one "
                       f"(topics: {found})")
    return series[hits[0]]


def _configs(series: dict[str, Any]) -> list[str]:
    hits = [s for k, s in series.items() if (k == t.CONFIG.name or k.endswith("/" + t.CONFIG.name))
            and s.msgtype == t.STRING]
    return [str(v) for v in hits[0].value] if len(hits) == 1 else []


def _well(las: Any, name: str, bag: Path, index: np.ndarray) -> None:
    import lasio

    mcap = bag if bag.is_file() else next(iter(sorted(bag.glob("*.mcap"))), bag)
    recorded = datetime.fromtimestamp(mcap.stat().st_mtime, tz=UTC)
    try:
        version = metadata.version("drill_sim")
    except metadata.PackageNotFoundError:
        version = "unknown"
    items = {
        "STRT": ("s", float(index[0]), "START TIME"),
        "STOP": ("s", float(index[-1]), "STOP TIME"),
        "STEP": ("s", 0.0, "STEP (0 for irregular sampling)"),
        "NULL": ("", NULL, "NULL VALUE"),
        "COMP": ("", "drill_sim", "COMPANY (simulated rig)"),
        "WELL": ("", _ascii(name), "WELL (the recording's name)"),
        "FLD": ("", "simulated", "FIELD"),
        "LOC": ("", "simulated horizontal well", "LOCATION"),
        "PROV": ("", "simulated", "PROVINCE"),
        "SRVC": ("", f"drill_sim {version}", "SERVICE COMPANY (simulator and version)"),
        "DATE": ("", recorded.strftime("%Y-%m-%d"), "LOG DATE (UTC date of the recording file)"),
        "UWI": ("", "", "UNIQUE WELL ID"),
    }
    for mnemonic, (unit, value, descr) in items.items():
        las.well[mnemonic] = lasio.HeaderItem(mnemonic, unit=unit, value=value, descr=descr)


def _mapping(config_yaml: str) -> dict[str, Any] | None:
    try:
        data = yaml.safe_load(config_yaml)
    except yaml.YAMLError:
        return None
    return data if isinstance(data, dict) and data else None


def _flow_yaml(data: dict[str, Any]) -> str:
    """The config as YAML in flow style, one top-level section per line: LAS readers strip
    leading blanks from ~Other lines, which would break block-style YAML but not this."""
    lines = [yaml.safe_dump({key: value}, default_flow_style=True, sort_keys=False, width=math.inf,
                            allow_unicode=False).strip()[1:-1] for key, value in data.items()]
    return "{" + ",\n ".join(lines) + "}"


def _parameters(las: Any, data: dict[str, Any], distinct: int) -> None:
    """One ~Parameter item per config key, with its unit and meaning from the parameter table."""
    import lasio

    from drill_sim.config import flatten, parameter_table

    documented = {key: (unit, symbol, meaning) for key, symbol, unit, _, meaning in parameter_table()}
    for key, value in flatten(data, empty="none").items():
        unit, symbol, meaning = documented.get(re.sub(r"\.\d+(?=\.|$)", "[]", key), ("", "", ""))
        unit = "" if unit == "-" else _ascii(unit).replace(" ", "")
        text = f"{key} ({symbol}) {meaning}" if symbol and symbol != "-" else f"{key} {meaning}"
        las.params.append(lasio.HeaderItem(key.upper().replace(".", "_"), unit=unit, value=_value(value),
                                           descr=_ascii(text).strip()))
    if distinct > 1:
        las.params.append(lasio.HeaderItem(
            "CONFIG_CHANGES", unit="", value=distinct - 1,
            descr="the configuration changed during the run; these values and ~Other are the ones at t = 0"))


def _value(value: Any) -> Any:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, (int, float)):
        return value
    return _ascii(str(value)).replace(":", "-")


_ASCII = {"·": ".", "ν": "nu", "ρ": "rho", "μ": "mu", "Θ": "Theta", "α": "alpha", "ε": "epsilon",
          "ζ": "zeta", "σ": "sigma", "ℓ": "l", "γ": "gamma", "Ω": "Omega", "ω": "omega", "Δ": "D",
          "κ": "kappa", "θ": "theta", "φ": "phi", "Φ": "Phi", "π": "pi", "≥": ">=", "≤": "<=",
          "−": "-", "½": "1/2", "…": "...", "≈": "~", "×": "x", "√": "sqrt", "²": "2", "³": "3",
          "₀": "0", "₁": "1", "₂": "2"}


def _ascii(text: str) -> str:
    """LAS 2.0 is ASCII: symbols spelled out, other accents dropped, no ':' (the description
    delimiter) inside a field."""
    spelled = "".join(_ASCII.get(ch, ch) for ch in re.sub(r"(\d)½", r"\1 1/2", text))
    plain = unicodedata.normalize("NFKD", spelled).encode("ascii", "ignore").decode("ascii")
    return plain.replace(":", " -")
