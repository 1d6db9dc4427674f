"""poolcap synth: determinism, truth consistency, stream headers, motions."""

import hashlib

import cv2
import numpy as np
import pytest

from poolcap import body, cli, v4l2rec
from poolcap.synth import SceneConfig, iter_frames, render_scene, truth

SHORT = dict(seconds=1.0, fps=60, empty_seconds=0.25, speed_mps=0.0)


def _sha(path):
    """Digest of every buffer (sequence, timestamp, flags, payload) of a recording."""
    h = hashlib.sha256()
    for b in v4l2rec.Reader(path):
        h.update(f"{b.sequence} {b.timestamp_ns} {b.flags} {b.bytesused}".encode())
        h.update(b.payload)
    return h.hexdigest()


@pytest.fixture(scope="module")
def crawl(tmp_path_factory):
    d = tmp_path_factory.mktemp("crawl")
    res = render_scene(d / "crawl", SceneConfig(profile="front_crawl", seed=7, **SHORT))
    return res, truth.load(res["truth"]), v4l2rec.Reader(res["v4l2rec"])


def _decode(reader, buf):
    if reader.info.fourcc == "MJPG":
        return cv2.imdecode(np.frombuffer(buf.payload, np.uint8), cv2.IMREAD_COLOR)
    yuyv = np.frombuffer(buf.payload, np.uint8).reshape(reader.info.height, reader.info.width, 2)
    return cv2.cvtColor(yuyv, cv2.COLOR_YUV2BGR_YUY2)


def test_same_seed_same_bytes_other_seed_other_bytes(tmp_path, crawl):
    res, _, _ = crawl
    again = render_scene(tmp_path / "again", SceneConfig(profile="front_crawl", seed=7, **SHORT))
    assert _sha(again["v4l2rec"]) == _sha(res["v4l2rec"])
    a, b = truth.load(res["truth"]), truth.load(again["truth"])
    assert np.array_equal(a.mask_packed, b.mask_packed)
    assert np.array_equal(a.angles_deg, b.angles_deg, equal_nan=True)
    other = render_scene(tmp_path / "other", SceneConfig(profile="front_crawl", seed=8, **SHORT))
    assert _sha(other["v4l2rec"]) != _sha(res["v4l2rec"])


def test_stream_header_and_buffers_match_the_request(crawl):
    res, tr, rd = crawl
    info = rd.info
    assert (info.fourcc, info.width, info.height) == ("MJPG", 1280, 720)
    assert info.fps == pytest.approx(60.0)
    bufs = list(rd)
    assert len(bufs) == len(tr) == 60
    assert [b.sequence for b in bufs] == list(tr.sequence) == list(range(60))
    assert [b.timestamp_ns for b in bufs] == list(tr.timestamp_ns)
    assert np.allclose(np.diff(tr.timestamp_ns), 1e9 / 60, atol=1)
    assert tr.time_s[0] == 0 and tr.time_s[-1] == pytest.approx(59 / 60)
    img = _decode(rd, bufs[30])
    assert img.shape == (720, 1280, 3)


def test_empty_pool_first_then_the_swimmer(crawl):
    _, tr, _ = crawl
    first = int(np.argmax(tr.swimmer_present))
    assert first == 15  # 0.25 s at 60 fps
    assert not tr.swimmer_present[:15].any() and tr.swimmer_present[15:].all()
    assert np.isnan(tr.angles_deg[:15]).all() and not np.isnan(tr.angles_deg[15:]).any()
    assert tr.mask_packed.shape == (60, 720, 160)
    assert not tr.mask_packed[:15].any()


def test_truth_mask_is_the_body_silhouette_of_the_truth_pose(crawl):
    _, tr, _ = crawl
    assert tr.joint_names == [s.joint for s in body.FRONT_CRAWL.segments]
    for i in (15, 30, 59):
        prof = tr.body_profile(i)
        chain = body.forward_kinematics(prof, tr.root_uv[i], tr.angles_deg[i], tr.height_px)
        assert np.allclose(chain.proximal, tr.proximal_uv[i]) and np.allclose(chain.distal, tr.distal_uv[i])
        sil = body.render_silhouette(prof, chain, tr.height_px, (tr.height, tr.width))
        m = tr.mask(i)
        assert m.sum() > 10000
        assert np.array_equal(m, sil)


