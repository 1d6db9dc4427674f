"""Gap filling with the smoothing spline (thesis: csaps, p = 0.8)."""

import numpy as np
import pytest
from csaps import csaps

from poolcap.errors import UserError
from poolcap.fill import fill_angles


def test_fills_flagged_frames_from_the_measured_ones():
    x = np.arange(300.0)
    truth = np.column_stack([40 * np.sin(2 * np.pi * x / 120), -360 * x / 200])  # a kick, an arm turning
    flagged = np.zeros_like(truth, bool)
    flagged[100:130, 0] = True
    flagged[200:240, 1] = True  # the arm above the water for a third of a second
    theta = truth.copy()
    theta[flagged] = 999.0  # whatever registration said there is not used
    res = fill_angles(theta, flagged, smooth_measured=False)
    assert np.array_equal(res.filled, flagged)
    assert np.abs(res.theta[flagged[:, 0], 0] - truth[flagged[:, 0], 0]).max() < 3.0
    assert np.abs(res.theta[flagged[:, 1], 1] - truth[flagged[:, 1], 1]).max() < 1.0
    assert np.array_equal(res.theta[~flagged], theta[~flagged])  # measured values are kept


def test_same_spline_as_csaps_at_p():
    rng = np.random.default_rng(0)
    x = np.arange(120.0)
    y = np.column_stack([np.sin(x / 9) * 20 + rng.normal(0, 0.5, 120)])
    flagged = np.zeros((120, 1), bool)
    flagged[::7] = True
    for p in (0.8, 0.3):
        res = fill_angles(y, flagged, p=p, smooth_measured=False)
        ref = csaps(x[~flagged[:, 0]], y[~flagged[:, 0], 0], smooth=p)(x)
        inner = flagged[:, 0] & (x > 0) & (x < 119)  # beyond the measured ends the end value is held
        assert np.allclose(res.theta[inner, 0], ref[inner])
        assert res.theta[0, 0] == y[1, 0]
    res = fill_angles(y, flagged, p=0.8, smooth_measured=True)
    assert not np.allclose(res.theta[~flagged], y[~flagged])
    ref = csaps(x[~flagged[:, 0]], y[~flagged[:, 0], 0], smooth=0.8)(x)
    assert np.allclose(res.theta[1:-1, 0], ref[1:-1])  # the same spline, measured frames too
    assert np.array_equal(res.filled, flagged)  # ... but only the flagged ones count as filled


def test_smoothing_the_measured_frames_removes_noise_not_the_stroke():
    # the default: a registration's frame-to-frame noise (1.5°) on a front crawl arm's fast swing
    # (0.6 strokes/s, 120° peak to peak, up to 4°/frame at 120 fps): the smoothed angle is nearer
    # the truth, and the swing's amplitude is kept
    rng = np.random.default_rng(5)
    fps = 120.0
    t = np.arange(600) / fps
    truth = 60.0 * np.sin(2 * np.pi * 0.6 * t) + 40.0 * np.sin(2 * np.pi * 1.8 * t + 1.0)
    theta = (truth + rng.normal(0.0, 1.5, t.size))[:, None]
    flagged = np.zeros_like(theta, bool)
    flagged[300:330] = True
    res = fill_angles(theta, flagged, fps=fps)
    rms = lambda e: float(np.sqrt(np.mean(e ** 2)))
    m = ~flagged[:, 0]
    raw_err = rms(theta[m, 0] - truth[m])
    smooth_err = rms(res.theta[m, 0] - truth[m])
    assert smooth_err < 0.6 * raw_err, (smooth_err, raw_err)
    inner = slice(30, -30)  # away from the ends, which no spline sees beyond
    assert abs(np.ptp(res.theta[inner, 0]) - np.ptp(truth[inner])) < 0.02 * np.ptp(truth[inner])
    assert not res.filled[m, 0].any()
    kept = fill_angles(theta, flagged, fps=fps, smooth_measured=False)
    assert np.array_equal(kept.theta[m, 0], theta[m, 0])


def test_gaps_too_long_stay_missing_and_bad_p_is_refused():
    y = np.column_stack([np.linspace(0, 10, 100)])
    flagged = np.zeros((100, 1), bool)
    flagged[20:80] = True
    res = fill_angles(y, flagged, max_gap=30)
    assert res.missing[20:80, 0].all() and np.isnan(res.theta[20:80, 0]).all()
    with pytest.raises(UserError, match="p = 1.5"):
        fill_angles(y, flagged, p=1.5)


