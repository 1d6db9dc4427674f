"""Rendered scenes for the registration tests and benchmark: silhouettes as the device makes them.

``poolcap synth`` renders a scene with ground truth; the device would then segment each frame.
:func:`segmented_scene` does both in memory: it renders the frames (bubbles, motion blur, waves,
the surface above which nothing can be measured), scales them to the processing size, and
segments them the way the thesis and the device do (4.2.2): a Gaussian background model on the
blue channel (all three channels on dry land), learnt on the empty pool first, the region above
the surface set to background, a morphological opening and closing. The result carries the
truth scaled to the same size.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass
class Scene:
    profile: str
    fps: float
    sil: np.ndarray  # (F, H, W) bool, segmented
    valid: np.ndarray  # (F, H, W) bool, under water (or the whole frame when running)
    true_mask: np.ndarray  # (F, H, W) bool
    angles: np.ndarray  # (F, S) truth, continuous
    root_uv: np.ndarray  # (F, 2) at processing size
    proximal: np.ndarray  # (F, S, 2)
    distal: np.ndarray  # (F, S, 2)
    above_water: np.ndarray  # (F, S)
    occluded: np.ndarray  # (F, S)
    height_px: float  # at processing size
    names: list[str]

    def __len__(self) -> int:
        return len(self.sil)


def segment_frames(frames_bgr, water_rows, size, *, learn_frames: int, swimming: bool = True) -> np.ndarray:
    """Background subtraction on the blue channel at the processing size (thesis 4.2.2).

    The background is learnt per pixel (mean and spread over the empty frames, which is how a
    Gaussian background model sees moving caustics); a pixel is foreground when it departs from
    it by more than three spreads and a fixed margin — under water the swimmer is darker than
    the water in blue, so bubbles (bright) punch holes rather than add blobs. Rows above the
    surface are background. Then an opening and a closing, and small specks are dropped.
    """
    w, h = size
    # swimming: the blue channel (the swimmer darker than the water in blue); on dry land all
    # three channels, the largest departure counting: a runner's lit limbs can match the
    # background in blue alone, and blue-only kept barely 60 % of the body (make bench-register)
    chans = [0] if swimming else [0, 1, 2]
    imgs = [np.ascontiguousarray(cv2.resize(b, (w, h), interpolation=cv2.INTER_AREA)[..., chans]) for b in frames_bgr]
    bg = np.array(imgs[:learn_frames], np.float32)
    mean = bg.mean(axis=0)
    spread = np.maximum(bg.std(axis=0), 2.0)
    k_open = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (3, 3))
    k_close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
    out = []
    for i, img in enumerate(imgs):
        diff = (mean - img) if swimming else np.abs(mean - img)
        m = (diff > np.maximum(3.0 * spread, 22.0)).any(axis=-1).astype(np.uint8)
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, k_open)
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, k_close)

        n, lab, st, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
        keep = np.zeros(n, bool)
        keep[1:] = st[1:, cv2.CC_STAT_AREA] >= 40
        m = keep[lab]
        if water_rows is not None:
            m &= np.arange(h)[:, None] >= water_rows[i][None, :]
        out.append(m)
    return np.array(out)


def segmented_scene(profile: str, *, seconds: float = 2.0, size=(640, 360), seed: int = 1,
                    motion_file: str | None = None, bubbles: bool = True, blur: bool = True,
                    waves: bool = True, empty_seconds: float = 0.5, stroke_rate_cpm: float | None = None,
                    fps: int = 120) -> Scene:
    """Render ``profile`` at 1280x720, segment at ``size``; keep only frames with the athlete."""
    from ..synth.render import SceneConfig, iter_frames

    cfg = SceneConfig(profile=profile, seconds=seconds + empty_seconds, fps=fps, empty_seconds=empty_seconds,
                      speed_mps=0.0, seed=seed, bubbles=bubbles, blur=blur, waves=waves,
                      motion_file=motion_file, treadmill=profile == "running",
                      stroke_rate_cpm=stroke_rate_cpm)
    k = size[0] / cfg.width
    frames, truths = [], []
    for fr in iter_frames(cfg):
        frames.append(fr.bgr)
        truths.append(fr.truth)
    swimming = profile != "running"
    learn = int(round(empty_seconds * fps))
    if swimming:
        # the surface row per column at the processing size, a little margin for the waves' blur
        rows = [np.ceil(cv2.resize(t["water_line_v"][None, :].astype(np.float32), (size[0], 1),
                                   interpolation=cv2.INTER_AREA)[0] * k + 2).astype(int) for t in truths]
    else:
        rows = None
    sil = segment_frames(frames, rows, size, learn_frames=learn, swimming=swimming)
    keep = [i for i, t in enumerate(truths) if t.get("swimmer_present")]
    from .. import body

    # the truth's angles are wrapped per frame; continuous ones compare with the tracker's
    ang = np.array([truths[i]["angles_deg"] for i in keep], float)
    ang = np.rad2deg(np.unwrap(np.deg2rad(ang), axis=0))
    names = body.profile(profile).names
    w, h = size
    if rows is not None:
        valid = np.array([np.arange(h)[:, None] >= rows[i][None, :] for i in keep])
    else:
        valid = np.ones((len(keep), h, w), bool)
    true_mask = np.array([cv2.resize(truths[i]["mask"].astype(np.uint8), size, interpolation=cv2.INTER_AREA) > 0
                          for i in keep])
    from ..synth.truth import to_processing_px

    def scaled(key):  # render pixels -> processing pixels
        return to_processing_px(np.array([truths[i][key] for i in keep], float), k)

    return Scene(profile=profile, fps=fps, sil=sil[keep], valid=valid, true_mask=true_mask, angles=ang,
                 root_uv=scaled("root_uv"), proximal=scaled("proximal_uv"), distal=scaled("distal_uv"),
                 above_water=np.array([truths[i]["above_water"] for i in keep]),
                 occluded=np.array([truths[i]["occluded"] for i in keep]),
                 height_px=cfg.height_px_eff * k, names=list(names))
