"""Stroke metrics, smoothing and cycles on motions whose values are known exactly."""

import numpy as np
import pytest

from poolcap.errors import UserError
from poolcap.kinematics import analysis, cycles, smoothing, synthetic


def _run(noise_px=0.0, **kw):
    method = kw.pop("smoothing", "butterworth")
    track, truth, dlt = synthetic.swim_track(noise_px=noise_px, seed=7, **kw)
    opts = analysis.Options(smoothing=method)
    return analysis.analyse(track, lambda p, size: dlt.reconstruct(p), opts), truth


@pytest.mark.parametrize("noise_px", [0.0, 1.5])
def test_front_crawl_metrics_match_the_known_motion(noise_px):
    res, truth = _run(noise_px)
    m = res.metrics
    assert m["cycles"] >= 3
    assert m["mean_speed_mps"] == pytest.approx(truth.speed_mps, rel=0.005)
    assert m["stroke_rate_cpm"] == pytest.approx(truth.stroke_rate_cpm, rel=0.005)
    assert m["stroke_length_m"] == pytest.approx(truth.stroke_length_m, rel=0.005)
    assert m["velocity_cv_pct"] == pytest.approx(truth.velocity_cv_pct, abs=0.5)
    assert m["kicks_per_cycle"] == pytest.approx(truth.kicks_per_cycle, abs=0.1)
    # the swimmer moves to the left of the image: found from the posture, filmed from the left
    assert m["direction_of_travel"] == "-x" and m["side_filmed"] == "left"
    # phases add up to the cycle
    T = 60 / truth.stroke_rate_cpm
    assert m["pull_r_s"] + m["recovery_r_s"] + m["entry_catch_r_s"] == pytest.approx(T, rel=0.01)
    # joint angles are those of the driven motion: the elbow bends up to 40 deg in the pull
    top = lambda j: np.percentile(res.joints[j], 99)  # noqa: E731 (noise widens the extremes)
    assert top("elbow_flexion_r") == pytest.approx(40, abs=1.5 + 3 * noise_px)
    assert top("hip_flexion_r") == pytest.approx(12, abs=2 + 3 * noise_px)


def test_swimming_the_other_way_gives_the_same_numbers():
    a, _ = _run(direction=-1)
    b, _ = _run(direction=+1)
    assert b.metrics["direction_of_travel"] == "+x"
    for k in ("mean_speed_mps", "stroke_rate_cpm", "velocity_cv_pct", "kicks_per_cycle", "pull_r_s"):
        assert a.metrics[k] == pytest.approx(b.metrics[k], rel=0.02, abs=0.02), k
    for j in a.joints:
        assert np.allclose(a.joints[j], b.joints[j], atol=0.05), j


def _with_registration_jitter(track, px, seed=3):
    """The whole body shifted by a smooth random jitter (the registration's root error: coloured,
    strongest at a few hertz), every joint alike."""
    from scipy import signal

    rng = np.random.default_rng(seed)
    sos = signal.butter(2, 12.0, fs=track.fps, output="sos")
    j = signal.sosfiltfilt(sos, rng.normal(0, 1, (track.n_frames, 2)), axis=0)
    j *= px / j.std(axis=0)
    track.proximal_uv = track.proximal_uv + j[:, None, :]
    track.distal_uv = track.distal_uv + j[:, None, :]
    return track


def test_a_swimmers_velocity_variation_survives_coloured_registration_error():
    track, truth, dlt = synthetic.swim_track(fps=120.0, seed=7)
    track = _with_registration_jitter(track, px=4.0)
    res = analysis.analyse(track, lambda p, size: dlt.reconstruct(p))
    m = res.metrics
    assert m["velocity_cv_pct"] == pytest.approx(truth.velocity_cv_pct, abs=3.0), m["com_velocity_smoothing"]
    assert m["com_velocity_smoothing"]["cutoff_rule"] == "6 x the stroke frequency"
    # the whitest residual lies above the jitter's band, where the variation reads 4 x the truth
    fc, _ = smoothing.auto_cutoff(res.com_m, track.fps, fmin=6 * truth.stroke_rate_cpm / 60)
    free = analysis.analyse(track, lambda p, size: dlt.reconstruct(p), analysis.Options(cutoff_hz=fc))
    assert fc > 15 and free.metrics["velocity_cv_pct"] > 2 * truth.velocity_cv_pct


