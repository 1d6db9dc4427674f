"""Both legs with the thighs exchanged (register/knees.py), on exact renderings."""

import numpy as np

from poolcap import body
from poolcap.register import knees
from poolcap.register.rig import Rig
from poolcap.register.track import Tracker, TrackParams

from test_register import FLY, H, W, template_model

PROF = body.FRONT_CRAWL
# the key frame: the legs apart in a kick, the arms in opposition
KEY = np.array([3, -2, -8, 205, 185, 175, 165, 170, 165, -20, -40, -50, -150, -170, -160], float)
# the frame registered: the kick further on
TRUE = KEY + np.array([0, 0, 0, 3, -5, -4, -2, 6, 5, 0, 0, 0, 0, 0, 0], float)
LEGS = [PROF.index(s) for s in ("thigh_r", "shank_r", "thigh_l", "shank_l")]


def _scene():
    m, _ = template_model(PROF, KEY)
    rig = Rig.from_model(m)
    root, _ = rig.rest_pose()
    sil = body.render_silhouette(PROF, body.forward_kinematics(PROF, root, TRUE, 200.0), 200.0, (H, W))
    tr = Tracker(rig, (H, W), TrackParams(knee_exchange=True))
    _, _, cost, root = tr._frame(sil, np.ones((H, W), bool), root)
    return rig, tr, cost, root


def _knees_exchanged(tr, root):
    """TRUE with each thigh at the other's angle and each shank from there to its own ankle."""
    wrong = TRUE.copy()
    a, b = PROF.index("thigh_r"), PROF.index("thigh_l")
    wrong[a], wrong[b] = TRUE[b], TRUE[a]
    ankles = tr.joints(root, TRUE)
    for side in "rl":
        shank, foot = PROF.index(f"shank_{side}"), PROF.index(f"foot_{side}")
        tries = np.arange(TRUE[shank] - 60.0, TRUE[shank] + 60.0, 0.1)
        miss = []
        for t in tries:
            wrong[shank] = t
            miss.append(np.linalg.norm(tr.joints(root, wrong)[foot] - ankles[foot]))
        wrong[shank] = tries[int(np.argmin(miss))]
    return wrong


def test_legs_with_the_knees_exchanged_are_put_right():
    rig, tr, cost, root = _scene()
    wrong = _knees_exchanged(tr, root)
    assert np.abs(wrong - TRUE)[LEGS].min() > 10.0  # every thigh and shank off
    cand, gain = knees.exchanged_knees(tr, cost, root, wrong, knees.leg_pair(rig))
    assert np.abs(cand - TRUE)[LEGS].max() < 2.0, (cand - TRUE)[LEGS].round(1)
    assert gain > 100.0  # pixels of eq. 7 over the same re-aim without the exchange


def test_legs_in_place_are_not_exchanged_whole():
    rig, tr, cost, root = _scene()
    # from the true pose the exchange can only move each ankle to the other's place: refused
    _, gain = knees.exchanged_knees(tr, cost, root, TRUE, knees.leg_pair(rig))
    assert gain == float("-inf")


def test_it_is_on_for_capsule_legs_only_and_needs_two_legs():
    m, _ = template_model(PROF, KEY)
    rig = Rig.from_model(m)
    assert knees.leg_pair(rig) == (PROF.index("thigh_r"), PROF.index("thigh_l"))
    # a model whose maker did not say its legs are alike (split from a silhouette, drawn by hand)
    assert Tracker(rig, (H, W)).p.knee_exchange is None and not Tracker(rig, (H, W))._knee_exchange
    m.notes["shapes"] = "silhouette"
    assert not Tracker(Rig.from_model(m), (H, W))._knee_exchange
    m.notes["shapes"] = "template"  # the profile's capsules: right and left legs alike
    assert Tracker(Rig.from_model(m), (H, W))._knee_exchange
    assert not Tracker(Rig.from_model(m), (H, W), TrackParams(knee_exchange=False))._knee_exchange
    m.notes["shapes"] = "silhouette"
    assert Tracker(Rig.from_model(m), (H, W), TrackParams(knee_exchange=True))._knee_exchange
    fly, _ = template_model(body.BUTTERFLY, FLY)
    assert knees.leg_pair(Rig.from_model(fly)) is None
