"""The near arm tracked the other way in time too, and the two tracks averaged where they agree.

The tracker is causal: each frame starts from the last one's pose. Where the silhouette says
little about a limb, the prediction decides and the limb lags behind its true motion. The near
arm at the end of its push lies over the trunk: only a stub of forearm shows between the trunk's
outline and the surface, and the tracked upper arm stalls there for ten frames, 8-9° behind
(the forearm 11-15° the other way), while eq. 7 cannot tell the two poses apart (within ±40 px
of each other on a rendered front crawl). Tracked the other way in time the arm comes into such
a stretch from its other side and errs the other way, as a causal filter run backward lags
backward; the mean of the two tracks cancels most of the lag (zero phase, as ``filtfilt`` does).

So after the main pass the arm alone is tracked from the sequence's ends toward the key frame
(:meth:`.track.Tracker.fit_limbs`: the same chain searches as a frame's sweeps, the rest of the
body held at the main track), and where a segment's two angles agree within ``agree_deg`` the
registration takes their mean, unless eq. 7 prefers one of the two tracks to it (``MEAN_MARGIN_PX``:
on most frames it does). Where they disagree more, one track lost the arm: it is taken
whole from the other-way track where eq. 7 prefers that by ``gain_px`` (the lost-limb search's
own margin), both poses have it mostly under water and it does not lie on the other arm; else
the main track stays (it has the lost-limb search, the other-way track has not).

Measured (throw-away loops over ``register_sequence`` and the bench's finishing, the same code):
front crawl, 18 renderings, mean RMSE, main track -> mean where agreeing -> and eq. 7 where not:
near upper arm 1.82 -> 1.68 -> 1.63°, near forearm 2.34 -> 1.97 -> 1.84°, near hand 4.82 -> 4.67
-> 4.62°. Three demo recordings (``scripts/demo_accuracy.py``), RMSE: near upper arm 17.0 / 15.8 /
13.4 -> 16.7 / 15.8 / 13.4 -> 16.6 / 15.8 / 13.4°, near forearm 18.9 / 22.4 / 23.6 -> 18.2 / 22.4 /
23.4 -> 18.1 / 22.4 / 23.2°, near hand 36.0 / 30.6 / 16.3 -> 36.0 / 30.6 / 16.5 -> 36.0 / 30.6 /
8.7°; nothing else changes. Eq. 7 deciding without the under-water test, or at 3 px: the
renderings a little better still (near forearm 1.82°), but on the demo recordings the near upper
arm 13.4 -> 17.7-18.0° in one and 15.8 -> 18.7° in another (an arm above the surface costs what
one lying over the trunk does). It costs a tenth of the tracker's CPU (x1.10-1.13, timed within
the same runs).
Which limbs (``TrackParams.two_way``). Only a limb in front of the body is averaged: a far limb
inside the body's outline is hidden behind the trunk, where the tracker holds its elbow and the
fill keeps the registration's forearm angle (averaged too, the far arm measured worse: 18
renderings, forearm 1.60 -> 1.71°, hand 3.26 -> 3.36°). The far arm tracked both ways with the eq. 7
choice alone ("arms"): 18 renderings far upper arm 1.83 -> 1.69°, forearm 1.60 -> 1.58°, hand
3.26 -> 2.51°; three demo recordings far hand 21.3 / 22.9 / 27.5 -> 19.7 / 18.2 / 26.4°, forearm
10.9 / 16.9 / 17.4 -> 11.1 / 17.6 / 16.7°; but 5-7 % more CPU (``make bench-register`` then read
fps_default=122, first runs 115, against the 120 target on a slow hour), so it is not the
default. The legs too ("limbs") helped on the renderings (nine: feet 2.39 / 2.91 -> 2.19 /
2.76°, averaged) but not on the demo recordings (near thigh 4.3 / 3.5 / 3.4 -> 4.6 / 3.3 / 3.9°,
far foot 4.9 -> 5.5° in one) and doubled the cost.
Tried and left out (near forearm over 18 renderings, against 1.97° for the mean): the smoother
of the two tracks per stretch instead of their mean 2.15°; one sweep a frame for the other-way
track 2.08°, and without its elbow slide 2.67° (the slide is what finds the arm there);
agreement within 10° or 20°: 2.10° either; weights moving from the main track at the key frame
to the other-way one at the ends 1.90° (within the spread); no search where the other-way
prediction is within 1-4° of the main track (to save time; nine renderings, against 1.97°
there): 2.07-2.29°.
"""

