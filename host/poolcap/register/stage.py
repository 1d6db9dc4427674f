"""Analysis stage ``register``: every frame's segment angles from the session's silhouettes.

Parameters (section ``[register]``): ``mode`` = ``default`` (tracker) or ``pso`` (thesis-faithful);
the tracker's options (:class:`poolcap.register.track.TrackParams` fields) and the faithful
mode's (:class:`poolcap.register.faithful.FaithfulParams`); ``min_fg_pixels`` (frames with a
smaller silhouette are not registered, default 50); ``edge_px`` (frames whose silhouette reaches
this close to the left or right edge — the athlete partly out of view — are not registered,
default 2; 0 registers them all); ``min_area_share`` (frames whose silhouette is smaller than this
share of the session's median are not registered either — half a body need not touch the edge —
default 0.6; 0 keeps them); ``stretch_gap_s`` and ``min_stretch_s`` (of what is left, a stretch
more than ``stretch_gap_s`` from the next registrable frame is registered only if it lasts
``min_stretch_s`` or holds the key frame — :mod:`.stretches`; defaults 0.1 and 0.5 s,
``stretch_gap_s`` 0 keeps them all); ``water_line_v`` (overrides the session).

Outputs: ``registration.npz`` (per frame and segment: ``theta_deg`` continuous, ``root_uv``,
``proximal_uv``/``distal_uv``, ``under_water``, ``fit``, ``exposed``, ``confidence``,
``pinned`` (limb segments under water and not hidden whose confidence is below 0.5: how firmly
the silhouette still holds the angle, :mod:`.pinned`; NaN elsewhere), ``above_water``, ``occluded``; per frame ``objective_px``, ``cpu_s``), ``segment_angles.csv``,
``overlay.png`` (the fitted model on eight silhouettes, and on the key frames when their
sequences were registered).
"""

from __future__ import annotations

NAME = "register"
REQUIRES = ["model"]


def run(ctx) -> None:
    import numpy as np

    from ..errors import UserError
    from ..model import load as load_model
    from .outputs import save_npz, write_angles_csv
    from .pipeline import register_sequence
    from .session_input import read_session
    from .stretches import followable

    model = load_model(ctx.input("model") / "model.npz")
    masks = read_session(ctx.session, ctx.params)
    if (masks.height, masks.width) != tuple(model.image_size):
        raise UserError(f"register: the model was made at {model.image_size[1]}x{model.image_size[0]} but the "
                        f"session's masks are {masks.width}x{masks.height}: re-run the model stage")
    min_px = int(ctx.params.get("min_fg_pixels", 50))
    edge = int(ctx.params.get("edge_px", 2))

    def in_view(i: int) -> bool:
        # An athlete cut by the left or right edge of the image is partly out of view: the model
        # cannot be matched to half a body (the thesis registers whole-body frames only).
        if edge <= 0:
            return True
        m = masks.mask(i)
        return not (m[:, :edge].any() or m[:, -edge:].any())

    use = [i for i in range(len(masks)) if masks.area(i) >= min_px and in_view(i)]
    if not use:
        raise UserError(f"register: no frame of {ctx.session.name} has a silhouette of {min_px} pixels or more")
    # An athlete half out of view may not touch the edge (the segmentation can lose the last
    # columns): a silhouette far smaller than the session's typical one is part of a body.
    share = float(ctx.params.get("min_area_share", 0.6))
    if share > 0:
        typical = float(np.median([masks.area(i) for i in use]))
        use = [i for i in use if masks.area(i) >= share * typical]

    def key_of(use) -> int:  # the registered frame nearest the model's key frame
        return int(np.argmin(np.abs(masks.sequence[use] - model.key_sequence))) if model.key_sequence >= 0 else 0

    keep = followable(masks.timestamp_ns[use], key_of(use), float(ctx.params.get("stretch_gap_s", 0.1)),
                      float(ctx.params.get("min_stretch_s", 0.5)))
    islands = int(np.count_nonzero(~keep))
    use = [i for i, k in zip(use, keep) if k]
    seq = masks.sequence[use]
    key = key_of(use)
    sils = _LazyMasks(masks, use)
    valid = masks.valid()
    mode = ctx.params.get("mode", "default")
    params = dict(ctx.params)
    if mode == "pso" and model.profile == "butterfly" and "reference" not in params:
        # thesis 3.4.1: the bounds come from the reference stroke at the same phase
        from ..synth.swim import Butterfly
        from .reference import PhaseBounds

        fps = float(masks.meta.get("fps", 60.0))
        params["reference"] = PhaseBounds.from_reference(Butterfly(), sils, fps, model.height_px)
    reg = register_sequence(sils, valid, model, key_index=key, mode=mode, params=params)
    npz = save_npz(ctx.out / "registration.npz", segment_names=np.array(reg.names), sequence=seq,
                   timestamp_ns=masks.timestamp_ns[use], theta_deg=reg.theta, root_uv=reg.root_uv,
                   proximal_uv=reg.proximal, distal_uv=reg.distal, under_water=reg.under_water, fit=reg.fit,
                   exposed=reg.exposed, confidence=reg.confidence, pinned=reg.pinned, above_water=reg.above_water,
                   occluded=reg.occluded, objective_px=reg.objective, cpu_s=reg.cpu_s,
                   key_index=np.array(key), mode=np.array(mode), profile=np.array(model.profile))
    csv = write_angles_csv(ctx.out / "segment_angles.csv", reg.names, seq, masks.timestamp_ns[use], reg.theta,
                           {"above_water": reg.above_water, "occluded": reg.occluded})
    png = ctx.out / "overlay.png"
    write_overlay(png, model, reg, sils, valid, seq, masks.key_frames)
    ctx.record(params=ctx.params, outputs=[npz, csv, png], mode=mode, frames=len(use), islands_left_out=islands,
               fps_cpu=float(np.nansum(np.isfinite(reg.cpu_s)) / max(np.nansum(reg.cpu_s), 1e-9)))


class _LazyMasks:
    """Frames unpacked on demand: a minute at 120 fps would not fit in memory unpacked."""

    def __init__(self, masks, use):
        self.m, self.use = masks, use

    def __len__(self):
        return len(self.use)

    def __getitem__(self, i):
        return self.m.mask(self.use[i])


def write_overlay(path, model, reg, sils, valid, seq, key_frames, n: int = 8) -> None:
    import cv2
    import numpy as np

    from .overlay import crop_box, draw_pose, silhouette_image, strip
    from .rig import Rig

    rig = Rig.from_model(model)
    F = len(sils)
    pick = np.unique(np.linspace(0, F - 1, min(n, F)).round().astype(int))
    ims, labels = [], []
    for i in pick:
        if not np.all(np.isfinite(reg.theta[i])):
            continue
        ims.append(draw_pose(silhouette_image(sils[i], valid), rig, reg.root_uv[i], reg.theta[i],
                             flags=reg.above_water[i] | reg.occluded[i]))
        labels.append(f"seq {int(seq[i])}")
    by_seq = {int(s): i for i, s in enumerate(seq)}
    for s, bgr in key_frames or []:
        i = by_seq.get(int(s))
        if i is None or bgr is None or bgr.shape[:2] != sils[0].shape or not np.all(np.isfinite(reg.theta[i])):
            continue
        ims.append(draw_pose(bgr, rig, reg.root_uv[i], reg.theta[i]))
        labels.append(f"key {int(s)}")
    if not ims:
        return
    box = crop_box(reg.proximal[pick], reg.distal[pick], sils[0].shape, margin=25)
    cv2.imwrite(str(path), strip(ims, labels, crop=box, cols=2))
