"""Registration on exact renderings: the transform chain, eq. 7, recovering known poses."""

import numpy as np
import pytest

from poolcap import body
from poolcap.model.joints import capsule_masks
from poolcap.model.labels import model_from_masks
from poolcap.register.pipeline import register_sequence
from poolcap.register.rig import Rig
from poolcap.register.track import Tracker, TrackParams, cost_map

H, W = 360, 640


def template_model(prof, theta, h=200.0, root=(300.0, 180.0)):
    ch = body.forward_kinematics(prof, root, theta, h)
    masks = capsule_masks(prof, ch.proximal, ch.distal, h, (H, W))
    return model_from_masks(prof, masks, proximal=ch.proximal, distal=ch.distal, height_px=h, caps=False), ch


FLY = np.array([2, -4, -10, 190, 170, 175, -60, -80, -85], float)


def test_chain_reproduces_the_key_frame_and_eq1_parameterisation():
    m, ch = template_model(body.BUTTERFLY, FLY)
    rig = Rig.from_model(m)
    r, t = rig.rest_pose()
    tr = Tracker(rig, (H, W))
    assert np.allclose(tr.joints(r, t), ch.proximal, atol=1e-9)
    assert np.allclose(rig.distal(t, tr.joints(r, t)), ch.distal, atol=1e-9)
    # eq. 1: translate the root's centroid, rotate about it; both parameterisations agree
    c = rig.centroid_from_root(r, t[rig.root])
    assert np.allclose(c, m.points[rig.root].mean(axis=0))
    assert np.allclose(rig.root_from_centroid(c + 5, t[rig.root] + 7), r + 5 - (rig.centroid_from_root(r, t[rig.root] + 7) - c))
    # the transformed model image at the rest pose is the model's own pixels
    lab = rig.labels(r, t, (H, W))
    own = np.zeros((H, W), bool)
    for p in m.points:
        own[p[:, 1].astype(int), p[:, 0].astype(int)] = True
    assert np.array_equal(lab > 0, own)


def test_objective_is_eq7_over_the_valid_region():
    m, _ = template_model(body.FRONT_CRAWL, np.array([3, -2, -8, 190, 170, 160, 175, 178, 172, -20, -40, -50,
                                                      -150, -170, -160], float))
    rig = Rig.from_model(m)
    tr = Tracker(rig, (H, W))
    rng = np.random.default_rng(3)
    r0, t0 = rig.rest_pose()
    sil = np.zeros((H, W), bool)
    sil[150:220, 150:480] = True
    valid = np.ones((H, W), bool)
    valid[:165] = False
    for _ in range(5):
        r = r0 + rng.normal(0, 4, 2)
        t = t0 + rng.normal(0, 10, len(t0))
        g = rig.labels(r, t, (H, W)) > 0
        direct = np.count_nonzero((sil != g) & valid)  # eq. 7, counted by hand
        e = tr.objective(cost_map(sil, valid), r, t) + np.count_nonzero(sil & valid)
        assert e == direct


@pytest.mark.parametrize("mode", ["default", "pso"])
def test_registers_a_known_motion_back(mode):
    # the skimage pattern: apply known transforms, register back, compare within a tolerance
    prof = body.BUTTERFLY
    m, _ = template_model(prof, FLY)
    n = 12 if mode == "default" else 4
    k = np.arange(n)[:, None]
    theta = FLY + np.array([0.3, 0.5, -0.4, 1.5, -2.0, 1.0, -3.0, -3.5, -3.0]) * k
    root = np.array([300.0, 180.0]) + np.array([1.5, 0.5]) * k
    sils = np.array([body.render_silhouette(prof, body.forward_kinematics(prof, root[i], theta[i], 200.0), 200.0, (H, W))
                     for i in range(n)])
    reg = register_sequence(sils, np.ones((H, W), bool), m, mode=mode,
                            params={"swarm": 40, "iterations": 60} if mode == "pso" else None)
    err = np.abs((reg.theta - theta + 180) % 360 - 180)
    limbs = [prof.index(x) for x in ("thigh", "shank", "upper_arm", "forearm")]
    # the faithful mode is the baseline: a stochastic search with a bounded budget; the tracker
    # lags by a few degrees while it has no velocity yet (the motion starts at full speed here)
    tol = 5.0 if mode == "default" else 6.0
    assert err[:, limbs].max() < tol, err.round(1)
    assert np.median(err) < (1.5 if mode == "default" else 3.0), err.round(1)
    assert np.abs(reg.root_uv - root).max() < 3.0
    assert not reg.above_water.any()


