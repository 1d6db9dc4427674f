"""Segments hidden at the key frame, shaped after the other side's same segment.

A side view shows the far limbs only where the near ones and the trunk do not cover them: at a
key frame where the far forearm lies behind the body the silhouette gives it a few dozen pixels,
and a segment that small cannot be registered (the demo's recording: a far forearm of 37 points
against the near one's 207; the far arm was then lost, or the near arm tracked the far one, for
most of the session). Right and left segments have the same size, so a segment with less than
``MIN_SHARE`` of its partner's pixels takes its partner's shape instead: the partner's points in
its own frame (proximal joint, axis toward the distal end), scaled along the axis to this
segment's length and placed on this segment's joint and axis. Where it lies behind the body the
registration counts it only where nothing nearer covers the same pixels (eq. 7 counts the union).
"""

from __future__ import annotations

import numpy as np

from .. import body

# A segment with less than this share of its right/left partner's pixels is taken as hidden.
MIN_SHARE = 0.5


def _frame(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, float]:
    """Rotation image -> segment frame (x along p0 -> p1) and the segment's length."""
    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.hypot(*d))
    c, s = (d / length) if length > 0 else (1.0, 0.0)
    return np.array([[c, s], [-s, c]]), length


def _mapped(src: np.ndarray, p_src, R_src, len_src, p_dst, R_dst, len_dst) -> np.ndarray:
    """The pixels of a shape ``src`` (N, 2) moved from one segment frame to another: every pixel
    of the destination whose place in the source frame is a source pixel (mapped backwards, so
    that the shape has no holes where a rotation would leave them)."""
    u0, v0 = src.min(axis=0).astype(int)
    have = np.zeros(tuple(np.ptp(src, axis=0).astype(int)[::-1] + 1), bool)
    have[(src[:, 1] - v0).astype(int), (src[:, 0] - u0).astype(int)] = True
    # the destination's bounding box: the source's corners carried over
    local = (src - p_src) @ R_src.T
    local[:, 0] *= len_dst / len_src
    fwd = local @ R_dst + p_dst
    lo, hi = np.floor(fwd.min(axis=0)) - 1, np.ceil(fwd.max(axis=0)) + 1
    uu, vv = np.meshgrid(np.arange(lo[0], hi[0] + 1), np.arange(lo[1], hi[1] + 1))
    cand = np.stack([uu.ravel(), vv.ravel()], axis=1)
    back = (cand - p_dst) @ R_dst.T
    back[:, 0] *= len_src / len_dst
    q = np.round(back @ R_src + p_src).astype(int) - [u0, v0]
    ok = (q[:, 0] >= 0) & (q[:, 1] >= 0) & (q[:, 0] < have.shape[1]) & (q[:, 1] < have.shape[0])
    ok[ok] = have[q[ok, 1], q[ok, 0]]
    return cand[ok].astype(float)


def complete_hidden(prof: body.Profile, points: list[np.ndarray], proximal: np.ndarray, distal: np.ndarray,
                    *, min_share: float = MIN_SHARE) -> tuple[list[np.ndarray], dict[str, str]]:
    """The points with every hidden paired segment shaped after its partner, and a note per
    segment replaced (name -> why)."""
    names = prof.names
    out = [np.asarray(p, float) for p in points]
    notes: dict[str, str] = {}
    for i, name in enumerate(names):
        if name[-2:] not in ("_r", "_l"):
            continue
        j = names.index(name[:-2] + ("_l" if name.endswith("_r") else "_r"))
        mine, theirs = len(points[i]), len(points[j])
        if theirs == 0 or mine >= min_share * theirs:
            continue
        R_j, len_j = _frame(proximal[j], distal[j])
        R_i, len_i = _frame(proximal[i], distal[i])
        if len_j <= 0 or len_i <= 0:
            continue
        out[i] = _mapped(np.asarray(points[j], float), proximal[j], R_j, len_j, proximal[i], R_i, len_i)
        notes[name] = (f"{mine} pixels at the key frame against {theirs} for {names[j]}: hidden, "
                       f"shaped as {names[j]}")
    return out, notes
