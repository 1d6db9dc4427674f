"""A low-confidence angle the silhouette still pins is kept; one resting on nothing is filled."""

import numpy as np

from poolcap import body
from poolcap.fill import untrusted
from poolcap.model.joints import capsule_masks
from poolcap.model.labels import model_from_masks
from poolcap.register.pinned import pinned
from poolcap.register.rig import Rig

H, W = 360, 640
FLY = np.array([2, -4, -10, 190, 170, 175, -60, -80, -85], float)


def _rig():
    h = 200.0
    ch = body.forward_kinematics(body.BUTTERFLY, (300.0, 180.0), FLY, h)
    masks = capsule_masks(body.BUTTERFLY, ch.proximal, ch.distal, h, (H, W))
    m = model_from_masks(body.BUTTERFLY, masks, proximal=ch.proximal, distal=ch.distal, height_px=h, caps=False)
    return Rig.from_model(m)


def _own_pixels(rig, root, theta, seg):
    p = np.floor(rig.world_points(root, theta, seg) + 0.5).astype(int)
    return p[:, 1], p[:, 0]


def test_a_forearm_half_lost_in_its_splash_is_still_pinned_by_what_is_seen():
    rig = _rig()
    names = list(rig.prof.names)
    fa, foot = names.index("forearm"), names.index("foot")
    root, theta = rig.rest_pose()
    valid = np.ones((H, W), bool)
    sil = rig.labels(root, theta, (H, W)) > 0
    # the forearm's half nearest the elbow is lost (a splash the segmentation called water)
    rows, cols = _own_pixels(rig, root, theta, fa)
    along = np.hypot(cols - rig.joints(root, theta)[fa][0], rows - rig.joints(root, theta)[fa][1])
    near = along < rig.length_px[fa] / 2
    sil[rows[near], cols[near]] = False
    # and the foot is nowhere in the silhouette: the tracker left it where the prediction said
    rows, cols = _own_pixels(rig, root, theta, foot)
    sil[rows, cols] = False

    held = pinned(rig, sil, valid, root, theta, fa)
    loose = pinned(rig, sil, valid, root, theta, foot)
    assert held > 0.5, held
    assert loose < 0.3, loose
    # both fit about half or less of their pixels: the confidence alone would fill both
    conf = np.array([0.4, 0.4])
    assert untrusted(conf, np.array([held, loose])).tolist() == [False, True]
    assert untrusted(conf).tolist() == [True, True]  # without the measure: as before


def test_a_segment_off_its_silhouette_is_not_pinned_where_it_is():
    # Turned 20° away from where the silhouette shows it, turning it back lowers eq. 7: whatever
    # its fit, the angle is not held where the tracker put it.
    rig = _rig()
    names = list(rig.prof.names)
    foot = names.index("foot")
    root, theta = rig.rest_pose()
    sil = rig.labels(root, theta, (H, W)) > 0
    off = theta.copy()
    off[foot] += 20
    assert pinned(rig, sil, np.ones((H, W), bool), root, off, foot) < 0
    # and where it fits, it is pinned
    assert pinned(rig, sil, np.ones((H, W), bool), root, theta, foot) > 0.5
