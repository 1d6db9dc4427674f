"""Analysis stage ``model``: the body model from one key frame of the session.

Parameters (section ``[model]``): ``profile`` (default: the session's ``profile`` metadata, else
``front_crawl``); ``method`` = ``template`` (default, automatic), ``labels`` or ``joints``;
``labels`` / ``joints`` (a file path for those methods); ``key_sequence`` (default: the frame
whose silhouette under water is largest among the middle 80 % of the session);
``height_px`` (optional; default: from ``athlete_height_m`` x ``px_per_m`` when both are given,
else estimated); ``shapes`` for the joints method (``silhouette`` or ``template``);
``water_line_v`` (surface row, overrides the session's metadata); ``facing`` (+1: the athlete faces
+u, -1: -u; default: the direction the silhouette travels, see :func:`facing_from_motion`).

Outputs: ``model.npz`` (the model file, README.md here) and ``model.png`` (the key frame's
silhouette with the segments in colour and the joints).
"""

from __future__ import annotations

NAME = "model"
REQUIRES: list[str] = []


def choose_key_frame(masks, valid, near_best: float = 0.95) -> int:
    """The key frame: the most of the athlete under water (every segment's shape is in view),
    between 10 % and 90 % of the recording; of the frames within ``near_best`` of that area, the
    one nearest the middle, since registration tracks from the key frame both ways and a tracker
    loses a limb more often the further it runs (a key frame near one end doubles the longest run).
    """
    import numpy as np

    n = len(masks)
    lo, hi = int(0.1 * n), max(int(0.9 * n), int(0.1 * n) + 1)
    areas = np.array([np.count_nonzero(masks.mask(i) & valid) for i in range(lo, hi)], float)
    good = np.flatnonzero(areas >= near_best * areas.max())
    frames = lo + good
    return int(frames[np.argmin(np.abs(frames - (n - 1) / 2.0))])


def facing_from_motion(masks, min_travel_body_lengths: float = 0.5) -> int | None:
    """+1 or -1 when the silhouette travels across the frame (athletes move head first), else None.

    A swimmer or runner crossing the view leads with the head, which settles the template's facing
    — a silhouette alone is nearly symmetric end to end, and a wrong guess turns every angle by
    180°. In place (a flume, a treadmill) there is no travel and the fit decides.
    """
    import numpy as np

    n = len(masks)
    step = max(1, n // 120)
    t, u, widths = [], [], []
    for i in range(0, n, step):
        m = masks.mask(i)
        cols = np.flatnonzero(m.any(axis=0))
        if len(cols) < 2:
            continue
        t.append(masks.timestamp_ns[i] * 1e-9)
        u.append(np.nonzero(m)[1].mean())
        widths.append(cols[-1] - cols[0])
    if len(t) < 5:
        return None
    t, u = np.asarray(t), np.asarray(u)
    slope = np.polyfit(t - t[0], u, 1)[0]
    travel = slope * (t[-1] - t[0])
    if abs(travel) < min_travel_body_lengths * float(np.median(widths)):
        return None
    return 1 if travel > 0 else -1


def build_model(masks, params: dict):
    """The model from a :class:`poolcap.register.session_input.SessionMasks` and stage params."""
    import numpy as np

    from .. import body
    from ..errors import UserError
    from . import fit_template, from_joints, from_label_image, read_joints_json, read_label_image

    profile = params.get("profile") or masks.meta.get("profile") or "front_crawl"
    prof = body.profile(profile)
    valid = masks.valid()
    if "key_sequence" in params:
        hits = np.nonzero(masks.sequence == int(params["key_sequence"]))[0]
        if not len(hits):
            raise UserError(f"model: key_sequence {params['key_sequence']} is not a frame of this session "
                            f"(sequences {masks.sequence[0]}..{masks.sequence[-1]})")
        k = int(hits[0])
    else:
        k = choose_key_frame(masks, valid)
    sil = masks.mask(k)
    h = params.get("height_px")
    if h is None and params.get("athlete_height_m") and params.get("px_per_m"):
        h = float(params["athlete_height_m"]) * float(params["px_per_m"])
    method = params.get("method", "template")
    seq = int(masks.sequence[k])
    if method == "template":
        facing = params.get("facing")
        if facing is None:
            facing = facing_from_motion(masks)
        m = fit_template(sil, prof.name, height_px=h, valid=valid, key_sequence=seq,
                         facing=int(facing) if facing else None)
    elif method == "labels":
        if "labels" not in params:
            raise UserError("model: method 'labels' needs 'labels' = the path of a label image")
        m = from_label_image(read_label_image(params["labels"], prof), prof.name, height_px=h, key_sequence=seq)
    elif method == "joints":
        if "joints" not in params:
            raise UserError("model: method 'joints' needs 'joints' = the path of a joints JSON file")
        m = from_joints(read_joints_json(params["joints"]), sil, profile=prof.name, height_px=h,
                        key_sequence=seq, shapes=params.get("shapes", "silhouette"))
    else:
        raise UserError(f"model: method {method!r}: use template, labels or joints")
    if tuple(m.image_size) != (masks.height, masks.width):
        raise UserError(f"model: the model is {m.image_size[1]}x{m.image_size[0]} but the session's masks are "
                        f"{masks.width}x{masks.height}: make the label image at the processing size")
    return m, k


def model_picture(model, sil):
    import cv2
    import numpy as np

    from .labels import PALETTE

    img = cv2.cvtColor(np.where(sil, 90, 20).astype(np.uint8), cv2.COLOR_GRAY2BGR)
    for i in range(len(model.points)):
        p = np.round(model.points[i]).astype(int)
        ok = (p[:, 0] >= 0) & (p[:, 1] >= 0) & (p[:, 0] < img.shape[1]) & (p[:, 1] < img.shape[0])
        col = PALETTE[i % len(PALETTE)][::-1]
        img[p[ok, 1], p[ok, 0]] = (0.5 * img[p[ok, 1], p[ok, 0]] + 0.5 * col).astype(np.uint8)
    for q in model.proximal:
        cv2.drawMarker(img, (int(round(q[0])), int(round(q[1]))), (255, 255, 255), cv2.MARKER_STAR, 7)
    return img


def run(ctx) -> None:
    import cv2

    from ..register.session_input import read_session

    masks = read_session(ctx.session, ctx.params)
    model, k = build_model(masks, ctx.params)
    out = model.save(ctx.out / "model.npz")
    cv2.imwrite(str(ctx.out / "model.png"), model_picture(model, masks.mask(k)))
    ctx.record(params=ctx.params, outputs=[out, ctx.out / "model.png"], key_sequence=model.key_sequence,
               source=model.source, height_px=model.height_px)
