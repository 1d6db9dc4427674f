"""Register a whole sequence of silhouettes: from the model's key frame forward and backward.

Both modes share this driver: :class:`.track.Tracker` (default) or :class:`.faithful.Faithful`
(the thesis's PSO/GA). The result holds, per frame and segment, the angle, the shares of points
under water / on the silhouette / exposed, and the flags derived from them.
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ..model.model_file import Model
from .rig import Rig
from .track import TrackParams, Tracker


@dataclass
class Registration:
    names: list[str]
    root_uv: np.ndarray  # (F, 2) root (hip joint centre) position
    theta: np.ndarray  # (F, S) continuous degrees
    proximal: np.ndarray  # (F, S, 2)
    distal: np.ndarray  # (F, S, 2)
    under_water: np.ndarray  # (F, S) share of the segment's points in the valid region
    fit: np.ndarray  # (F, S) share of those on the silhouette
    exposed: np.ndarray  # (F, S) share not covered by other segments
    objective: np.ndarray  # (F,) eq. 7 in pixels
    cpu_s: np.ndarray  # (F,) CPU time per frame
    mode: str
    refits: np.ndarray = field(default_factory=lambda: np.zeros(0))
    params: dict = field(default_factory=dict)
    # (F, S) where the confidence is low: how firmly the silhouette still holds the angle
    # (pinned.py; NaN where not measured)
    pinned: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    @property
    def above_water(self) -> np.ndarray:
        return self.under_water < self.params.get("above_water_below", 0.5)

    @property
    def occluded(self) -> np.ndarray:
        return ~self.above_water & (self.exposed < self.params.get("occluded_below", 0.25))

    @property
    def confidence(self) -> np.ndarray:
        """How far a segment's angle can be trusted, 0..1: its fit times its under-water share,
        reduced when other segments hide it."""
        return np.clip(self.fit * self.under_water * np.minimum(1.0, self.exposed / 0.5), 0.0, 1.0)

    @property
    def theta_wrapped(self) -> np.ndarray:
        return 180.0 - np.mod(180.0 - self.theta, 360.0)


def make_engine(rig: Rig, shape, mode: str, params: dict | None):
    params = dict(params or {})
    if mode == "default":
        return Tracker(rig, shape, TrackParams.from_dict(params))
    if mode == "pso":
        from .faithful import Faithful, FaithfulParams

        return Faithful(rig, shape, FaithfulParams.from_dict(params))
    raise ValueError(f"unknown registration mode {mode!r}: use 'default' or 'pso'")


def _retrace(eng, sils, valid_of, k, replaced, root, theta, stats, obj, cpu) -> None:
    """Each re-placed limb tracked back toward the key frame over the frames it was lost in
    (:mod:`.retrace`); the changed frames' statistics and eq. 7 recomputed."""
    from .retrace import retrace_limb

    for b, seg in replaced:
        t0 = time.process_time()
        direction = -1 if b > k else 1
        for i in retrace_limb(eng, sils, valid_of, root, theta, b, seg, direction, stop=k):
            stats[i], obj[i] = eng.measure(sils[i], valid_of(i), root[i], theta[i])
        cpu[b] += time.process_time() - t0  # counted where it was caused: the speed stays honest


def _two_way(eng, sils, valid_of, k, root, theta, stats, obj, cpu) -> None:
    """The arms (``TrackParams.two_way``) tracked the other way in time as well and combined with
    the main track (:mod:`.twoway`); the changed frames' statistics and eq. 7 recomputed, the CPU
    spread over the tracked frames."""
    from .twoway import combine, limbs_other_way

    F = len(theta)
    t0 = time.process_time()
    tops = eng.two_way_tops()
    other = limbs_other_way(eng, sils, valid_of, root, theta, k, tops)
    # a lag to cancel only in front of the body: a far limb inside the outline is hidden there
    averaged = [t for t in tops if eng.rig.in_front(t)]
    mixed = combine(eng, sils, valid_of, root, theta, other, tops, eng.p.two_way_agree_deg, eng.p.two_way_gain_px,
                    averaged=averaged, mean_margin_px=eng.p.two_way_mean_margin_px)
    for i in np.flatnonzero(np.any(mixed != theta, axis=1)):
        theta[i] = mixed[i]
        stats[i], obj[i] = eng.measure(sils[i], valid_of(i), root[i], theta[i])
    spent = time.process_time() - t0
    others = np.arange(F) != k  # the key frame's pose is the model's own: every other frame was tracked back
    cpu[others] += spent / max(int(others.sum()), 1)


