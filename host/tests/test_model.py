"""Body models: the three makers, joints at overlap centroids, the file, the command line."""

import json

import cv2
import numpy as np
import pytest

from poolcap import body
from poolcap.cli import main
from poolcap.errors import UserError
from poolcap.model import fit_template, from_joints, from_label_image, load, read_label_image
from poolcap.model.labels import PALETTE

H, W = 360, 640


def pose(prof, h=200.0, root=(300.0, 180.0)):
    theta = {"front_crawl": [3, -2, -8, 190, 170, 160, 175, 178, 172, -20, -40, -50, -150, -170, -160],
             "butterfly": [2, -4, -10, 190, 170, 175, -60, -80, -85],
             "running": [95, 92, -60, -100, -10, -110, -150, -60]}[prof.name]
    return np.array(theta, float), body.forward_kinematics(prof, root, theta, h), h


def label_image(prof, chain, h):
    # far side first, so the near limbs are whole: what a person paints over a key frame
    order = [i for i, s in enumerate(prof.segments) if s.side == "l"] + \
            [i for i, s in enumerate(prof.segments) if s.side != "l"]
    return body.render_labels(prof, chain, h, (H, W), order)


@pytest.mark.parametrize("name", ["running", "butterfly"])
def test_label_image_joints_at_overlap_centroids(name):
    prof = body.profile(name)
    theta, chain, h = pose(prof)
    m = from_label_image(label_image(prof, chain, h), name)
    # every joint within a few pixels of where the segments were drawn from; a hip joint lies
    # inside the thick pelvis, where the painted border between thigh and hip is off-centre
    err = np.hypot(*(m.proximal - chain.proximal).T)
    tol = np.array([0.08 if s.joint.startswith("hip") else 0.05 for s in prof.segments]) * h
    assert np.all(err < tol), dict(zip(prof.names, err.round(1)))
    # angles between joints follow; the estimated height is near the drawn one
    d = (m.rest_deg - theta + 180) % 360 - 180
    assert np.abs(d).max() < 12, dict(zip(prof.names, d.round(1)))
    assert abs(m.height_px - h) < 0.15 * h


def test_model_file_round_trip(tmp_path):
    prof = body.BUTTERFLY
    theta, chain, h = pose(prof)
    m = from_label_image(label_image(prof, chain, h), prof.name, height_px=h, key_sequence=42)
    p = m.save(tmp_path / "model.npz")
    m2 = load(p)
    assert m2.profile == "butterfly" and m2.key_sequence == 42 and m2.height_px == h
    assert all(np.array_equal(a, b) for a, b in zip(m.points, m2.points))
    assert np.allclose(m2.proximal, m.proximal) and np.array_equal(m2.labels, m.labels)
    assert "shapes" not in m2.notes  # a label image says nothing of like limbs: the tracker reads "not alike"
    m.notes["shapes"] = "template"  # what the joints and template makers note, kept in the file
    assert load(m.save(tmp_path / "noted.npz")).notes["shapes"] == "template"
    (tmp_path / "junk.npz").write_bytes(b"not a model")
    with pytest.raises(UserError, match="not a poolcap body model"):
        load(tmp_path / "junk.npz")


def test_missing_segment_is_a_clear_error():
    prof = body.RUNNING
    theta, chain, h = pose(prof)
    lab = label_image(prof, chain, h)
    lab[lab == prof.index("foot_l") + 1] = 0
    with pytest.raises(UserError, match="foot_l"):
        from_label_image(lab, "running")


