"""Model maker 1: a label image (one label per segment), as drawn in any image editor.

A label image is either single-channel with value ``i + 1`` for segment ``i`` of the profile
(0 = background), or colour using :data:`PALETTE` (``poolcap model palette`` writes a legend).
Joints are placed at the centroid of the overlap of two neighbouring segments (thesis 2.2.2):
labels do not overlap, so each label is grown by a couple of pixels and the grown regions'
intersection is taken, which is the band along their shared border.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from .. import body
from ..errors import UserError
from .hidden import complete_hidden
from .model_file import Model

# Distinct colours (RGB) for label images painted by hand, in profile order.
PALETTE = np.array([
    (230, 25, 75), (60, 180, 75), (255, 225, 25), (0, 130, 200), (245, 130, 48), (145, 30, 180),
    (70, 240, 240), (240, 50, 230), (210, 245, 60), (250, 190, 212), (0, 128, 128), (220, 190, 255),
    (170, 110, 40), (128, 0, 0), (170, 255, 195)], np.uint8)

GROW_PX = 2  # how far labels are grown to find the overlap band between neighbours


def read_label_image(path: str | Path, prof: body.Profile) -> np.ndarray:
    """Read a label PNG (index or palette colours) into an (H, W) uint8 label array."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise UserError(f"cannot read the label image {path}: give a PNG with one label per segment")
    n = len(prof.segments)
    if img.ndim == 2:
        labels = img.astype(np.int64)
        if labels.max() > n:
            raise UserError(f"label image {path} has label {labels.max()} but profile {prof.name} has "
                            f"{n} segments: use values 1..{n} (0 = background) or the palette colours")
        return labels.astype(np.uint8)
    rgb = cv2.cvtColor(img[..., :3], cv2.COLOR_BGR2RGB).astype(np.int32)
    # nearest palette colour within a tolerance (anti-aliased edges of a brush count as background)
    d = np.abs(rgb[:, :, None, :] - PALETTE[None, None, :n].astype(np.int32)).sum(-1)
    best = d.argmin(-1)
    labels = np.where(d.min(-1) <= 60, best + 1, 0).astype(np.uint8)
    return labels


def _grow(mask: np.ndarray, r: int) -> np.ndarray:
    k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))
    return cv2.dilate(mask.astype(np.uint8), k) > 0


def overlap_centroid(a: np.ndarray, b: np.ndarray, grow: int = GROW_PX) -> np.ndarray:
    """Centroid of the overlap of two segment masks (grown first when they merely touch)."""
    ov = a & b
    if ov.sum() < 3:
        ov = _grow(a, grow) & _grow(b, grow)
    if not ov.any():
        return np.full(2, np.nan)
    v, u = np.nonzero(ov)
    return np.array([u.mean(), v.mean()])


def tip_of(points: np.ndarray, joint: np.ndarray) -> np.ndarray:
    """Distal end of a leaf segment: along its principal axis, away from its joint, at its extent."""
    c = points.mean(axis=0)
    cov = np.cov((points - c).T)
    w, vec = np.linalg.eigh(cov)
    axis = vec[:, -1]
    if np.dot(c - joint, axis) < 0:
        axis = -axis
    reach = np.max((points - joint) @ axis)
    return joint + axis * reach


def estimate_height_px(prof: body.Profile, proximal: np.ndarray, distal: np.ndarray) -> float:
    """Standing height in pixels from the segments that run joint to joint (median ratio)."""
    has_child = {s.parent for s in prof.segments}
    ratios = [np.hypot(*(distal[i] - proximal[i])) / s.length
              for i, s in enumerate(prof.segments) if s.name in has_child and s.parent is not None]
    if not ratios:
        ratios = [np.hypot(*(distal[i] - proximal[i])) / s.length for i, s in enumerate(prof.segments)]
    return float(np.median(ratios))