from __future__ import annotations

import numpy as np

AGREE_DEG = 15.0
GAIN_PX = 15.0  # as the lost-limb search's recover_gain_px
# Where the two tracks agree, their mean is kept unless eq. 7 of the limb at the mean is worse by
# more than this (pixels) than at one of the two tracks, which then gives the limb whole. The mean
# of two poses is no fit of its own: where one track erred by 10° and the other by 1°, the mean
# erred by 5° and left a forearm hanging below the body off its pixels (frame 90 of the third
# rendering: eq. 7 999 px at the mean, 819 at the main track). Nine front crawl renderings, mean
# RMSE, mean alone -> this at 60 / 30 / 15 / 0 px: near forearm 2.02 -> 1.93 / 1.88 / 1.84 /
# 1.82°, near upper arm 1.68 -> 1.66 / 1.57 / 1.57 / 1.57°, near hand 4.46 -> 4.43 / 4.39 / 4.26 /
# 3.93°; nothing else changes (only the near arm is averaged). At 0 px the mean gives way on most
# frames where the two agree (182 of 199 and 149 of 167 on two renderings): what is kept is, frame
# by frame, the track that fits, the mean only where eq. 7 cannot tell. The check costs 0.26 ms a
# frame (3 % of the tracker's CPU), counted in the frames' time.
MEAN_MARGIN_PX = 0.0
# The whole body tracked both ways (``two_way = "body"``, a runner's default): a frame takes the mean
# of the two poses only where the two roots are also this close, as a share of the athlete's
# height (a few pixels: two poses agreeing in every angle but placed apart are not one pose).
AGREE_HEIGHT_SHARE = 0.03


def limbs_other_way(eng, sils, valid_of, root: np.ndarray, theta: np.ndarray, key: int, tops) -> np.ndarray:
    """The limbs ``tops`` (and what hangs from them) tracked from the sequence's ends toward frame
    ``key``, starting from the main track's pose at each end, the rest of the body held at
    ``theta`` (F, S); returns the angles (F, S), the other segments' copied from ``theta``. A frame
    without a pose ends the stretch."""
    F = len(theta)
    out = np.array(theta, float)
    members = np.zeros(theta.shape[1], bool)
    for t in tops:
        members[list(eng.rig.subtrees[t])] = True
    damping = eng.p.velocity_damping
    for start, step in ((F - 1, -1), (0, 1)):
        if start == key or not np.all(np.isfinite(theta[start])):
            continue
        t1 = out[start].copy()
        t0 = t1.copy()
        for i in range(start + step, key, step):
            if not (np.all(np.isfinite(theta[i])) and np.all(np.isfinite(root[i]))):
                break
            pred = theta[i].copy()
            pred[members] = t1[members] + damping * (t1[members] - t0[members])
            new = eng.fit_limbs(sils[i], valid_of(i), root[i], theta[i], pred, tops, omega=t1 - t0)
            out[i, members] = new[members]
            t0, t1 = t1, out[i].copy()
    return out


