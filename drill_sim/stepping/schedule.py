"""A command schedule: top-drive and hook-load setpoints as functions of simulated time.

Why a schedule and not a script: a run is reproducible only if its inputs are data. A schedule
file (YAML, or CSV for spreadsheets) lists entries, each setting one or more channels at a
time::

    commands:
      - {time: 0, top_drive_speed: 3.0, hook_load: 950000}
      - {time: 20, top_drive_speed: 6.0, ramp: true}   # 3 -> 6 rad/s linearly over 0..20 s
      - {time: 40, top_drive_torque: 20000}            # the drive switches to torque mode

Channels (SI, except where the name says the unit):

* ``top_drive_speed`` [rad/s]: speed setpoint of the drive's speed loop (speed mode);
* ``top_drive_rpm`` [rev/min]: the same channel given in rev/min (converted to rad/s);
* ``top_drive_torque`` [N·m]: motor torque, applied directly (torque mode);
* ``hook_load`` [N]: hook-load setpoint (the simulator rate-limits the applied hook load);
* ``wob`` [N]: WOB set-point of the autodriller, which moves the hook load to hold it. The
  hoist follows one of ``hook_load`` and ``wob`` at a time, as the drive follows one of speed
  and torque: each entry of one switches from the other.

Semantics: an entry sets the channel's target at its time, held until the channel's next
entry; if that next entry has ``ramp: true`` the value instead moves linearly between the two.
Speed and torque are the two modes of one drive, so they form one sequence: the latest of
them decides the mode, and a ramp must start from an entry of the same mode. Before a
channel's first entry nothing is commanded and the config's initial commands hold. Times are
simulated seconds (the simulator's clock, starting at 0).

Every problem is a :class:`~drill_sim.errors.ScheduleError` with one line naming the file, the
entry index and the key.
"""

from __future__ import annotations

import bisect
import csv
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drill_sim.config import Config, read_yaml
from drill_sim.errors import ScheduleError
from drill_sim.units import rpm_to_rad_s

SPEED = "top_drive_speed"
RPM = "top_drive_rpm"
TORQUE = "top_drive_torque"
HOOK_LOAD = "hook_load"
WOB = "wob"  # the autodriller's WOB set-point; the hoist's alternative to a hook-load command

#: Channels an entry may set, with their unit (for messages and docs).
CHANNELS: dict[str, str] = {SPEED: "rad/s", RPM: "rev/min", TORQUE: "N·m", HOOK_LOAD: "N", WOB: "N"}
#: Channels that cannot be negative.
_NON_NEGATIVE = (SPEED, RPM, HOOK_LOAD, WOB)
#: The two tracks: the drive (speed or torque, its mode) and the hoist (hook load, or a WOB the autodriller holds).
DRIVE_CHANNELS = (SPEED, TORQUE)
HOIST_CHANNELS = (HOOK_LOAD, WOB)
_KEYS = ("time", "ramp", *CHANNELS)


@dataclass(frozen=True)
class Setpoint:
    """One channel's value at one entry (rpm already converted to ``top_drive_speed``)."""

    index: int  # entry index in the file (for messages)
    time: float  # [s]
    channel: str  # SPEED, TORQUE, HOOK_LOAD or WOB
    value: float  # SI
    ramp: bool  # ramp to this value from the previous setpoint of the sequence


class _Track:
    """One sequence of setpoints (the drive, or the hoist) with O(log n) look-up."""

    def __init__(self, points: list[Setpoint]) -> None:
        self.points = points
        self.times = [p.time for p in points]

    def at(self, t: float) -> tuple[str, float] | None:
        k = bisect.bisect_right(self.times, t) - 1
        if k < 0:
            return None
        here = self.points[k]
        if k + 1 < len(self.points) and self.points[k + 1].ramp:
            nxt = self.points[k + 1]
            fraction = (t - here.time) / (nxt.time - here.time)
            return here.channel, here.value + (nxt.value - here.value) * fraction
        return here.channel, here.value

    def steady(self, start: float, end: float) -> bool:
        """True if the value in force at ``start`` holds through ``end`` (no entry, no ramp)."""
        k = bisect.bisect_right(self.times, start)
        return k >= len(self.points) or (self.times[k] > end and not self.points[k].ramp)


