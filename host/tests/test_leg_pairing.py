"""Which shank goes with which thigh, from the kick's coordination (poolcap.leg_pairing)."""

import numpy as np

from poolcap import body
from poolcap.leg_pairing import pair_legs
from poolcap.sides import limb_pairs
from test_sides import crossing_legs


def kicking_legs(n=480, noise=0.5, seed=0):
    """A flutter kick at 1.8 Hz, 120 fps, the legs half a cycle apart, the shank lagging its
    thigh (``test_sides.crossing_legs``), measured with the registration's jitter."""
    prof, th = crossing_legs(n)
    return prof, th, th + np.random.default_rng(seed).normal(0, noise, th.shape)


def slipped(prof, truth, est, level, a_near, b_near):
    """``est`` with the two segments at ``level`` exchanged between their crossings nearest the
    frames given: the registration can only slip where they meet."""
    R, L = limb_pairs(prof)[0]
    r, l_ = R[level], L[level]
    cross = np.nonzero(np.diff(np.sign(truth[:, r] - truth[:, l_])))[0] + 1
    a, b = (int(cross[np.argmin(np.abs(cross - x))]) for x in (a_near, b_near))
    out = est.copy()
    out[a:b, r], out[a:b, l_] = est[a:b, l_], est[a:b, r]
    return out, a, b


def test_shanks_exchanged_for_longer_than_the_crossing_test_mends_are_put_back():
    prof, truth, est = kicking_legs()
    bad, a, b = slipped(prof, truth, est, 1, 150, 420)  # 270 frames: longer than untangle's 120
    seen = np.ones_like(bad, bool)
    seen[:, prof.index("thigh_l")] = False  # the far thigh behind the near one
    fixed, ex = pair_legs(bad, seen, prof, key_index=0, fps=120.0)
    assert ex[a + 5:b - 5, 0, 1].all() and not ex[:a - 5, 0, 1].any() and not ex[b + 5:, 0, 1].any()
    assert not ex[:, 0, 0].any()  # the thighs were right: left alone
    assert not ex[:, 1].any()  # the arms are not this module's
    R, L = limb_pairs(prof)[0]
    assert np.percentile(np.abs(fixed[:, [R[1], L[1]]] - truth[:, [R[1], L[1]]]), 95) < 2.0


def test_frames_without_angles_are_not_seen_and_the_rest_is_still_put_back():
    prof, truth, est = kicking_legs(seed=4)
    bad, a, b = slipped(prof, truth, est, 1, 150, 420)
    bad[300:310] = np.nan  # frames the registration left out
    fixed, ex = pair_legs(bad, np.ones_like(bad, bool), prof, key_index=0, fps=120.0)
    assert ex[a + 5:b - 5, 0, 1].all() and not ex[:a - 5].any() and not ex[b + 5:].any()
    assert np.isnan(fixed[300:310]).all()


def test_feet_on_the_other_legs_shanks_are_put_back():
    prof, truth, est = kicking_legs(seed=5)
    bad, a, b = slipped(prof, truth, est, 2, 150, 420)
    fixed, ex = pair_legs(bad, np.ones_like(bad, bool), prof, key_index=0, fps=120.0)
    assert ex[a + 5:b - 5, 0, 2].all() and not ex[:, 0, :2].any()
    R, L = limb_pairs(prof)[0]
    assert np.percentile(np.abs(fixed[:, [R[2], L[2]]] - truth[:, [R[2], L[2]]]), 95) < 2.0


def test_thighs_exchanged_alone_are_put_back_at_the_thighs():
    prof, truth, est = kicking_legs(seed=1)
    bad, a, b = slipped(prof, truth, est, 0, 100, 380)
    fixed, ex = pair_legs(bad, np.ones_like(bad, bool), prof, key_index=479, fps=120.0)
    assert ex[a + 5:b - 5, 0, 0].all() and not ex[:, 0, 1].any()
    R, L = limb_pairs(prof)[0]
    assert np.percentile(np.abs(fixed[:, [R[0], L[0]]] - truth[:, [R[0], L[0]]]), 95) < 2.0


def test_legs_in_place_and_legs_without_a_kick_to_learn_are_left_alone():
    prof, truth, est = kicking_legs(seed=2)
    fixed, ex = pair_legs(est, np.ones_like(est, bool), prof, key_index=240, fps=120.0)
    assert not ex.any() and np.array_equal(fixed, est)
    # shanks that do not follow their thighs near the key frame (noise): nothing to lean on
    rng = np.random.default_rng(3)
    R, L = limb_pairs(prof)[0]
    est[:, [R[1], L[1]]] = 170 + rng.normal(0, 10, (len(est), 2))
    fixed, ex = pair_legs(est, np.ones_like(est, bool), prof, key_index=240, fps=120.0)
    assert not ex.any()
    assert pair_legs(est, np.ones((len(est), 9), bool), body.BUTTERFLY, key_index=0, fps=120.0)[1].size == 0
    # a session shorter than one comparison window (the bench's 12 PSO frames) comes back as it is
    short, ex = pair_legs(est[:12], np.ones((12, 15), bool), prof, key_index=0, fps=120.0)
    assert ex.shape == (12, 2, 3) and not ex.any() and np.array_equal(short, est[:12])
