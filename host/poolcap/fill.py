"""Gap filling: a smoothing spline through the frames where a segment was measured (thesis 2.4).

The thesis estimates the angles of segments it could not see (above the surface, hidden behind
the body) with MATLAB's ``csaps`` at smoothing parameter ``p = 0.8``; this is the same
spline (the ``csaps`` package implements de Boor's algorithm as MATLAB does). ``p`` depends on
the spacing of the samples (the roughness term scales with its cube), so it is given for time in
units of the thesis's own sample spacing: 1/20 s for swimming (TIME_UNIT_HZ: its front crawl was
every third frame of 60 fps video, and its butterfly 24 frames of a cycle, about the same) and 1/60 s
for running (half its 120 fps frame interval: at the interval itself the registration's
frame-to-frame noise passed through, see TIME_UNIT_HZ_BY_PROFILE), with frames as the abscissa. At 120 fps with frames as the
abscissa, 0.8 hardly smooths: a gap's ends, where the segment is already half lost, set its
slopes and the spline swings through the gap (rendered scenes, 9 front crawl and 6 butterfly
renderings, mean RMSE at a 1/30 s unit: front crawl feet 4.4 / 3.5 -> 2.8 / 3.2°, butterfly foot 3.0 ->
2.2°, nothing worse; make bench-register). ``fps=None`` keeps frames as the abscissa. Filled values are
marked.

The measured frames take the spline's value too (``SMOOTH_MEASURED``): the thesis validated "the
smoothed rotation angle obtained from the image matching process" (2.3), and the registration's
frame-to-frame error is noise the spline removes — rendered scenes (3 front crawl, 3 butterfly, jog,
sprint; make bench-register), mean RMSE raw -> smoothed: butterfly hip 2.20 -> 1.89°, forearm
2.34 -> 1.80°; front crawl upper arms 2.65 / 2.01 -> 2.23 / 1.59°, forearms 3.84 / 2.12 -> 3.47 /
1.77°; jog foot 4.01 -> 3.77°; every segment of every scene lower (at the 1/30 s unit used then).
The thesis's 1/20 s against 1/30 s, measured frames smoothed: 9 front crawl renderings, mean over
the segments 2.22 -> 2.10° (upper arms 2.02 / 2.04 -> 1.90 / 1.90°, feet 2.91 / 3.56 -> 2.48 /
3.15°, forearms 2.75 / 1.76 -> 2.82 / 1.84°); 6 butterfly 1.36 -> 1.30°; four recorded demo
sessions, medians: feet 5.1 / 4.7 -> 4.5 / 3.8°, upper arms 3.9 / 4.7 -> 3.6 / 4.2°, nothing
worse by more than 0.05°; but the bench's own three front crawl renderings: forearm_l 1.77 -> 2.03°,
upper arms 2.23 / 1.59 -> 2.12 / 1.48°. A stroke's fast swing keeps its amplitude
(``test_smoothing_the_measured_frames_removes_noise_not_the_stroke``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import UserError
from .runs import true_runs


@dataclass
class Filled:
    theta: np.ndarray  # (F, S) degrees
    filled: np.ndarray  # (F, S) bool: the value comes from the spline
    missing: np.ndarray  # (F, S) bool: no measured frame near enough to fill from


# Below this confidence (register: fit x under-water share x exposure) a measured angle is filled
# like a flagged one: a foot skimming the surface where the segmentation lost it fits half on
# background (confidence ~0.3) and its angle is the prior's guess. Measured on the rendered scenes
# (make bench-register): front crawl feet 11.1° / 5.4° -> 2.4° / 2.7° RMSE, nothing else worse.
MIN_CONFIDENCE = 0.5
# ... unless the silhouette still pins the angle (register/pinned.py): eq. 7 rises, when the
# segment is turned 3°, by at least this share of a perfectly fitting rod's rise. An arm entering
# the water through its splash fits half its pixels and is placed within 1-3° (rise 0.6-2.3);
# the feet at the same confidence rise under 0.3.
MIN_PINNED = 0.5
# Segments whose frames hidden behind the body keep the registration's angle instead of the
# spline's. While a segment is hidden the tracker holds its joint angle (register.track,
# hold_hidden_joints), and for a forearm that is the elbow, which changes slowly through the pull:
# the far forearm, behind the hip at the end of its push, was then filled by a spline across the
# hidden stretch and the recovery after it, 50-110° off for a sixth of a second once a stroke on
# every demo recording. Forearms kept, three recordings (`scripts/demo_accuracy.py`): far forearm
# RMSE 16.2 / 21.6 / 25.4 -> 10.9 / 16.9 / 17.4°, nothing else changed; the whole far arm kept:
# its upper arm 9.2 / 9.8 -> 11.7 / 17.2°; the hand: mixed. The bench's renderings: no change.
HELD_WHEN_HIDDEN = ("elbow",)
# A pose whose root does not fit is lost as a whole: every joint hangs from the root, and a segment
# placed from a misplaced joint can fit part of its pixels where it lands. On one of 18 device
# recordings the swimmer's hip was placed 17 px above the surface for the first 45 frames
# (confidence 0.00-0.18), the trunk 35-50° off at confidence 0.6, a shank 2-33° off at 0.65-0.94;
# everywhere else, on the 18 recordings and the bench's renderings, the hip's confidence is 0.97
# or more (fitted) or, on recordings, over 0.4. Such frames are not measured.
ROOT_LOST_BELOW = 0.2
SMOOTH_MEASURED = True  # the spline's value at the measured frames too (see the module's docstring)
TIME_UNIT_HZ = 20.0  # the abscissa's unit for p: 1/20 s, the thesis's swimming samples (see the module's docstring)
# running: 1/60 s, half the thesis's 120 fps frame interval. A sprinter's foot turns 170° in a
# stride, so smoothing it as a swimmer's would cost (sprint feet 2.6 / 3.3 -> 4.1 / 4.6° RMSE at
# 1/30 s); but at 1/120 s the registration's frame-to-frame noise passed through. Measured on the
# bench's jog and sprint (make bench-register), 1/120 -> 1/60 s lowered every segment's RMSE in
# both: sprint hip 2.71 -> 2.53°, shanks 1.66 / 2.07 -> 1.36 / 1.89°, feet 2.75 / 3.66 -> 2.55 /
# 3.54°; jog hip 1.55 -> 1.37°, feet 2.24 / 3.77 -> 2.02 / 3.46° (1/50 s: sprint feet worse again).
TIME_UNIT_HZ_BY_PROFILE = {"running": 60.0}
# Before a segment's first measured frame and after its last there is nothing to interpolate
# between: the end value is held this long, and the frames beyond are missing, not filled. A
# front crawl arm turns some 200°/s; held through the last 46 frames of a demo recording (the
# near arm's recovery and entry as the swimmer left the view) the near forearm was 112-180° off.
MAX_END_HOLD_S = 0.1


def held_when_hidden(prof, joints: tuple = HELD_WHEN_HIDDEN) -> np.ndarray:
    """(S,) bool: the profile's segments whose hidden frames count as measured."""
    return np.array([s.joint.split("_")[0] in joints for s in prof.segments])