def test_missing_frames_are_put_back_on_the_time_base():
    track, truth, dlt = synthetic.swim_track(fps=120.0, seed=7)
    keep = np.ones(track.n_frames, bool)
    keep[300:310] = False  # 83 ms not registered
    keep[600:602] = False  # two frames dropped
    cut = analysis.Track(track.profile, track.time_s[keep], track.angles_deg[keep], track.proximal_uv[keep],
                         track.distal_uv[keep], track.image_size)
    res = analysis.analyse(cut, lambda p, size: dlt.reconstruct(p))
    assert len(res.time_s) == track.n_frames and np.allclose(np.diff(res.time_s), 1 / 120.0)
    m = res.metrics
    assert m["mean_speed_mps"] == pytest.approx(truth.speed_mps, rel=0.005)
    assert m["velocity_cv_pct"] == pytest.approx(truth.velocity_cv_pct, abs=0.5)
    # a longer gap ends the stretch analysed: the longer side is kept
    keep[300:360] = False
    cut = analysis.Track(track.profile, track.time_s[keep], track.angles_deg[keep], track.proximal_uv[keep],
                         track.distal_uv[keep], track.image_size)
    res = analysis.analyse(cut, lambda p, size: dlt.reconstruct(p))
    assert res.time_s[0] == pytest.approx(track.time_s[360]) and res.time_s[-1] == pytest.approx(track.time_s[-1])


@pytest.mark.parametrize("fraction", [0.4, 0.5, 0.6])
def test_index_of_coordination(fraction):
    # a straight arm turning with the body at rest: propulsion lasts exactly the under-water part
    res, truth = _run(speed_mps=0.0, elbow_deg=0.0, underwater_fraction=fraction, left_lag_deg=10)
    assert res.metrics["index_of_coordination_pct"] == pytest.approx(truth.index_of_coordination_pct, abs=2.0)
    T = 60 / truth.stroke_rate_cpm
    assert res.metrics["pull_r_s"] == pytest.approx(fraction * T, abs=0.05)
    assert res.metrics["recovery_r_s"] == pytest.approx((1 - fraction) * T, abs=0.05)


def test_butterfly_two_kicks_and_spline_smoothing():
    res, truth = _run(profile="butterfly", kick_beats=4, stroke_rate_cpm=50, speed_mps=1.3, smoothing="spline")
    m = res.metrics
    assert truth.kicks_per_cycle == 2 and m["kicks_per_cycle"] == pytest.approx(2, abs=0.05)
    assert m["mean_speed_mps"] == pytest.approx(1.3, rel=0.005)
    assert m["stroke_rate_cpm"] == pytest.approx(50, rel=0.005)
    assert m["velocity_cv_pct"] == pytest.approx(truth.velocity_cv_pct, abs=0.5)
    assert "index_of_coordination_pct" not in m  # front crawl only
    assert m["com_velocity_smoothing"]["method"] == "spline"


def test_resampling_per_cycle():
    res, truth = _run()
    n101, n24 = res.per_cycle["n101"], res.per_cycle["n24"]
    C = res.metrics["cycles"]
    assert n101["knee_flexion_r"].shape == (C, 101) and n24["com_vx_mps"].shape == (C, 24)
    # 101 points include both ends: the last point of a cycle is the first of the next
    k = n101["hip_flexion_r"]
    assert np.allclose(k[:-1, -1], k[1:, 0], atol=1e-6)
    # a periodic motion looks the same in every cycle
    assert np.abs(n24["hip_flexion_r"] - n24["hip_flexion_r"][0]).max() < 0.2
    tau = cycles.tau(res.time_s, res.cycle_starts_s)
    assert np.nanmax(tau) < C and np.nanmin(tau) == pytest.approx(0, abs=0.01)


def test_auto_cutoff_recovers_a_noisy_signal_and_its_derivative():
    fs = 100.0
    t = np.arange(0, 6, 1 / fs)
    x = 1.5 * t + 0.05 * np.sin(2 * np.pi * 1.2 * t) + 0.02 * np.sin(2 * np.pi * 2.4 * t + 1)
    v = 1.5 + 0.05 * 2 * np.pi * 1.2 * np.cos(2 * np.pi * 1.2 * t) + 0.02 * 2 * np.pi * 2.4 * np.cos(2 * np.pi * 2.4 * t + 1)
    noisy = x + np.random.default_rng(0).normal(0, 0.005, len(t))
    s = smoothing.smooth(noisy, fs, min_cutoff_hz=1.0)
    assert 2.4 < s.cutoff_hz < 15
    inner = slice(30, -30)
    assert np.sqrt(np.mean((s.value - x)[inner] ** 2)) < 0.005  # better than the raw samples
    raw_v = np.gradient(noisy, 1 / fs)
    err = np.sqrt(np.mean((s.derivative - v)[inner] ** 2))
    assert err < 0.1 and err < 0.1 * np.sqrt(np.mean((raw_v - v)[inner] ** 2))
    with pytest.raises(UserError, match="gap filling"):
        smoothing.smooth(np.r_[noisy[:50], np.nan, noisy[51:]], fs)


