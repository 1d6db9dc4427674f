"""The near arm tracked the other way in time too (register/twoway.py), on exact renderings."""

import numpy as np
import pytest

from poolcap import body
from poolcap.errors import UserError
from poolcap.register.pipeline import register_sequence
from poolcap.register.rig import Rig
from poolcap.register.track import Tracker, TrackParams
from poolcap.register.twoway import average_body_where_agreeing, average_where_agreeing, body_other_way, limbs_other_way

from test_register import FLY, H, W, template_model


def test_the_tracks_are_averaged_where_they_agree_and_the_main_one_kept_where_not():
    theta = np.array([[10.0, 100.0, -30.0, 5.0]])
    other = np.array([[14.0, 130.0, np.nan, 5.0 - 14.9]])
    out = average_where_agreeing(theta, other, agree_deg=15.0)
    assert out.tolist() == [[12.0, 100.0, -30.0, 5.0 - 7.45]]


def test_the_near_arm_is_the_limb_tracked_both_ways_by_default():
    prof = body.FRONT_CRAWL
    m, _ = template_model(prof, np.array([3, -2, -8, 190, 170, 160, 175, 178, 172, -20, -40, -50, -150, -170, -160],
                                         float))
    rig = Rig.from_model(m)
    names = lambda p: [prof.segments[t].name for t in Tracker(rig, (H, W), p).two_way_tops()]
    assert names(TrackParams()) == ["upper_arm_r"]  # rig.NEAR_SIDE: the right side faces the camera
    assert names(TrackParams(two_way="arms")) == ["upper_arm_r", "upper_arm_l"]
    assert sorted(names(TrackParams(two_way="limbs"))) == ["thigh_l", "thigh_r", "upper_arm_l", "upper_arm_r"]
    assert names(TrackParams(two_way="off")) == []
    assert [prof.segments[t].name for t in Tracker(Rig.from_model(m, near_side="l"), (H, W),
                                                   TrackParams(two_way="near_arm")).two_way_tops()] == ["upper_arm_l"]
    assert [rig.in_front(t) for t in Tracker(rig, (H, W), TrackParams(two_way="arms")).two_way_tops()] == [True, False]
    with pytest.raises(UserError, match="two_way = 'both'"):
        Tracker(rig, (H, W), TrackParams(two_way="both")).two_way_tops()


def _arm_turning(n=14, step=3.0):
    """A butterfly swimmer whose arm turns at ``step`` degrees a frame, everything else still."""
    prof = body.BUTTERFLY
    m, _ = template_model(prof, FLY)
    rig = Rig.from_model(m)
    r, t = rig.rest_pose()
    arm = [prof.index(x) for x in ("upper_arm", "forearm", "hand")]
    truth = np.repeat(t[None], n, 0)
    truth[:, arm] += step * np.arange(n)[:, None]
    sils = np.array([body.render_silhouette(prof, body.forward_kinematics(prof, r, truth[i], 200.0), 200.0, (H, W))
                     for i in range(n)])
    return m, rig, np.asarray(r, float), truth, sils, arm


def test_an_arm_tracked_from_the_end_finds_where_the_main_track_lagged():
    m, rig, r, truth, sils, arm = _arm_turning()
    n = len(truth)
    theta = truth.copy()
    theta[3:9, arm] -= 6.0  # the main track lagging behind the arm, as where the silhouette hides it
    root = np.repeat(r[None], n, 0)
    tr = Tracker(rig, (H, W))
    other = limbs_other_way(tr, sils, lambda i: np.ones((H, W), bool), root, theta, key=0, tops=tr.two_way_tops())
    rest = [i for i in range(rig.n) if i not in arm]
    assert np.array_equal(other[:, rest], theta[:, rest])  # the rest of the body is held
    ua_fa, hand = arm[:2], arm[2]
    err = np.abs(other - truth)[1:]
    assert err[:, ua_fa].max() < 2.0 and err[:, hand].max() < 6.0, (other - truth)[:, arm].round(1)
    mixed = average_where_agreeing(theta, other)
    # the 6° lag halved, give or take the tracker's precision
    assert np.abs(mixed[3:9, ua_fa] - truth[3:9, ua_fa]).max() < 4.0
    assert np.abs(mixed[3:9, ua_fa] - truth[3:9, ua_fa]).mean() < 3.3


