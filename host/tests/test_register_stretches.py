"""Short islands of registrable frames, far from the rest, are left out of the registration."""

import json

import numpy as np

from poolcap import analyze
from poolcap.register import session_input
from poolcap.register.session_input import SessionMasks
from poolcap.register.stretches import followable, split

FRAME_NS = 8_333_333  # 120 fps


def times(frames):
    return np.asarray(frames, np.int64) * FRAME_NS


def test_islands_at_the_start_go_the_main_stretch_stays():
    # as a demo recording began: 7 frames, 29 left out, 5 frames, 30 left out, then the main run
    # with a few single frames missing (a drop, a frame touching the edge)
    frames = list(range(0, 7)) + list(range(36, 41)) + [f for f in range(71, 400) if f % 50 != 0]
    keep = followable(times(frames), key_index=100)
    assert not keep[:12].any()
    assert keep[12:].all()
    assert [len(r) for r in split(times(frames), 0.1)] == [7, 5, len(frames) - 12]


def test_the_key_frames_stretch_is_kept_however_short_and_long_ones_elsewhere_too():
    frames = list(range(0, 20)) + list(range(100, 200)) + list(range(300, 310))
    keep = followable(times(frames), key_index=5)  # the key in the 20-frame island (0.16 s)
    assert keep[:20].all() and keep[20:120].all()  # the 100-frame stretch lasts 0.83 s
    assert not keep[120:].any()  # 10 frames, 0.08 s, no key
    assert followable(times(frames), key_index=5, stretch_gap_s=0).all()


def _masks_with_an_island(n_island=4, gap_frames=36, n_main=36):
    from test_register_stages import rendered_masks

    base, theta = rendered_masks(n_island + n_main)
    seq = np.concatenate([np.arange(100, 100 + n_island),
                          np.arange(100 + n_island + gap_frames, 100 + n_island + gap_frames + n_main)])
    return SessionMasks(seq, 1_000_000_000 + seq * FRAME_NS, base.packed, base.width, base.height,
                        base.water_rows, base.meta, []), seq


def test_the_register_stage_leaves_the_island_out_and_says_so(tmp_path, monkeypatch):
    masks, seq = _masks_with_an_island()
    monkeypatch.setattr(session_input, "read_session", lambda path, params=None: masks)
    session = tmp_path / "20261213T080000Z-island"
    session.mkdir()
    params = {"model": {"method": "template", "height_px": 200.0, "key_sequence": int(seq[10])}}
    analyze.analyze_session(session, stages=["model", "register"], params=params, log=lambda m: None)
    rec = json.loads((session / "analysis" / "register" / "stage.json").read_text())
    assert rec["frames"] == 36 and rec["islands_left_out"] == 4
    z = np.load(session / "analysis" / "register" / "registration.npz")
    assert list(z["sequence"]) == list(seq[4:])