def _two_way_body(eng, sils, valid_of, k, root, theta, stats, obj, cpu) -> None:
    """The whole body tracked the other way in time as well (``TrackParams.two_way = "body"``),
    each frame the mean of the two poses where they agree, or the one of them eq. 7 prefers to the
    mean (:mod:`.twoway`); the changed frames' statistics and eq. 7 recomputed, the CPU spread
    over the tracked frames."""
    from .twoway import AGREE_HEIGHT_SHARE, average_body_where_agreeing, body_mean_only_where_it_fits, body_other_way

    t0 = time.process_time()
    other_root, other = body_other_way(eng, sils, valid_of, root, theta, k)
    new_root, new_theta, agree = average_body_where_agreeing(
        root, theta, other_root, other, eng.p.two_way_agree_deg, AGREE_HEIGHT_SHARE * eng.rig.model.height_px)
    agree[k] = False  # the key frame's pose is the model's own
    if eng.p.two_way_mean_margin_px is not None:
        body_mean_only_where_it_fits(eng, sils, valid_of, root, theta, other_root, other, new_root, new_theta, agree,
                                     eng.p.two_way_mean_margin_px)
    for i in np.flatnonzero(agree):
        root[i], theta[i] = new_root[i], new_theta[i]
        stats[i], obj[i] = eng.measure(sils[i], valid_of(i), root[i], theta[i])
    spent = time.process_time() - t0
    others = np.arange(len(theta)) != k
    cpu[others] += spent / max(int(others.sum()), 1)


@contextmanager
def _opencv_on_one_thread():
    """The tracker is one core by design; OpenCV's thread pool on its small regions (the blob
    labelling of the lost-limb test) only added CPU: 0.91 against 0.47 ms a call."""
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def register_sequence(sils, valids, model: Model, *, key_index: int = 0, mode: str = "default",
                      params: dict | None = None, frames: list[int] | None = None,
                      progress=None) -> Registration:
    """Register every frame of ``sils`` (F, H, W) with ``valids`` (F, H, W) (or one (H, W) mask).

    Tracking starts at ``key_index`` (the model's key frame, where the model's own pose is the
    answer) and runs forward to the end, then backward to the start; re-placed limbs are tracked
    back (:mod:`.retrace`), and the near arm (a runner or a butterfly swimmer: the whole body; a
    runner at two sub-pixel phases of the model, :mod:`.phases`) also from both ends inward
    (:mod:`.twoway`). ``frames`` restricts the
    work to a subset (the rest are NaN), e.g. for the slow mode.
    """
    with _opencv_on_one_thread():
        return _register_sequence(sils, valids, model, key_index=key_index, mode=mode, params=params,
                                  frames=frames, progress=progress)


def _register_sequence(sils, valids, model: Model, *, key_index, mode, params, frames, progress) -> Registration:
    def valid_of(i):
        return valids if np.ndim(valids) == 2 else valids[i]

    eng, k, root, theta, stats, obj, cpu, refits = _track(sils, valid_of, model, key_index=key_index, mode=mode,
                                                          params=params, frames=frames, progress=progress)
    if isinstance(eng, Tracker) and frames is None and eng.p.model_phases > 1:
        _other_phases(eng, sils, valid_of, model, k, root, theta, stats, obj, cpu, params, progress)
    return _assemble(eng.rig, sils, valid_of, root, theta, stats, obj, cpu, refits, mode, params)