def test_smoothing_is_set_in_time_not_in_frames():
    # p applies to time in units of 1/20 s: at 20 fps that is the frame; at 120 fps the thesis's
    # 0.8 on frames would barely smooth, and the noisy ends of a gap would swing the spline
    rng = np.random.default_rng(3)
    fps = 120.0
    t = np.arange(480) / fps
    truth = 40.0 * np.sin(2 * np.pi * 0.6 * t)  # a limb's swing, 0.6 cycles/s
    theta = (truth + rng.normal(0.0, 1.5, t.size))[:, None]
    flagged = np.zeros_like(theta, bool)
    flagged[200:230] = True  # a quarter second lost
    per_frame = fill_angles(theta, flagged).theta[200:230, 0]
    in_time = fill_angles(theta, flagged, fps=fps).theta[200:230, 0]
    err_frames = np.abs(per_frame - truth[200:230]).max()
    err_time = np.abs(in_time - truth[200:230]).max()
    assert err_time < 2.0 < err_frames, (err_time, err_frames)
    # at 20 fps the unit is the frame: the same as no frame rate given
    assert np.allclose(fill_angles(theta, flagged, fps=20.0).theta, fill_angles(theta, flagged).theta)
    with pytest.raises(UserError, match="frame rate"):
        fill_angles(theta, flagged, fps=0.0)


def test_an_arm_keeps_turning_its_way_through_a_recovery_it_was_not_seen_in():
    from poolcap.fill import count_turns_across_gaps

    # an arm turning -3°/frame; above the water for 70 frames the tracker's count of turns went
    # wrong: found again, its angle is right modulo 360 but a turn short
    truth = -3.0 * np.arange(300.0)
    theta = truth.copy()
    theta[170:] += 360.0
    flagged = np.zeros(300, bool)
    flagged[100:170] = True
    fixed = count_turns_across_gaps(theta[:, None], flagged[:, None], [0])[:, 0]
    assert np.allclose(fixed[170:], truth[170:])
    filled = fill_angles(theta[:, None], flagged[:, None], turning=[0]).theta[:, 0]
    assert np.abs(filled - truth).max() < 1.0  # through the gap the arm turns on, not back
    # less than half a turn from the prediction is never touched: a re-placed arm's real jump stays
    theta2 = truth.copy()
    theta2[205:] += 100.0
    flagged2 = np.zeros(300, bool)
    flagged2[200:205] = True
    assert np.allclose(count_turns_across_gaps(theta2[:, None], flagged2[:, None], [0])[:, 0], theta2)


def test_the_key_frames_angles_count_as_measured():
    from poolcap.fill import measured_at_key_frame

    # a forearm flagged (low confidence) for nine frames around the key frame, where its angle is
    # the model's own: the spline passes through it instead of bridging the whole run
    fps = 120.0
    t = np.arange(240) / fps
    truth = 120.0 * np.sin(2 * np.pi * 0.6 * t) + 60.0 * np.sin(2 * np.pi * 1.8 * t)
    theta = truth[:, None].copy()
    flagged = np.zeros_like(theta, bool)
    k = 100
    flagged[k - 12:k + 13] = True
    theta[flagged] = np.nan  # nothing known there but the key frame
    theta[k, 0] = truth[k]
    kept = measured_at_key_frame(flagged, theta, k)
    assert not kept[k, 0] and kept[k - 12:k].all() and kept[k + 1:k + 13].all()
    assert flagged[k, 0]  # the input is not changed
    bridged = fill_angles(theta, flagged, fps=fps).theta[k, 0]
    anchored = fill_angles(theta, kept, fps=fps).theta[k, 0]
    assert abs(anchored - truth[k]) < 0.5 * abs(bridged - truth[k]), (anchored, bridged, truth[k])
    # a key frame without an angle stays flagged; no key frame changes nothing
    theta[k, 0] = np.nan
    assert measured_at_key_frame(flagged, theta, k)[k, 0]
    assert np.array_equal(measured_at_key_frame(flagged, theta, None), flagged)


