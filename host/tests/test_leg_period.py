"""Right and left legs from the kick's period (poolcap.leg_period)."""

import numpy as np

from poolcap import body
from poolcap.leg_pairing import pair_legs
from poolcap.leg_period import kick_period, relabel_by_period
from poolcap.sides import limb_pairs
from poolcap.sides_stage import right_left
from test_leg_pairing import kicking_legs


def exchanged_whole(prof, truth, est, a_near, b_near=None):
    """``est`` with the legs exchanged whole (thigh, shank and foot), each segment from its own
    crossing nearest ``a_near`` to the one nearest ``b_near`` (None: to the end): bounces the
    registration never undid (it can only slip where the two segments meet, so without a jump).
    Returns the frames where the thighs are exchanged."""
    R, L = limb_pairs(prof)[0]
    out = est.copy()
    spans = []
    for r, l_ in zip(R, L):
        cross = np.nonzero(np.diff(np.sign(truth[:, r] - truth[:, l_])))[0] + 1
        a = int(cross[np.argmin(np.abs(cross - a_near))])
        b = len(est) if b_near is None else int(cross[np.argmin(np.abs(cross - b_near))])
        out[a:b, r], out[a:b, l_] = est[a:b, l_], est[a:b, r]
        spans.append((a, b))
    return out, spans


def test_legs_exchanged_whole_for_hundreds_of_frames_are_put_back():
    prof, truth, est = kicking_legs(n=720)
    bad, spans = exchanged_whole(prof, truth, est, 200, 500)
    seen = np.ones_like(bad, bool)
    # the crossing test and the pairing do not see it: each leg is whole, its slopes continue
    _, paired = pair_legs(bad, seen, prof, key_index=0, fps=120.0)
    assert not paired.any()
    fixed, ex = relabel_by_period(bad, seen, prof, key_index=0, fps=120.0)
    for level, (a, b) in enumerate(spans):
        assert ex[a + 3:b - 3, 0, level].all(), level
        assert not ex[:a - 3, 0, level].any() and not ex[b + 3:, 0, level].any(), level
    assert not ex[:, 1].any()  # the arms turn, they do not kick
    R, L = limb_pairs(prof)[0]
    assert np.percentile(np.abs(fixed[:, R + L] - truth[:, R + L]), 95) < 2.0


def test_a_stretch_running_to_the_end_is_put_back_and_the_key_frame_decides():
    prof, truth, est = kicking_legs(n=600)
    bad, spans = exchanged_whole(prof, truth, est, 300)
    a = spans[0][0]
    seen = np.ones_like(bad, bool)
    _, ex = relabel_by_period(bad, seen, prof, key_index=50, fps=120.0)
    assert ex[a + 3:, 0, 0].all() and not ex[:a - 3, 0, 0].any()
    # with the key frame in the exchanged stretch, its labels are the given ones: the rest is exchanged
    _, ex = relabel_by_period(bad, seen, prof, key_index=500, fps=120.0)
    assert ex[:a - 3, 0, 0].all() and not ex[a + 3:, 0, 0].any()


def test_feet_too_noisy_to_repeat_follow_their_shanks():
    # a leg exchanged whole, its feet measured so badly that their own period says nothing (a
    # foot skimming the surface): on their own they stay exchanged; following the level above,
    # they go back with their shanks
    prof, truth, est = kicking_legs(n=720)
    bad, spans = exchanged_whole(prof, truth, est, 200, 500)
    R, L = limb_pairs(prof)[0]
    feet = [R[2], L[2]]
    bad[:, feet] += np.random.default_rng(1).normal(0, 10.0, (len(bad), 2))
    seen = np.ones_like(bad, bool)
    _, alone = relabel_by_period(bad, seen, prof, key_index=0, fps=120.0, follow_parent=())
    assert not alone[:, 0, 2].any()
    fixed, ex = relabel_by_period(bad, seen, prof, key_index=0, fps=120.0, follow_parent=(2,))
    assert np.array_equal(ex[:, 0, 2], ex[:, 0, 1]) and ex[:, 0, 1].sum() > 250
    inner = slice(max(a for a, _ in spans) + 3, min(b for _, b in spans) - 3)
    err = np.abs(fixed[inner][:, feet] - (truth[inner][:, feet]))
    assert np.median(err) < 10.0  # the noise's, not the other foot's half a cycle away
    assert np.median(np.abs(bad[inner][:, feet] - truth[inner][:, feet])) > np.median(err) + 5.0


