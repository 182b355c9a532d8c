"""One run as plain arrays, whatever it came from: a bag, a foreign bag, or an in-memory run.

:class:`RunData` is what every analysis function takes, so the metrics of a recording and of
the :class:`~drill_sim.stepping.run.Samples` of the run that made it are computed by the same
code (and a test can check they agree).

Where the signals come from in a bag (first found wins; ``topic_map`` renames any role):

* ``state`` (``drill/state``, DrillState): bit and top-drive speed, WOB, TOB, surface torque,
  ROP, hook load, all on one time base;
* otherwise the std_msgs topics: ``bit_rpm`` (``bit/rpm``, rev/min), ``top_drive_speed``
  (rad/s), ``wob``, ``tob``, ``top_drive_torque`` (the *motor* torque: stands in for the
  surface torque, which has no std_msgs topic), ``hook_load``; each is interpolated onto the
  bit-speed times. ``wob``/``tob`` also come from ``wrench`` (``bit/wrench``: force.z, torque.z);
* ``lateral`` (``lateral/state``): station positions, y, z, radial displacement, contact force;
* ``config`` (``drill_sim/config``): bit radius (for MSE) and the stick threshold.

A namespaced recording (``/rig1/drill/state``) is found by suffix when the suffix is unique.
Missing optional signals are NaN; a run with no bit speed at all is a one-line error.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from drill_sim.io.errors import BagError
from drill_sim.units import rpm_to_rad_s

from .metrics import DEFAULT_THRESHOLD

if TYPE_CHECKING:
    from drill_sim.config import Config
    from drill_sim.stepping.run import Samples

#: role -> default relative topic name
DEFAULT_TOPICS: dict[str, str] = {
    "state": "drill/state",
    "lateral": "lateral/state",
    "bit_rpm": "bit/rpm",
    "wob": "bit/wob",
    "tob": "bit/tob",
    "wrench": "bit/wrench",
    "top_drive_speed": "top_drive/speed",
    "top_drive_torque": "top_drive/torque",
    "hook_load": "hook_load",
    "config": "drill_sim/config",
}
ROLES = tuple(DEFAULT_TOPICS)


@dataclass
class Lateral:
    """Lateral station histories, each ``(n_samples, n_stations)`` (positions: ``(n_stations,)``)."""

    time: np.ndarray
    axial_position: np.ndarray
    y: np.ndarray
    z: np.ndarray
    radial: np.ndarray
    contact_force: np.ndarray

    @property
    def n_stations(self) -> int:
        return int(self.y.shape[1]) if self.y.ndim == 2 else 0


@dataclass
class RunData:
    """A run's signals in SI on one time base (``time``); NaN where a signal was not recorded."""

    name: str
    time: np.ndarray
    bit_speed: np.ndarray  # rad/s
    drive_speed: np.ndarray  # top-drive speed, rad/s
    wob: np.ndarray  # N
    tob: np.ndarray  # N·m
    surface_torque: np.ndarray  # N·m
    rop: np.ndarray  # m/s
    hook_load: np.ndarray  # N
    lateral: Lateral | None = None
    threshold: float = DEFAULT_THRESHOLD  # stick speed, rad/s
    bit_radius: float = math.nan  # m (MSE needs it)
    config_yaml: str | None = None
    sources: dict[str, str] = field(default_factory=dict)  # signal -> where it came from
    notes: list[str] = field(default_factory=list)

    def __len__(self) -> int:
        return int(self.time.size)

    @property
    def duration(self) -> float:
        return float(self.time[-1] - self.time[0]) if self.time.size > 1 else 0.0


def _nan(n: int) -> np.ndarray:
    return np.full(n, np.nan)


def from_arrays(
    time: np.ndarray, bit_speed: np.ndarray, drive_speed: np.ndarray | None = None, *, name: str = "run",
    threshold: float = DEFAULT_THRESHOLD, bit_radius: float = math.nan, lateral: Lateral | None = None,
    **signals: np.ndarray,
) -> RunData:
    """A run from arrays (synthetic signals, notebooks); signals not given are NaN."""
    t = np.asarray(time, dtype=np.float64)
    n = t.size

    def get(key: str, given: Any = None) -> np.ndarray:
        value = signals.pop(key, given)
        return _nan(n) if value is None else np.asarray(value, dtype=np.float64)

    run = RunData(
        name=name, time=t, bit_speed=np.asarray(bit_speed, dtype=np.float64), drive_speed=get("drive", drive_speed),
        wob=get("wob"), tob=get("tob"), surface_torque=get("surface_torque"), rop=get("rop"),
        hook_load=get("hook_load"), lateral=lateral, threshold=threshold, bit_radius=bit_radius,
    )
    if signals:
        raise TypeError(f"unknown signals: {', '.join(sorted(signals))}")
    return run


