"""Stroke metrics of swimming, from the CoM, the hands and the feet in the plane of motion.

Definitions (every time in s, distance in m; canonical frame: x forward, y up)
-------------------------------------------------------------------------------
* **Mean speed**: CoM displacement over the complete cycles / their duration.
* **Stroke rate**: cycles per minute, 60 / mean cycle duration; **stroke length**: mean CoM
  displacement per cycle (= speed / stroke frequency).
* **Intra-cycle velocity variation**: coefficient of variation of the CoM's forward velocity
  within each cycle, std / mean × 100 %, averaged over cycles.
* **Pull** (the propulsive phase, pull + push of Chollet et al. 2000): from the moment the hand
  starts to move backwards relative to the water (the pool frame) until it stops doing so, the
  longest such stretch while the hand is under water in each cycle. **Recovery**: the hand above
  the water — from the registration's above-water flags when known, otherwise the hand above its
  shoulder. **Entry & catch**: the rest of the cycle.
* **Index of coordination** (front crawl; Chollet, Chalies & Chatard 2000, Int J Sports Med
  21:54-59): the lag between the end of one arm's propulsion and the start of the other's, as %
  of the cycle, averaged over the two arms: IdC < 0 catch-up (a gap between propulsions), 0
  opposition, > 0 superposition.
* **Kicks per cycle**: down-beats are the local minima of each foot's height (prominence at
  least 20 % of the foot's vertical range and 1 cm); per leg, the cycle duration over the median
  interval between down-beats, summed over the legs (butterfly: one leg stands for both, which
  kick together). The plain count in each cycle is reported beside it.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import find_peaks

from ..runs import true_runs


def _cycle_slices(t, starts):
    for s0, s1 in zip(starts[:-1], starts[1:]):
        yield s0, s1, (t >= s0) & (t < s1)


def propulsive_phases(t, hand_vx, under_water) -> list[tuple[float, float]]:
    """(start, end) times of every stretch where the hand moves backwards under water."""
    back = (np.asarray(hand_vx) < 0) & np.asarray(under_water, bool)
    dt = np.median(np.diff(t))
    phases = []
    for a, b in true_runs(back):
        if (b - a) * dt < 0.05:  # a few frames of backward jitter are not a pull
            continue
        phases.append((float(t[a]), float(t[b - 1])))
    return phases


def arm_phases(t, starts, hand_vx, hand_above) -> dict:
    """Per-cycle durations of pull, recovery and entry/catch for one arm (means and per cycle)."""
    under = ~np.asarray(hand_above, bool)
    props = propulsive_phases(t, hand_vx, under)
    dt = float(np.median(np.diff(t)))
    pull, rec, entry = [], [], []
    for s0, s1, m in _cycle_slices(t, starts):
        inside = [(a, b) for a, b in props if a >= s0 - 1e-9 and a < s1]
        p = max((b - a + dt for a, b in inside), default=0.0)
        r = float(np.sum(np.asarray(hand_above)[m]) * dt)
        pull.append(p)
        rec.append(r)
        entry.append(max(0.0, (s1 - s0) - p - r))
    return {"pull_s": pull, "recovery_s": rec, "entry_catch_s": entry, "propulsive": props}


def index_of_coordination(starts, props_r, props_l) -> list[float]:
    """IdC (%) per cycle of the reference (right) arm, from both arms' propulsive phases."""
    out = []
    for s0, s1 in zip(starts[:-1], starts[1:]):
        T = s1 - s0
        r = [(a, b) for a, b in props_r if s0 - 1e-9 <= a < s1]
        if not r:
            continue
        ra, rb = max(r, key=lambda p: p[1] - p[0])
        # the left arm's propulsion that follows the right's end, and the right's that follows the left's
        nxt_l = [p for p in props_l if p[0] > ra]
        if not nxt_l:
            continue
        la, lb = min(nxt_l, key=lambda p: abs(p[0] - rb))
        nxt_r = [p for p in props_r if p[0] > la]
        if not nxt_r:
            continue
        ra2, _ = min(nxt_r, key=lambda p: abs(p[0] - lb))
        lag1 = rb - la  # > 0: the left arm starts before the right ends (superposition)
        lag2 = lb - ra2
        out.append(100.0 * 0.5 * (lag1 + lag2) / T)
    return out


