"""Stick-slip metrics: pure functions of sampled arrays (no simulator, no files).

Conventions shared by every function here:

* ``time`` [s] is increasing; ``bit_speed``/``drive_speed`` [rad/s] are sampled at ``time``.
* The signal between two samples is the straight line joining them. Stick intervals and stick
  time are therefore exact for piecewise-linear signals and do not depend on where the samples
  fall, and a threshold crossing is located by linear interpolation, not rounded to a sample.
* The bit is stuck where ``|bit_speed| < threshold`` (as :attr:`Outputs.stuck`): a bit that
  spins backwards fast is not stuck.
* Undefined results (no slip, a zero mean speed, fewer than two stick onsets) are ``nan``, not
  an exception, so a sweep over many runs can tabulate them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_THRESHOLD = 0.1  # rad/s, the config's output.stick_speed default


def _arrays(time: np.ndarray, signal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(time, dtype=np.float64)
    x = np.asarray(signal, dtype=np.float64)
    if t.ndim != 1 or t.shape != x.shape:
        raise ValueError(f"time and signal must be 1-D arrays of one length, got {t.shape} and {x.shape}")
    if t.size > 1 and np.any(np.diff(t) <= 0):
        raise ValueError("time must be strictly increasing")
    return t, x


def _segment_stuck(t: np.ndarray, x: np.ndarray, threshold: float) -> tuple[np.ndarray, np.ndarray]:
    """Per segment [t_i, t_i+1], the fractions (lo, hi) of it where |linear interpolant| < thr.

    The segment is empty where hi <= lo. On a segment x(s) = a + (b - a)s, s in [0, 1], the
    set |x| < thr is one interval in s (a line crosses a band at most once each way).
    """
    a, b = x[:-1], x[1:]
    slope = b - a
    flat_inside = np.abs(a) < threshold
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = (-threshold - a) / slope
        s2 = (threshold - a) / slope
    moving = slope != 0
    lo = np.where(moving, np.minimum(s1, s2), np.where(flat_inside, 0.0, 1.0))
    hi = np.where(moving, np.maximum(s1, s2), np.where(flat_inside, 1.0, 0.0))
    return np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)


def _at(t: np.ndarray, i: int, fraction: float) -> float:
    """Time at ``fraction`` of segment i, exact at the segment's ends."""
    if fraction <= 0.0:
        return float(t[i])
    if fraction >= 1.0:
        return float(t[i + 1])
    return float(t[i] + fraction * (t[i + 1] - t[i]))


def stick_intervals(
    time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD, min_duration: float = 0.0
) -> np.ndarray:
    """The stick phases as an ``(n, 2)`` array of (start, end) times [s].

    A phase already under way at ``time[0]`` starts at ``time[0]``, one still going at
    ``time[-1]`` ends there (both are cut by the record; :func:`stick_onsets` leaves the first
    out). Phases shorter than ``min_duration`` are dropped (e.g. a slip phase that merely
    grazes the threshold).
    """
    t, x = _arrays(time, bit_speed)
    if t.size < 2:
        return np.zeros((0, 2))
    lo, hi = _segment_stuck(t, x, threshold)
    intervals: list[list[float]] = []
    open_to_next = False  # the last interval reaches the end of the previous segment
    for i in map(int, np.flatnonzero(hi > lo)):
        start, end = _at(t, i, lo[i]), _at(t, i, hi[i])
        if open_to_next and lo[i] == 0.0 and intervals and intervals[-1][1] == t[i]:
            intervals[-1][1] = end
        else:
            intervals.append([start, end])
        open_to_next = hi[i] == 1.0
    result = np.asarray(intervals, dtype=np.float64).reshape(-1, 2)
    if min_duration > 0:
        result = result[result[:, 1] - result[:, 0] >= min_duration]
    return result


def stick_time(time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD) -> float:
    """Total time [s] the bit is stuck (``|bit_speed| < threshold``), linear interpolation between samples."""
    t, x = _arrays(time, bit_speed)
    if t.size < 2:
        return 0.0
    lo, hi = _segment_stuck(t, x, threshold)
    return float(np.sum(np.maximum(hi - lo, 0.0) * np.diff(t)))


def stick_fraction(time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD) -> float:
    """Stick time divided by the record length ``time[-1] - time[0]`` (``nan`` for < 2 samples)."""
    t, _ = _arrays(time, bit_speed)
    if t.size < 2:
        return math.nan
    return stick_time(time, bit_speed, threshold) / float(t[-1] - t[0])


def stick_onsets(
    time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD, min_duration: float = 0.0
) -> np.ndarray:
    """Times [s] at which the bit sticks: starts of stick phases, except one under way at ``time[0]``."""
    t, _ = _arrays(time, bit_speed)
    intervals = stick_intervals(time, bit_speed, threshold, min_duration)
    if t.size == 0:
        return np.zeros(0)
    return intervals[intervals[:, 0] > t[0], 0]