def test_the_stage_chain_mends_a_leg_exchanged_whole():
    prof, truth, est = kicking_legs(n=720)
    bad, _ = exchanged_whole(prof, truth, est, 200, 500)
    R, L = limb_pairs(prof)[0]
    seen_of = lambda th: np.isfinite(th)  # noqa: E731
    for on, worst in ((False, 20.0), (True, 2.0)):
        th, _, _ = right_left(bad, seen_of, prof, key_index=0, fps=120.0, follow=lambda ex, level: None,
                              params={"leg_period": on})
        err = np.percentile(np.abs(th[:, R + L] - truth[:, R + L]), 95)
        assert (err > worst) if not on else (err < worst), (on, err)


def test_legs_in_place_are_left_alone_though_the_kick_drifts():
    prof, truth, _ = kicking_legs(n=720)
    n = len(truth)
    # the kick slows from 2.0 to 1.6 Hz and its swing grows, with the registration's jitter
    t = np.arange(n) / 120.0
    phase = 2 * np.pi * np.cumsum(np.linspace(2.0, 1.6, n)) / 120.0
    est = truth.copy()
    for side, off in (("r", 0.0), ("l", np.pi)):
        swing = 1.0 + 0.3 * t / t[-1]
        est[:, prof.index(f"thigh_{side}")] = 183 + 12 * swing * np.sin(phase + off)
        est[:, prof.index(f"shank_{side}")] = 170 + 22 * swing * np.sin(phase + off - 1.2)
        est[:, prof.index(f"foot_{side}")] = 165 + 10 * swing * np.sin(phase + off - 2.4)
    est += np.random.default_rng(3).normal(0, 1.0, est.shape)
    fixed, ex = relabel_by_period(est, np.ones_like(est, bool), prof, key_index=360, fps=120.0)
    assert not ex.any()
    np.testing.assert_array_equal(fixed, est)


def test_no_period_no_change():
    prof = body.FRONT_CRAWL
    rng = np.random.default_rng(1)
    # legs wandering without a rhythm (a glide, a start): nothing to compare a cycle later
    est = 180 + np.cumsum(rng.normal(0, 1.0, (480, 15)), axis=0)
    T, strength = kick_period(est[:, prof.index("thigh_r")], est[:, prof.index("thigh_l")],
                              np.ones(480, bool), 120.0)
    fixed, ex = relabel_by_period(est, np.ones_like(est, bool), prof, key_index=0, fps=120.0)
    assert not ex.any() and strength < 0.5
    np.testing.assert_array_equal(fixed, est)
    # too short for two cycles, and the butterfly's one leg
    _, ex = relabel_by_period(est[:60], np.ones((60, 15), bool), prof, key_index=0, fps=120.0)
    assert not ex.any()
    fly = np.zeros((300, len(body.BUTTERFLY.segments)))
    _, ex = relabel_by_period(fly, np.ones_like(fly, bool), body.BUTTERFLY, key_index=0, fps=120.0)
    assert ex.shape == (300, 0, 3)


def test_unseen_frames_neither_decide_nor_break_it():
    prof, truth, est = kicking_legs(n=720)
    bad, spans = exchanged_whole(prof, truth, est, 200, 500)
    (a, b) = spans[1]
    seen = np.ones_like(bad, bool)
    R, L = limb_pairs(prof)[0]
    bad[600:650, R[2]] = np.nan  # a foot lost in the splash
    seen[600:650, R[2]] = False
    seen[:, L[0]] = False  # the far thigh behind the near one throughout
    fixed, ex = relabel_by_period(bad, seen, prof, key_index=0, fps=120.0)
    assert ex[a + 3:b - 3, 0, 1].all() and not ex[b + 3:, 0, 1].any()
    assert np.isnan(fixed[600:650, R[2]]).all()


def test_the_period_is_the_kicks():
    prof, truth, est = kicking_legs(n=480)
    T, strength = kick_period(est[:, prof.index("thigh_r")], est[:, prof.index("thigh_l")], np.ones(480, bool), 120.0)
    assert abs(T - 120.0 / 1.8) <= 1 and strength > 0.9
