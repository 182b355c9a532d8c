"""The paper's numbers and statements that ``drill-sim study paper`` checks: one table, by figure.

The paper is "Dynamic Model and Quantitative Analysis of Stick-Slip Vibration in Horizontal
Well" (numerical study in §3, laboratory rig in §4). Everything the study takes from it is
written here once: the sweeps it ran (:data:`SWEEPS`, its inputs) and what it reports about
them (:data:`CHECKS`, its numbers and statements, each with the figure and the passage). The
tolerances and the quantitative reading of a statement ("fades", "does not change
significantly") are ours, from issue 9; :attr:`Check.target` marks the issue's targets, the
other checks are the paper's further statements, scored the same way.

What the paper does not give, and the study assumes (also in the report):

* the field rig's string, well, friction, rock, mud and drive (``config/default.yaml``, a
  plausible rig with the paper's 127/76 mm steel pipe) and the WOB of the drive-speed sweep
  (the config's static WOB);
* the lab rig (``config/lab_scale.yaml``, the paper's apparatus and its similarity ratios)
  and the drive speed of the lab load sweep (100 rpm lab, the similar speed of the field load
  sweep's 35.7 rpm, Table 3);
* the record over which Fig 15's stick durations are summed (:data:`LAB_RECORD_LENGTH`);
* that a "load" of Figs 8 and 14-15 is the static weight on bit at t = 0 (the sweep's ``wob``
  axis): the paper adds "an initial equivalent axial force" (§3.2) and measures the lab's on
  the bit's plate (§4.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from drill_sim.units import RPM_PER_RAD_S

KGF = 9.80665  # N per kilogram-force
#: [s] The record over which the study sums the lab stick durations of Fig 15. The paper does
#: not say how long its record was; we take the scored half of the issue's 60 s runs, and a
#: study of another ``--duration`` compares its stick fraction times this length.
LAB_RECORD_LENGTH = 30.0

Rig = Literal["field", "lab"]
#: How a check scores its sweep's points:
#: ``match``: each point within ``tolerance`` (relative) of the paper's value;
#: ``falling`` / ``rising``: the values strictly monotone over the sweep (one row);
#: ``flat``: each point within ``tolerance`` (relative) of the mean over the sweep;
#: ``at_least``: each selected point's value >= ``tolerance`` (an absolute bound);
#: ``fading``: the selected point's value below ``tolerance`` and below the first point's.
Kind = Literal["match", "falling", "rising", "flat", "at_least", "fading"]


@dataclass(frozen=True)
class SweepDef:
    """One of the paper's sweeps: a rig, one varied input, the others fixed."""

    key: str
    figures: str
    rig: Rig
    title: str
    axis: Literal["drive_rpm", "wob"]  # the sweep axis (rev/min; N of static WOB)
    paper_values: tuple[float, ...]  # the inputs as the paper writes them
    paper_unit: Literal["rpm", "kN", "kgf"]
    drive_rpm: float | None = None  # [rev/min] the fixed drive speed of a load sweep
    source: str = ""

    @property
    def values(self) -> tuple[float, ...]:
        """The axis values in the sweep's units (rev/min, or N)."""
        scale = {"rpm": 1.0, "kN": 1e3, "kgf": KGF}[self.paper_unit]
        return tuple(v * scale for v in self.paper_values)

    @property
    def axis_word(self) -> str:
        return "drive speed" if self.axis == "drive_rpm" else "load"

    def label(self, i: int) -> str:
        return f"{self.paper_values[i]:g} {self.paper_unit}"


SWEEPS: tuple[SweepDef, ...] = (
    SweepDef("field_speed", "Figs 6-7", "field", "field rig, drive speed", "drive_rpm",
             (17.9, 35.7, 53.6, 74.4, 89.3, 107.1), "rpm", source="§3.1, Fig 6 caption"),
    SweepDef("field_load", "Fig 8", "field", "field rig, axial load at 35.7 rpm", "wob",
             (44.5, 98.0, 133.5, 178.0, 222.5, 267.0), "kN", drive_rpm=35.7,
             source="§3.2, Fig 8 caption; 35.7 rpm, the field speed of the lab's 100 rpm (Table 3)"),
    SweepDef("lab_speed", "Figs 12-13", "lab", "lab rig, drive speed", "drive_rpm",
             (100.0, 200.0, 300.0), "rpm", source="§4.2, Table 3, Fig 12 caption"),
    SweepDef("lab_load", "Figs 14-15", "lab", "lab rig, axial load at 100 rpm", "wob",
             (0.5, 1.5, 2.5), "kgf", drive_rpm=100.0, source="§4.3, Table 4, Fig 14 caption"),
)
BY_SWEEP = {s.key: s for s in SWEEPS}