class Schedule:
    """Setpoints against time. ``Schedule()`` is the empty schedule: the config's commands hold."""

    def __init__(self, setpoints: Sequence[Setpoint] = (), source: str = "schedule") -> None:
        self.source = source
        self.setpoints: tuple[Setpoint, ...] = tuple(setpoints)
        drive = [p for p in self.setpoints if p.channel in DRIVE_CHANNELS]
        hook = [p for p in self.setpoints if p.channel in HOIST_CHANNELS]
        for track in (drive, hook):
            for previous, point in zip([None, *track[:-1]], track):
                if not point.ramp:
                    continue
                if previous is None:
                    raise ScheduleError(
                        f"{source}: commands[{point.index}].ramp: no earlier {point.channel} entry to ramp from"
                    )
                if previous.channel != point.channel:
                    raise ScheduleError(
                        f"{source}: commands[{point.index}].ramp: cannot ramp from {previous.channel} "
                        f"(commands[{previous.index}]) to {point.channel}"
                    )
        self._drive = _Track(drive)
        self._hook = _Track(hook)

    # ------------------------------------------------------------------ construction

    @classmethod
    def load(cls, path: str | Path) -> Schedule:
        """Read a ``.yaml``/``.yml`` or ``.csv`` schedule file."""
        path = Path(path)
        if not path.is_file():
            raise ScheduleError(f"{path}: schedule file not found")
        if path.suffix.lower() == ".csv":
            return cls.from_entries(_read_csv(path), str(path))
        data = read_yaml(path, ScheduleError)
        if not isinstance(data, dict) or set(data) != {"commands"}:
            raise ScheduleError(f"{path}: expected a mapping with the single key 'commands' (a list of entries)")
        return cls.from_entries(data["commands"], str(path))

    @classmethod
    def from_entries(cls, entries: Any, source: str = "schedule") -> Schedule:
        """Validate plain entries (dicts as in the YAML file) and build the schedule."""
        if entries is None:
            entries = []
        if not isinstance(entries, list):
            raise ScheduleError(f"{source}: commands must be a list of entries, got {type(entries).__name__}")
        setpoints: list[Setpoint] = []
        last_time = -math.inf
        for i, entry in enumerate(entries):
            where = f"{source}: commands[{i}]"
            if not isinstance(entry, Mapping):
                raise ScheduleError(f"{where}: an entry must be a mapping like {{time: 0, top_drive_speed: 3}}")
            for key in entry:
                if key not in _KEYS:
                    raise ScheduleError(f"{where}.{key}: unknown key (known: {', '.join(_KEYS)})")
            if "time" not in entry:
                raise ScheduleError(f"{where}.time: missing")
            time = _number(entry["time"], f"{where}.time")
            if time < 0:
                raise ScheduleError(f"{where}.time: {time:g} s is negative")
            if time <= last_time:
                raise ScheduleError(f"{where}.time: {time:g} s is not after the previous entry's {last_time:g} s")
            last_time = time
            ramp = entry.get("ramp", False)
            if not isinstance(ramp, bool):
                raise ScheduleError(f"{where}.ramp: {ramp!r} is not true or false")
            channels = [key for key in CHANNELS if key in entry]
            if not channels:
                raise ScheduleError(f"{where}: sets no channel (give one of {', '.join(CHANNELS)})")
            for group in ((SPEED, RPM, TORQUE), HOIST_CHANNELS):
                same = [key for key in channels if key in group]
                if len(same) > 1:
                    raise ScheduleError(f"{where}.{same[1]}: conflicts with {same[0]} in the same entry")
            for key in channels:
                value = _number(entry[key], f"{where}.{key}")
                if key in _NON_NEGATIVE and value < 0:
                    raise ScheduleError(f"{where}.{key}: {value:g} {CHANNELS[key]} is negative")
                channel = SPEED if key == RPM else key
                si = rpm_to_rad_s(value) if key == RPM else value
                setpoints.append(Setpoint(i, time, channel, si, ramp))
        return cls(setpoints, source)

    # ------------------------------------------------------------------ use

    def __bool__(self) -> bool:
        return bool(self.setpoints)

    @property
    def end_time(self) -> float:
        """Time of the last entry [s] (0 for the empty schedule)."""
        return max((p.time for p in self.setpoints), default=0.0)

    def steady(self, start: float, end: float) -> bool:
        """True if no command changes in (start, end]: a run may step through it in one go."""
        return self._drive.steady(start, end) and self._hook.steady(start, end)

    def commands_at(self, t: float) -> dict[str, float]:
        """The setpoints in force at simulated time ``t``: channel -> SI value.

        Holds at most one of ``top_drive_speed``/``top_drive_torque`` (the drive's mode at
        ``t``) and one of ``hook_load``/``wob`` (what the hoist follows at ``t``); a channel
        before its first entry is absent.
        """
        result: dict[str, float] = {}
        for track in (self._drive, self._hook):
            found = track.at(t)
            if found is not None:
                result[found[0]] = found[1]
        return result

    def check_against(self, config: Config, hook_load_limit: Callable[..., float] | None = None) -> None:
        """Refuse setpoints the simulator would refuse mid-run (beyond the drive's and hook's limits).

        Done before the run so that a typo fails at once with the entry's index, not after
        minutes of simulation with a :class:`~drill_sim.errors.CommandError`.
        ``hook_load_limit`` is a simulator's :meth:`HookLoadLimits.check
        <drill_sim.stepping.limits.HookLoadLimits.check>` (the string-weight limit needs the model);
        without it the rig capacity ``top_drive.max_hook_load`` is checked.
        """
        td = config.top_drive
        for p in self.setpoints:
            key = p.channel
            if p.channel == HOOK_LOAD:
                where = f"{self.source}: commands[{p.index}].{key}"
                if hook_load_limit is not None:
                    hook_load_limit(p.value, where, ScheduleError)
                elif p.value > td.max_hook_load:
                    raise ScheduleError(f"{where}: {p.value:g} N exceeds top_drive.max_hook_load {td.max_hook_load:g} N")
            if p.channel == SPEED and p.value > td.max_speed:
                raise ScheduleError(
                    f"{self.source}: commands[{p.index}].{key}: {p.value:g} rad/s exceeds "
                    f"top_drive.max_speed {td.max_speed:g} rad/s"
                )
            if p.channel == TORQUE and abs(p.value) > td.max_torque:
                raise ScheduleError(
                    f"{self.source}: commands[{p.index}].{key}: {p.value:g} N·m exceeds "
                    f"top_drive.max_torque {td.max_torque:g} N·m"
                )


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ScheduleError(f"{where}: {value!r} is not a number")
    number = float(value)
    if not math.isfinite(number):
        raise ScheduleError(f"{where}: {number} is not finite")
    return number