def severity(bit_speed: np.ndarray) -> float:
    """Stick-slip severity (Ω_max - Ω_min) / (2 Ω_mean) of the bit speed.

    This is the common definition: 0 for a steadily turning bit, 1 for a bit speed that swings
    symmetrically from 0 to twice its mean (the onset of full stick-slip), above 1 for severe
    stick-slip with long stick phases. The mean is the plain sample mean, so the samples
    should be uniform in time (as recorded). ``nan`` if the mean speed is zero.
    """
    x = np.asarray(bit_speed, dtype=np.float64)
    if x.size == 0:
        return math.nan
    mean = float(np.mean(x))
    if mean == 0.0:
        return math.nan
    return (float(np.max(x)) - float(np.min(x))) / (2.0 * mean)


def peak_ratio(bit_speed: np.ndarray, drive_speed: np.ndarray) -> float:
    """Peak bit speed over mean top-drive speed, max(Ω_b) / mean(Ω_td).

    The slip phase of stick-slip overshoots the drive speed (about 2x in developed stick-slip);
    the ratio is 1 for steady drilling. ``nan`` if the mean drive speed is zero.
    """
    x = np.asarray(bit_speed, dtype=np.float64)
    d = np.asarray(drive_speed, dtype=np.float64)
    if x.size == 0 or d.size == 0:
        return math.nan
    mean = float(np.mean(d))
    if mean == 0.0:
        return math.nan
    return float(np.max(x)) / mean


@dataclass(frozen=True)
class StickSlipPeriod:
    """Two estimates of the stick-slip period [s]; they agree for regular stick-slip."""

    spectral: float  # 1 / frequency of the dominant spectral peak of the detrended bit speed
    onsets: float  # mean time between successive stick onsets (nan with fewer than two)
    onset_count: int


def spectral_period(time: np.ndarray, signal: np.ndarray, oversample: int = 8) -> float:
    """1 / the frequency of the largest spectral peak of the linearly detrended signal [s].

    Non-uniform samples are first interpolated onto a uniform grid of the median spacing. A
    Hann window limits leakage, zero padding (``oversample``) and a parabolic fit of the
    log-magnitude around the peak bin locate the peak between bins, so a record of a few
    periods already gives the period to a fraction of a percent. The zero-frequency bin is
    excluded; ``nan`` for a record that is constant after detrending.
    """
    t, x = _arrays(time, signal)
    if t.size < 4:
        return math.nan
    dt = float(np.median(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=0.0):
        grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt)) + 1)
        x = np.interp(grid, t, x)
    s = np.arange(x.size, dtype=np.float64)
    y = x - np.polyval(np.polyfit(s, x, 1), s)  # linear detrend (scipy.signal costs 1.4 s to import)
    if not np.any(np.abs(y) > 1e-12 * max(1.0, float(np.max(np.abs(x))))):
        return math.nan
    y = y * np.hanning(y.size)
    n_fft = 1 << int(math.ceil(math.log2(y.size * max(1, oversample))))
    spectrum = np.abs(np.fft.rfft(y, n_fft))
    k = 1 + int(np.argmax(spectrum[1:]))
    offset = 0.0
    if 1 < k < spectrum.size - 1 and np.all(spectrum[k - 1 : k + 2] > 0):
        lm, l0, lp = np.log(spectrum[k - 1 : k + 2])
        denominator = lm - 2.0 * l0 + lp
        if denominator < 0:
            offset = 0.5 * (lm - lp) / denominator
    frequency = (k + offset) / (n_fft * dt)
    return float(1.0 / frequency) if frequency > 0 else math.nan


def stick_slip_period(
    time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD, min_duration: float = 0.0
) -> StickSlipPeriod:
    """The stick-slip period from the spectrum and, separately, from the stick onsets.

    Both are reported because each fails differently: the spectral peak needs a few periods of
    record and can lock on a harmonic of a very spiky signal; the onset mean needs at least
    two stick phases and is blind to slip-only oscillations.
    """
    onsets = stick_onsets(time, bit_speed, threshold, min_duration)
    onset_period = float(np.mean(np.diff(onsets))) if onsets.size >= 2 else math.nan
    return StickSlipPeriod(spectral_period(time, bit_speed), onset_period, int(onsets.size))


# -- cycles, drilling efficiency, lateral motion ------------------------------------------


