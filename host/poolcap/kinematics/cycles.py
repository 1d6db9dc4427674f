"""Cycles from the periodic motion, non-dimensional time, and resampling per cycle.

Swimming: the arm turns once per stroke cycle (front crawl, butterfly), so its angle to the
horizontal, unwrapped, falls by 360° a cycle. A cycle starts each time the arm points straight
ahead (canonical angle 0° + k·360°, i.e. reached forward at the end of the entry), found with
sub-frame precision by linear interpolation between frames. Running: a stride starts at each foot
strike of the reference foot (:mod:`poolcap.kinematics.running`).

Non-dimensional time τ in [0, 1] runs from one cycle start to the next. Each cycle is resampled
to N points: 101 (0..100 %, both ends included, the biomechanics convention) or 24 (τ = k/24,
k = 0..23, the thesis's 24 frames per cycle).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..errors import UserError


def level_crossings(t: np.ndarray, y: np.ndarray, level: float, *, falling: bool = True) -> np.ndarray:
    """Times where ``y`` crosses ``level`` (falling or rising), linearly interpolated."""
    y = np.asarray(y, float) - level
    a, b = y[:-1], y[1:]
    idx = np.flatnonzero((a > 0) & (b <= 0)) if falling else np.flatnonzero((a < 0) & (b >= 0))
    frac = a[idx] / (a[idx] - b[idx])
    return t[idx] + frac * (t[idx + 1] - t[idx])


# Human limits that separate a measurement glitch from motion: an arm turns at most about
# 1500°/s (front-crawl recovery peaks near 800°/s), and no stroke cycle is shorter than 0.5 s.
MAX_ARM_RATE_DEG_S = 1500.0
MIN_CYCLE_S = 0.5
# the share of a trial whose measured frames alone give its stroke frequency (see rotation_period)
MIN_MEASURED = 0.10


def rotation_cycles(t: np.ndarray, angle_deg: np.ndarray, *, start_deg: float = 0.0) -> np.ndarray:
    """Cycle start times of a segment that turns round once a cycle (either way).

    ``angle_deg`` is the canonical angle to the horizontal; the start is each passage through
    ``start_deg`` (mod 360) in the segment's direction of turning.
    """
    t = np.asarray(t, float)
    theta = np.asarray(angle_deg, float)
    ok = np.isfinite(theta)
    t, theta = t[ok], theta[ok]
    if len(t) < 2:
        raise UserError("the arm was not measured in any frame: check the registration")
    # Unwrap by the turning rate, not by the nearest multiple of 360°: a measurement glitch (a limb
    # flipped for a frame or two) would otherwise add or remove whole turns. A step faster than a
    # human arm can turn is taken as a glitch and contributes no turning.
    step = (np.diff(theta) + 180.0) % 360.0 - 180.0
    step = np.where(np.abs(step) <= MAX_ARM_RATE_DEG_S * np.diff(t), step, 0.0)
    a = theta[0] + np.concatenate([[0.0], np.cumsum(step)])
    turn = a[-1] - a[0]
    if abs(turn) < 360:
        raise UserError(f"the arm turns {abs(turn):.0f}° over the recording, less than one full cycle; "
                        "record at least one complete stroke cycle (two or more for metrics)")
    falling = turn < 0
    # smooth out frame-to-frame jitter of the measurement before looking for crossings
    k = np.arange(np.floor(min(a.min(), a.max()) / 360) - 1, np.ceil(max(a.min(), a.max()) / 360) + 2)
    times = []
    for level in start_deg + 360 * k:
        c = level_crossings(t, a, level, falling=falling)
        if len(c):
            times.append(c[0])  # first passage only: a wobble back over the level is not a new cycle
    times = np.sort(np.asarray(times))
    # no stroke is shorter than MIN_CYCLE_S: a crossing that soon after the last is a wobble
    kept: list[float] = []
    for x in times:
        if not kept or x - kept[-1] >= MIN_CYCLE_S:
            kept.append(float(x))
    return np.asarray(kept)


def rotation_period(t: np.ndarray, arms_deg: list[np.ndarray], *, measured: list[np.ndarray] | None = None,
                    min_s: float = MIN_CYCLE_S, max_s: float = 4.0, step_hz: float = 0.001) -> float | None:
    """The period of the arms' turning (s): the frequency at which they turn, over the whole trial.

    An arm's direction on the unit circle, ``exp(i theta)``, turns once per cycle: its spectrum
    peaks at the stroke frequency (either sign: the way it turns). A stretch where the
    registration lost an arm, even in the same phase of every cycle, adds power only at
    multiples of that frequency, never below it, so the peak is the stroke itself and not half of
    it (an autocorrelation has a peak at every multiple of the period, and an arm lost for a
    stretch of every cycle can make the second the highest). With two arms (front crawl) the
    signal is the sum of their angles, which turns twice per cycle whatever their phase lag and
    is the same when the registration has swapped them. Each arm alone is no use: it jumps half a
    turn at every swap, and a far arm seen only in one phase of each cycle peaks at twice the
    stroke frequency (the demo's recording: the far arm alone reads 71 cycles/min, the sum 36).

    ``measured`` (one bool array per arm) leaves out the frames where an arm was not measured
    (gap-filled): a spline through a gap of a second does not turn like an arm, and on the demo's
    recording the far arm is filled in more than half of the frames. The spectrum is taken over
    the frames where every arm was measured when they are at least ``MIN_MEASURED`` of the trial,
    over all frames otherwise. Whole turns miscounted do not matter. ``None`` when nothing turns
    between ``min_s`` and ``max_s``.
    """
    t = np.asarray(t, float)
    arms = [np.asarray(a, float) for a in arms_deg]
    if len(t) < 4 or not arms or not t[-1] - t[0] >= min_s:
        return None
    a, turns = (arms[0] + arms[1], 2.0) if len(arms) == 2 else (arms[0], 1.0)
    ok = np.isfinite(a)
    if measured is not None:
        both = ok & np.logical_and.reduce([np.asarray(m, bool) for m in measured])
        if both.mean() >= MIN_MEASURED:
            ok = both
    if ok.mean() < MIN_MEASURED:
        return None
    tt = t[ok] - t[0]
    z = np.exp(1j * np.deg2rad(a[ok]))
    z = z - z.mean()  # what turns, not where it rests
    freqs = np.arange(1.0 / max_s, 1.0 / min_s + step_hz, step_hz)
    # the demodulated mean, frequency by frequency, either way of turning (a DTFT on a fine grid)
    power = np.stack([np.abs(np.exp(-1j * 2.0 * np.pi * sign * turns * np.outer(freqs, tt)) @ z / len(z)) ** 2
                      for sign in (1.0, -1.0)])
    k, j = np.unravel_index(int(np.argmax(power)), power.shape)
    if power[k, j] < 0.05:  # nothing turns: a unit vector turning steadily has power 1
        return None
    return float(1.0 / freqs[j])


def phase_locked_starts(t: np.ndarray, angle_deg: np.ndarray, period_s: float, *, start_deg: float = 0.0) -> np.ndarray:
    """Cycle starts of an arm turning once every ``period_s``, from its phase over the whole trial.

    The arm's angle is demodulated at the stroke frequency (the mean of its direction turned back
    by the expected rotation), which gives one phase for the trial; a start is each time that
    phase puts the arm at ``start_deg``. Every cycle is then exactly one period long: the cycle-
    to-cycle variation is lost, but no cycle is missed or split where the arm was not measured.
    """
    t = np.asarray(t, float)
    a = np.asarray(angle_deg, float)
    ok = np.isfinite(a)
    t, a = t[ok], a[ok]
    w = 2.0 * np.pi / float(period_s)
    z = np.exp(1j * np.deg2rad(a - start_deg))
    # which way the arm turns: the better of the two demodulations
    c_fall = np.mean(z * np.exp(1j * w * t))
    c_rise = np.mean(z * np.exp(-1j * w * t))
    falling = abs(c_fall) >= abs(c_rise)
    phi = float(np.angle(c_fall if falling else c_rise))
    # falling: angle = phi - w t, at start_deg when t = (phi + 2 pi m) / w; rising: t = (2 pi m - phi) / w
    t0 = (phi if falling else -phi) / w
    m = np.arange(np.floor((t[0] - t0) / period_s), np.ceil((t[-1] - t0) / period_s) + 1)
    starts = t0 + m * period_s
    return starts[(starts >= t[0]) & (starts <= t[-1])]


def consistent(starts: np.ndarray, period_s: float | None, *, span_s: float | None = None,
               tolerance: float = 0.25, mean_tolerance: float = 0.08) -> bool:
    """Every cycle between the starts lasts the period within ``tolerance`` (a share of it), and
    on average within ``mean_tolerance``: a swimmer's strokes vary a few per cent in a trial, so
    passages that average 15 % longer than the whole trial's period have misplaced one (the demo:
    2 cycles of 2.0 s where the period is 1.72 s, a stroke rate of 30 instead of 35 cycles/min).
    With the trial's duration ``span_s``, the starts must also cover it: at most one whole cycle
    fewer than fit in it (the demo: 1 cycle found by its passages in a trial of 4.2 periods)."""
    if period_s is None:
        return True
    d = np.diff(np.asarray(starts, float))
    covered = span_s is None or len(d) >= np.floor(span_s / period_s) - 1
    if len(starts) < 2:
        # one passage (or none) is consistent with anything except a trial that holds more: on a
        # recording whose near arm was lost for half the trial (it turned 451° where the far arm
        # turned 1186°), one start in 3.3 periods ended the analysis ("fewer than two cycle
        # starts") where the phase over the trial gives all of them
        return bool(covered)
    return bool(covered and np.all(np.abs(d / period_s - 1.0) <= tolerance)
                and abs(float(np.mean(d)) / period_s - 1.0) <= mean_tolerance)


def fill_missed_cycles(starts: np.ndarray, period_s: float | None) -> np.ndarray:
    """Cycle starts with a missed passage put back: a gap of n periods (n >= 2) between two
    starts is split into n equal cycles. Where the arm was lost or swapped for a while its passage
    was not seen; two strokes counted as one would halve the stroke rate and double the stroke
    length of that cycle."""
    starts = np.asarray(starts, float)
    if period_s is None or len(starts) < 2:
        return starts
    out = [starts[0]]
    for a, b in zip(starts[:-1], starts[1:]):
        r = (b - a) / period_s
        n = int(round(r))
        if abs(r - n) > 0.25:
            n = 1  # not clearly n whole cycles: left for the caller's consistency check
        for j in range(1, n):
            out.append(a + j * (b - a) / n)
        out.append(b)
    return np.asarray(out)


def resample(t: np.ndarray, y: np.ndarray, starts: np.ndarray, n: int, *, endpoint: bool | None = None) -> np.ndarray:
    """(C, n, ...) samples of ``y`` (F, ...) at non-dimensional times of each full cycle.

    ``endpoint`` defaults to True for n = 101-style grids and False for 24 (thesis) — i.e. True
    unless n is 24.
    """
    if endpoint is None:
        endpoint = n != 24
    starts = np.asarray(starts, float)
    if len(starts) < 2:
        raise UserError("fewer than 2 cycle starts: no complete cycle to resample")
    y = np.asarray(y, float)
    f = PchipInterpolator(t, y, axis=0, extrapolate=False)
    tau = np.linspace(0, 1, n, endpoint=endpoint)
    out = [f(s0 + tau * (s1 - s0)) for s0, s1 in zip(starts[:-1], starts[1:])]
    return np.stack(out)


def tau(t: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Non-dimensional time of every frame (NaN outside complete cycles): cycle index + fraction."""
    t = np.asarray(t, float)
    out = np.full(len(t), np.nan)
    for k, (s0, s1) in enumerate(zip(starts[:-1], starts[1:])):
        m = (t >= s0) & (t < s1)
        out[m] = k + (t[m] - s0) / (s1 - s0)
    return out