#: What a check measures on each case: label, display unit, scale SI -> display.
QUANTITIES: dict[str, tuple[str, str, float]] = {
    "peak_ratio": ("peak bit speed / mean drive speed", "-", 1.0),
    "bit_speed_max": ("peak bit speed", "rpm", RPM_PER_RAD_S),
    "stick_time": ("total stick duration", "s", 1.0),
    "stick_time_record": (f"total stick duration per {LAB_RECORD_LENGTH:g} s record", "s", 1.0),
    "stick_phase_median": ("median stick phase", "s", 1.0),
    "severity": ("stick-slip severity (max-min)/(2 mean)", "-", 1.0),
    "period_spectral": ("stick-slip period (spectral peak)", "s", 1.0),
}


@dataclass(frozen=True)
class Check:
    key: str
    figure: str
    sweep: str  # a SweepDef key
    quantity: str  # a QUANTITIES key
    kind: Kind
    statement: str  # the paper's words (or its numbers)
    source: str  # where in the paper
    paper: tuple[float, ...] = ()  # per point, for kind "match" (display units)
    tolerance: float | None = None  # see Kind
    points: tuple[int, ...] | None = None  # the sweep points scored (default all)
    target: bool = False  # one of issue 9's targets


CHECKS: tuple[Check, ...] = (
    Check("fig7_peak_ratio", "Fig 7", "field_speed", "peak_ratio", "match",
          "the proportion between the maximum angular velocity and the driving velocity is decreasing, "
          "whose ratios are 4.8, 4.0, 3.7, 2.6, 2.43, and 2.4",
          "§3.1, text on Fig 7", paper=(4.8, 4.0, 3.7, 2.6, 2.43, 2.4), tolerance=0.15, target=True),
    Check("fig7_ratio_falls", "Fig 7", "field_speed", "peak_ratio", "falling",
          "the ratio of the maximum stick-slip angular velocity to the driving angular velocity decreases",
          "§3.1 and Conclusion (1)", target=True),
    Check("fig7_peak_rises", "Fig 7", "field_speed", "bit_speed_max", "rising",
          "With the drive speed increases, the maximum amplitude of the angular velocity also increases",
          "§3.1, text on Fig 7"),
    Check("fig8_peak_flat", "Fig 8", "field_load", "bit_speed_max", "flat",
          "the fluctuation of the maximum angular velocity of the stick-slip vibration does not change "
          "significantly with the increase of the axial load", "§3.2", tolerance=0.20, target=True),
    Check("fig8_stick_rises", "Fig 8", "field_load", "stick_time", "rising",
          "the stick state caused by the bigger axial load lasts longer than the smaller load",
          "§3.2", target=True),
    Check("fig8_frequency_rises", "Fig 8", "field_load", "period_spectral", "falling",
          "the frequency of stick-slip vibration caused by smaller axial load is lower than that of "
          "higher axial load (the period falls with load)", "§3.2"),
    Check("fig12_real_sticks", "Fig 12", "lab_speed", "stick_phase_median", "at_least",
          "when the driving velocity is at the low-speed range, the angular velocity of the bit "
          "fluctuates violently (real stick phases, >= 0.2 s each, at 100 rpm)", "§4.2, Fig 12(a)",
          tolerance=0.2, points=(0,), target=True),
    Check("fig12_fades", "Fig 12", "lab_speed", "severity", "fading",
          "When the driving speed is 300 r/min, the test speed rises and fluctuates regularly "
          "(stick-slip fades: severity below 1, i.e. no full stick-slip, and below that at 100 rpm)",
          "§4.2, Fig 12(c)", tolerance=1.0, points=(2,), target=True),
    Check("fig13_ratio_falls", "Fig 13", "lab_speed", "peak_ratio", "falling",
          "with the driving velocity increases, the maximum angular velocity ... will also increase ... "
          "However, the ratio between them is decreasing", "§4.2, text on Fig 13"),
    Check("fig13_peak_rises", "Fig 13", "lab_speed", "bit_speed_max", "rising",
          "with the driving velocity increases, the maximum angular velocity in experiment and simulation "
          "will also increase", "§4.2, text on Fig 13"),
    Check("fig14_peak_flat", "Fig 14", "lab_load", "bit_speed_max", "flat",
          "there are no significant changes on the maximum of the angular velocity", "§4.3, text on Fig 14",
          tolerance=0.20),
    Check("fig15_stick_time", "Fig 15", "lab_load", "stick_time_record", "match",
          "the total stick durations of the bit are 11.5 s, 13.6 s, and 14.3 s under different axial load",
          "§4.3, text on Fig 15", paper=(11.5, 13.6, 14.3), tolerance=0.20, target=True),
    Check("fig15_stick_rises", "Fig 15", "lab_load", "stick_time_record", "rising",
          "with the initial axial load increase, the total stick duration shows an upward trend",
          "§4.3, text on Fig 15", target=True),
)
