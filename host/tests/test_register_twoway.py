"""The near arm tracked the other way in time too (register/twoway.py), on exact renderings."""

import numpy as np
import pytest

from poolcap import body
from poolcap.errors import UserError
from poolcap.register.pipeline import register_sequence
from poolcap.register.rig import Rig
from poolcap.register.track import Tracker, TrackParams
from poolcap.register.twoway import average_where_agreeing, limbs_other_way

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
    assert [prof.segments[t].name for t in Tracker(Rig.from_model(m, near_side="l"), (H, W)).two_way_tops()] == [
        "upper_arm_l"]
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
    two = register_sequence(sils, valid, m)
    rest = [i for i in range(rig.n) if i not in arm]
    assert np.array_equal(one.theta[:, rest], two.theta[:, rest])
    assert np.abs(two.theta[:, arm] - truth[:, arm]).max() < 3.0
    # statistics follow the averaged pose: every frame is fully under water and on the silhouette here
    assert np.allclose(two.under_water, 1.0) and two.fit[:, arm].min() > 0.9
