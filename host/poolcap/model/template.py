"""Model maker 3, automatic: the profile's template, scaled from the athlete's height, fitted to
the key frame's silhouette.

1. Height in pixels: given (athlete's height x the camera's pixels per metre), or estimated
   from the silhouette's area against the template's area at a neutral pose.
2. The template (``body.py`` capsules) in a neutral pose of the profile, facing either way, is
   placed over the silhouette by a grid search of the root's position.
3. Registration with a full-circle search per segment (:class:`poolcap.register.track.Tracker`,
   ``wide=True``) bends it onto the silhouette; the better-fitting facing direction wins.
4. The model is the template's capsules at the fitted pose, its joints where the fit put them.

A silhouette does not say which limb is the right one: the maker labels the limbs as the fit
found them; the sides stage keeps them consistent over time from there.
"""

from __future__ import annotations

import numpy as np

from .. import body
from ..errors import UserError
from .joints import capsule_masks
from .labels import model_from_masks
from .model_file import Model


def neutral_pose(prof: body.Profile, facing: int = 1) -> np.ndarray:
    """A neutral pose per profile, athlete facing +u (``facing=1``) or -u (``-1``)."""
    a = {}
    for s in prof.segments:
        n = s.name.rsplit("_", 1)[0] if s.side else s.name
        if prof.name == "running":
            a[s.name] = {"hip": 90.0, "hat": 90.0, "thigh": -80.0, "shank": -100.0, "foot": -10.0}[n]
        else:
            a[s.name] = {"hip": 0.0, "trunk": 0.0, "head": -5.0, "thigh": 180.0, "shank": 180.0,
                         "foot": 175.0, "upper_arm": -60.0, "forearm": -80.0, "hand": -85.0}[n]
    th = np.array([a[n] for n in prof.names])
    if facing < 0:
        th = 180.0 - th
    # a second arm or leg a little apart so the search can separate them
    for i, s in enumerate(prof.segments):
        if s.side == "l":
            th[i] += 12.0 * (1 if "arm" in s.name or "hand" in s.name else -1) * facing
    return th


def template_area_share(prof: body.Profile) -> float:
    """Silhouette area of the neutral template divided by height^2."""
    h = 200.0
    ch = body.forward_kinematics(prof, (400, 400), neutral_pose(prof), h)
    return float(body.render_silhouette(prof, ch, h, (800, 800)).sum()) / h ** 2


def estimate_height_px(prof: body.Profile, silhouette: np.ndarray) -> float:
    area = float(np.count_nonzero(silhouette))
    if area < 50:
        raise UserError("the key frame's silhouette is (almost) empty: choose a frame with the whole "
                        "athlete in view, or give the height in pixels")
    return float(np.sqrt(area / template_area_share(prof)))


def _template_model(prof, root_uv, theta, h, shape) -> Model:
    ch = body.forward_kinematics(prof, root_uv, theta, h)
    masks = capsule_masks(prof, ch.proximal, ch.distal, h, shape)
    return model_from_masks(prof, masks, proximal=ch.proximal, distal=ch.distal, height_px=h,
                            source="template", caps=False)


def fit_template(silhouette: np.ndarray, profile: str, *, height_px: float | None = None,
                 valid: np.ndarray | None = None, key_sequence: int = -1, facing: int | None = None) -> Model:
    """Fit the profile's template to one silhouette; returns the model (source ``template``)."""
    from ..register.rig import Rig
    from ..register.track import TrackParams, Tracker, cost_map

    prof = body.profile(profile)
    sil = np.ascontiguousarray(silhouette, bool)
    valid = np.ones_like(sil) if valid is None else np.ascontiguousarray(valid, bool)
    if np.count_nonzero(sil & valid) < 50:
        raise UserError("the key frame's silhouette is (almost) empty under water: choose a frame with "
                        "the whole athlete in view")
    h = float(height_px) if height_px else estimate_height_px(prof, sil & valid)
    shape = sil.shape
    v, u = np.nonzero(sil & valid)
    centre = np.array([u.mean(), v.mean()])
    best = None
    for face in ([facing] if facing else [1, -1]):
        theta = neutral_pose(prof, face)
        # the root relative to the body's middle at the neutral pose
        ch = body.forward_kinematics(prof, (0.0, 0.0), theta, h)
        mid = np.vstack([ch.proximal, ch.distal]).mean(axis=0)
        model0 = _template_model(prof, centre - mid, theta, h, shape)
        rig = Rig.from_model(model0)
        tr = Tracker(rig, shape, TrackParams(prior_px_per_deg2=0.0, waist_stiffness_px_per_deg2=0.0))
        cost = cost_map(sil, valid)
        # grid search of the root's position, the body rigid
        r0, t0 = rig.rest_pose()
        grid = np.arange(-0.2, 0.201, 0.025) * h
        cand = [(tr.objective(cost, r0 + (du, dv), t0), du, dv) for du in grid for dv in grid]
        _, du, dv = min(cand)
        root = r0 + (du, dv)
        # the body's core turns little from the neutral pose; the limbs go anywhere
        ranges = np.where(np.isin(np.arange(rig.n), rig.limbs), 180.0, 40.0)
        res = tr.fit(sil, valid, root, t0, wide=True, ranges=ranges)
        res = tr.fit(sil, valid, res.root_uv, res.theta, wide=True, ranges=ranges)
        res = tr.fit(sil, valid, res.root_uv, res.theta)
        if best is None or res.objective < best[0]:
            best = (res.objective, res.root_uv, res.theta)
    _, root, theta = best
    m = _template_model(prof, root, theta, h, shape)
    m.key_sequence = key_sequence
    m.notes = {"fit_objective_px": float(best[0]), "height_estimated": height_px is None, "shapes": "template"}
    return m