def from_samples(s: Samples, config: Config, lateral: Lateral | None = None, name: str = "in-memory") -> RunData:
    """A run from the samples of :func:`~drill_sim.stepping.run.run_headless` and the run's config."""
    return RunData(
        name=name, time=s.time.copy(), bit_speed=s.bit_speed.copy(), drive_speed=s.top_drive_speed.copy(),
        wob=s.wob.copy(), tob=s.tob.copy(), surface_torque=s.surface_torque.copy(), rop=s.rop.copy(),
        hook_load=s.hook_load.copy(), lateral=lateral, threshold=float(config.output.stick_speed),
        bit_radius=float(config.bit.radius), sources={"all": "in-memory samples"},
    )


# ------------------------------------------------------------------------------ bags


def parse_topic_map(items: Mapping[str, str] | list[str] | None, path: str | None = None) -> dict[str, str]:
    """``role=topic`` items (and/or a YAML file mapping role: topic) -> {role: topic}."""
    mapping: dict[str, str] = {}
    if path is not None:
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as err:
            raise BagError(f"{p}: cannot read topic map ({' '.join(str(err).split())})") from None
        if not isinstance(data, dict) or not all(isinstance(v, str) for v in data.values()):
            raise BagError(f"{p}: a topic map is a YAML mapping of role: topic name")
        mapping.update({str(k): v for k, v in data.items()})
    if isinstance(items, Mapping):
        mapping.update(items)
    else:
        for item in items or []:
            role, sep, topic = item.partition("=")
            if not sep or not topic.strip():
                raise BagError(f"--map {item!r}: expected ROLE=TOPIC, e.g. bit_rpm=/rig/bit_rpm")
            mapping[role.strip()] = topic.strip()
    unknown = sorted(set(mapping) - set(ROLES))
    if unknown:
        raise BagError(f"topic map: unknown role {unknown[0]!r} (known: {', '.join(ROLES)})")
    return mapping


def _find(series: Mapping[str, Any], role: str, topic_map: Mapping[str, str]) -> tuple[str, Any] | None:
    name = topic_map.get(role, DEFAULT_TOPICS[role]).strip("/")
    if name in series:
        return name, series[name]
    if role in topic_map:
        return None  # an explicit name is not guessed around
    matches = [k for k in series if k.endswith("/" + name)]
    if len(matches) == 1:
        return matches[0], series[matches[0]]
    return None


def from_bag(
    path: str | os.PathLike[str], topic_map: Mapping[str, str] | None = None, *,
    threshold: float | None = None, bit_radius: float | None = None, progress: bool = False,
    name: str | None = None,
) -> RunData:
    """Read a recording (ours or foreign) into a :class:`RunData`; one-line BagError on failure."""
    from drill_sim.io.reader import read_bag

    topic_map = dict(topic_map or {})
    bar: list[Any] = []

    def report(done: int, total: int) -> None:
        if not bar:
            if total < 20_000:
                return
            from tqdm import tqdm

            bar.append(tqdm(total=total, unit="msg", desc=f"reading {Path(path).name}", leave=False))
        bar[0].update(done - bar[0].n)

    try:
        series = read_bag(path, progress=report if progress else None)
    finally:
        if bar:
            bar[0].close()
    label = name or _bag_name(path)
    return from_series(series, label, topic_map, threshold=threshold, bit_radius=bit_radius, where=str(path))


def _bag_name(path: str | os.PathLike[str]) -> str:
    p = Path(path)
    return p.stem if p.suffix == ".mcap" else p.name


