"""String properties the impedance-matching controllers are tuned from.

* ζ = I_p sqrt(Gρ) [N·m·s/rad], the characteristic torsional impedance of the pipe at surface
  (the *top* section, the one the drive looks into): a torsional wave travelling up the pipe
  carries torque T = ζ·ω; a drive whose impedance equals ζ absorbs it instead of reflecting it.
  ``drill_sim.physics.sections.top_section(config).torsional_impedance``; for the default 5 in pipe
  (OD 127 mm, ID 76 mm) ζ ≈ 561 N·m·s/rad.
* J_td = ``top_drive.inertia``.
* f_s: the stick-slip frequency, taken as the string's first torsional natural frequency
  (``drill_sim.physics.modal.modal_analysis(config, count=1, kinds=("torsional",))``, the
  first line of ``drill-sim modes``); stick-slip runs at or a little below it.

To retune for another string, the config is all that is needed: :func:`string_parameters`
reads ζ, J_td and f_s from it (``drill-sim modes --config X`` prints f_s). Measured online,
f_s is the period of the band-passed pipe torque (:class:`FrequencyEstimator`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from drill_sim.config import Config
from drill_sim.physics.sections import top_section


@dataclass(frozen=True)
class StringParameters:
    zeta: float  # N·m·s/rad, torsional impedance of the top section
    drive_inertia: float  # kg·m², J_td
    stick_slip_frequency: float  # Hz, f_s
    max_torque: float  # N·m
    speed_kp: float  # the drive's own (stiff) gains, N·m·s/rad
    speed_ki: float  # N·m/rad


def string_parameters(config: Config, stick_slip_frequency: float | None = None) -> StringParameters:
    """ζ, J_td and f_s of ``config`` (f_s from the modal analysis unless given)."""
    f_s = stick_slip_frequency
    if f_s is None:
        from drill_sim.physics.modal import modal_analysis  # scipy and the kernels: only when needed

        f_s = modal_analysis(config, count=1, kinds=("torsional",))[0].frequency
    td = config.top_drive
    return StringParameters(top_section(config).torsional_impedance, td.inertia, float(f_s), td.max_torque,
                            td.speed_kp, td.speed_ki)


class FirstOrderLowPass:
    """y' = (x − y)·ω_c, discretised exactly for a piecewise-constant input."""

    def __init__(self, cutoff_hz: float) -> None:
        self.omega = 2.0 * math.pi * cutoff_hz
        self.y: float | None = None

    def reset(self) -> None:
        self.y = None

    def __call__(self, x: float, dt: float) -> float:
        if self.y is None:
            self.y = x
        else:
            self.y += (1.0 - math.exp(-self.omega * dt)) * (x - self.y)
        return self.y


class BandPass:
    """x minus its low-pass at ``low_hz`` (the mean removed), then low-passed at ``high_hz``.

    Passes f_s with little phase shift when low_hz << f_s << high_hz; starts at zero output
    for a constant input (the initial mean is taken as the first sample).
    """

    def __init__(self, low_hz: float, high_hz: float) -> None:
        if not 0 < low_hz < high_hz:
            raise ValueError(f"band-pass needs 0 < low < high (got {low_hz}, {high_hz})")
        self.mean = FirstOrderLowPass(low_hz)
        self.smooth = FirstOrderLowPass(high_hz)

    def reset(self) -> None:
        self.mean.reset()
        self.smooth.reset()

    def __call__(self, x: float, dt: float) -> float:
        return self.smooth(x - self.mean(x, dt), dt)


class FrequencyEstimator:
    """Frequency of an oscillating signal from the time between upward zero crossings.

    Each new period within ``[lo, hi]`` Hz updates the estimate (mean of the last ``keep``
    periods); until one is seen the initial guess holds.
    """

    def __init__(self, initial_hz: float, lo: float, hi: float, keep: int = 3, deadband: float = 0.0) -> None:
        self.initial, self.lo, self.hi, self.keep, self.deadband = initial_hz, lo, hi, keep, deadband
        self.reset()

    def reset(self) -> None:
        self.frequency = self.initial
        self._last: float | None = None
        self._armed = False
        self._periods: list[float] = []

    def __call__(self, t: float, x: float) -> float:
        if x < -self.deadband:
            self._armed = True
        elif x > self.deadband and self._armed:
            self._armed = False
            if self._last is not None:
                period = t - self._last
                if self.lo <= 1.0 / period <= self.hi:
                    self._periods = (self._periods + [period])[-self.keep:]
                    self.frequency = len(self._periods) / sum(self._periods)
            self._last = t
        return self.frequency