def test_surface_hides_what_is_above_it():
    prof = body.BUTTERFLY
    m, ch = template_model(prof, FLY)
    theta = FLY.copy()
    theta[prof.index("upper_arm")] = 80.0  # the arm up out of the water
    theta[prof.index("forearm")] = 85.0
    theta[prof.index("hand")] = 90.0
    sil = body.render_silhouette(prof, body.forward_kinematics(prof, (300, 180), theta, 200.0), 200.0, (H, W))
    valid = np.ones((H, W), bool)
    valid[:150] = False
    sil &= valid
    tr = Tracker(Rig.from_model(m), (H, W))
    res = tr.fit(sil, valid, *Rig.from_model(m).rest_pose())
    flags_above = res.under_water < 0.5
    assert not flags_above[prof.index("trunk")]
    # a hand the tracker left under water would sit on background; it either went up with the
    # arm or is flagged: either way nothing is claimed where nothing can be seen
    h = prof.index("hand")
    assert flags_above[h] or res.fit[h] < 0.6 or abs(((res.theta[h] - 90) + 180) % 360 - 180) < 20


def test_butterfly_reference_bounds_follow_the_phase():
    # a recording of the reference stroke itself: its bounds at each frame are its own angles
    from poolcap.register.reference import PhaseBounds
    from poolcap.synth.swim import Butterfly

    prof = body.BUTTERFLY
    motion = Butterfly()
    fps = 60.0
    t = np.arange(int(2.5 * motion.period_s * fps)) / fps
    s = motion.sample(t)
    masks = [body.render_silhouette(prof, body.forward_kinematics(prof, (320, 150 - s.root_m[i, 1] * 120), s.angles_deg[i],
                                                                  200.0), 200.0, (H, W)) for i in range(len(t))]
    pb = PhaseBounds.from_reference(motion, masks, fps, 200.0)
    assert abs(pb.period - motion.period_s * fps) <= 2
    err = [np.abs((pb.angles_at(i) - s.angles_deg[i] + 180) % 360 - 180).max() for i in range(len(t))]
    assert np.median(err) < 15  # in phase to within a frame or two of the 24 per cycle


def test_only_segments_nearer_the_camera_hide_one():
    """The near (right) arm across the trunk is in front of it and still measured; the far (left)
    arm behind the trunk is hidden; every overlap counts when no side faces the camera."""
    prof = body.FRONT_CRAWL
    theta = np.array([3, -2, -8, 190, 170, 160, 175, 178, 172, -20, -40, -50, -25, -45, -55], float)
    theta[prof.index("upper_arm_r")] = theta[prof.index("upper_arm_l")] = -178.0  # both along the trunk
    theta[prof.index("forearm_r")] = theta[prof.index("forearm_l")] = -175.0
    m, ch = template_model(prof, theta)
    sil = body.render_silhouette(prof, ch, 200.0, (H, W))
    valid = np.ones((H, W), bool)
    for near, hidden in (("r", {"upper_arm_l"}), (None, {"upper_arm_r", "upper_arm_l"})):
        rig = Rig.from_model(m, near_side=near)
        tr = Tracker(rig, (H, W))
        r, t = rig.rest_pose()
        st = tr.stats(sil, valid, r, t)
        exposed = st[:, 3] / np.maximum(st[:, 1], 1)
        for name in ("upper_arm_r", "upper_arm_l"):
            assert (exposed[prof.index(name)] < 0.5) == (name in hidden), (near, name, exposed[prof.index(name)])