def test_above_water_flags_follow_the_surface_line(crawl):
    _, tr, _ = crawl
    s = np.linspace(0, 1, 9)[:, None]
    seen_above = 0
    for i in np.flatnonzero(tr.swimmer_present):
        pts = tr.proximal_uv[i][:, None] + s[None] * (tr.distal_uv[i] - tr.proximal_uv[i])[:, None]
        u = np.clip(np.round(pts[..., 0]).astype(int), 0, tr.width - 1)
        expect = (pts[..., 1] < tr.water_line_v[i][u]).mean(axis=1) > 0.5
        assert np.array_equal(tr.above_water[i], expect)
        seen_above += expect.sum()
    assert seen_above > 0  # a recovering arm is above the water in a second of crawl
    # the trunk never is
    assert not tr.above_water[:, tr.index("trunk")].any()
    # waves: the line moves
    assert tr.water_line_v.std(axis=1).max() > 0.5


def test_swimmer_is_darker_than_the_water_in_blue(crawl):
    _, tr, rd = crawl
    bufs = list(rd)
    for i in (20, 45):
        img = _decode(rd, bufs[i]).astype(float)
        m, valid = tr.mask(i), tr.valid(i)
        body_px = m & valid
        # water near the swimmer (a band around the silhouette), under the surface
        near = cv2.dilate(m.astype(np.uint8), np.ones((41, 41), np.uint8)).astype(bool) & ~cv2.dilate(
            m.astype(np.uint8), np.ones((9, 9), np.uint8)).astype(bool) & valid
        assert img[..., 0][body_px].mean() < img[..., 0][near].mean() - 25


def test_far_side_limbs_are_drawn_behind_and_can_be_occluded(crawl):
    _, tr, _ = crawl
    prof = body.FRONT_CRAWL
    from poolcap.synth.render import draw_order

    order = draw_order(prof)
    names = [prof.segments[i].name for i in order]
    assert names.index("upper_arm_l") < names.index("trunk") < names.index("upper_arm_r")
    assert names.index("thigh_l") < names.index("thigh_r")
    # occlusion only ever hits segments that are in the frame
    assert not (tr.occluded & ~tr.in_frame).any()
    far = [tr.index(n) for n in ("thigh_l", "shank_l", "upper_arm_l", "forearm_l")]
    near = [tr.index(n) for n in ("thigh_r", "upper_arm_r", "head")]
    assert tr.occluded[:, far].any()
    assert tr.visible_fraction[tr.swimmer_present][:, near].mean() > 0.8


def test_yuyv_payload_decodes_to_the_rendered_frame(tmp_path):
    cfg = SceneConfig(profile="butterfly", seed=3, format="yuyv", seconds=0.5, fps=120,
                      empty_seconds=0.1, speed_mps=0.0)
    rendered = next(f.bgr for f in iter_frames(cfg) if f.index == 40)
    res = render_scene(tmp_path / "fly", cfg)
    rd = v4l2rec.Reader(res["v4l2rec"])
    assert (rd.info.fourcc, rd.info.width, rd.info.height, rd.info.fps) == ("YUYV", 1280, 720, 120.0)
    assert rd.info.format.bytesperline == 2560
    bufs = list(rd)
    assert len(bufs) == 60 and all(b.bytesused == 1280 * 720 * 2 for b in bufs)
    dec = _decode(rd, bufs[40]).astype(int)
    diff = np.abs(dec - rendered.astype(int))
    assert diff.mean() < 3.0  # chroma subsampling and rounding only
    tr = truth.load(res["truth"])
    assert tr.profile == "butterfly" and len(tr.segment_names) == 9
    assert body.BUTTERFLY.mirrored


def test_mjpeg_decodes_close_to_the_rendered_frame_at_its_quality():
    cfg = SceneConfig(profile="front_crawl", seed=2, seconds=0.2, fps=60, empty_seconds=0.0,
                      speed_mps=0.0, quality=90)
    from poolcap.synth import encode

    f = list(iter_frames(cfg))[-1]
    hi = cv2.imdecode(np.frombuffer(encode.mjpeg(f.bgr, 90), np.uint8), cv2.IMREAD_COLOR)
    lo_bytes = encode.mjpeg(f.bgr, 40)
    assert cv2.PSNR(hi, f.bgr) > 34
    assert len(lo_bytes) < len(encode.mjpeg(f.bgr, 90))


def test_bubbles_appear_bright_and_only_when_asked():
    base = dict(profile="front_crawl", seed=5, seconds=1.6, fps=60, empty_seconds=0.0, speed_mps=0.0)
    brighter, darker = [], []
    for a, b in zip(iter_frames(SceneConfig(**base, bubbles=True)),
                    iter_frames(SceneConfig(**base, bubbles=False))):
        d = cv2.subtract(a.bgr, b.bgr).min(axis=2)  # lighter in every channel
        e = cv2.subtract(b.bgr, a.bgr).max(axis=2)
        brighter.append(int((d > 30).sum()))
        darker.append(int((e > 60).sum()))
    assert max(brighter) > 50  # bubbles: bright specks
    assert max(darker) < max(brighter)
    assert brighter[0] == 0  # none before any hand entered or foot kicked


