"""The model drawn at two sub-pixel phases, a track each, averaged (register/phases.py)."""

import numpy as np

from poolcap import body
from poolcap.model import from_joints
from poolcap.register.phases import shifted_models
from poolcap.register.pipeline import register_sequence
from poolcap.register.rig import Rig
from poolcap.register.track import Tracker

from test_register import H, W
from test_register_twoway import RUN


def _clicked(theta, shapes, h=180.0, root=(300.0, 200.0)):
    prof = body.RUNNING
    ch = body.forward_kinematics(prof, root, theta, h)
    joints = {}
    for i, s in enumerate(prof.segments):
        joints.setdefault(s.joint, ch.proximal[i].tolist())
        joints[f"{s.name}_end"] = ch.distal[i].tolist()
    sil = body.render_silhouette(prof, ch, h, (H, W))
    return from_joints({"joints": joints}, sil, profile="running", height_px=h, shapes=shapes), ch


def test_only_capsule_models_are_drawn_again_half_a_pixel_off():
    m, _ = _clicked(RUN, "template")
    (shift, other), = list(shifted_models(m, 2))
    assert shift.tolist() == [0.5, 0.5]
    assert np.allclose(other.proximal, m.proximal + 0.5) and np.allclose(other.distal, m.distal + 0.5)
    assert other.notes["shapes"] == "template"
    moved = []
    for a, b in zip(m.points, other.points):  # the same capsules, drawn on the grid where they fall
        assert abs(len(a) - len(b)) <= 0.08 * len(a)
        moved.append(b.mean(axis=0) - a.mean(axis=0))
    moved = np.array(moved)
    # OpenCV's fill takes every pixel the outline touches, so a segment's pixels move by less than
    # the half pixel, some hardly at all: on average toward it
    assert np.all(moved.mean(axis=0) > 0.2) and np.all(moved.mean(axis=0) < 0.7), moved.round(2)
    assert np.abs(moved).max() < 1.0
    assert list(shifted_models(m, 1)) == []
    split, _ = _clicked(RUN, "silhouette")
    assert list(shifted_models(split, 2)) == []  # pixels split from a silhouette: nothing finer to draw


def test_a_runner_is_registered_as_the_mean_of_both_phases_tracks():
    prof = body.RUNNING
    n = 8
    theta = np.repeat(RUN[None], n, 0)
    theta[:, prof.index("hip")] += 4.0 * np.sin(np.linspace(0, np.pi, n))
    theta[:, prof.index("thigh_r")] += 3.0 * np.arange(n)
    m, _ = _clicked(RUN, "template")
    rig = Rig.from_model(m)
    assert Tracker(rig, (H, W)).p.model_phases == 2  # a runner's default
    r0 = rig.rest_pose()[0]
    sils = np.array([body.render_silhouette(prof, body.forward_kinematics(prof, r0, theta[i], 180.0), 180.0, (H, W))
                     for i in range(n)])
    valid = np.ones((H, W), bool)
    # the phases' mean as such: each track's own two ways in time averaged, not chosen by eq. 7
    # (twoway.body_mean_only_where_it_fits: here one frame's hip 1.3 -> 3.2° off)
    mean = {"two_way_mean_margin_px": None}
    both = register_sequence(sils, valid, m, params=mean)
    one = register_sequence(sils, valid, m, params={"model_phases": 1, **mean})
    (shift, m2), = list(shifted_models(m, 2))
    other = register_sequence(sils, valid, m2, params={"model_phases": 1, **mean})
    mean_theta = 0.5 * (one.theta + other.theta)
    mean_root = 0.5 * (one.root_uv + other.root_uv - shift)
    assert np.array_equal(both.theta[0], one.theta[0])  # the key frame is the model's own
    assert np.allclose(both.theta[1:], mean_theta[1:]) and np.allclose(both.root_uv[1:], mean_root[1:])
    assert not np.allclose(one.theta[1:], other.theta[1:])  # two tracks, not one twice
    err = np.abs((both.theta - theta + 180.0) % 360.0 - 180.0)
    feet = [prof.index("foot_r"), prof.index("foot_l")]
    assert np.delete(err, feet, axis=1).max() < 3.0 and err[:, feet].max() < 6.0, err.round(1)
    assert both.cpu_s[1:].min() > one.cpu_s[1:].min()  # both tracks' CPU is counted


def test_a_phase_with_a_segment_drawn_off_the_frame_is_left_out_not_an_error():
    from dataclasses import replace

    m, _ = _clicked(RUN, "template")
    off = np.array([m.distal[:, 0].max() + 40.0, 0.0])  # every joint left of the frame: no pixels to draw
    gone = replace(m, proximal=m.proximal - off, distal=m.distal - off)
    assert list(shifted_models(gone, 2)) == []
    assert len(list(shifted_models(m, 2))) == 1