def combine(eng, sils, valid_of, root: np.ndarray, theta: np.ndarray, other: np.ndarray, tops,
            agree_deg: float = AGREE_DEG, gain_px: float = GAIN_PX, averaged=None,
            mean_margin_px: float | None = MEAN_MARGIN_PX) -> np.ndarray:
    """The registration from the main track ``theta`` and the other-way one ``other`` (F, S) of
    the limbs ``tops``. For the limbs in ``averaged`` (default: all of them), each segment's mean
    where the two agree within ``agree_deg`` (:func:`average_where_agreeing`); the others keep the
    main track there, and a limb whose mean fits worse by eq. 7 than one of the two tracks by more
    than ``mean_margin_px`` comes whole from that track (:func:`mean_only_where_it_fits`; None:
    the mean stays). Where a limb's two tracks disagree more, one of them lost it, and the limb
    is taken whole from the other-way track if eq. 7 prefers it by ``gain_px``, both poses have
    the limb mostly under water (above it eq. 7 counts nothing: an arm in the air costs what one
    over the trunk does) and it does not lie on the other arm (as :mod:`.retrace` refuses); else
    from the main track."""
    averaged = list(tops) if averaged is None else list(averaged)
    mean_cols = np.zeros(theta.shape[1], bool)
    for t in averaged:
        mean_cols[list(eng.rig.subtrees[t])] = True
    out = np.where(mean_cols, average_where_agreeing(theta, other, agree_deg), theta)
    below = eng.p.above_water_below
    for top in tops:
        limb = np.array(sorted(int(m) for m in eng.rig.subtrees[top]))
        d = other[:, limb] - theta[:, limb]
        apart = np.any(np.isfinite(d) & (np.abs(d) >= agree_deg), axis=1) & np.all(np.isfinite(other[:, limb]), axis=1)
        for i in np.flatnonzero(apart):
            x = theta[i].copy()
            x[limb] = other[i, limb]
            e_main, e_other = eng.objectives(sils[i], valid_of(i), root[i], theta[i], x)
            if not e_other < e_main - gain_px:
                continue
            sil = np.ascontiguousarray(sils[i], dtype=np.bool_)
            valid = np.ascontiguousarray(valid_of(i), dtype=np.bool_)
            stats = (eng.stats(sil, valid, root[i], t) for t in (theta[i], x))  # eq. 7 is known: the shares only
            if not all(st[limb, 1].sum() >= below * st[limb, 0].sum() for st in stats):
                continue
            if not eng.lies_on_partner(sils[i], valid_of(i), root[i], x, top):
                out[i, limb] = other[i, limb]
    if mean_margin_px is not None:
        for top in averaged:
            mean_only_where_it_fits(eng, sils, valid_of, root, theta, other, out, top, mean_margin_px)
    return out


def track_preferred_to_mean(e_main: float, e_other: float, e_mean: float, margin_px: float) -> int | None:
    """Which track replaces the two tracks' mean, by eq. 7 of the three poses: 0 the main track,
    1 the other-way one (ties go to the main track), None where the mean fits within
    ``margin_px`` of the better of them."""
    if e_mean > min(e_main, e_other) + margin_px:
        return 0 if e_main <= e_other else 1
    return None


def mean_only_where_it_fits(eng, sils, valid_of, root, theta, other, out, top: int, margin_px: float) -> int:
    """In ``out`` (F, S, changed in place), the limb ``top`` where it holds the two tracks' mean:
    replaced by the main track's (``theta``) or the other-way track's limb where eq. 7 at the mean
    exceeds the better of theirs by more than ``margin_px`` (ties keep the main track). Returns
    how many frames changed."""
    limb = np.array(sorted(int(m) for m in eng.rig.subtrees[top]))
    changed = 0
    for i in range(len(theta)):
        mean_limb = out[i, limb]
        if (not np.all(np.isfinite(mean_limb)) or not np.all(np.isfinite(other[i, limb]))
                or np.array_equal(mean_limb, theta[i, limb]) or np.array_equal(mean_limb, other[i, limb])):
            continue  # not a mean here
        main, alt, mean = theta[i].copy(), theta[i].copy(), theta[i].copy()
        alt[limb], mean[limb] = other[i, limb], mean_limb
        e_main, e_alt, e_mean = eng.objectives(sils[i], valid_of(i), root[i], main, alt, mean)
        pick = track_preferred_to_mean(e_main, e_alt, e_mean, margin_px)
        if pick is not None:
            out[i, limb] = (main, alt)[pick][limb]
            changed += 1
    return changed


def average_where_agreeing(theta: np.ndarray, other: np.ndarray, agree_deg: float = AGREE_DEG) -> np.ndarray:
    """Per frame and segment the mean of the two tracks where they agree within ``agree_deg``,
    else ``theta``'s angle."""
    d = other - theta
    agree = np.isfinite(d) & (np.abs(d) < agree_deg)
    return np.where(agree, theta + 0.5 * np.where(agree, d, 0.0), theta)