def test_front_crawl_has_a_six_beat_kick_and_full_arm_turns():
    from poolcap.synth.swim import FrontCrawl

    m = FrontCrawl()
    t = np.linspace(0, m.period_s, 721)[:-1]
    s = m.sample(t)
    prof = m.profile
    thigh = s.angles_deg[:, prof.index("thigh_r")]
    thigh = np.mod(thigh, 360)
    spectrum = np.abs(np.fft.rfft(thigh - thigh.mean()))
    assert int(np.argmax(spectrum)) == 3  # three kicks per leg per arm cycle: six beats
    other = np.mod(s.angles_deg[:, prof.index("thigh_l")], 360)
    assert np.corrcoef(thigh, other)[0, 1] < -0.99  # the legs alternate
    arm = np.unwrap(s.angles_deg[:, prof.index("upper_arm_r")], period=360)
    assert arm[0] - arm[-1] == pytest.approx(360, abs=5)  # once around, clockwise on screen
    assert np.all(np.diff(arm) < 0.5)  # never swinging back
    # left arm half a cycle behind: opposite
    left = s.angles_deg[:, prof.index("upper_arm_l")]
    half = len(t) // 2
    assert np.allclose(np.mod(left[:half] - s.angles_deg[half:, prof.index("upper_arm_r")] + 180, 360) - 180, 0,
                       atol=1e-6)
    # knee never hyper-extends: shank angle <= thigh angle (legs point back, flexion turns the shank up)
    shank = np.mod(s.angles_deg[:, prof.index("shank_r")], 360)
    assert np.all(thigh - shank >= -1e-9)


def test_running_from_the_dorn_jog_follows_the_mapping(shared_data, tmp_path):
    from poolcap.formats import mot
    from poolcap.synth.running import running_from_mot

    path = shared_data("running-dorn2012", "jog_ik.mot")
    m = mot.read(path)
    run = running_from_mot(path)
    assert run.speed_mps == pytest.approx(3.58, abs=0.1)  # the treadmill speed of the thesis, too
    assert run.period_s == pytest.approx(0.756, abs=0.01)
    s = run.sample(m.time - m.time[0])
    prof = body.RUNNING
    a = {n: s.angles_deg[:, prof.index(n)] for n in prof.names}
    c = m.column
    # the mapping, up to the drift removed to close the loop (small for one stride)
    assert np.abs(a["hip"] - (90 + c("pelvis_tilt"))).max() < 4
    assert np.abs(a["thigh_r"] - (-90 + c("pelvis_tilt") + c("hip_flexion_r"))).max() < 4
    knee = np.mod(a["shank_l"] - a["thigh_l"] + 180, 360) - 180
    assert np.abs(knee - c("knee_angle_l")).max() < 4
    ankle = np.mod(a["foot_r"] - a["shank_r"] - 90 + 180, 360) - 180
    assert np.abs(ankle - c("ankle_angle_r")).max() < 4
    # a runner: trunk upright-ish, thighs swinging about the vertical, shank behind in swing
    assert np.all((a["hat"] > 60) & (a["hat"] < 110))
    assert a["thigh_r"].min() < -110 and a["thigh_r"].max() > -70
    # the loop is continuous: one period later the same pose
    s2 = run.sample(m.time - m.time[0] + run.period_s)
    assert np.allclose(s2.angles_deg, s.angles_deg, atol=1e-9)
    # rendered on a treadmill: no water, feet on the ground line
    res = render_scene(tmp_path / "jog", SceneConfig(profile="running", motion_file=str(path), treadmill=True,
                                                     seconds=1.0, fps=60, empty_seconds=0.2, seed=1))
    tr = truth.load(res["truth"])
    assert not tr.above_water.any() and tr.valid(30).all()
    ground = tr.params["geometry"]["water_v"]
    lowest = [np.flatnonzero(tr.mask(i).any(axis=1)).max() for i in range(12, 60)]
    assert abs(max(lowest) - ground) <= 3  # stance foot on the track, never through it