def add_joint_caps(prof: body.Profile, masks: list[np.ndarray], proximal: np.ndarray) -> list[np.ndarray]:
    """Give each segment and its parent the disc of pixels around their shared joint.

    Hand-drawn segments end at a line; once a limb bends, that line would leave a notch at the
    joint. The thesis draws segments overlapping; the disc (radius = half the body's local width)
    is that overlap.
    """
    union = np.zeros_like(masks[0])
    for m in masks:
        union |= m
    dist = cv2.distanceTransform(union.astype(np.uint8), cv2.DIST_L2, 5)
    h, w = union.shape
    vv, uu = np.mgrid[0:h, 0:w]
    out = [m.copy() for m in masks]
    names = prof.names
    for i, s in enumerate(prof.segments):
        if s.parent is None:
            continue
        j = names.index(s.parent)
        ju, jv = proximal[i]
        r = float(dist[int(np.clip(round(jv), 0, h - 1)), int(np.clip(round(ju), 0, w - 1))])
        if r < 1:
            continue
        disc = ((uu - ju) ** 2 + (vv - jv) ** 2 <= r * r)
        out[i] |= disc & masks[j]
        out[j] |= disc & masks[i]
    return out


def _partner_seen(name: str, names: list[str], masks: list[np.ndarray]) -> bool:
    """The other side's same segment has pixels."""
    if name[-2:] not in ("_r", "_l"):
        return False
    other = name[:-2] + ("_l" if name.endswith("_r") else "_r")
    return other in names and masks[names.index(other)].sum() >= 3


def model_from_masks(prof: body.Profile, masks: list[np.ndarray], *, proximal=None, distal=None,
                     height_px: float | None = None, source: str = "labels", key_sequence: int = -1,
                     caps: bool = True, complete: bool = True) -> Model:
    """Build a model from per-segment masks; joints from overlaps unless given. ``complete``:
    segments hidden at the key frame take the other side's shape (:mod:`.hidden`)."""
    n = len(prof.segments)
    names = prof.names
    missing = [prof.segments[i].name for i in range(n) if masks[i].sum() < 3]
    if complete and proximal is not None:
        # with the joints known, a right or left segment hidden whole takes its partner's shape
        # (below), as one hidden in part does
        missing = [m for m in missing if not _partner_seen(m, names, masks)]
    if missing:
        raise UserError(f"body model: segment(s) {', '.join(missing)} are missing from the key frame's "
                        f"labels: every segment of the {prof.name} profile needs some pixels")
    labels = np.zeros(masks[0].shape, np.uint8)
    for i in range(n):
        labels[masks[i] & (labels == 0)] = i + 1
    if proximal is None:
        proximal = np.full((n, 2), np.nan)
        for i, s in enumerate(prof.segments):
            if s.parent is None:
                kids = [k for k, c in enumerate(prof.segments) if c.parent == s.name and c.attach == "proximal"]
                kid_mask = np.zeros_like(masks[i])
                for k in kids:
                    kid_mask |= masks[k]
                proximal[i] = overlap_centroid(masks[i], kid_mask)
            else:
                proximal[i] = overlap_centroid(masks[i], masks[names.index(s.parent)])
        bad = [prof.segments[i].name for i in range(n) if not np.all(np.isfinite(proximal[i]))]
        if bad:
            raise UserError(f"body model: segment(s) {', '.join(bad)} do not touch their parent in the "
                            f"label image: draw neighbouring segments touching")
    proximal = np.asarray(proximal, float)
    if caps:
        masks = add_joint_caps(prof, masks, proximal)
    points = []
    for m in masks:
        v, u = np.nonzero(m)
        points.append(np.stack([u, v], axis=1).astype(np.float64))
    if distal is None:
        distal = np.full((n, 2), np.nan)
        for i, s in enumerate(prof.segments):
            kids = [k for k, c in enumerate(prof.segments) if c.parent == s.name and c.attach == "distal"]
            distal[i] = proximal[kids[0]] if kids else tip_of(points[i], proximal[i])
    distal = np.asarray(distal, float)
    if height_px is None:
        height_px = estimate_height_px(prof, proximal, distal)
    notes = {}
    if complete:
        points, hidden = complete_hidden(prof, points, proximal, distal)
        if hidden:
            notes["hidden_at_key_frame"] = hidden
    return Model(profile=prof.name, image_size=masks[0].shape, height_px=float(height_px), points=points,
                 proximal=proximal, distal=distal, labels=labels, source=source, key_sequence=key_sequence,
                 notes=notes)


def from_label_image(labels: np.ndarray, profile: str, *, height_px: float | None = None,
                     key_sequence: int = -1) -> Model:
    """Model from an (H, W) label array (0 background, i + 1 segment i)."""
    prof = body.profile(profile)
    masks = [labels == i + 1 for i in range(len(prof.segments))]
    return model_from_masks(prof, masks, height_px=height_px, source="labels", key_sequence=key_sequence)