def test_joint_limits_follow_the_way_the_athlete_faces():
    from poolcap.model.template import neutral_pose
    from poolcap.register.rig import facing

    for prof in (body.FRONT_CRAWL, body.RUNNING):
        for face in (1, -1):
            th = neutral_pose(prof, face)
            rig = Rig.from_model(template_model(prof, th)[0])
            assert facing(prof, rig.rest_deg) == face == rig.facing
            lim = {prof.names[s]: (lo, hi) for s, lo, hi in zip(rig.limited, rig.rel_min, rig.rel_max)}
            # the knee folds the shank back behind the thigh, whichever way the athlete faces
            lo, hi = lim["shank_r"]
            assert (lo < -90 < hi) if face > 0 else (lo < 90 < hi)
            assert not (lo < -90 * -face < hi)


def test_a_thigh_cannot_swing_up_along_the_trunk():
    # a demo recording tracked back 500 frames from its key frame had a thigh turning through the
    # trunk (the legs then spun for a second); the hip allows 110° either way from the key frame's
    # angle, more than any stroke or stride bends it
    from poolcap.model.template import neutral_pose
    from poolcap.register import search as S

    prof = body.FRONT_CRAWL
    rig = Rig.from_model(template_model(prof, neutral_pose(prof, 1))[0])
    tr = Tracker(rig, (H, W))
    r, t = rig.rest_pose()
    lam, limited, *rest = tr._prior_args(0.0)  # the limits alone, no pull to a prediction
    th = prof.index("thigh_r")
    for turn, outside in ((60.0, 0.0), (-60.0, 0.0), (150.0, 40.0), (-150.0, 40.0)):
        pose = t.copy()
        pose[th] += turn
        for kid in (prof.index("shank_r"), prof.index("foot_r")):
            pose[kid] += turn  # the leg turns as one: only the hip bends
        # beyond the range a steep penalty per degree (a pull back, not a wall)
        assert S.prior(pose, t, lam, limited, rig.parent, *rest) == pytest.approx(S.LIMIT_PX_PER_DEG * outside), turn


def test_a_swimmers_shank_cannot_fold_back_along_the_thigh_a_runners_can():
    # demo recordings: the lower legs, lost by the segmentation at the image's edge as the
    # swimmer came into view, were tracked folded back onto the thighs (shanks 130-150° off);
    # a swimmer's knee bends 110° at most here, a runner's 170°
    from poolcap.model.template import neutral_pose
    from poolcap.register import search as S

    for prof, shank, foot, limit in ((body.FRONT_CRAWL, "shank_r", "foot_r", 110.0),
                                     (body.BUTTERFLY, "shank", "foot", 110.0),
                                     (body.RUNNING, "shank_r", "foot_r", 170.0)):
        rig = Rig.from_model(template_model(prof, neutral_pose(prof, 1))[0])
        tr = Tracker(rig, (H, W))
        r, t = rig.rest_pose()
        lam, limited, *rest = tr._prior_args(0.0)  # the limits alone
        sh, ft, th = prof.index(shank), prof.index(foot), int(rig.parent[prof.index(shank)])
        for bend in (100.0, 140.0):
            pose = t.copy()
            pose[sh] = t[th] - rig.facing * bend  # knee flexion: the shank turns back behind the thigh
            pose[ft] = t[ft] + (pose[sh] - t[sh])  # the foot follows (the ankle as it was)
            outside = max(0.0, bend - limit)
            assert S.prior(pose, t, lam, limited, rig.parent, *rest) == pytest.approx(S.LIMIT_PX_PER_DEG * outside), \
                (prof.name, bend)