def test_too_short_a_recording_is_a_clear_error():
    track, _, dlt = synthetic.swim_track(seconds=1.0)
    with pytest.raises(UserError, match="less than one full cycle|complete"):
        analysis.analyse(track, lambda p, size: dlt.reconstruct(p))


def test_rotation_period_survives_swapped_arms_and_missed_passages():
    from poolcap.kinematics import cycles

    t = np.arange(0, 8.0, 1 / 120)
    T = 1.6
    right = -360.0 * t / T  # one clockwise turn per cycle
    left = right + 180.0  # in opposition
    # the registration swaps the arms for a third of every cycle
    swapped = (t % T) > 0.6 * T
    r = np.where(swapped, left, right)
    l_ = np.where(swapped, right, left)
    assert abs(cycles.rotation_period(t, [r, l_]) - T) < 0.02
    # a single arm with the swaps looks like a half-cycle jump: the pair is what to use
    starts = np.array([0.0, T, 3 * T, 4 * T])  # the passage at 2T was missed
    filled = cycles.fill_missed_cycles(starts, T)
    assert np.allclose(filled, [0.0, T, 2 * T, 3 * T, 4 * T])
    assert np.allclose(cycles.fill_missed_cycles(starts, None), starts)


def _arms_in_opposition(seconds: float, period: float):
    """Times at 120 fps and two arms turning once a period, half a turn apart."""
    t = np.arange(0, seconds, 1 / 120)
    right = -360.0 * t / period
    return t, right, right + 180.0


def _lost_each_cycle(t, arm, period, seen_share):
    """``arm`` held where it was lost after the first ``seen_share`` of every cycle, and where."""
    lost = (t % period) > seen_share * period
    held = arm[np.searchsorted(t, (t // period) * period + seen_share * period).clip(0, len(t) - 1)]
    return np.where(lost, held, arm), lost


def test_rotation_period_survives_an_arm_lost_in_the_same_phase_of_every_cycle():
    from poolcap.kinematics import cycles

    T = 1.6
    t, right, left = _arms_in_opposition(8.0, T)
    # the far arm stuck where it was lost for 40 % of every cycle: the sum of the two angles then
    # repeats once per cycle, not twice, and alone would read half the stroke rate
    stuck, _ = _lost_each_cycle(t, left, T, 0.6)
    assert abs(cycles.rotation_period(t, [right, stuck]) - T) < 0.03


def test_rotation_period_leaves_out_the_gap_filled_frames():
    from poolcap.kinematics import cycles

    T = 1.7
    t, right, left = _arms_in_opposition(7.3, T)
    # the demo's recording: the far arm filled in 60 % of every cycle, the near arm lost (and
    # held where it was lost) for 3 s at a stretch; both flagged as filled
    l_, far_lost = _lost_each_cycle(t, left, T, 0.4)
    near_lost = (t > 2.0) & (t < 5.0)
    r = np.where(near_lost, right[np.searchsorted(t, 2.0)], right)
    assert abs(cycles.rotation_period(t, [r, l_], measured=[~near_lost, ~far_lost]) - T) < 0.03
    # every frame taken as measured, the held arm reads a period off by more than a quarter
    assert abs(cycles.rotation_period(t, [r, l_]) / T - 1) > 0.25
    # passages that cover a fraction of the trial are not its cycles
    assert not cycles.consistent(np.array([2.0, 2.0 + T]), T, span_s=7.3)
    assert cycles.consistent(np.array([0.5, 0.5 + T, 0.5 + 2 * T, 0.5 + 3 * T]), T, span_s=7.3)
    # one passage found in a trial of four periods (the arm lost for the rest) is not its cycles
    # either: the phase over the trial gives them
    assert not cycles.consistent(np.array([4.7]), T, span_s=7.3)
    assert cycles.consistent(np.array([0.4]), T, span_s=2.0)  # a trial of one period holds no more


def test_phase_locked_starts_follow_the_arm_and_ignore_a_lost_stretch():
    from poolcap.kinematics import cycles

    t = np.arange(0, 6.0, 1 / 120)
    T = 1.5
    arm = 40.0 - 360.0 * t / T  # passes 0° at t = 40/360 T and every T after
    lost = (t > 2.0) & (t < 2.8)
    arm = np.where(lost, arm + 150.0, arm)  # a stretch where the registration had it wrong
    starts = cycles.phase_locked_starts(t, arm, T)
    expect = 40.0 / 360.0 * T + T * np.arange(4)
    assert np.allclose(starts, expect, atol=0.03), starts
    assert cycles.consistent(starts, T) and not cycles.consistent(np.array([0.0, 1.5, 4.4]), T)
