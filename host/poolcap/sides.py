"""Right/left identification: which of two limb angles belongs to the right limb (thesis 2.2.4, 4.2.4).

A silhouette cannot tell the right leg from the left by shape. Registration gives two limbs'
angles per frame; identification follows them from known initial angles and directions (the
model's key frame, where the labels are given) by least distance plus angular-velocity
continuity: at each frame the labelling whose angles are closest to where each limb was heading
(its angle plus its angular velocity) wins. A whole limb (thigh, shank and foot; upper arm,
forearm and hand) changes label at once, decided on its segments together; frames where either
limb is not seen (above water, hidden) carry the current labelling over.
"""

from __future__ import annotations

import numpy as np

from . import body
from .runs import true_runs


def limb_pairs(prof: body.Profile) -> list[tuple[list[int], list[int]]]:
    """(right segments, left segments) for each paired limb of the profile, proximal first."""
    names = prof.names
    pairs = []
    for root in ("thigh", "upper_arm"):
        if f"{root}_r" not in names:
            continue
        chain_r, chain_l = [names.index(f"{root}_r")], [names.index(f"{root}_l")]
        while True:
            kids_r = [i for i, s in enumerate(prof.segments) if s.parent == names[chain_r[-1]]]
            kids_l = [i for i, s in enumerate(prof.segments) if s.parent == names[chain_l[-1]]]
            if not kids_r or not kids_l:
                break
            chain_r.append(kids_r[0])
            chain_l.append(kids_l[0])
        pairs.append((chain_r, chain_l))
    return pairs