def cycle_onsets(
    time: np.ndarray, bit_speed: np.ndarray, threshold: float = DEFAULT_THRESHOLD, release: float = 0.0,
    min_duration: float = 0.0,
) -> np.ndarray:
    """Starts [s] of stick-slip cycles: stick onsets that follow a real slip.

    A stuck bit held by the stick spring rattles across the threshold; each rattle is a stick
    onset (:func:`stick_onsets`) but not a new cycle. An onset starts a cycle only if, since
    the previous stick phase ended (or the record began), the bit speed reached ``release``
    [rad/s]; with ``release <= threshold`` every onset counts. A stick under way at
    ``time[0]`` is not an onset.
    """
    t, x = _arrays(time, bit_speed)
    intervals = stick_intervals(time, bit_speed, threshold, min_duration)
    if t.size == 0 or intervals.shape[0] == 0:
        return np.zeros(0)
    onsets = []
    previous_end = float(t[0])
    for start, end in intervals:
        if start > t[0]:
            lo = int(np.searchsorted(t, previous_end, "left"))
            hi = int(np.searchsorted(t, start, "right"))
            peak = float(np.max(x[lo:hi])) if hi > lo else -math.inf
            if release <= threshold or peak >= release:
                onsets.append(float(start))
        previous_end = float(end)
    return np.asarray(onsets, dtype=np.float64)


def mechanical_specific_energy(
    wob: np.ndarray, tob: np.ndarray, bit_speed: np.ndarray, rop: np.ndarray, bit_radius: float
) -> float:
    """Teale's mechanical specific energy [Pa = J/m³] over a record.

    MSE = mean(WOB)/A + mean(Ω_b·TOB) / (A·mean(ROP)), A = π a²: the work done on the rock per
    unit volume drilled (thrust term + rotary term), taken as a ratio of means so that stick
    phases (ROP = 0) do not make it infinite. ``nan`` if the radius is unknown or nothing was
    drilled (mean ROP <= 0).
    """
    w, q, om, v = (np.asarray(a, dtype=np.float64) for a in (wob, tob, bit_speed, rop))
    if not math.isfinite(bit_radius) or bit_radius <= 0 or w.size == 0:
        return math.nan
    mean_rop = float(np.mean(v))
    if not math.isfinite(mean_rop) or mean_rop <= 0:
        return math.nan
    area = math.pi * bit_radius**2
    return float(np.mean(w)) / area + float(np.mean(om * q)) / (area * mean_rop)


def contact_fraction(contact_force: np.ndarray) -> float:
    """Fraction of samples with a wall contact force > 0 (``nan`` with no samples)."""
    f = np.asarray(contact_force, dtype=np.float64)
    f = f[np.isfinite(f)]
    return float(np.mean(f > 0.0)) if f.size else math.nan


@dataclass(frozen=True)
class Whirl:
    """Whirl of one station's orbit (y, z) about its mean position."""

    direction: str  # "forward", "backward" or "undetermined"
    revolutions: float  # net orbit revolutions over the record (+: with the drilling rotation)
    ratio: float  # mean orbit angular speed / mean drive speed (nan without a drive speed)


def whirl(
    time: np.ndarray, y: np.ndarray, z: np.ndarray, drive_speed: float = math.nan,
    min_revolutions: float = 2.0, min_radius: float = 1e-5,
) -> Whirl:
    """Whirl direction from the orbit's net winding about its mean position.

    Convention: x runs down the string, y up, z across the hole (right-handed), and the
    drilling rotation is positive about +x, i.e. from +y towards +z; an orbit angle
    atan2(z, y) that grows is *forward* whirl (with the rotation), one that shrinks is
    *backward* whirl. It can be told only when the orbit winds at least ``min_revolutions``
    times around its centre at a mean radius >= ``min_radius`` [m]; otherwise (a pipe
    lying on the wall, noise, a pendulum-like swing) it is ``undetermined``.
    """
    t, yy, zz = (np.asarray(a, dtype=np.float64) for a in (time, y, z))
    ok = np.isfinite(yy) & np.isfinite(zz)
    t, yy, zz = t[ok], yy[ok], zz[ok]
    if t.size < 3 or t[-1] <= t[0]:
        return Whirl("undetermined", math.nan, math.nan)
    dy, dz = yy - np.mean(yy), zz - np.mean(zz)
    radius = np.hypot(dy, dz)
    phi = np.unwrap(np.arctan2(dz, dy))
    revolutions = float((phi[-1] - phi[0]) / (2.0 * math.pi))
    rate = (phi[-1] - phi[0]) / (t[-1] - t[0])
    ratio = float(rate / drive_speed) if math.isfinite(drive_speed) and drive_speed != 0 else math.nan
    if float(np.mean(radius)) < min_radius or abs(revolutions) < min_revolutions:
        return Whirl("undetermined", revolutions, ratio)
    return Whirl("forward" if revolutions > 0 else "backward", revolutions, ratio)
