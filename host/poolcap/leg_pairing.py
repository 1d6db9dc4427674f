"""Which shank belongs to which thigh: the kick's coordination, over whole stretches.

Right/left identification (:mod:`.sides`) decides at each crossing, from ten frames of slope on
either side, whether the registration kept each leg or slipped onto the other. On recordings it
slips often and the local test is wrong a quarter of the times it exchanges (18 of 70 over 13
recordings), so a thigh or a shank can keep the other leg's label for hundreds of frames. A leg
is one chain, though: in a flutter kick, a dolphin kick or a running stride the shank follows its
own thigh with a lag, so over a stretch it is a linear function of the thigh's angle and angular
velocity (for a periodic kick: the same amplitude ratio and phase lag). The other leg's shank is
half a cycle away from that. The relation is learnt around the key frame, where the labels are
given, and tested over windows of the whole recording.

Where the test says the shanks are paired with the wrong thigh, one level slipped: the thighs or
the shanks. The registration can only slip where that level's two segments meet, and a slip
there is a bounce (each turns back the way it came), so the level whose exchange, where its two
segments met nearest the pairing's change, continues both slopes better is relabelled. No level is relabelled where the relation does not hold near the key frame
(``min_r2``: no kick to learn) or the test cannot decide (``ratio``).

The feet are then paired with the shanks the same way, each foot on its own side's shank (both
shanks are seen), and only the feet relabelled.

Measured (make bench-recordings SEEDS="1 ... 18" ARGS="--again ..." against the same recordings
without it; thighs and shanks pooled RMSE): better on five recordings (9.2 -> 7.9, 13.1 -> 12.2,
8.2 -> 4.4, 18.1 -> 11.7, 12.6 -> 12.0°), worse on one (17.1 -> 18.1°), the other twelve the
same; nothing changed on the bench's 29 rendered scenes. Legs exchanged whole (thigh and shank
together; seeds 7, 9, 14, 15) pair correctly with each other and are not seen by this test: the
legs' largest error then, which :mod:`.leg_period` (run before this) mends from the kick's period. Where the undecided frames before the first mispaired window were
counted as mispaired (a leg lost at the image's edge), one recording read 18.1 -> 23.1°. The
feet (foot_r / foot_l RMSE, the same runs): seed 10 23.6 / 22.1 -> 15.0 / 6.8°, seed 13 14.5 /
25.4 -> 10.5 / 23.3°, the other sixteen the same.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import savgol_filter

from . import body
from .runs import true_runs


def pair_legs(theta: np.ndarray, seen: np.ndarray, prof: body.Profile, *, key_index: int, fps: float,
              reference_s: float = 0.5, window_s: float = 0.25, ratio: float = 0.5, min_r2: float = 0.5,
              search_s: float = 0.15, min_run_s: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Relabel thighs or shanks where a shank is paired with the other leg's thigh, then the feet
    where a foot is paired with the other leg's shank.

    ``seen`` (F, S): the frames each segment was measured in. The relation (child on the better
    seen parent's angle and angular velocity) is fitted over ``reference_s`` either side of the
    key frame; over ``window_s`` windows the misfit with the labels kept and with the children
    exchanged are compared, and one must be under ``ratio`` of the other (RMS) to decide. A
    mispaired stretch of at least ``min_run_s`` is relabelled at the level (thighs or shanks; for
    the feet, the feet) whose exchange within ``search_s`` of its ends continues both slopes.

    Returns the angles and ``exchanged`` (F, limb pairs, 3) bool, as :func:`.sides.untangle_limbs`
    gives ``crossed``: where the legs' thighs (level 0), shanks (1) or feet (2) were exchanged.
    Profiles without two legs of two segments come back unchanged.
    """
    from .sides import limb_pairs

    theta = np.array(theta, float)
    F = len(theta)
    pairs = limb_pairs(prof)
    out = np.zeros((F, len(pairs), 3), bool)
    legs = [p for p, (R, L) in enumerate(pairs) if prof.names[R[0]].startswith("thigh") and len(R) >= 2]
    if not legs or F < 10:
        return theta, out
    R, L = pairs[legs[0]]
    levels = [(R[i], L[i]) for i in range(min(len(R), len(L), 3))]
    seen = seen.copy()
    seen[:, R + L] &= np.isfinite(theta[:, R + L])  # frames without an angle are not seen
    reach = int(round(search_s * fps))
    t = np.arange(F, dtype=float)
    exchanged = np.zeros((F, 3), bool)
    fit = dict(key_index=key_index, fps=fps, reference_s=reference_s, window_s=window_s, ratio=ratio, min_r2=min_r2)
    for child in range(1, len(levels)):
        mispaired = _mispaired(theta, seen, levels[child - 1], levels[child], own=child > 1, **fit)
        if mispaired is None:
            if child == 1:
                return theta, out  # no kick to learn near the key frame: nothing below either
            continue
        # shanks: the thighs or the shanks slipped; feet: the shanks are settled by now
        candidates = (0, 1) if child == 1 else (child,)
        for lo, hi in true_runs(mispaired):
            if hi - lo < min_run_s * fps:
                continue
            best = None
            for level in candidates:
                gain, ends = 0.0, []
                for end in (lo, hi):
                    if end in (0, F):
                        ends.append(end)
                        continue
                    j, g = _slip(theta, seen, t, levels[level], end, reach)
                    gain += g
                    ends.append(j)
                if best is None or gain > best[0]:
                    best = (gain, level, ends)
            gain, level, (s0, s1) = best
            if gain <= 0.0 and len(candidates) > 1:
                continue  # neither level slipped where the pairing changed: left as it is
            # (the feet have no level to choose; their slopes in the splash do not confirm a
            # slip: required, it left seed 10's feet exchanged for 230 frames)
            exchanged[s0:s1, level] ^= True
            r, l_ = levels[level]
            theta[s0:s1, r], theta[s0:s1, l_] = theta[s0:s1, l_].copy(), theta[s0:s1, r].copy()
            seen[s0:s1, r], seen[s0:s1, l_] = seen[s0:s1, l_].copy(), seen[s0:s1, r].copy()
    out[:, legs[0], :] = exchanged
    return theta, out