def test_the_pipeline_changes_only_the_near_arm():
    m, rig, r, truth, sils, arm = _arm_turning(n=10)
    valid = np.ones((H, W), bool)
    one = register_sequence(sils, valid, m, params={"two_way": "off"})
    two = register_sequence(sils, valid, m, params={"two_way": "near_arm"})  # butterfly's default is "body"
    rest = [i for i in range(rig.n) if i not in arm]
    assert np.array_equal(one.theta[:, rest], two.theta[:, rest])
    err = np.abs(two.theta[:, arm] - truth[:, arm])
    assert err[:, :2].max() < 3.0 and err[:, 2].max() < 5.0, err.round(1)  # upper arm, forearm; the small hand
    # statistics follow the averaged pose: every frame is fully under water and on the silhouette here
    assert np.allclose(two.under_water, 1.0) and two.fit[:, arm].min() > 0.9


def _combined(theta, other, valid, sils, rig):
    from poolcap.register.twoway import combine

    tr = Tracker(rig, (H, W))
    root = np.repeat(np.asarray(rig.rest_pose()[0], float)[None], len(theta), 0)
    return combine(tr, sils, lambda i: valid, root, theta, other, tr.two_way_tops())


def test_where_the_tracks_disagree_the_limb_comes_whole_from_the_one_eq7_prefers():
    m, rig, r, truth, sils, arm = _arm_turning(n=8)
    valid = np.ones((H, W), bool)
    lost = truth.copy()
    lost[2:6, arm] += np.array([40.0, 25.0, 30.0])  # an arm lost for four frames
    out = _combined(lost, truth, valid, sils, rig)  # the main track lost it: the other way's arm
    assert np.array_equal(out[2:6, arm], truth[2:6, arm])
    out = _combined(truth, lost, valid, sils, rig)  # the other way lost it: the main track's
    assert np.array_equal(out, truth)


def test_a_mean_that_fits_worse_than_one_of_the_tracks_gives_way_to_that_track():
    # the main track 10° off, the other way right: within the agreement, but their mean is 5° off
    # the arm's pixels, and eq. 7 says so
    from poolcap.register.twoway import combine

    m, rig, r, truth, sils, arm = _arm_turning(n=8)
    valid = np.ones((H, W), bool)
    off = truth.copy()
    off[2:6, arm] += 10.0
    tr = Tracker(rig, (H, W))
    root = np.repeat(np.asarray(r, float)[None], len(truth), 0)
    args = (tr, sils, lambda i: valid, root, off, truth, tr.two_way_tops())
    out = combine(*args)
    assert np.array_equal(out[2:6, arm], truth[2:6, arm])
    assert np.array_equal(out, truth)  # elsewhere the two tracks are one
    kept_mean = combine(*args, mean_margin_px=None)
    assert np.allclose(kept_mean[2:6, arm], truth[2:6, arm] + 5.0)
    # a margin wider than what the 5° cost keeps the mean too
    e_mean, e_right = tr.objectives(sils[3], valid, r, kept_mean[3], truth[3])
    assert e_mean > e_right
    assert np.allclose(combine(*args, mean_margin_px=e_mean - e_right + 1.0)[3, arm], truth[3, arm] + 5.0)