def _slope(t: np.ndarray, y: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Weighted least-squares slope of y(t) (deg/frame) and the mean weight; NaN if too few."""
    ok = np.isfinite(y) & (w > 0)
    if ok.sum() < 3:
        return float("nan"), 0.0
    t, y, w = t[ok], y[ok], w[ok]
    tc = t - np.average(t, weights=w)
    return float(np.sum(w * tc * (y - np.average(y, weights=w))) / np.sum(w * tc * tc)), float(w.mean())


# The limbs whose crossings are untangled, by their first segment. Legs only: in a flutter or
# dolphin kick the legs swing past each other in opposite directions, so the slopes at a touch
# point tell a crossing from a bounce. Front crawl arms turn the same way round, half a turn
# apart: where two of their segments' angles meet, their slopes are alike, and the test can
# choose wrong. It did in one of six demo recordings, exchanging the forearms for 155 frames
# (forearm RMSE 19 / 16 -> 80 / 70°); in the other five and over nine rendered front crawl
# scenes untangling the arms changed nothing.
UNTANGLED_LIMBS = ("thigh",)


def touch_points(gap: np.ndarray, near_deg: float, spacing: int) -> list[int]:
    """Frames where two segments meet: local minima of their angle difference ``gap`` under
    ``near_deg``, the closest frame of any within ``spacing`` frames of each other (NaN: apart)."""
    g = np.where(np.isfinite(gap), gap, np.inf)
    minima = [i for i in range(1, len(g) - 1) if g[i] <= near_deg and g[i] <= g[i - 1] and g[i] < g[i + 1]]
    touches: list[int] = []
    for i in sorted(minima, key=lambda i: g[i]):  # the closest frame of each crossing
        if all(abs(i - j) > spacing for j in touches):
            touches.append(i)
    return sorted(touches)


def untangle_crossings(theta: np.ndarray, seen: np.ndarray, prof: body.Profile, *, key_index: int = 0,
                       near_deg: float = 6.0, window: int = 10, gap: int = 2, margin: float = 0.3,
                       unseen_weight: float = 0.3, level: int = 0, max_frames: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """Relabel the segments at ``level`` of the legs (0: thighs; 1: shanks; 2: feet; the limbs in
    ``UNTANGLED_LIMBS``) where the registration made them bounce off each other instead of
    crossing.

    In a side view two thighs that cross are one shape for a few frames; when they part, the
    registration may give each label the other's thigh (eq. 7 cannot tell which is which, and the
    near thigh's model, the larger, takes whichever fits it better). Each limb keeps moving
    through a crossing: at every touch point (the two angles within ``near_deg``, the closest
    frame of a stretch of ``window`` frames) the slopes of both angles over ``window`` frames on
    each side (``gap`` frames around the touch left out) are compared with the labels kept and
    exchanged; the exchange is made where it continues both slopes better by ``margin`` deg/frame
    (frames where a segment is not seen count ``unseen_weight``). The labels change from the
    touch point on, away from the key frame, where they are known. One level at a time: the
    segments below were fitted from the knee or shoulder the registration chose and mostly stay on
    their own limb when the thighs bounce (front crawl renderings: thighs exchanged over 28 frames,
    the shanks not), but the shanks bounce on their own too (a demo recording: at every other
    crossing of a flutter kick for two seconds, the thighs right), so each level is untangled by
    its own slopes (:func:`untangle_limbs`).

    A bounce lasts until a later crossing where the registration bounces back: an exchanged
    stretch longer than ``max_frames`` (default: a second at 120 fps) is left as registered. On a
    demo recording one wrong decision exchanged correct thighs over 296 frames, from a touch point
    to the start (a flutter kick crosses them every ~33 frames, and each later touch judged the
    exchanged labels consistent); the bounces this rule mends lasted 26-28 frames on the rendered
    scenes, two crossings (66 frames) in the test.

    Tried and left out (recordings' registrations from make bench-recordings, sides and fill
    re-run both ways; thighs and shanks pooled RMSE, seeds 1-13 chosen on, 14-18 held out; no
    change on 29 rendered scenes). The registration bounces often on recordings: 66 bounces over
    13 recordings, 52 of them mended, 18 wrong exchanges, 14 missed; correct exchanged stretches
    run to 230-333 frames (seeds 7, 9), so ``max_frames`` leaves them.

    - Any length for a stretch closed by a second exchange (only one running to the recording's
      start or end is limited): seeds 1-13 better on four (13.1 -> 9.6, 13.6 -> 4.3, 8.2 -> 7.7,
      17.1 -> 16.4°), worse on four (9.2 -> 14.8, 8.1 -> 9.1, 7.1 -> 8.2, 4.9 -> 6.0°); held out
      12.8 / 13.1 / 4.8 / 5.3 / 12.6 -> 4.9 / 7.8 / 4.8 / 5.3 / 13.2°. Of the 11 closed stretches
      over 120 frames, 5 were exchanged by the registration and 6 were made by two wrong decisions.
    - An exchange only where it continues the slopes twice as well as keeping (most wrong ones
      were 0.55-0.8 of the keeping's misfit, most right ones under 0.4): seeds 1-13 mean 9.64 ->
      9.27°, held out 9.72 -> 10.97°.

    Returns the relabelled angles and ``crossed`` (F, n_pairs) bool, where the segments at
    ``level`` were exchanged relative to ``theta``.
    """
    theta = np.array(theta, float)
    F = len(theta)
    pairs = limb_pairs(prof)
    crossed = np.zeros((F, len(pairs)), bool)
    t = np.arange(F, dtype=float)
    for k, (R, L) in enumerate(pairs):
        if level >= min(len(R), len(L)):
            continue
        if prof.names[R[0]].rsplit("_", 1)[0] not in UNTANGLED_LIMBS:
            continue
        r, l_ = R[level], L[level]
        touches = touch_points(np.abs((theta[:, r] - theta[:, l_] + 180.0) % 360.0 - 180.0), near_deg, window)
        flip = np.zeros(F, bool)
        ys = {m: np.degrees(np.unwrap(np.radians(theta[:, m]))) for m in (r, l_)}
        ws = {m: np.where(seen[:, m], 1.0, unseen_weight) for m in (r, l_)}
        for c in touches:
            lo = slice(max(0, c - gap - window), max(0, c - gap))
            hi = slice(min(F, c + gap + 1), min(F, c + gap + 1 + window))
            if lo.stop - lo.start < 4 or hi.stop - hi.start < 4:
                continue
            (a0, wa0), (a1, wa1) = (_slope(t[s_], ys[r][s_], ws[r][s_]) for s_ in (lo, hi))
            (b0, wb0), (b1, wb1) = (_slope(t[s_], ys[l_][s_], ws[l_][s_]) for s_ in (lo, hi))
            if not np.all(np.isfinite([a0, a1, b0, b1])):
                continue
            keep = min(wa0, wa1) * abs(a1 - a0) + min(wb0, wb1) * abs(b1 - b0)
            swap = min(wa0, wb1) * abs(b1 - a0) + min(wb0, wa1) * abs(a1 - b0)
            flip[c] = swap + margin < keep
        state = False
        for i in range(key_index + 1, F):
            state ^= bool(flip[i])
            crossed[i, k] = state
        state = False
        for i in range(key_index - 1, -1, -1):
            state ^= bool(flip[i])
            crossed[i, k] = state
        for a, b in true_runs(crossed[:, k]):
            if b - a > max_frames:
                crossed[a:b, k] = False
        rows = np.nonzero(crossed[:, k])[0]
        theta[rows, r], theta[rows, l_] = theta[rows, l_].copy(), theta[rows, r].copy()
    return theta, crossed


# An exchange of labels is evidence only where the exchanged labels continue both limbs' motion.
# Where one limb is lost and jumps past the other's angle (an arm model turned half round, say),
# angles on a line make keeping and exchanging cost nearly the same (|x - a| = |x - b| + |b - a|),
# and the other limb's frame-to-frame noise decides: on a demo recording (seed 6) a near arm lost
# for 50 frames jumped past the far arm, the labels were exchanged at 43° per segment from either
# prediction (keep: 45°), and both arms were then labelled wrong from there to the recording's
# start, 200 frames. That was identification's only exchange over the registrations of 13
# recordings (make bench-recordings SEEDS="1 ... 13") and 29 rendered scenes (18 front crawl,
# 9 butterfly, jog, sprint); with this rule there is none, and seed 6's arms read 76.7 -> 25.2°
# pooled RMSE (the far arm 69 -> 7°), the other recordings unchanged. A limb turns a few degrees
# a frame: a true exchange continues within that.
CONTINUE_DEG = 20.0


def identify(theta: np.ndarray, seen: np.ndarray, prof: body.Profile, *, key_index: int = 0,
             velocity_weight: float = 1.0, margin_deg: float = 2.0,
             continue_deg: float = CONTINUE_DEG) -> tuple[np.ndarray, np.ndarray]:
    """Relabel right/left limbs for continuity.

    Parameters
    ----------
    theta : (F, S) continuous segment angles from registration.
    seen : (F, S) bool, where the angle was measured.
    key_index : the frame whose labelling is known (the model's key frame).
    velocity_weight : weight of the angular-velocity term against the angle term.
    margin_deg : a swap must beat keeping the labels by this much (per segment) to be made.
    continue_deg : ... and the exchanged labels must continue both limbs within this, in the
        mean over their segments (``CONTINUE_DEG``).

    Returns
    -------
    theta : (F, S) with the limbs relabelled; swapped : (F, n_pairs) bool, where the labels were
    exchanged relative to registration.
    """
    theta = np.array(theta, float)
    F = len(theta)
    pairs = limb_pairs(prof)
    swapped = np.zeros((F, len(pairs)), bool)
    for k, (R, L) in enumerate(pairs):
        idx = R + L
        for direction in (1, -1):
            frames = range(key_index + 1, F) if direction == 1 else range(key_index - 1, -1, -1)
            state = swapped[key_index, k]
            for i in frames:
                prev = i - direction
                prev2 = prev - direction
                a = _pair_values(theta, i, R, L, False)
                b = _pair_values(theta, i, R, L, True)
                ok = seen[i, idx].all() and seen[prev, idx].all()
                if ok:
                    cur = _pair_values(theta, prev, R, L, state)
                    vel = (cur - _pair_values(theta, prev2, R, L, swapped[prev2, k])) if 0 <= prev2 < F else 0.0
                    pred = cur + velocity_weight * vel
                    keep = b if state else a
                    swap = a if state else b
                    cost = np.abs(swap - pred).sum()
                    if cost + margin_deg * len(R) < np.abs(keep - pred).sum() and cost <= continue_deg * len(idx):
                        state = not state
                swapped[i, k] = state
        for i in np.nonzero(swapped[:, k])[0]:
            theta[i, R], theta[i, L] = theta[i, L].copy(), theta[i, R].copy()
    return theta, swapped


def untangle_limbs(theta: np.ndarray, seen_of, prof: body.Profile, *, key_index: int = 0, near_deg: float = 6.0,
                   follow=None, levels: int = 2, max_frames: int = 120) -> tuple[np.ndarray, np.ndarray]:
    """:func:`untangle_crossings` at every level of the limbs, proximal first. ``seen_of(theta)``
    gives the frames each segment was seen in (it may change as labels move); ``follow(crossed,
    level)`` relabels the caller's other per-segment arrays after each level. Returns the angles
    and ``crossed`` (F, n_pairs, levels)."""
    depth = min(levels, max((min(len(R), len(L)) for R, L in limb_pairs(prof)), default=0))
    crossed = np.zeros((len(theta), len(limb_pairs(prof)), depth), bool)
    for level in range(depth):
        theta, crossed[:, :, level] = untangle_crossings(theta, seen_of(theta), prof, key_index=key_index,
                                                         near_deg=near_deg, level=level, max_frames=max_frames)
        if follow is not None:
            follow(crossed[:, :, level], level)
    return theta, crossed


def relabel(a: np.ndarray, exchanged: np.ndarray, prof: body.Profile, *, level: int | None = None) -> np.ndarray:
    """A per-segment array (F, S, ...) with each limb pair's labels exchanged where ``exchanged``
    (F, n_pairs): whole limbs (:func:`identify`) or the segments at ``level`` only
    (:func:`untangle_crossings`)."""
    a = np.array(a, copy=True)
    for k, (R, L) in enumerate(limb_pairs(prof)):
        if level is not None and level >= min(len(R), len(L)):
            continue
        rows = np.nonzero(exchanged[:, k])[0]
        r, l_ = ([R[level]], [L[level]]) if level is not None else (R, L)
        a[np.ix_(rows, r)], a[np.ix_(rows, l_)] = a[np.ix_(rows, l_)], a[np.ix_(rows, r)]
    return a


def _pair_values(theta, i, R, L, swapped: bool) -> np.ndarray:
    """Angles of (right limb, left limb) at frame i under a labelling."""
    return np.concatenate([theta[i, L], theta[i, R]]) if swapped else np.concatenate([theta[i, R], theta[i, L]])
