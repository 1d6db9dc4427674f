"""Which of the registrable frames the tracker can follow: stretches without long gaps.

The register stage leaves out frames where the athlete is partly out of view (:mod:`.stage`).
What remains at the start and end of a recording, while the swimmer enters or leaves the view,
is often a few frames here and there between long runs of left-out ones. The tracker carries its
pose from one registered frame to the next; across a quarter of a second an arm turns by 50° or
more at an ordinary stroke rate, so it arrives at such an island with the wrong arm and stays
wrong there (a demo recording: frames 541-549 and 578-582 before the main run from 612, 30
frames apart; the near upper arm 113-180° off in all twelve, most of that segment's squared
error over the whole recording).

So the frames are split wherever two registrable frames lie more than ``stretch_gap_s`` apart; the
stretch holding the key frame is kept, and so is every other stretch at least ``min_stretch_s``
long; the short islands are left out, as the frames around them were.
"""

from __future__ import annotations

import numpy as np


def split(timestamp_ns: np.ndarray, stretch_gap_s: float) -> list[np.ndarray]:
    """Indices of the stretches, in order: a new one wherever the next frame is over
    ``stretch_gap_s`` after the last."""
    t = np.asarray(timestamp_ns, np.int64)
    if len(t) == 0:
        return []
    cuts = np.nonzero(np.diff(t) > stretch_gap_s * 1e9)[0] + 1
    return np.split(np.arange(len(t)), cuts)


def followable(timestamp_ns: np.ndarray, key_index: int, stretch_gap_s: float = 0.1,
               min_stretch_s: float = 0.5) -> np.ndarray:
    """Which frames to register (bool per frame): the key frame's stretch, and every stretch of
    at least ``min_stretch_s``. ``stretch_gap_s`` <= 0 keeps every frame."""
    t = np.asarray(timestamp_ns, np.int64)
    keep = np.zeros(len(t), bool)
    if stretch_gap_s <= 0:
        keep[:] = True
        return keep
    for run in split(t, stretch_gap_s):
        span_s = (t[run[-1]] - t[run[0]]) / 1e9
        if key_index in run or span_s >= min_stretch_s:
            keep[run] = True
    return keep