def test_an_arm_above_the_surface_is_not_chosen_by_eq7():
    # eq. 7 counts nothing above the surface: an arm there is no evidence against one that is
    # under water, however little of either the silhouette shows
    m, rig, r, truth, sils, arm = _arm_turning(n=6)
    up = truth.copy()
    up[:, arm] = truth[:, arm] + 90.0  # the arm raised above the head
    sils_up = np.array([body.render_silhouette(body.BUTTERFLY, body.forward_kinematics(body.BUTTERFLY, r, up[i], 200.0),
                                               200.0, (H, W)) for i in range(len(up))])
    J = Tracker(rig, (H, W)).joints(r, up[0])
    valid = np.ones((H, W), bool)
    valid[:int(J[arm[0], 1]) - 10] = False  # the surface just above the shoulder: the raised arm mostly above it
    wrong = truth.copy()
    wrong[:, arm] += 40.0  # under water, where the silhouette has no arm
    out = _combined(wrong, up, valid, sils_up, rig)
    tr = Tracker(rig, (H, W))
    from poolcap.register.track import cost_map

    e_wrong, e_up = (tr.objective(cost_map(sils_up[3], valid), r, t) for t in (wrong[3], up[3]))
    assert e_up < e_wrong - 15.0  # eq. 7 would take the raised arm
    assert np.array_equal(out, wrong)  # but it is above water: the main track stays


def test_a_limb_not_averaged_keeps_the_main_track_where_the_two_agree():
    from poolcap.register.twoway import combine

    m, rig, r, truth, sils, arm = _arm_turning(n=5)
    tr = Tracker(rig, (H, W))
    root = np.repeat(r[None], len(truth), 0)
    near = truth.copy()
    near[:, arm] += 4.0  # within the agreement: a lag, not a loss
    valid_of = lambda i: np.ones((H, W), bool)
    tops = tr.two_way_tops()
    averaged = combine(tr, sils, valid_of, root, near, truth, tops, mean_margin_px=None)  # the mean as it is
    assert np.allclose(averaged[:, arm], truth[:, arm] + 2.0)
    kept = combine(tr, sils, valid_of, root, near, truth, tops, averaged=[])
    assert np.array_equal(kept, near)


def test_a_runner_and_a_butterfly_swimmer_are_tracked_both_ways_whole_a_front_crawler_by_the_near_arm():
    crawl = np.array([3, -2, -8, 190, 170, 160, 175, 178, 172, -20, -40, -50, -150, -170, -160], float)
    for prof, angles, want in ((body.RUNNING, RUN, "body"), (body.BUTTERFLY, FLY, "body"),
                               (body.FRONT_CRAWL, crawl, "near_arm")):
        rig = Rig.from_model(template_model(prof, angles)[0])
        assert Tracker(rig, (H, W)).p.two_way == want
        assert Tracker(rig, (H, W), TrackParams(two_way="off")).p.two_way == "off"


def test_whole_poses_are_averaged_where_every_angle_and_the_root_agree():
    root = np.array([[100.0, 50.0], [100.0, 50.0], [100.0, 50.0]])
    theta = np.array([[90.0, 10.0], [90.0, 10.0], [90.0, 10.0]])
    other_root = root + np.array([[2.0, 0.0], [2.0, 0.0], [9.0, 0.0]])
    other = theta + np.array([[4.0, -2.0], [4.0, -20.0], [4.0, -2.0]])
    r, t, agree = average_body_where_agreeing(root, theta, other_root, other, agree_deg=15.0, agree_px=5.0)
    assert agree.tolist() == [True, False, False]  # frame 1: one angle apart; frame 2: the roots apart
    assert r.tolist() == [[101.0, 50.0], [100.0, 50.0], [100.0, 50.0]]
    assert t.tolist() == [[92.0, 9.0], [90.0, 10.0], [90.0, 10.0]]


# a runner at mid-stance (body.py convention, facing +u): hip, hat, right leg, left leg
RUN = np.array([95, 84, -60, -100, -10, -110, -135, -45], float)