def from_series(
    series: Mapping[str, Any], name: str, topic_map: Mapping[str, str] | None = None, *,
    threshold: float | None = None, bit_radius: float | None = None, where: str = "recording",
) -> RunData:
    """Build a :class:`RunData` from :func:`~drill_sim.io.reader.read_bag` output."""
    topic_map = dict(topic_map or {})
    sources: dict[str, str] = {}
    notes: list[str] = []
    found = {role: _find(series, role, topic_map) for role in ROLES}
    for role, hit in found.items():
        if role in topic_map and hit is None:
            raise BagError(f"{where}: mapped topic {topic_map[role]} for {role} not in recording "
                           f"(or of a type the reader does not know)")

    config_yaml = None
    cfg_data: dict[str, Any] = {}
    if found["config"] is not None and len(found["config"][1]):
        config_yaml = str(found["config"][1].value[0])
        try:
            cfg_data = yaml.safe_load(config_yaml) or {}
        except yaml.YAMLError:
            notes.append("recorded config is not valid YAML; ignored")
        if len(found["config"][1]) > 1 and len(set(found["config"][1].value)) > 1:
            notes.append("config changed during the run; the first one is used")

    state = found["state"]
    if state is not None and state[1].msgtype.endswith("/DrillState") and len(state[1]):
        topic, s = state
        time = s.time
        run = RunData(
            name=name, time=time, bit_speed=s["bit_speed"], drive_speed=s["top_drive_speed"], wob=s["wob"],
            tob=s["tob"], surface_torque=s["surface_torque"], rop=s["rop"], hook_load=s["hook_load"],
        )
        sources.update({k: f"/{topic}" for k in ("bit_speed", "drive_speed", "wob", "tob", "surface_torque", "rop")})
    else:
        run = _from_std(series, found, name, where, sources, notes)

    if run.time.size < 2:
        raise BagError(f"{where}: fewer than two bit-speed samples; nothing to analyse")
    keep = np.concatenate([[True], np.diff(run.time) > 0])  # duplicate stamps (a restart) would break metrics
    if not np.all(keep):
        notes.append(f"{int(np.sum(~keep))} samples with repeated time dropped")
        for attr in ("time", "bit_speed", "drive_speed", "wob", "tob", "surface_torque", "rop", "hook_load"):
            setattr(run, attr, getattr(run, attr)[keep])

    lat = found["lateral"]
    if lat is not None and lat[1].msgtype.endswith("/LateralState") and len(lat[1]):
        s = lat[1]
        run.lateral = Lateral(
            time=s.time, axial_position=np.nanmax(s["axial_position"], axis=0) if s["y"].size else np.zeros(0),
            y=s["y"], z=s["z"], radial=s["radial"], contact_force=s["contact_force"],
        )
        sources["lateral"] = f"/{lat[0]}"

    run.threshold = float(threshold if threshold is not None
                          else _get(cfg_data, ("output", "stick_speed"), DEFAULT_THRESHOLD))
    radius = bit_radius if bit_radius is not None else _get(cfg_data, ("bit", "radius"), math.nan)
    run.bit_radius = float(radius)
    if not math.isfinite(run.bit_radius):
        notes.append("bit radius unknown (no recorded config): MSE not computed; pass --bit-radius")
    run.config_yaml = config_yaml
    run.sources.update(sources)
    run.notes.extend(notes)
    return run


def _get(data: Mapping[str, Any], keys: tuple[str, ...], default: float) -> float:
    node: Any = data
    for key in keys:
        if not isinstance(node, Mapping) or key not in node:
            return default
        node = node[key]
    try:
        return float(node)
    except (TypeError, ValueError):
        return default


def _from_std(
    series: Mapping[str, Any], found: Mapping[str, Any], name: str, where: str, sources: dict[str, str],
    notes: list[str],
) -> RunData:
    """The run from std_msgs topics only (a bag without DrillState)."""
    hit = found["bit_rpm"]
    if hit is None or not hit[1].msgtype.endswith("/Float64") or not len(hit[1]):
        looked = f"{DEFAULT_TOPICS['state']} or {DEFAULT_TOPICS['bit_rpm']}"
        raise BagError(f"{where}: no bit speed in recording (looked for {looked}; "
                       f"map another topic with --map bit_rpm=TOPIC); topics: {', '.join(sorted(series)) or 'none'}")
    topic, s = hit
    time = s.time
    n = time.size
    sources["bit_speed"] = f"/{topic} (rpm)"

    def float_role(role: str, scale: float = 1.0) -> np.ndarray:
        h = found[role]
        if h is None or not h[1].msgtype.endswith("/Float64") or not len(h[1]):
            return _nan(n)
        sources[role] = f"/{h[0]}"
        return np.interp(time, h[1].time, h[1].value * scale)

    wob, tob = float_role("wob"), float_role("tob")
    w = found["wrench"]
    if w is not None and w[1].msgtype.endswith("/WrenchStamped") and len(w[1]):
        if not np.any(np.isfinite(wob)):
            wob = np.interp(time, w[1].time, w[1]["force_z"])
            sources["wob"] = f"/{w[0]} force.z"
        if not np.any(np.isfinite(tob)):
            tob = np.interp(time, w[1].time, w[1]["torque_z"])
            sources["tob"] = f"/{w[0]} torque.z"
    torque = float_role("top_drive_torque")
    if "top_drive_torque" in sources:
        sources["surface_torque"] = sources.pop("top_drive_torque") + " (motor torque)"
        notes.append("no DrillState: surface torque is the top-drive motor torque")
    drive = float_role("top_drive_speed")
    if "top_drive_speed" in sources:
        sources["drive_speed"] = sources.pop("top_drive_speed")
    run = RunData(
        name=name, time=time, bit_speed=rpm_to_rad_s(s.value), drive_speed=drive, wob=wob, tob=tob,
        surface_torque=torque, rop=_nan(n), hook_load=float_role("hook_load"),
    )
    notes.append("no DrillState: ROP (hence MSE) not recorded")
    return run