def test_the_elbow_slides_out_of_a_compensating_bend():
    # upper arm +7° and forearm -12° keep the hand where it was: each segment alone is at its best
    # there; the coupled move (the elbow sliding, the forearm's far end held) undoes it
    prof = body.BUTTERFLY
    m, _ = template_model(prof, FLY)
    rig = Rig.from_model(m)
    r, t = rig.rest_pose()
    sil = body.render_silhouette(prof, body.forward_kinematics(prof, r, FLY, 200.0), 200.0, (H, W))
    valid = np.ones((H, W), bool)
    ua, fa = prof.index("upper_arm"), prof.index("forearm")
    start = t.copy()
    start[ua] += 7.0
    start[fa] -= 12.0
    errs = {}
    for rng in (1.0, 10.0):
        from poolcap.register.track import TrackParams

        tr = Tracker(rig, (H, W), TrackParams(coupled_range_deg=rng))
        res = tr.fit(sil, valid, r, start)
        errs[rng] = max(abs(res.theta[ua] - t[ua]), abs(res.theta[fa] - t[fa]))
    assert errs[10.0] < 1.5, errs
    assert errs[1.0] > errs[10.0], errs


def test_a_re_placed_limb_is_tracked_back_over_the_frames_it_was_lost():
    from poolcap.register.retrace import retrace_limb

    prof = body.BUTTERFLY
    m, _ = template_model(prof, FLY)
    rig = Rig.from_model(m)
    r, t = rig.rest_pose()
    n = 14
    ua, fa = prof.index("upper_arm"), prof.index("forearm")
    truth = np.repeat(t[None], n, 0)
    truth[:, ua] += 3.0 * np.arange(n)
    truth[:, [fa, prof.index("hand")]] += 3.0 * np.arange(n)[:, None]
    sils = [body.render_silhouette(prof, body.forward_kinematics(prof, r, truth[i], 200.0), 200.0, (H, W)) for i in range(n)]
    valid = np.ones((H, W), bool)
    theta = truth.copy()
    lost = slice(6, 12)
    theta[lost, ua] -= 50.0  # the arm carried on wrong by the tracker until frame 12 re-placed it
    theta[lost, fa] -= 50.0
    theta[lost, prof.index("hand")] -= 50.0
    root = np.repeat(np.asarray(r, float)[None], n, 0)
    tr = Tracker(rig, (H, W))
    changed = retrace_limb(tr, sils, lambda i: valid, root, theta, start=12, top=ua, direction=-1, stop=0)
    assert set(range(6, 12)) <= set(changed)
    # the lost frames are right again, and the frames before, right already, stay right
    err = np.abs(theta[:12][:, [ua, fa]] - truth[:12][:, [ua, fa]])
    assert err.max() < 3.0, err.round(1)  # the tracker's own precision on these renderings


def test_an_arm_is_not_re_placed_along_the_other_arm():
    from poolcap.model.template import neutral_pose

    prof = body.FRONT_CRAWL
    th = neutral_pose(prof, 1).astype(float)
    tr = Tracker(Rig.from_model(template_model(prof, th)[0]), (H, W))
    ua_r, ua_l, th_r = (prof.index(n) for n in ("upper_arm_r", "upper_arm_l", "thigh_r"))
    trial = th.copy()
    trial[ua_r] = trial[ua_l] + 12.0  # the near arm searched for above water, found on the far one
    assert tr._on_partner_angle(ua_r, trial)
    trial[ua_r] = trial[ua_l] + 180.0  # in opposition, as front crawl's arms are
    assert not tr._on_partner_angle(ua_r, trial)
    trial[th_r] = trial[prof.index("thigh_l")] + 5.0  # legs cross every kick: no such rule
    assert not tr._on_partner_angle(th_r, trial)
    trial[ua_r] = trial[ua_l] + 12.0
    assert not Tracker(tr.rig, (H, W), TrackParams(recover_min_partner_deg_arm=0.0))._on_partner_angle(ua_r, trial)
