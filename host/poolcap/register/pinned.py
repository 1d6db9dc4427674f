"""Is a segment's angle pinned by the silhouette, whatever its share of matching pixels?

The confidence (fit x under-water share x exposure) says how much of a segment agrees with the
silhouette, not how well that agreement fixes its angle. An arm entering the water through its
own splash fits half its pixels (confidence 0.3-0.5) and is still placed within 1-3°: the outline
it does match holds it. A foot skimming the surface at the same confidence sits on nothing of its
own, where the pull to the prediction left it, 20-50° off. What tells them apart is how much eq. 7
rises when the segment, with everything hanging from it, is turned a little: on the rendered front
crawl (three renderings, every under-water frame with confidence below 0.5) the forearms' rise
was 0.6-2.3 of a perfectly fitting rod's, every foot's and hand's under 0.3.

``pinned`` is that rise, the lesser of the two directions, as a share of a rod's: a rod of length
L turned by d radians about its joint uncovers L²d/2 pixels and covers as many. Short segments are
measured against at least ROD_FLOOR_PX: a foot lost 46° off on a demo recording still rose 11 px
(0.65 of its 17-px rod), the wrong feet of the rendered scenes up to 9 px, the forearms 26-119.
"""

from __future__ import annotations

import time

import numpy as np

from .rig import Rig, rot

TURN_DEG = 3.0
ROD_FLOOR_PX = 30.0


def world_points(rig: Rig, root_uv, theta) -> tuple[np.ndarray, list[np.ndarray]]:
    """The joints and every segment's points in the image at a pose (float; rounded where counted)."""
    theta = np.asarray(theta, float)
    J = rig.joints(root_uv, theta)
    return J, [rig.world_points(root_uv, theta, i, joints=J) for i in range(rig.n)]


def pinned(rig: Rig, sil: np.ndarray, valid: np.ndarray, root_uv, theta, seg: int, turn_deg: float = TURN_DEG,
           world: tuple[np.ndarray, list[np.ndarray]] | None = None) -> float:
    """eq. 7's rise when ``seg`` and its subtree turn by +-turn_deg about its joint (the lesser), over
    the rise of a perfectly fitting rod of the segment's length. ``world``: the pose's
    :func:`world_points`, when several segments of one frame are measured."""
    J, world = world_points(rig, root_uv, theta) if world is None else world
    sub = set(rig.subtrees[seg].tolist())
    pivot = J[seg]
    own = np.concatenate([world[i] for i in sub]) - pivot
    poses = [np.floor(own @ rot(d).T + pivot + 0.5).astype(int) for d in (0.0, -turn_deg, turn_deg)]
    h, w = sil.shape
    allp = np.concatenate(poses)
    lo = np.maximum(allp.min(axis=0) - 1, 0)
    hi = np.minimum(allp.max(axis=0) + 2, [w, h])
    if np.any(hi <= lo):
        return float("nan")
    box = (slice(lo[1], hi[1]), slice(lo[0], hi[0]))
    f = sil[box].astype(bool)
    v = valid[box].astype(bool)
    shape = f.shape

    def stamp(img, p):
        q = p - lo
        ok = (q[:, 0] >= 0) & (q[:, 1] >= 0) & (q[:, 0] < shape[1]) & (q[:, 1] < shape[0])
        img[q[ok, 1], q[ok, 0]] = True

    rest = np.zeros(shape, bool)
    others = [world[i] for i in range(rig.n) if i not in sub]
    if others:
        stamp(rest, np.floor(np.concatenate(others) + 0.5).astype(int))
    mism = []
    for p in poses:
        g = rest.copy()
        stamp(g, p)
        mism.append(int(np.count_nonzero((g != f) & v)))
    rod = rig.length_px[seg] ** 2 * np.deg2rad(turn_deg)
    return (min(mism[1], mism[2]) - mism[0]) / max(rod, ROD_FLOOR_PX)


def pinned_where(rig: Rig, sils, valid_of, root_uv: np.ndarray, theta: np.ndarray, todo: np.ndarray,
                 cpu_s: np.ndarray | None = None) -> np.ndarray:
    """``pinned`` for the (frame, segment) pairs marked in ``todo`` (F, S); NaN elsewhere. Each
    frame's CPU time is added to ``cpu_s`` (it is part of registering that frame)."""
    out = np.full(todo.shape, np.nan)
    for f in np.nonzero(todo.any(axis=1))[0]:
        if not (np.all(np.isfinite(theta[f])) and np.all(np.isfinite(root_uv[f]))):
            continue
        t0 = time.process_time()
        world = world_points(rig, root_uv[f], theta[f])
        for i in np.nonzero(todo[f])[0]:
            out[f, i] = pinned(rig, sils[f], valid_of(f), root_uv[f], theta[f], int(i), world=world)
        if cpu_s is not None and np.isfinite(cpu_s[f]):
            cpu_s[f] += time.process_time() - t0
    return out