def test_segment_angle_table_drives_the_body(tmp_path):
    from poolcap.formats import mot

    prof = body.BUTTERFLY
    t = np.arange(0, 1.0, 0.01)
    cols = {n: np.full_like(t, 0.0 if i < 3 else 180.0) for i, n in enumerate(prof.names)}
    cols["upper_arm"] = 10 * np.sin(2 * np.pi * t) + 20 * t  # not periodic: played as recorded
    p = mot.write(tmp_path / "fly.mot", t, cols)
    cfg = SceneConfig(profile="butterfly", motion_file=str(p), seconds=0.5, fps=60, empty_seconds=0.0,
                      speed_mps=0.0, seed=1)
    frames = list(iter_frames(cfg))
    got = np.array([f.truth["angles_deg"][prof.index("upper_arm")] for f in frames])
    tt = np.arange(30) / 60
    want = 10 * np.sin(2 * np.pi * tt) + 20 * tt
    assert np.allclose(got, want, atol=0.05)
    # a scene longer than the table loops it, continuously (the 20-degree mismatch spread as drift)
    from poolcap.synth.running import table_from_file

    looped = table_from_file(p, prof, duration_s=2.5)
    arm = looped.sample(np.arange(0, 2.5, 0.01)).angles_deg[:, prof.index("upper_arm")]
    assert np.abs(np.diff(arm)).max() < 1.0
    # the same motion as CSV
    csv = tmp_path / "fly.csv"
    csv.write_text("time," + ",".join(prof.names) + "\n" + "\n".join(
        ",".join([f"{x:.4f}"] + [f"{cols[n][k]:.6f}" for n in prof.names]) for k, x in enumerate(t)))
    got_csv = np.array([f.truth["angles_deg"][prof.index("upper_arm")] for f in
                        iter_frames(SceneConfig(**{**cfg.__dict__, "motion_file": str(csv)}))])
    assert np.allclose(got_csv, got, atol=1e-4)


def test_cli_writes_both_files_and_rejects_bad_input(tmp_path, capsys):
    out = tmp_path / "c"
    rc = cli.main(["synth", "--profile", "front_crawl", "--seconds", "0.3", "--fps", "60", "--empty-seconds",
                   "0.1", "--seed", "4", "--no-bubbles", "--stroke", "roll_deg=20", "-q", "-o", str(out)])
    assert rc == 0
    assert (tmp_path / "c.v4l2rec").is_file() and (tmp_path / "c.truth.npz").is_file()
    assert not list(tmp_path.glob("*.part"))
    tr = truth.load(tmp_path / "c.truth.npz")
    assert tr.params["config"]["bubbles"] is False and tr.params["config"]["seed"] == 4
    assert tr.params["motion"]["roll_deg"] == 20.0
    capsys.readouterr()
    assert cli.main(["synth", "--size", "640x480", "-o", str(tmp_path / "x")]) == 2
    assert "1280x720 or 1920x1080" in capsys.readouterr().err
    assert cli.main(["synth", "--stroke", "kick_amplitude=3", "-o", str(tmp_path / "x")]) == 2
    assert "kick_amplitude_deg" in capsys.readouterr().err  # the valid keys are listed
    assert cli.main(["synth", "--motion", str(tmp_path / "none.csv"), "-o", str(tmp_path / "x")]) == 2
    assert not (tmp_path / "x.v4l2rec").exists()
    with pytest.raises(Exception, match="ground-truth"):
        truth.load(tmp_path / "c.v4l2rec")


def test_athlete_widths_and_full_hd_scale_the_body():
    base = dict(profile="front_crawl", seconds=0.05, fps=60, empty_seconds=0.0, speed_mps=0.0, seed=1,
                bubbles=False)
    normal = next(iter_frames(SceneConfig(**base)))
    wide = next(iter_frames(SceneConfig(**base, widths={"trunk": 0.16, "thigh_r": 0.12})))
    assert wide.truth["mask"].sum() > normal.truth["mask"].sum() + 500
    assert np.allclose(wide.truth["angles_deg"], normal.truth["angles_deg"])
    tall = next(iter_frames(SceneConfig(**base, athlete_height_m=1.95)))
    assert tall.truth["mask"].sum() / normal.truth["mask"].sum() == pytest.approx((1.95 / 1.75) ** 2, rel=0.05)
    hd = next(iter_frames(SceneConfig(**base, width=1920, height=1080)))
    assert hd.bgr.shape == (1080, 1920, 3)
    # the athlete scales with the frame: 1.5x the size, 2.25x the area
    assert hd.truth["mask"].sum() / normal.truth["mask"].sum() == pytest.approx(2.25, rel=0.05)
    from poolcap.errors import UserError

    with pytest.raises(UserError, match="no such segment"):
        next(iter_frames(SceneConfig(**base, widths={"tail": 0.1})))