def _track(sils, valid_of, model: Model, *, key_index, mode, params, frames, progress):
    """One model's track over the sequence: from the key frame forward, then backward; re-placed
    limbs tracked back, the limbs of ``two_way`` (or the whole body) the other way too."""
    rig = Rig.from_model(model)
    F = len(sils)
    shape = sils[0].shape
    eng = make_engine(rig, shape, mode, params)
    n = rig.n
    root = np.full((F, 2), np.nan)
    theta = np.full((F, n), np.nan)
    stats = np.zeros((F, n, 4))
    obj = np.full(F, np.nan)
    cpu = np.full(F, np.nan)
    refits = np.zeros(F, int)
    todo = set(range(F)) if frames is None else set(frames)
    replaced: list[tuple[int, int]] = []  # (frame, limb) the lost-limb search re-placed

    def run(i, first=False):
        eng.frame = i  # the faithful mode's butterfly bounds depend on the frame's phase
        t0 = time.process_time()
        if first:
            r0, t0_ = rig.rest_pose()
            eng.reset(r0, t0_)
            res = eng.fit(sils[i], valid_of(i), r0, t0_)
            eng.reset(res.root_uv, res.theta)
        else:
            res = eng.step(sils[i], valid_of(i))
        cpu[i] = time.process_time() - t0
        root[i], theta[i], stats[i], obj[i], refits[i] = res.root_uv, res.theta, res.stats, res.objective, res.refits
        replaced.extend((i, int(seg)) for seg in getattr(res, "replaced", ()))

    k = int(np.clip(key_index, 0, F - 1))
    run(k, first=True)
    key_state = list(eng.history)
    for i in range(k + 1, F):
        if i in todo or frames is None:
            run(i)
        if progress and i % 100 == 0:
            progress(f"register: frame {i}/{F}")
    eng.history = [h for h in key_state]
    for i in range(k - 1, -1, -1):
        run(i)
    if isinstance(eng, Tracker) and eng.p.retrace and frames is None:
        _retrace(eng, sils, valid_of, k, replaced, root, theta, stats, obj, cpu)
    if isinstance(eng, Tracker) and frames is None:
        if eng.p.two_way == "body":
            _two_way_body(eng, sils, valid_of, k, root, theta, stats, obj, cpu)
        elif eng.two_way_tops():
            _two_way(eng, sils, valid_of, k, root, theta, stats, obj, cpu)
    if frames is not None:
        drop = np.array([i not in todo for i in range(F)])
        theta[drop] = np.nan
        root[drop] = np.nan
    return eng, k, root, theta, stats, obj, cpu, refits


def _other_phases(eng, sils, valid_of, model, k, root, theta, stats, obj, cpu, params, progress) -> None:
    """The model drawn again a fraction of a pixel off and tracked again (:mod:`.phases`); each
    frame the mean pose of the tracks where they agree, its statistics and eq. 7 recomputed, the
    other tracks' CPU added to each frame's."""
    from .phases import shifted_models
    from .twoway import AGREE_HEIGHT_SHARE, poses_agree

    one = dict(params or {}, model_phases=1)
    roots, thetas = [root.copy()], [theta.copy()]
    for shift, m in shifted_models(model, eng.p.model_phases):
        _, _, r, t, _, _, c, _ = _track(sils, valid_of, m, key_index=k, mode="default", params=one, frames=None,
                                        progress=progress)
        roots.append(r - shift)  # back into the frame of the model as given
        thetas.append(t)
        cpu += c
    if len(roots) == 1:
        return
    agree = np.ones(len(theta), bool)
    for r, t in zip(roots[1:], thetas[1:]):
        agree &= poses_agree(root, theta, r, t, eng.p.two_way_agree_deg, AGREE_HEIGHT_SHARE * model.height_px)
    agree[k] = False  # the key frame's pose is the model's own
    for i in np.flatnonzero(agree):
        root[i] = np.mean([r[i] for r in roots], axis=0)
        theta[i] = np.mean([t[i] for t in thetas], axis=0)
        stats[i], obj[i] = eng.measure(sils[i], valid_of(i), root[i], theta[i])


def _assemble(rig, sils, valid_of, root, theta, stats, obj, cpu, refits, mode, params) -> Registration:
    F, n = theta.shape
    shape = sils[0].shape
    prox = np.full((F, n, 2), np.nan)
    dist = np.full((F, n, 2), np.nan)
    tr = Tracker(rig, shape)
    for i in range(F):
        if np.all(np.isfinite(theta[i])):
            prox[i] = tr.joints(root[i], theta[i])
            dist[i] = rig.distal(theta[i], prox[i])
    tot = np.maximum(stats[..., 0], 1)
    val = np.maximum(stats[..., 1], 1)
    p = dict(params or {})
    tp = TrackParams.from_dict(p)
    p.setdefault("above_water_below", tp.above_water_below)
    p.setdefault("occluded_below", tp.occluded_below)
    reg = Registration(names=rig.prof.names, root_uv=root, theta=theta, proximal=prox, distal=dist,
                       under_water=stats[..., 1] / tot, fit=stats[..., 2] / val, exposed=stats[..., 3] / val,
                       objective=obj, cpu_s=cpu, mode=mode, refits=refits, params=p)
    from ..fill import MIN_CONFIDENCE
    from .pinned import pinned_where

    # Limbs only: the core's subtree is the whole upper body, whose arms would pin a trunk that
    # was 58-61° wrong as the swimmer entered the view (a demo recording's first frames).
    limb = np.isin(np.arange(n), rig.limbs)
    low = (reg.confidence < MIN_CONFIDENCE) & ~reg.above_water & ~reg.occluded & limb
    reg.pinned = pinned_where(rig, sils, valid_of, root, theta, low, cpu_s=reg.cpu_s)
    return reg