def not_measured(prof, *, theta, above_water, occluded, confidence, fit=None, under_water=None, pinned=None,
                 min_confidence: float = MIN_CONFIDENCE, min_pinned: float = MIN_PINNED,
                 held: tuple = HELD_WHEN_HIDDEN, root_lost_below: float = ROOT_LOST_BELOW) -> np.ndarray:
    """(F, S) the frames a segment's angle is filled in rather than taken from the registration:
    above water, hidden (but see HELD_WHEN_HIDDEN: their confidence then leaves the exposure out,
    when ``fit`` and ``under_water`` are given), low confidence and not pinned, or no angle; and
    every segment where the root's confidence is under ``root_lost_below`` (see ROOT_LOST_BELOW)."""
    root_lost = _root_confidence(prof, confidence) < root_lost_below
    occluded = np.asarray(occluded, bool)
    if held and fit is not None and under_water is not None:
        keep = held_when_hidden(prof, held)
        occluded = occluded & ~keep
        confidence = np.where(keep, np.clip(np.asarray(fit) * np.asarray(under_water), 0.0, 1.0), confidence)
    flagged = np.asarray(above_water, bool) | occluded | untrusted(confidence, pinned, min_confidence=min_confidence,
                                                                 min_pinned=min_pinned)
    return flagged | ~np.isfinite(theta) | root_lost[:, None]