def test_palette_label_image_reads_like_an_index_image(tmp_path):
    prof = body.BUTTERFLY
    theta, chain, h = pose(prof)
    lab = label_image(prof, chain, h)
    rgb = np.zeros((H, W, 3), np.uint8)
    for i in range(len(prof.segments)):
        rgb[lab == i + 1] = PALETTE[i]
    cv2.imwrite(str(tmp_path / "paint.png"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    assert np.array_equal(read_label_image(tmp_path / "paint.png", prof), lab)


@pytest.mark.parametrize("shapes", ["silhouette", "template"])
def test_joints_split_the_silhouette(shapes):
    prof = body.FRONT_CRAWL
    theta, chain, h = pose(prof)
    sil = body.render_silhouette(prof, chain, h, (H, W))
    joints = {s.joint: chain.proximal[i].tolist() for i, s in enumerate(prof.segments)}
    joints.update({f"{s.name}_end": chain.distal[i].tolist() for i, s in enumerate(prof.segments)})
    m = from_joints({"profile": "front_crawl", "joints": joints}, sil, height_px=h, shapes=shapes)
    assert m.notes["shapes"] == shapes  # the tracker reads it (legs alike or not)
    assert np.allclose(m.proximal, chain.proximal)
    d = (m.rest_deg - theta + 180) % 360 - 180
    assert np.abs(d).max() < 1e-6
    # every silhouette pixel belongs to some segment, and each segment looks like its capsule
    covered = np.zeros((H, W), bool)
    for p in m.points:
        covered[p[:, 1].astype(int), p[:, 0].astype(int)] = True
    if shapes == "silhouette":
        assert covered[sil].all()
    for i, s in enumerate(prof.segments):
        expect = s.length * h * 0.5 * (s.width_proximal + s.width_distal) * h
        assert 0.5 * expect < len(m.points[i]) < 2.5 * expect, s.name


def test_joints_file_without_a_joint_says_which():
    prof = body.RUNNING
    _, chain, h = pose(prof)
    sil = body.render_silhouette(prof, chain, h, (H, W))
    joints = {s.joint: chain.proximal[i].tolist() for i, s in enumerate(prof.segments) if s.joint != "knee_l"}
    with pytest.raises(UserError, match="knee_l"):
        from_joints({"profile": "running", "joints": joints}, sil)


@pytest.mark.parametrize("name", ["butterfly", "running"])
def test_template_fit_finds_the_pose(name):
    prof = body.profile(name)
    theta, chain, h = pose(prof)
    sil = body.render_silhouette(prof, chain, h, (H, W))
    m = fit_template(sil, name, height_px=h)
    # a silhouette cannot say which leg is the right one: compare with the better labelling
    est = m.rest_deg.copy()
    swapped = est.copy()
    for i, n in enumerate(prof.names):
        if n.endswith("_r"):
            j = prof.index(n[:-2] + "_l")
            swapped[i], swapped[j] = est[j], est[i]
    d = min((np.abs((e - theta + 180) % 360 - 180) for e in (est, swapped)), key=lambda x: x.sum())
    # the core lands within a few degrees, most limbs within a few more (the automatic maker is
    # a starting point: a runner's scissored legs can end in a local optimum, see README)
    core = [i for i, n in enumerate(prof.names) if n in ("trunk", "hat", "hip")]
    assert d[core].max() < 8, dict(zip(prof.names, d.round(1)))
    if name == "butterfly":
        assert np.median(d) < 6, dict(zip(prof.names, d.round(1)))
    # the height estimate from the silhouette's area alone is within 15 %
    assert abs(fit_template(sil, name).height_px - h) < 0.15 * h


def test_cli_makes_and_shows_models(tmp_path, capsys):
    prof = body.BUTTERFLY
    theta, chain, h = pose(prof)
    cv2.imwrite(str(tmp_path / "labels.png"), label_image(prof, chain, h))
    assert main(["model", "labels", str(tmp_path / "labels.png"), "--profile", "butterfly",
                 "-o", str(tmp_path / "m.npz")]) == 0
    assert main(["model", "show", str(tmp_path / "m.npz"), "--picture", str(tmp_path / "m.png")]) == 0
    out = capsys.readouterr().out
    assert "upper_arm" in out and (tmp_path / "m.png").stat().st_size > 0
    sil = body.render_silhouette(prof, chain, h, (H, W))
    cv2.imwrite(str(tmp_path / "sil.png"), sil.astype(np.uint8) * 255)
    joints = {s.joint: chain.proximal[i].tolist() for i, s in enumerate(prof.segments)}
    (tmp_path / "j.json").write_text(json.dumps({"profile": "butterfly", "joints": joints}))
    assert main(["model", "joints", str(tmp_path / "j.json"), "--silhouette", str(tmp_path / "sil.png"),
                 "-o", str(tmp_path / "j.npz")]) == 0
    assert load(tmp_path / "j.npz").source == "joints"
    assert main(["model", "palette", "--profile", "front_crawl", "-o", str(tmp_path / "legend.png")]) == 0
    # bad input: a clear message and status 2, no traceback
    assert main(["model", "labels", str(tmp_path / "nope.png"), "--profile", "butterfly", "-o", str(tmp_path / "x.npz")]) == 2
    assert "cannot read the label image" in capsys.readouterr().err


def test_a_segment_hidden_at_the_key_frame_takes_the_other_sides_shape():
    from poolcap.model.joints import capsule_masks
    from poolcap.model.labels import model_from_masks

    prof = body.FRONT_CRAWL
    theta, chain, h = pose(prof)
    masks = capsule_masks(prof, chain.proximal, chain.distal, h, (H, W))
    fr, fl = prof.index("forearm_r"), prof.index("forearm_l")
    # the far forearm behind the body: only its elbow end is seen
    p0, p1 = chain.proximal[fl], chain.distal[fl]
    vv, uu = np.mgrid[0:H, 0:W]
    along = ((uu - p0[0]) * (p1[0] - p0[0]) + (vv - p0[1]) * (p1[1] - p0[1])) / np.sum((p1 - p0) ** 2)
    masks[fl] = masks[fl] & (along < 0.15)
    kw = dict(proximal=chain.proximal, distal=chain.distal, height_px=h, caps=False)
    seen = model_from_masks(prof, masks, complete=False, **kw)
    assert len(seen.points[fl]) < 0.3 * len(seen.points[fr])
    m = model_from_masks(prof, masks, **kw)
    assert abs(len(m.points[fl]) / len(m.points[fr]) - 1) < 0.1
    assert "forearm_l" in m.notes["hidden_at_key_frame"] and len(m.notes["hidden_at_key_frame"]) == 1
    # on the far forearm's own axis, from its elbow to its wrist
    q = m.points[fl]
    t = ((q - p0) @ (p1 - p0)) / np.sum((p1 - p0) ** 2)
    assert t.min() > -0.2 and t.max() < 1.2 and np.ptp(t) > 0.9
    assert np.array_equal(m.points[fr], seen.points[fr])  # the seen segments as they were
    # hidden whole: the joints are known, so it is made the same way rather than refused
    masks[fl][:] = False
    whole = model_from_masks(prof, masks, **kw)
    assert abs(len(whole.points[fl]) / len(whole.points[fr]) - 1) < 0.1
    with pytest.raises(UserError, match="forearm_l"):
        model_from_masks(prof, masks, complete=False, **kw)


def test_capsule_shapes_are_the_template_makers_not_a_split_silhouette():
    from dataclasses import replace

    prof = body.RUNNING
    _, chain, h = pose(prof)
    m = from_label_image(label_image(prof, chain, h), prof.name)
    assert replace(m, notes={"shapes": "template"}).capsule_shapes
    assert not replace(m, notes={"shapes": "silhouette"}).capsule_shapes
    assert replace(m, source="template", notes={}).capsule_shapes
    assert not replace(m, source="labels", notes={}).capsule_shapes
