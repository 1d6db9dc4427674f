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


def test_a_lost_arm_that_jumps_past_the_other_does_not_exchange_the_labels():
    # front crawl arms 150° apart, the far one measured with the registration's frame-to-frame
    # noise; the near one lost for 30 frames, turned half round (past the far arm's angle), then
    # found again. Keeping and exchanging the labels then cost nearly the same, and the far arm's
    # noise tipped the thesis's rule into exchanging them for the rest of the recording.
    prof = body.FRONT_CRAWL
    t = np.arange(240) / 60.0
    truth = np.zeros((240, 15))
    for side, off in (("r", 0.0), ("l", 150.0)):
        ua = -216 * t - off  # 36 strokes/min
        truth[:, prof.index(f"upper_arm_{side}")] = ua
        truth[:, prof.index(f"forearm_{side}")] = ua - 30
        truth[:, prof.index(f"hand_{side}")] = ua - 40
    R, L = limb_pairs(prof)[1]
    est = truth + np.random.default_rng(0).normal(0, 1.5, truth.shape)
    est[100:130, R] = truth[100:130, R] - 180
    seen = np.ones_like(est, bool)
    _, sw_thesis = identify(est, seen, prof, key_index=0, continue_deg=np.inf)
    assert sw_thesis[130:, 1].all()  # the failure, without the rule
    _, sw = identify(est, seen, prof, key_index=0)
    assert not sw[:, 1].any()  # (the legs here are noise about one angle: not looked at)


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


def test_a_long_exchange_is_left_as_registered():
    # One decision at a touch point changes the labels all the way to the sequence's end: a wrong
    # one exchanged correct thighs over 296 frames of a demo recording. Bounces last until a
    # later crossing; an exchange longer than max_frames is not one, and is left alone.
    from poolcap.sides import untangle_crossings

    prof, truth = crossing_legs(n=240)
    R, L = limb_pairs(prof)[0]
    r, l_ = R[0], L[0]
    rng = np.random.default_rng(5)
    est = truth + rng.normal(0, 0.4, truth.shape)
    cross = np.nonzero(np.diff(np.sign(truth[:, r] - truth[:, l_])))[0]
    a, b = cross[1] + 1, cross[7] + 1  # 166 frames, five crossings
    est[a:b, r], est[a:b, l_] = est[a:b, l_].copy(), est[a:b, r].copy()
    seen = np.ones_like(est, bool)
    _, crossed = untangle_crossings(est, seen, prof, key_index=0)
    assert not crossed.any()
    _, crossed = untangle_crossings(est, seen, prof, key_index=0, max_frames=200)
    assert crossed[a + 3:b - 3, 0].all()  # the limit is what decided


def test_shanks_that_bounced_are_crossed_back_with_the_thighs_right():
    from poolcap.sides import relabel, untangle_limbs

    # a demo recording: the thighs right, the shanks exchanged at every other crossing of the
    # flutter kick (each label on the other shank for half a kick), for two seconds
    prof, truth = crossing_legs(n=240)
    R, L = limb_pairs(prof)[0]
    rng = np.random.default_rng(6)
    est = truth + rng.normal(0, 0.4, truth.shape)
    s_r, s_l = R[1], L[1]
    cross = np.nonzero(np.diff(np.sign(truth[:, s_r] - truth[:, s_l])))[0]
    assert len(cross) >= 6
    bounced = np.zeros(len(est), bool)
    for a, b in zip(cross[1::4] + 1, cross[2::4] + 1):
        bounced[a:b] = True
    est[bounced, s_r], est[bounced, s_l] = est[bounced, s_l].copy(), est[bounced, s_r].copy()
    seen = np.ones_like(est, bool)
    flags = np.zeros_like(est, bool)
    flags[bounced, s_r] = True  # a per-segment array that must follow the labels
    moved = []

    def follow(crossed, level):
        nonlocal flags
        moved.append(level)
        flags = relabel(flags, crossed, prof, level=level)

    fixed, crossed = untangle_limbs(est, lambda th: seen, prof, key_index=0, follow=follow)
    assert moved == [0, 1] and crossed.shape == (len(est), 2, 2)
    assert not crossed[:, 0, 0].any()  # the thighs were right
    near = np.zeros(len(est), bool)  # a label changes at the touch point, a frame either side
    for c in cross:
        near[max(0, c - 2):c + 3] = True
    assert np.array_equal(crossed[~near, 0, 1], bounced[~near])  # the shanks put back, and only them
    assert np.percentile(np.abs(fixed[:, [s_r, s_l]] - truth[:, [s_r, s_l]]), 95) < 2.0
    assert flags[bounced & ~near, s_l].all() and not flags[bounced & ~near, s_r].any()  # the flag moved with its shank
    assert np.array_equal(fixed[:, [R[2], L[2]]], est[:, [R[2], L[2]]])  # the feet are not untangled


def test_arms_are_left_to_the_whole_limb_identification():
    # front crawl arms turn the same way round, half a turn apart: where their forearms' angles
    # meet, the slopes are alike and the crossing test can choose wrong (a demo recording: the
    # forearms exchanged for 155 frames). The same bounce that is put back on the thighs is left
    # on the arms (the whole-limb identification is theirs).
    from poolcap import sides

    prof, truth = crossing_legs(n=240)
    (R, L), (AR, AL) = limb_pairs(prof)
    est = truth.copy()
    est[:, AR[1]], est[:, AL[1]] = truth[:, R[0]] - 180, truth[:, L[0]] - 180  # forearms swinging as the thighs
    cross = np.nonzero(np.diff(np.sign(est[:, R[0]] - est[:, L[0]])))[0]
    a, b = cross[1] + 1, cross[3] + 1
    bounced = est.copy()
    for r, l_ in ((R[0], L[0]), (AR[1], AL[1])):
        bounced[a:b, r], bounced[a:b, l_] = est[a:b, l_].copy(), est[a:b, r].copy()
    seen = np.ones_like(est, bool)
    fixed, crossed = sides.untangle_crossings(bounced, seen, prof, key_index=0, level=0)
    assert crossed[a + 3:b - 3, 0].all()  # the thighs put back
    fixed, crossed = sides.untangle_crossings(bounced, seen, prof, key_index=0, level=1)
    assert not crossed[:, 1].any() and np.array_equal(fixed[:, [AR[1], AL[1]]], bounced[:, [AR[1], AL[1]]])
    saved = sides.UNTANGLED_LIMBS
    try:  # with the arms untangled too, the same forearms would have been exchanged
        sides.UNTANGLED_LIMBS = ("thigh", "upper_arm")
        _, crossed = sides.untangle_crossings(bounced, seen, prof, key_index=0, level=1)
        assert crossed[a + 3:b - 3, 1].all()
    finally:
        sides.UNTANGLED_LIMBS = saved