def _root_confidence(prof, confidence) -> np.ndarray:
    """(F,) the root segment's confidence (the hip: every joint hangs from it)."""
    return np.asarray(confidence, float)[:, int(np.flatnonzero(prof.parent_index() < 0)[0])]


def untrusted(confidence: np.ndarray, pinned: np.ndarray | None = None, *, min_confidence: float = MIN_CONFIDENCE,
              min_pinned: float = MIN_PINNED) -> np.ndarray:
    """Measured angles to fill like flagged ones: low confidence, and not pinned by the outline."""
    low = confidence < min_confidence
    if pinned is not None and np.shape(pinned) == np.shape(confidence):
        low &= ~(np.nan_to_num(pinned, nan=-np.inf) >= min_pinned)
    return low


def measured_at_key_frame(flagged: np.ndarray, theta: np.ndarray, key_index: int | None) -> np.ndarray:
    """``flagged`` with the key frame's angles counted as measured, whatever its flags say.

    The model is made on the key frame: its segments' angles there are the model's own (the
    clicked joints, or the fitted template), and registration starts from them. A far forearm
    half behind the trunk there fits with low confidence and would be filled from frames around
    it, yet is right by construction (rendered front crawl, far forearm over the bench's three
    renderings 2.03 -> 1.56° RMSE, over nine 1.84 -> 1.65°; nothing else changed)."""
    out = np.array(flagged, bool, copy=True)
    if key_index is not None and 0 <= int(key_index) < len(out):
        out[int(key_index)] = ~np.isfinite(theta[int(key_index)])
    return out


def turning_segments(prof) -> list[int]:
    """Segments that turn whole circles one way: a swimmer's arms (upper arm, forearm, hand)."""
    if prof.name not in ("front_crawl", "butterfly"):
        return []
    return [i for i, n in enumerate(prof.names) if n.startswith(("upper_arm", "forearm", "hand"))]


def time_unit_hz(profile: str) -> float:
    """The abscissa's unit for ``p`` for a profile (1/Hz seconds)."""
    return TIME_UNIT_HZ_BY_PROFILE.get(profile, TIME_UNIT_HZ)


