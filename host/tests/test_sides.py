"""Right/left identification by continuity (thesis 2.2.4)."""

import numpy as np

from poolcap import body
from poolcap.register.evaluate import count_swaps
from poolcap.sides import identify, limb_pairs


def crossing_legs(n=200):
    prof = body.FRONT_CRAWL
    t = np.arange(n) / 120.0
    th = np.zeros((n, 15))
    for side, off in (("r", 0.0), ("l", np.pi)):
        x = 2 * np.pi * 1.8 * t + off
        th[:, prof.index(f"thigh_{side}")] = 183 + 12 * np.sin(x)
        th[:, prof.index(f"shank_{side}")] = 170 + 22 * np.sin(x - 1.2)
        th[:, prof.index(f"foot_{side}")] = 165 + 10 * np.sin(x - 2.4)
        th[:, prof.index(f"upper_arm_{side}")] = -200 * t - (0 if side == "r" else 180)
    return prof, th


def test_limb_pairs_follow_the_chain():
    prof = body.FRONT_CRAWL
    pairs = limb_pairs(prof)
    assert [[prof.names[i] for i in r] for r, _ in pairs] == [["thigh_r", "shank_r", "foot_r"],
                                                             ["upper_arm_r", "forearm_r", "hand_r"]]
    assert limb_pairs(body.BUTTERFLY) == []


def test_labels_exchanged_at_crossings_are_put_back():
    prof, truth = crossing_legs()
    est = truth.copy()
    R, L = limb_pairs(prof)[0]
    # a registration that loses the labels each time the legs cross (where the thighs meet)
    cross = np.nonzero(np.diff(np.sign(truth[:, R[0]] - truth[:, L[0]])))[0]
    assert len(cross) >= 3
    swapped = np.zeros(len(truth), bool)
    for c in cross[::2]:
        swapped[c + 1:] = ~swapped[c + 1:]
    est[np.ix_(swapped, R + L)] = truth[np.ix_(swapped, L + R)]
    seen = np.ones_like(est, bool)
    mask = np.ones_like(est, bool)
    assert count_swaps(est, truth, prof.names, mask) > 20
    fixed, sw = identify(est, seen, prof, key_index=0)
    assert count_swaps(fixed, truth, prof.names, mask) == 0
    assert np.allclose(fixed, truth)


def test_unseen_frames_keep_the_labels_and_the_key_frame_anchors_them():
    prof, truth = crossing_legs()
    seen = np.ones_like(truth, bool)
    seen[50:90] = False
    fixed, sw = identify(truth, seen, prof, key_index=120)
    assert not sw.any()  # correct labels stay as they are, forward and backward of the key frame
    assert np.allclose(fixed, truth)


def test_thighs_that_bounced_off_each_other_are_crossed_back():
    from poolcap.sides import untangle_crossings

    prof, truth = crossing_legs(n=240)
    R, L = limb_pairs(prof)[0]
    r, l_ = R[0], L[0]
    rng = np.random.default_rng(4)
    est = truth + rng.normal(0, 0.4, truth.shape)  # the registration's jitter
    # a registration that made the thighs bounce at the second crossing and keep the other's
    # thigh until the fourth: the shanks stayed on their own legs
    cross = np.nonzero(np.diff(np.sign(truth[:, r] - truth[:, l_])))[0]
    a, b = cross[1] + 1, cross[3] + 1
    est[a:b, r], est[a:b, l_] = est[a:b, l_].copy(), est[a:b, r].copy()
    seen = np.ones_like(est, bool)
    seen[:, l_] = rng.random(len(est)) < 0.5  # the far thigh mostly behind the near one
    fixed, crossed = untangle_crossings(est, seen, prof, key_index=0)
    assert crossed[a + 3:b - 3, 0].all() and not crossed[:a - 3, 0].any() and not crossed[b + 3:, 0].any()
    err = np.abs(fixed[:, [r, l_]] - truth[:, [r, l_]])
    assert np.percentile(err, 95) < 2.0, np.percentile(err, 95)
    assert np.array_equal(fixed[:, R[1:] + L[1:]], est[:, R[1:] + L[1:]])  # the shanks and feet untouched
    # legs that crossed as they should are left alone, key frame before or after
    for key in (0, 200):
        same, crossed = untangle_crossings(truth + rng.normal(0, 0.4, truth.shape), seen, prof, key_index=key)
        assert not crossed.any()