def _runner_swinging_a_leg(n: int, tilt_deg: float = 0.0):
    """A runner whose right leg swings 2° a frame and whose pelvis tilts by up to ``tilt_deg``
    and back, rendered exactly: (profile, tracker, truth angles, roots, silhouettes)."""
    prof = body.RUNNING
    m, _ = template_model(prof, RUN)
    rig = Rig.from_model(m)
    r0, t0 = rig.rest_pose()
    truth = np.repeat(t0[None], n, 0)
    truth[:, prof.index("hip")] += tilt_deg * np.sin(np.linspace(0.0, np.pi, n))
    truth[:, [prof.index("thigh_r"), prof.index("shank_r")]] += 2.0 * np.arange(n)[:, None]
    tr = Tracker(rig, (H, W))
    roots = np.array([tr.joints(r0, truth[0])[rig.root]] * n)
    sils = np.array([body.render_silhouette(prof, body.forward_kinematics(prof, roots[i], truth[i], 200.0), 200.0, (H, W))
                     for i in range(n)])
    return prof, tr, truth, roots, sils


def test_the_body_tracked_from_the_end_halves_a_pelvis_the_main_track_turned_too_far():
    prof, tr, truth, roots, sils = _runner_swinging_a_leg(12, tilt_deg=6.0)
    hip = prof.index("hip")
    main = truth.copy()
    main[3:9, hip] += 6.0  # the main track settled 6° off in the hip's flat valley
    valid_of = lambda i: np.ones((H, W), bool)
    other_root, other = body_other_way(tr, sils, valid_of, roots, main, key=0)
    assert np.array_equal(other[0], main[0])  # the key frame is the model's own
    err = np.abs(other - truth)
    # on exact renderings too the pelvis is the least certain angle (eq. 7 is nearly flat in it)
    assert err[:, hip].max() < 2.5 and err.max() < 4.0, (other - truth).round(1)
    assert np.abs(other_root - roots).max() < 1.0
    _, mixed, agree = average_body_where_agreeing(roots, main, other_root, other, agree_deg=15.0, agree_px=6.0)
    assert agree[1:].all()
    off = np.abs(mixed[3:9, hip] - truth[3:9, hip])
    assert off.max() < 4.0 and off.mean() < 3.5, off.round(1)  # 6° halved, give or take the tracker


def test_a_whole_mean_pose_that_fits_worse_gives_way_to_the_track_that_fits():
    # the main track's pelvis 8° off in a stretch, the other way's right: within the agreement,
    # so averaged; the mean pose fits worse than the other-way pose and gives way to it, frame
    # by frame, while frames where both tracks are one keep their (equal) mean
    from poolcap.register.twoway import body_mean_only_where_it_fits

    prof, tr, truth, roots, sils = _runner_swinging_a_leg(8)
    hip = prof.index("hip")
    main = truth.copy()
    main[2:6, hip] += 8.0
    valid_of = lambda i: np.ones((H, W), bool)
    mean_root, mean_theta, agree = average_body_where_agreeing(roots, main, roots.copy(), truth.copy(),
                                                               agree_deg=15.0, agree_px=6.0)
    assert agree.all() and np.allclose(mean_theta[2:6, hip], truth[2:6, hip] + 4.0)
    changed = body_mean_only_where_it_fits(tr, sils, valid_of, roots, main, roots.copy(), truth.copy(), mean_root,
                                           mean_theta, agree, margin_px=0.0)
    assert changed == 4
    assert np.array_equal(mean_theta, truth) and np.array_equal(mean_root, roots)
    # with the margin wide open, the mean stays
    _, kept, _ = average_body_where_agreeing(roots, main, roots.copy(), truth.copy(), agree_deg=15.0, agree_px=6.0)
    assert body_mean_only_where_it_fits(tr, sils, valid_of, roots, main, roots.copy(), truth.copy(), roots.copy(),
                                        kept, agree, margin_px=1e9) == 0
    assert np.allclose(kept[2:6, hip], truth[2:6, hip] + 4.0)