def test_the_ends_are_held_only_briefly_then_missing():
    # an arm turning 200°/s at 120 fps, last seen 40 frames before the recording ends
    F = 200
    theta = (200.0 / 120.0 * np.arange(F))[:, None]
    flagged = np.zeros((F, 1), bool)
    flagged[:15] = True
    flagged[160:] = True
    res = fill_angles(theta, flagged, fps=120.0, max_end_hold=12)
    assert res.filled[3:15, 0].all() and res.filled[160:172, 0].all()  # held 12 frames either end
    assert np.isnan(res.theta[:3, 0]).all() and res.missing[:3, 0].all()
    assert np.isnan(res.theta[172:, 0]).all() and res.missing[172:, 0].all() and not res.filled[172:, 0].any()
    assert np.isfinite(res.theta[3:172, 0]).all()
    held = fill_angles(theta, flagged, fps=120.0)  # the default: every end frame held
    assert np.isfinite(held.theta).all() and abs(held.theta[-1, 0] - theta[159, 0]) < 1.0


def test_a_hidden_forearm_keeps_the_registrations_angle_other_hidden_segments_are_filled():
    from poolcap import body
    from poolcap.fill import not_measured

    prof = body.FRONT_CRAWL
    names = list(prof.names)
    F, S = 40, len(names)
    theta = np.zeros((F, S))
    above = np.zeros((F, S), bool)
    hidden = np.zeros((F, S), bool)
    fore, upper = names.index("forearm_l"), names.index("upper_arm_l")
    hidden[10:30, [fore, upper]] = True  # behind the hip at the end of the push
    exposed = np.where(hidden, 0.05, 1.0)
    fit = np.ones((F, S))
    uw = np.ones((F, S))
    conf = fit * uw * np.minimum(1.0, exposed / 0.5)  # as the registration computes it
    flagged = not_measured(prof, theta=theta, above_water=above, occluded=hidden, confidence=conf, fit=fit,
                           under_water=uw)
    assert not flagged[:, fore].any()  # the tracker held its elbow: kept
    assert flagged[10:30, upper].all() and not flagged[:10, upper].any()  # filled as before
    # the forearm's angle is still not taken where it is above water, or fits badly
    above[35:, fore] = True
    fit[5, fore] = 0.2
    flagged = not_measured(prof, theta=theta, above_water=above, occluded=hidden, confidence=conf, fit=fit,
                           under_water=uw)
    assert flagged[35:, fore].all() and flagged[5, fore] and not flagged[10:30, fore].any()
    # without the rule every hidden frame is filled, as the thesis does
    flagged = not_measured(prof, theta=theta, above_water=above, occluded=hidden, confidence=conf, fit=fit,
                           under_water=uw, held=())
    assert flagged[10:30, fore].all()


def test_a_pose_whose_root_does_not_fit_is_not_measured_at_all():
    from poolcap import body
    from poolcap.fill import fill_angles, not_measured

    prof = body.FRONT_CRAWL
    names = list(prof.names)
    F, S = 60, len(names)
    theta = np.tile(np.linspace(0.0, 30.0, S), (F, 1))
    conf = np.full((F, S), 0.9)
    hip, trunk = names.index("hip"), names.index("trunk")
    # the hip placed above the surface for the first 20 frames: the trunk hanging from it still
    # fits part of its pixels (0.6), 40° off
    conf[:20, hip] = 0.08
    conf[:20, trunk] = 0.6
    theta[:20, trunk] += 40.0
    kw = dict(theta=theta, above_water=np.zeros((F, S), bool), occluded=np.zeros((F, S), bool), confidence=conf)
    flagged = not_measured(prof, **kw)
    assert flagged[:20].all() and not flagged[20:].any()
    filled = fill_angles(theta, flagged, fps=120.0, max_end_hold=6)
    assert np.isnan(filled.theta[:14, trunk]).all() and filled.missing[:14].all()  # missing, not 40° off
    assert abs(filled.theta[16, trunk] - theta[30, trunk]) < 1.0  # the first fitted value held briefly
    # a root merely half under water (a hip near the surface) is no lost pose
    conf[:20, hip] = 0.45
    assert not not_measured(prof, **dict(kw, confidence=conf))[:, trunk].any()
    # and the rule can be turned off
    conf[:20, hip] = 0.08
    assert not not_measured(prof, **dict(kw, confidence=conf), root_lost_below=0.0)[:, trunk].any()