def downbeats(t, y) -> np.ndarray:
    """Times of a foot's down-beats: local minima of its height of a real kick's size."""
    y = np.asarray(y, float)
    rng = np.nanpercentile(y, 98) - np.nanpercentile(y, 2)
    idx, _ = find_peaks(-y, prominence=max(0.01, 0.2 * rng))
    return np.asarray(t)[idx]


def kicks_per_cycle(t, starts, foot_heights: list[np.ndarray]) -> tuple[float, list[float]]:
    """Kicks per cycle summed over the feet given: from each foot's median down-beat interval
    (robust to a cycle cut by the recording's end), and the plain count in every cycle."""
    counts = np.zeros(len(starts) - 1)
    rate = 0.0
    T = float(np.median(np.diff(starts)))
    for y in foot_heights:
        tk = downbeats(t, y)
        if len(tk) >= 2:
            rate += T / float(np.median(np.diff(tk)))
        for c, (s0, s1) in enumerate(zip(starts[:-1], starts[1:])):
            counts[c] += np.sum((tk >= s0) & (tk < s1))
    return rate, counts.tolist()


def velocity_cv(t, starts, vx) -> list[float]:
    out = []
    for _, _, m in _cycle_slices(t, starts):
        v = np.asarray(vx)[m]
        # not defined for a swimmer at rest (tethered, or a wall push-off cut out)
        ok = len(v) > 2 and abs(np.mean(v)) > 0.05
        out.append(float(100.0 * np.std(v) / np.mean(v)) if ok else float("nan"))
    return out


def swim_metrics(t, starts, com_x, com_vx, *, hands: dict, feet: list[np.ndarray], crawl: bool) -> dict:
    """Every stroke metric. ``hands``: side -> dict(vx=(F,), above=(F,) bool)."""
    starts = np.asarray(starts, float)
    durations = np.diff(starts)
    x_at = np.interp(starts, t, com_x)
    dist = np.diff(x_at)
    m = {
        "cycles": int(len(durations)),
        "cycle_starts_s": starts.tolist(),
        "cycle_duration_s": durations.tolist(),
        "mean_speed_mps": float((x_at[-1] - x_at[0]) / (starts[-1] - starts[0])),
        "stroke_rate_cpm": float(60.0 / durations.mean()),
        "stroke_length_m": float(dist.mean()),
        "stroke_length_per_cycle_m": dist.tolist(),
        "velocity_cv_pct_per_cycle": velocity_cv(t, starts, com_vx),
    }
    cv = np.asarray(m["velocity_cv_pct_per_cycle"], float)
    m["velocity_cv_pct"] = float(np.mean(cv[np.isfinite(cv)])) if np.isfinite(cv).any() else float("nan")
    phases = {}
    for side, h in hands.items():
        ph = arm_phases(t, starts, h["vx"], h["above"])
        phases[side] = ph
        key = f"_{side}" if side else ""
        for k in ("pull_s", "recovery_s", "entry_catch_s"):
            m[k.replace("_s", key + "_s")] = float(np.mean(ph[k]))
            m[k.replace("_s", key + "_pct")] = float(100 * np.mean(np.asarray(ph[k]) / durations))
    if crawl and {"r", "l"} <= set(phases):
        idc = index_of_coordination(starts, phases["r"]["propulsive"], phases["l"]["propulsive"])
        m["index_of_coordination_pct_per_cycle"] = idc
        m["index_of_coordination_pct"] = float(np.mean(idc)) if idc else float("nan")
    rate, kicks = kicks_per_cycle(t, starts, feet)
    m["kicks_per_cycle_per_cycle"] = kicks
    m["kicks_per_cycle"] = float(rate)
    return m