def fill_angles(theta: np.ndarray, flagged: np.ndarray, *, p: float = 0.8, smooth_measured: bool = SMOOTH_MEASURED,
                max_gap: int | None = None, fps: float | None = None, unit_hz: float = TIME_UNIT_HZ,
                turning: list[int] | None = None, max_end_hold: int | None = None) -> Filled:
    """Fill the flagged frames of every column of ``theta`` (F, S) from the others.

    Parameters
    ----------
    theta : (F, S) continuous angles (not wrapped: arms turn through whole circles).
    flagged : (F, S) bool, True where the angle was not measured (above water, occluded).
    p : csaps smoothing parameter in (0, 1]; 1 interpolates, 0 is the least-squares line.
    smooth_measured : the measured frames take the spline's value too (else they are kept).
    max_gap : longest run of flagged frames to fill (None: any); longer runs stay NaN and are
        reported as missing.
    max_end_hold : frames before the first measured frame and after the last that take its
        (smoothed) value (None: all of them); the ones further out stay NaN, reported as missing
        (the fill stage: :data:`MAX_END_HOLD_S`).
    turning : columns of segments that turn whole circles in one direction (front crawl and
        butterfly arms): across each gap their turns are re-counted (:func:`count_turns_across_gaps`).
    fps : the frame rate; ``p`` then applies to time in units of 1/``unit_hz`` s (None: frames;
        :func:`time_unit_hz` gives a profile's unit).
    """
    from csaps import csaps

    if not 0.0 < p <= 1.0:
        raise UserError(f"fill: smoothing parameter p = {p} must be in (0, 1] (the thesis uses 0.8)")
    theta = np.asarray(theta, float)
    flagged = np.asarray(flagged, bool) | ~np.isfinite(theta)
    if turning:
        theta = count_turns_across_gaps(theta, flagged, turning)
    F, S = theta.shape
    out = theta.copy()
    filled = np.zeros((F, S), bool)
    missing = np.zeros((F, S), bool)
    x = np.arange(F, dtype=float)
    if fps is not None:
        if not fps > 0:
            raise UserError(f"fill: frame rate {fps} must be positive")
        x *= float(unit_hz) / float(fps)
    for s in range(S):
        good = ~flagged[:, s]
        if good.sum() < 4:
            missing[:, s] = flagged[:, s]
            out[flagged[:, s], s] = np.nan
            continue
        spline = csaps(x[good], theta[good, s], smooth=p)
        est = spline(x)
        target = flagged[:, s].copy()
        # no extrapolation far beyond the measured range: keep the ends the spline can support
        lo, hi = x[good][0], x[good][-1]
        if max_gap is not None:
            runs = true_runs(target)
            for a, b in runs:
                if b - a > max_gap:
                    target[a:b] = False
                    missing[a:b, s] = True
                    out[a:b, s] = np.nan
        outside = (x < lo) | (x > hi)
        ends = est[good] if smooth_measured else theta[good, s]
        est[outside] = np.interp(x[outside], x[good], ends)  # hold the end values
        if max_end_hold is not None:
            first, last = np.flatnonzero(good)[[0, -1]]
            far = (np.arange(F) < first - max_end_hold) | (np.arange(F) > last + max_end_hold)
            target &= ~far
            missing[far, s] = True
            out[far, s] = np.nan
        out[target, s] = est[target]
        filled[target, s] = True
        if smooth_measured:
            out[good, s] = est[good]
    return Filled(out, filled, missing)


def count_turns_across_gaps(theta: np.ndarray, flagged: np.ndarray, columns: list[int]) -> np.ndarray:
    """Re-count whole turns across each gap of a segment that turns one way (a swimmer's arm).

    Above the water in the recovery (70 frames at 120 fps) the tracker's continuous angle is a
    guess; when the arm is found again its angle is right modulo 360°, but the turns counted in
    between may not be, and a spline through them swings the arm backward through the recovery
    (the stroke then reads slower than it is). Across each gap the angles after it are shifted
    by the whole turns that bring the jump nearest to what the arm's typical rate over the trial
    (the median frame-to-frame change of its measured angle) predicts for the gap's length.
    Wrapped angles do not change; a short gap, where the prediction is small, keeps its count.
    """
    out = np.array(theta, float, copy=True)
    F = len(out)
    for s in columns:
        good = ~flagged[:, s] & np.isfinite(out[:, s])
        both = good[1:] & good[:-1]
        if both.sum() < 10:
            continue
        rate = float(np.median(np.diff(out[:, s])[both]))
        for a, b in true_runs(~good):
            if a == 0 or b >= F:
                continue
            jump = out[b, s] - out[a - 1, s]
            k = np.round((rate * (b - a + 1) - jump) / 360.0)
            if k:
                out[b:, s] += 360.0 * k
    return out


def outliers(theta: np.ndarray, flagged: np.ndarray, *, window: int = 9, threshold_deg: float = 6.0) -> np.ndarray:
    """Frames whose angle leaves its neighbours' running median by more than ``threshold_deg``.

    A tracker that slips for a frame or two (a limb caught on a bubble, legs crossing) leaves a
    spike no limb can make at 60-120 frames per second; such frames are treated as not measured
    and filled like the rest. The median ignores already flagged frames.
    """
    from scipy.ndimage import median_filter

    th = np.where(flagged, np.nan, np.asarray(theta, float))
    out = np.zeros(th.shape, bool)
    for s in range(th.shape[1]):
        col = th[:, s]
        ok = np.isfinite(col)
        if ok.sum() < window:
            continue
        # the median of the measured neighbours: fill the gaps by interpolation first
        x = np.arange(len(col))
        filled = np.interp(x, x[ok], col[ok])
        med = median_filter(filled, size=window, mode="nearest")
        out[:, s] = ok & (np.abs(col - med) > threshold_deg)
    return out