def test_bubbles_rise_and_die_young():
    from poolcap.synth.bubbles import Bubbles

    b = Bubbles(200.0, np.random.default_rng(1))
    surface = np.full(1280, 100.0)
    b.emit((600.0, 400.0), 200, 0.02, (0.0, 0.0), life_s=(0.3, 0.6))
    b.emit_cloud((600.0, 400.0), 0.07, life_s=0.4)
    n0, v0 = b.count, b.pos[:, 1].mean()
    assert n0 > 120 and len(b.clouds) == 1
    for _ in range(24):  # 0.2 s at 120 fps
        b.step(1 / 120, surface)
    assert b.pos[:, 1].mean() < v0 - 5  # rising (v decreases) at some 0.15-0.3 m/s
    for _ in range(60):  # another 0.5 s: all dead
        b.step(1 / 120, surface)
    assert b.count == 0 and not b.clouds
    # a bubble that reaches the surface bursts
    b.emit((600.0, 104.0), 50, 0.001, (0.0, -400.0), life_s=(5.0, 6.0))
    for _ in range(30):
        b.step(1 / 120, surface)
    assert b.count == 0


def test_motion_blur_smears_only_the_athlete_edges():
    base = dict(profile="front_crawl", seconds=0.3, fps=60, empty_seconds=0.0, speed_mps=0.0, seed=2,
                bubbles=False)
    for a, b in zip(iter_frames(SceneConfig(**base, blur=True)), iter_frames(SceneConfig(**base, blur=False))):
        pass  # the last frame of each
    assert np.array_equal(a.truth["mask"], b.truth["mask"])  # the truth is the pose at the timestamp
    diff = cv2.absdiff(a.bgr, b.bgr).max(axis=2) > 12
    assert diff.sum() > 100
    m = a.truth["mask"].astype(np.uint8)
    near = cv2.dilate(m, np.ones((25, 25), np.uint8)).astype(bool) & ~cv2.erode(m, np.ones((5, 5), np.uint8)).astype(bool)
    assert (diff & near).sum() / diff.sum() > 0.97


def test_parametric_jog_when_no_motion_file_is_given():
    cfg = SceneConfig(profile="running", seconds=0.8, fps=60, empty_seconds=0.0, treadmill=True, seed=1,
                      timestamp_jitter_us=50.0)
    frames = list(iter_frames(cfg))
    ang = np.array([f.truth["angles_deg"] for f in frames])
    prof = body.RUNNING
    thigh_r, thigh_l = ang[:, prof.index("thigh_r")], ang[:, prof.index("thigh_l")]
    assert np.corrcoef(thigh_r, thigh_l)[0, 1] < -0.8  # legs in opposition
    knee = ang[:, prof.index("shank_r")] - thigh_r
    assert knee.min() < -80 and knee.max() < 0  # flexed through the swing, never hyper-extended
    lowest = [np.flatnonzero(f.truth["mask"].any(axis=1)).max() for f in frames]
    ts = np.array([f.truth["timestamp_ns"] for f in frames])
    assert 0 < np.std(np.diff(ts)) < 200_000  # jittered like a driver's timestamps, still in order
    ground = frames[0].truth["water_line_v"]
    assert np.all(ground == -1)  # no water on a track
    assert max(lowest) - min(lowest) < 60  # feet near the ground line throughout


def test_an_interrupted_render_leaves_no_files(tmp_path):
    def stop(_msg):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_scene(tmp_path / "cut", SceneConfig(seconds=0.1, fps=60, empty_seconds=0.0, seed=1), progress=stop)
    assert list(tmp_path.iterdir()) == []


def test_truth_coordinates_at_the_processing_size_follow_the_pixels():
    import cv2

    from poolcap.synth.truth import to_processing_px

    centre = np.array([401.3, 207.8])  # render pixels (1280x720)
    img = np.zeros((720, 1280), np.float32)
    cv2.circle(img, tuple(int(round(c * 16)) for c in centre), 40 * 16, 1.0, -1, lineType=cv2.LINE_AA, shift=4)
    half = cv2.resize(img, (640, 360), interpolation=cv2.INTER_AREA)  # as the scenes are segmented

    def centroid(im):
        v, u = np.mgrid[:im.shape[0], :im.shape[1]]
        return np.array([(u * im).sum(), (v * im).sum()]) / im.sum()

    drawn, seen = centroid(img), centroid(half)
    assert np.abs(drawn - centre).max() < 0.1
    assert np.abs(to_processing_px(drawn, 0.5) - seen).max() < 1e-3
    assert np.abs(drawn * 0.5 - seen).min() > 0.24  # scaling alone is a quarter pixel off
