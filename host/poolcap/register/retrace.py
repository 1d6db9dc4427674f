"""Track a re-placed limb back over the frames before it was found.

When the lost-limb search (:meth:`.track.Tracker._recover`) re-places a limb, the frames just
before were wrong for that limb: the tracker had carried it on from where it lost it (typically
an arm entering the water, which arrives from the blind recovery above the surface through the
splash, where too little of it is segmented to pull it in). Going the other way in time the
limb comes from frames where it is clearly seen. So the limb alone is tracked back from the
re-placed pose, the rest of the body held at each frame's result, and its angles are kept
frame by frame where eq. 7 prefers them. It stops where eq. 7 gains nothing for a few frames in
a row (the two tracks agree, or the limb is above water where neither can be checked), where it
would lie on the other side's same limb (as the lost-limb search refuses), or after
``retrace_max_frames``.
"""

from __future__ import annotations

import numpy as np


def retrace_limb(eng, sils, valid_of, root, theta, start: int, top: int, direction: int, stop: int,
                 progress=None) -> list[int]:
    """Re-track limb ``top`` from frame ``start`` (its re-placed pose) in ``direction`` (-1 back in
    time, +1 forward) up to, not including, frame ``stop``. Changes ``theta`` in place and returns
    the frames it changed."""
    p = eng.p
    prev = start - direction  # the frame tracked after the re-placement, for the velocity
    t1 = theta[start].copy()
    t0 = theta[prev].copy() if 0 <= prev < len(theta) and np.all(np.isfinite(theta[prev])) else t1.copy()
    changed, misses = [], 0
    i = start + direction
    for _ in range(p.retrace_max_frames):
        if (i - stop) * direction >= 0 or not np.all(np.isfinite(theta[i])):
            break
        pred = t1 + p.velocity_damping * (t1 - t0)
        sil, valid = sils[i], valid_of(i)
        new, e_new, e_old = eng.fit_limb(sil, valid, root[i], theta[i], pred, top, omega=t1 - t0)
        if e_new < e_old - p.retrace_gain_px and eng.lies_on_partner(sil, valid, root[i], new, top):
            # the re-track has slid onto the other side's same limb (an arm traced back into its
            # blind recovery finds the other arm's pixels): what the lost-limb search refuses
            break
        if e_new < e_old - p.retrace_gain_px:
            theta[i] = new
            changed.append(i)
            misses = 0
        else:
            misses += 1
            if misses >= p.retrace_misses:
                break
        t0, t1 = t1, new  # the re-track follows its own hypothesis, kept or not
        i += direction
    return changed
