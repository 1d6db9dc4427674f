"""Right and left legs from the kick's period: each leg repeats itself a cycle later.

Right/left identification (:mod:`.sides`) decides at each crossing, from ten frames of slope,
whether the registration kept each leg or let it bounce off the other; a wrong or missed decision
leaves a leg's labels exchanged until the next one, often for hundreds of frames, and where the
thigh and shank slipped together (a leg exchanged whole) :mod:`.leg_pairing` sees nothing wrong.
A kick (and a running stride) is periodic, though: a leg's angle now is close to its angle one
cycle ago, while the other leg is half a cycle from it. Where the labels changed within the last
cycle, the angles a cycle apart disagree by the kick's full swing (25-35° on recordings, against
2-5° with the right labels): each wrong exchange shows for one whole cycle, not a few frames.

The labels may change only where the two segments meet (a bounce happens at a touch), so the
frames are cut there into intervals, each either kept or exchanged. The choice minimises, over
the whole recording, the disagreement of every frame with the frame one period earlier (both as
relabelled) plus a price for every change (``margin_deg`` per frame of a cycle: a change must
pay for itself), with the key frame's interval kept (its labels are given); a Viterbi pass over
the intervals, remembering the choices a period back, finds it exactly. Each level (thighs,
shanks, feet) is relabelled on its own angles, the feet starting from their shanks' new labels
(``FOLLOW_PARENT``: a foot hangs from its shank). Nothing is changed where the legs do not repeat:
no period found, or, with the new labels, the legs' autocorrelation at the period under
``min_autocorrelation`` (checked after the choice: exchanged stretches themselves pull it down,
0.49 before and 0.8-0.9 after on one recording).

Our renderer's kick is strictly periodic (six beats locked to the stroke); a swimmer's varies
from cycle to cycle. The test with the legs right and a kick slowing from 2.0 to 1.6 Hz while
its swing grows by 30 % changes nothing (``test_leg_period.py``); real recordings should be
checked when we have them with a truth.

Measured (make bench-recordings SEEDS="1 ... 18" ARGS="--again ..." against the same recordings
without it, 22 December), thighs and shanks pooled RMSE: better on thirteen of 18 (seed 3 7.9 ->
4.8, 5 12.2 -> 6.3, 7 13.6 -> 4.3, 9 18.1 -> 6.1, 13 9.2 -> 4.6, 14 12.8 -> 4.0, 15 13.1 -> 5.7, 18
12.0 -> 6.8°), worse on none, mean 8.99 -> 5.50°; no thigh or shank is left exchanged against the
truth for ten frames or more on any of them (feet on five). Feet pooled, over the same sides and
fill re-run on the recordings' registrations (a throw-away script): mean 15.6 -> 10.1°, none
worse. The price was chosen on those 18 (all of them: 0.75-2° gave the legs the same; the feet
10.1 at 0.75-1°, 10.9 at 2°, 11.2 at 3°, 13.1 at 6°). The bench's 20 rendered scenes (front
crawl and butterfly nine each, jog, sprint): no change.
"""

from __future__ import annotations

import numpy as np

from . import body
from .sides import UNTANGLED_LIMBS, limb_pairs, touch_points

MIN_AUTOCORRELATION = 0.5
PERIOD_S = (0.25, 1.5)  # a flutter kick's cycle and a running stride lie within
MARGIN_DEG = 1.0
NEAR_DEG = 20.0  # segments this close may have bounced
UNSEEN_WEIGHT = 0.3
MAX_STATES = 1 << 12
# Levels that start from the exchanges the level above was given (a foot hangs from its shank:
# where the registration let a leg slip to the other's place it mostly slipped whole), their own
# period then choosing from there, free to change back where the level above changed as well as
# where they meet, at PARENT_PRICE_DEG a frame for each frame they depart from the level above.
# Why: a foot's own period is weak (feet skim the surface), and which of two labellings it keeps
# was decided by the few frames of the key frame's interval. On one of ten device recordings
# (make bench-recordings SEEDS="1 ... 10" ARGS="--again ...", 25 December) the tracker had
# exchanged the feet two frames from the key frame, and each foot was relabelled the wrong way
# round for the whole recording (RMSE 36.1 / 35.2°). Feet following their shanks, against each
# level on its own, at a price of 1 / 3 / 10° a frame: that recording 10.4 / 8.8° at any price;
# feet mean RMSE over the ten 10.3 -> 7.8 / 7.7 / 9.5°; stretches of 10 frames or more with the feet
# exchanged against the truth 14 on three recordings -> 2 / 1 / 6; at 3°, besides that one: one
# better (9.5 / 5.9 -> 9.0 / 3.6°), two mixed (9.5 / 5.9 -> 9.3 / 7.0°; 8.5 / 12.3 -> 13.6 / 9.4°,
# its exchanged stretch moved), six within 0.2°; nothing but the feet changed. Following without changing back where the level
# above changed (no price) left the feet of a cleanly mended leg exchanged wherever their own
# crossing was not their shanks' (test_leg_period.py). The shanks following the thighs too was
# worse (feet 17.5° on one). The bench's renderings: no change.
FOLLOW_PARENT: tuple = (2,)
PARENT_PRICE_DEG = 3.0


