"""Both knees in each other's place: a wrong pose of the two legs that no one-leg move undoes.

In a side view the legs cross every kick. Tracked through a crossing, the model's legs can come
out with each thigh at the other's angle while the feet stay where they are: each knee sits where
the other leg's knee is, each shank runs from there back to its own foot, and the two shanks
cross. Front crawl rendering 7 of the bench held that for 30 frames (thighs +17-20° and -15°,
shanks -16° and +14°) while eq. 7 rated it 185-660 px worse than the truth; a demo recording
showed it too (15-frame stretches, thighs +18° / -14°). The lost-limb search cannot get out of
it: any move of one leg puts that leg on the other one's pixels, costs more, or is refused as
lying on the other leg.

The candidate here is the way out: the thighs exchanged, the shanks re-aimed from the new knees
(without the pull to the prediction, which is the wrong pose), then thighs and shanks refined.
It is compared with the same re-aim without the exchange, not with the pose as tracked: a shank
re-aimed is a gain either way and no reason to exchange anything. The feet keep their angles
(with the knees exchanged they are where they belong; re-aimed in the splash at the surface they
made gains of their own, and the exchange was chosen for their sake). Exchanged legs whose
knees were right cost what the right pose costs, to within a few pixels (eq. 7 counts a pixel
once, whichever leg covers it), so the candidate must win by a large share of the legs' points,
and a candidate that moves each ankle to the other's place (the legs exchanged whole) is refused.

Off by default (``TrackParams.knee_exchange``): it mends the rendered scenes, but on the daemon's
recordings it was mixed (the numbers are in the note at ``track.SWEEPS``).
"""

from __future__ import annotations

import numpy as np

from . import search as S


def leg_pair(rig) -> tuple[int, int] | None:
    """The two thighs of a profile with two legs (front crawl, running), else None."""
    names = list(rig.prof.names)
    if "thigh_r" in names and "thigh_l" in names:
        return names.index("thigh_r"), names.index("thigh_l")
    return None


def exchanged_knees(eng, cost, root_uv, theta, thighs: tuple[int, int]) -> tuple[np.ndarray, float]:
    """The pose with the thighs exchanged and the shanks re-aimed, and how many pixels of eq. 7
    it gains (positive: better) over ``theta`` re-aimed the same way without the exchange, or
    ``theta`` itself if that is better.
    ``eng`` is the :class:`.track.Tracker` and ``cost`` the frame's cost map as its ``fit`` built
    it."""
    a, b = thighs
    swapped = np.array(theta, float)
    swapped[a], swapped[b] = theta[b], theta[a]
    cand = _reaimed(eng, cost, root_uv, swapped, thighs)
    if _feet_exchanged(eng, root_uv, theta, cand, thighs):
        return cand, float("-inf")
    control = _reaimed(eng, cost, root_uv, np.array(theta, float), thighs)
    # the re-aim's coarse step counts a quarter of the points, so it can end worse than it began
    e_keep = min(eng.objective(cost, root_uv, control), eng.objective(cost, root_uv, np.asarray(theta, float)))
    return cand, float(e_keep - eng.objective(cost, root_uv, cand))


def _feet_exchanged(eng, root_uv, theta, cand, thighs) -> bool:
    """Whether ``cand`` has each ankle nearer the other's place in ``theta`` than its own: the legs
    exchanged whole, not the knees. Eq. 7 cannot tell the legs apart (a side view's near and far
    leg models differ only by what the key frame showed of them, and it preferred exchanged legs by
    150 px on a demo recording); which is which is :mod:`poolcap.sides`' to decide."""
    rig = eng.rig
    feet = [int(rig.main_child[int(rig.main_child[t])]) for t in thighs]
    if min(feet) < 0:
        return False
    a0 = eng.joints(root_uv, np.asarray(theta, float))[feet]
    a1 = eng.joints(root_uv, cand)[feet]
    own = np.linalg.norm(a1 - a0, axis=1).sum()
    other = np.linalg.norm(a1 - a0[::-1], axis=1).sum()
    return bool(other < own)


def _reaimed(eng, cost, root_uv, theta, thighs) -> np.ndarray:
    """``theta`` (changed in place) with the shanks re-aimed from the knees, then thighs and
    shanks refined, by the tracker's 1-D searches with no pull to the prediction."""
    rig, p = eng.rig, eng.p
    eng._clear_cover()
    S.render(eng.cover, eng.mark, eng.rows, rig.pts, rig.off, eng._all, theta, eng.joints(root_uv, theta), 1)
    shanks = [int(rig.main_child[t]) for t in thighs]
    for m in shanks:
        eng._segment(cost, root_uv, theta, theta.copy(), m, p.knee_exchange_range_deg, False, lam=0.0)
    for m in (*thighs, *shanks):
        eng._segment(cost, root_uv, theta, theta.copy(), m, p.min_range_deg, True, lam=0.0)
    return theta