_TRUE = {"true", "yes", "1"}
_FALSE = {"false", "no", "0", ""}


def _read_csv(path: Path) -> list[dict[str, Any]]:
    """CSV rows -> entries: a header row of keys, empty cells leave a channel unset."""
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as err:
        raise ScheduleError(f"{path}: cannot read ({err})") from None
    rows = [r for r in rows if any(c.strip() for c in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        return []
    header = [h.strip() for h in rows[0]]
    entries: list[dict[str, Any]] = []
    for i, row in enumerate(rows[1:]):
        if len(row) > len(header):
            raise ScheduleError(f"{path}: commands[{i}]: {len(row)} cells but {len(header)} columns")
        entry: dict[str, Any] = {}
        for key, cell in zip(header, row):
            cell = cell.strip()
            if key == "ramp":
                if cell.lower() not in _TRUE | _FALSE:
                    raise ScheduleError(f"{path}: commands[{i}].ramp: {cell!r} is not true or false")
                entry["ramp"] = cell.lower() in _TRUE
            elif cell:
                try:
                    entry[key] = float(cell)
                except ValueError:
                    entry[key] = cell  # from_entries names the key and refuses it
            elif key not in _KEYS:
                entry[key] = None  # an unknown column is refused even when empty
        entries.append(entry)
    return entries