def relabel_by_period(theta: np.ndarray, seen: np.ndarray, prof: body.Profile, *, key_index: int, fps: float,
                      levels: tuple = (0, 1, 2), margin_deg: float = MARGIN_DEG, near_deg: float = NEAR_DEG,
                      min_autocorrelation: float = MIN_AUTOCORRELATION,
                      follow_parent: tuple = FOLLOW_PARENT,
                      parent_price_deg: float = PARENT_PRICE_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Relabel the legs' segments at ``levels`` (0: thighs, 1: shanks, 2: feet) where the kick's period
    says they are exchanged; a level in ``follow_parent`` first takes the exchanges made a level
    up (see FOLLOW_PARENT), its own period then deciding from there. Returns the angles and
    ``exchanged`` (F, limb pairs, max level + 1)."""
    theta = np.array(theta, float)
    F = len(theta)
    pairs = limb_pairs(prof)
    out = np.zeros((F, len(pairs), max(levels) + 1 if levels else 0), bool)
    for k, (R, L) in enumerate(pairs):
        if prof.names[R[0]].rsplit("_", 1)[0] not in UNTANGLED_LIMBS:
            continue
        for level in levels:
            if level >= min(len(R), len(L)):
                continue
            r, l_ = R[level], L[level]
            inherited = out[:, k, level - 1] if level in follow_parent and level - 1 in levels else np.zeros(F, bool)
            if inherited.any():
                theta[inherited, r], theta[inherited, l_] = theta[inherited, l_].copy(), theta[inherited, r].copy()
            seen_both = seen[:, r] & seen[:, l_]  # both segments, so unchanged by exchanging them
            # the inherited labels change where the level above met, not where these segments
            # do: they may change back there too
            flip = _exchanged(theta[:, r], theta[:, l_], seen_both, key_index=key_index, fps=fps,
                              margin_deg=margin_deg, near_deg=near_deg, min_autocorrelation=min_autocorrelation,
                              extra_cuts=np.flatnonzero(np.diff(inherited.astype(np.int8))) + 1,
                              frame_price_deg=parent_price_deg if level in follow_parent else 0.0)
            if flip.any():
                theta[flip, r], theta[flip, l_] = theta[flip, l_].copy(), theta[flip, r].copy()
            out[:, k, level] = inherited ^ flip
    return theta, out


def kick_period(a: np.ndarray, b: np.ndarray, seen: np.ndarray, fps: float,
                period_s: tuple = PERIOD_S) -> tuple[int, float]:
    """The legs' common period (frames) from both angles' autocorrelation (the strongest peak
    within ``period_s``), and its value there (0 when there is none: too few frames, no peak).
    Where the labels are exchanged a leg is half a cycle off and the value falls (0.49 on a
    recording with a 170-frame exchange, 0.8-0.9 once mended), but the peak stays."""
    ok = seen & np.isfinite(a) & np.isfinite(b)
    lo, hi = int(round(period_s[0] * fps)), int(round(period_s[1] * fps))
    if ok.sum() < 2 * lo or len(a) < 2 * lo:
        return 0, 0.0
    t = np.arange(len(a))
    ac = 0.5 * sum(_autocorrelation(np.interp(t, t[ok], x[ok])) for x in (a, b))
    T = _strongest_peak(ac, lo, min(hi, len(a) // 2))
    return (0, 0.0) if T is None else (T, float(ac[T]))


def _autocorrelation(y: np.ndarray) -> np.ndarray:
    """Normalised, unbiased autocorrelation of ``y`` after removing its linear trend (unseen
    frames bridged by the caller: they must not add a period of their own)."""
    t = np.arange(len(y))
    y = y - np.polyval(np.polyfit(t, y, 1), t)
    n = len(y)
    spec = np.fft.rfft(y, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    return ac / np.maximum(n - np.arange(n), 1) / max(float(np.mean(y * y)), 1e-12)


def _strongest_peak(ac: np.ndarray, lo: int, hi: int) -> int | None:
    """The lag of the highest local maximum of ``ac`` within [lo, hi)."""
    if hi <= lo + 2:
        return None
    seg = ac[lo:hi]
    peaks = [i for i in range(1, len(seg) - 1) if seg[i] >= seg[i - 1] and seg[i] > seg[i + 1]]
    return lo + max(peaks, key=lambda i: seg[i]) if peaks else None


def _exchanged(a, b, seen, *, key_index, fps, margin_deg, near_deg, min_autocorrelation, extra_cuts=(),
               frame_price_deg: float = 0.0) -> np.ndarray:
    F = len(a)
    flip = np.zeros(F, bool)
    T, _ = kick_period(a, b, seen, fps)
    if T == 0 or F < 2 * T:
        return flip
    d = lambda x, y: np.abs((x - y + 180.0) % 360.0 - 180.0)  # noqa: E731
    t = np.arange(T, F)
    keep = d(a[t], a[t - T]) + d(b[t], b[t - T])
    swap = d(a[t], b[t - T]) + d(b[t], a[t - T])
    w = np.where(seen[t], 1.0, UNSEEN_WEIGHT) * np.where(seen[t - T], 1.0, UNSEEN_WEIGHT)
    w = np.where(np.isfinite(keep) & np.isfinite(swap), w, 0.0)
    keep, swap = np.nan_to_num(keep) * w, np.nan_to_num(swap) * w
    cuts = touch_points(d(a, b), near_deg, max(T // 4, 2))
    bounds = np.unique(np.r_[0, cuts, np.asarray(extra_cuts, int), F])
    m = len(bounds) - 1
    of = np.searchsorted(bounds, np.arange(F), side="right") - 1  # frame -> interval
    j, jl = of[t], of[t - T]
    K = int(np.max(j - jl)) if len(t) else 0
    if 1 << (K + 1) > MAX_STATES:
        return flip
    # per interval and lag (intervals back), the summed disagreement kept and exchanged
    ks = np.zeros((m, K + 1))
    ss = np.zeros((m, K + 1))
    np.add.at(ks, (j, j - jl), keep)
    np.add.at(ss, (j, j - jl), swap)
    price = margin_deg * T
    key_j = int(of[int(np.clip(key_index, 0, F - 1))])
    choice = _viterbi(ks, ss, price, key_j, flip_cost=frame_price_deg * np.diff(bounds))
    for i in range(m):
        if choice[i]:
            flip[bounds[i]:bounds[i + 1]] = True
    # the legs must repeat with the new labels (or with the old, if nothing changed): no
    # relabelling of legs that do not kick in a rhythm
    a2, b2 = np.where(flip, b, a), np.where(flip, a, b)
    _, strength = kick_period(a2, b2, seen, fps)
    if strength < min_autocorrelation:
        flip[:] = False
    return flip


def _viterbi(ks: np.ndarray, ss: np.ndarray, price: float, key_j: int, flip_cost=None) -> np.ndarray:
    """Each interval kept (0) or exchanged (1): the least summed disagreement plus ``price`` per
    change, interval ``key_j`` kept. ``ks[j, l]`` / ``ss[j, l]``: interval j's disagreement with
    the frames a period earlier that lie ``l`` intervals back, when both have the same / different
    choice. A state is the last K + 1 choices (bit l: the choice l intervals back)."""
    m, K1 = ks.shape
    n = 1 << K1
    states = np.arange(n)
    bits = (states[:, None] >> np.arange(K1)[None, :]) & 1  # (n, K1)
    # the cost of interval j in state s: lag l compares bit 0 with bit l (unknown bits before the
    # first interval are never used: ks/ss are zero there)
    same = bits == bits[:, :1]
    cost = np.full(n, np.inf)
    cost[0] = 0.0  # before the first interval: nothing chosen (never compared: ks, ss are zero there)
    back = np.zeros((m, n), np.int64)
    # state s (this choice in bit 0) follows one of two states: the same history shifted, with
    # the choice that falls off the end either way
    p0 = states >> 1
    p1 = p0 | (1 << (K1 - 1))
    c0 = price * ((states & 1) != (p0 & 1))  # a change of choice from that state
    c1 = price * ((states & 1) != (p1 & 1))
    for jj in range(m):
        v0, v1 = (cost[p0] + c0, cost[p1] + c1) if jj > 0 else (cost[p0], cost[p1])
        new = np.minimum(v0, v1)
        arg = np.where(v1 < v0, p1, p0)
        local = np.where(same, ks[jj][None, :], ss[jj][None, :]).sum(1)
        if flip_cost is not None:
            local = local + flip_cost[jj] * (states & 1)
        new = new + local
        if jj == key_j:
            new[(states & 1) == 1] = np.inf
        cost = new
        back[jj] = arg
    s = int(np.argmin(cost))
    choice = np.zeros(m, bool)
    for jj in range(m - 1, -1, -1):
        choice[jj] = bool(s & 1)
        s = int(back[jj, s])
    return choice