def _mispaired(theta, seen, parents, children, *, own, key_index, fps, reference_s, window_s, ratio, min_r2):
    """Frames where the ``children`` (right, left) go with the other side's parent, by the
    relation learnt near the key frame; None where there is none to learn. ``own``: each child
    from its own side's parent (both parents seen: the shanks for the feet), else both from the
    better seen one (the far thigh is mostly behind the near one)."""
    F = len(theta)
    better = max(parents, key=lambda i: int(np.count_nonzero(seen[:, i])))
    drivers = parents if own else (better, better)
    span = max(5, int(round(0.075 * fps)) | 1)  # a few frames of smoothing for the angular velocity
    w = np.ones(max(3, int(round(window_s * fps))))
    if F <= span or len(w) > F:
        return None  # shorter than one window: nothing to compare over
    frames = np.arange(F)
    near = np.abs(frames - key_index) <= reference_s * fps
    pred, good_all = [], np.ones(F, bool)
    for c, d in zip(children, drivers):
        good = seen[:, d] & np.isfinite(theta[:, d])
        if np.count_nonzero(good) < 2:
            return None
        good_all &= good
        # the parent is interpolated across frames without an angle only to keep the filter going
        drv = np.interp(frames, frames[good], theta[good, d])
        A = np.c_[np.ones(F), savgol_filter(drv, span, 2), savgol_filter(drv, span, 2, deriv=1)]
        m = near & seen[:, c] & good
        if np.count_nonzero(m) < max(10, 0.5 * np.count_nonzero(near)):
            return None
        coef = np.linalg.lstsq(A[m], theta[m, c], rcond=None)[0]
        resid = theta[m, c] - A[m] @ coef
        if 1.0 - resid.var() / max(theta[m, c].var(), 1e-9) < min_r2:
            return None  # no coordination to lean on near the key frame
        pred.append(A @ coef)
    good = good_all
    a, b = theta[:, children[0]], theta[:, children[1]]
    ok = (seen[:, children[0]] & seen[:, children[1]] & good).astype(float)
    keep = np.where(ok > 0, (a - pred[0]) ** 2 + (b - pred[1]) ** 2, 0.0)
    swap = np.where(ok > 0, (b - pred[0]) ** 2 + (a - pred[1]) ** 2, 0.0)
    n = np.convolve(ok, w, "same")
    K = np.convolve(keep, w, "same") / np.maximum(n, 1e-9)
    E = np.convolve(swap, w, "same") / np.maximum(n, 1e-9)
    enough = n >= 0.5 * len(w)
    r2 = ratio * ratio
    verdict = np.where(enough & (E < r2 * K), 1, np.where(enough & (K < r2 * E), 0, -1))
    verdict[near] = 0  # the key frame's labels are given
    # mispaired where the windows say so, and across undecided frames between two such windows;
    # undecided frames before the first or after the last (a leg lost near the image's edge is
    # neither paired nor mispaired) stay as registered
    mispaired = verdict == 1
    decided = np.nonzero(verdict >= 0)[0]
    for x, y in zip(decided[:-1], decided[1:]):
        if y > x + 1 and verdict[x] == 1 and verdict[y] == 1:
            mispaired[x:y] = True
    return mispaired


def _slip(theta, seen, t, pair, end, reach, window: int = 10, gap: int = 2):
    """Where near frame ``end`` the two segments of ``pair`` came closest, and how much better
    exchanging them there continues both slopes than keeping them (deg/frame, as
    :func:`.sides.untangle_crossings` measures a bounce)."""
    from .sides import _slope

    F = len(theta)
    r, l_ = pair
    diff = np.abs((theta[:, r] - theta[:, l_] + 180.0) % 360.0 - 180.0)
    win = np.arange(max(0, end - reach), min(F, end + reach + 1))
    if not np.isfinite(diff[win]).any():
        return end, 0.0
    j = int(win[np.nanargmin(diff[win])])
    lo = slice(max(0, j - gap - window), max(0, j - gap))
    hi = slice(min(F, j + gap + 1), min(F, j + gap + 1 + window))
    if lo.stop - lo.start < 4 or hi.stop - hi.start < 4:
        return j, 0.0
    w = {m: np.where(seen[:, m], 1.0, 0.3) for m in pair}
    (a0, _), (a1, _) = (_slope(t[s_], theta[s_, r], w[r][s_]) for s_ in (lo, hi))
    (b0, _), (b1, _) = (_slope(t[s_], theta[s_, l_], w[l_][s_]) for s_ in (lo, hi))
    if not np.all(np.isfinite([a0, a1, b0, b1])):
        return j, 0.0
    return j, (abs(a1 - a0) + abs(b1 - b0)) - (abs(b1 - a0) + abs(a1 - b0))