def body_other_way(eng, sils, valid_of, root: np.ndarray, theta: np.ndarray, key: int):
    """The whole body tracked from the sequence's ends toward frame ``key`` (every frame's full
    search, :meth:`.track.Tracker.step`), starting from the main track's pose at each end; returns
    the roots (F, 2) and angles (F, S), the main track's where nothing was tracked (the key frame,
    and beyond a frame without a pose)."""
    F = len(theta)
    out_root, out = np.array(root, float), np.array(theta, float)
    for start, step in ((F - 1, -1), (0, 1)):
        if start == key or not (np.all(np.isfinite(theta[start])) and np.all(np.isfinite(root[start]))):
            continue
        eng.reset(root[start], theta[start])
        for i in range(start + step, key, step):
            if not (np.all(np.isfinite(theta[i])) and np.all(np.isfinite(root[i]))):
                break
            res = eng.step(sils[i], valid_of(i))
            out_root[i], out[i] = res.root_uv, res.theta
    return out_root, out


def poses_agree(root, theta, other_root, other, agree_deg: float, agree_px: float) -> np.ndarray:
    """(F,) where every angle of the two tracks agrees within ``agree_deg`` and the roots within
    ``agree_px``."""
    d = np.abs(other - theta)
    agree = np.all(np.isfinite(d) & (d < agree_deg), axis=1)
    return agree & np.all(np.isfinite(other_root), axis=1) & (np.hypot(*(other_root - root).T) < agree_px)


def body_mean_only_where_it_fits(eng, sils, valid_of, root, theta, other_root, other, mean_root, mean_theta,
                                 frames, margin_px: float) -> int:
    """The whole-body form of :func:`mean_only_where_it_fits`: at each of ``frames`` the mean pose
    (``mean_root``, ``mean_theta``, changed in place) is replaced by the main track's or the
    other-way track's pose where eq. 7 of either, each at its own root, is lower than the mean's
    by more than ``margin_px`` (ties keep the main track). Returns how many frames changed.

    Measured (throw-away loops over the same code), mean RMSE over the renderings, mean alone ->
    this at 0 px: three sprints hip 0.96 -> 0.85° (lowest ICC 0.969 -> 0.974), feet 1.76 / 2.73 ->
    1.71 / 2.81°, shanks 0.71 / 0.86 -> 0.59 / 0.80°; three jogs hip 0.82 -> 0.84°, near foot 2.34
    -> 1.80°, thighs and shanks 0.47-0.89 -> 0.50-0.79°; nine butterfly hip 1.58 -> 1.44°, trunk
    0.71 -> 0.61°, forearm 1.34 -> 1.29°, hand 2.46 -> 2.65°. The mean gave way on 85-95 % of the
    frames where the two agreed. The three poses share one cost map (0.12 against 0.18 ms a frame
    for three). Eq. 7 weighs the whole body, so a pose with better legs can bring
    a worse pelvis: on an exact eight-frame rendering of a runner (test_register_phases.py) one
    frame's hip went 1.3 -> 3.2° off, the RMS over the segments 0.62 -> 0.81°."""
    changed = 0
    for i in np.flatnonzero(frames):
        e_main, e_other, e_mean = eng.objectives_at(
            sils[i], valid_of(i), [(root[i], theta[i]), (other_root[i], other[i]), (mean_root[i], mean_theta[i])])
        pick = track_preferred_to_mean(e_main, e_other, e_mean, margin_px)
        if pick is not None:
            mean_root[i], mean_theta[i] = ((root[i], theta[i]), (other_root[i], other[i]))[pick]
            changed += 1
    return changed


def average_body_where_agreeing(root, theta, other_root, other, agree_deg: float, agree_px: float):
    """Per frame the mean pose of the two tracks where they agree (:func:`poses_agree`); else the
    main track's pose. Returns (root, theta, which frames)."""
    agree = poses_agree(root, theta, other_root, other, agree_deg, agree_px)
    root_out, theta_out = np.array(root, float), np.array(theta, float)
    root_out[agree] = 0.5 * (root[agree] + other_root[agree])
    theta_out[agree] = 0.5 * (theta[agree] + other[agree])
    return root_out, theta_out, agree
