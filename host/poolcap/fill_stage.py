"""Analysis stage ``fill``: smoothing-spline gap filling (thesis 2.4, csaps p = 0.8), and the
motion the later stages read.

Parameters (section ``[fill]``): ``p`` (0.8), ``smooth_measured`` (true: the measured frames are
smoothed too, as the thesis's validated angles were; `fill.SMOOTH_MEASURED`), ``max_gap_s``
(longest gap filled, default 2 s), ``max_end_hold_s`` (how long a segment's first and last
measured values are held before and after them, default `fill.MAX_END_HOLD_S` = 0.1 s; beyond,
missing), ``min_confidence`` (segments below it count as not measured,
default `fill.MIN_CONFIDENCE` = 0.5, unless the silhouette still pins their angle: ``min_pinned``,
default `fill.MIN_PINNED` = 0.5, the registration's ``pinned``; a large value turns that off),
``root_lost_below`` (every segment counts as not measured where the root's confidence is below
it: the pose is lost, default `fill.ROOT_LOST_BELOW` = 0.2; 0 turns it off), ``held_when_hidden`` (comma-separated joint kinds whose segments keep the registration's angle
where hidden behind the body, default `fill.HELD_WHEN_HIDDEN` = ``elbow``: the forearms; empty:
every hidden frame is filled), ``outlier_deg`` (6: a frame further than this from its neighbours' running median
counts as not measured; 0 turns it off), ``time_unit_hz`` (``p`` applies to time in units of
1/this s: 20 for swimming, the thesis's sample rate; 60 for running, half the thesis's frame interval, `fill.time_unit_hz`).

Outputs: ``motion.npz`` (the track the kinematics stage reads: ``segment_names``, ``sequence``, ``timestamp_ns``, ``theta_deg``
continuous, ``filled``, ``missing``, ``joint_names``, ``joint_angles_deg``, ``root_uv``,
``proximal_uv``/``distal_uv`` from the filled angles, ``above_water``, ``occluded``,
``image_size`` = width, height), ``segment_angles.csv`` (with ``_filled``
flags), ``joint_angles.csv``, ``joint_positions.csv`` (u, v of every joint and segment end).
"""

from __future__ import annotations

NAME = "fill"
REQUIRES = ["sides", "model"]


def run(ctx) -> None:
    import numpy as np

    from . import body
    from .fill import (HELD_WHEN_HIDDEN, MAX_END_HOLD_S, MIN_CONFIDENCE, MIN_PINNED, ROOT_LOST_BELOW, SMOOTH_MEASURED, fill_angles, measured_at_key_frame, outliers, time_unit_hz,
                       turning_segments, not_measured)
    from .model import load as load_model
    from .register.outputs import frame_rate, joint_angles, load_npz, save_npz, write_angles_csv, write_csv
    from .register.rig import Rig
    from .register.track import Tracker

    src = load_npz(ctx.input("sides") / "sides.npz", "sides output")
    model = load_model(ctx.input("model") / "model.npz")
    prof = body.profile(str(src["profile"]))
    names = list(src["segment_names"])
    p = float(ctx.params.get("p", 0.8))
    ts = src["timestamp_ns"]
    fps = frame_rate(ts, default=1.0)
    max_gap = int(round(float(ctx.params.get("max_gap_s", 2.0)) * fps))
    held = tuple(str(ctx.params.get("held_when_hidden", ",".join(HELD_WHEN_HIDDEN))).replace(" ", "").split(","))
    flagged = not_measured(prof, theta=src["theta_deg"], above_water=src["above_water"], occluded=src["occluded"],
                           confidence=src["confidence"], fit=src.get("fit"), under_water=src.get("under_water"),
                           pinned=src.get("pinned"), held=tuple(h for h in held if h),
                           min_confidence=float(ctx.params.get("min_confidence", MIN_CONFIDENCE)),
                           min_pinned=float(ctx.params.get("min_pinned", MIN_PINNED)),
                           root_lost_below=float(ctx.params.get("root_lost_below", ROOT_LOST_BELOW)))
    if float(ctx.params.get("outlier_deg", 6.0)) > 0:
        flagged |= outliers(src["theta_deg"], flagged, threshold_deg=float(ctx.params.get("outlier_deg", 6.0)))
    if "key_index" in src:
        flagged = measured_at_key_frame(flagged, src["theta_deg"], int(src["key_index"]))
    res = fill_angles(src["theta_deg"], flagged, p=p, smooth_measured=bool(ctx.params.get("smooth_measured", SMOOTH_MEASURED)), fps=fps, unit_hz=float(ctx.params.get("time_unit_hz", time_unit_hz(prof.name))),
                      turning=turning_segments(prof),
                      max_gap=max_gap,
                      max_end_hold=int(round(float(ctx.params.get("max_end_hold_s", MAX_END_HOLD_S)) * fps)))
    theta = res.theta
    jn, ja = joint_angles(prof, theta)
    # joint positions from the filled angles along the model's chain (the root as registered,
    # interpolated over frames where it is missing)
    rig = Rig.from_model(model)
    tr = Tracker(rig, tuple(model.image_size))
    root = src["root_uv"].copy()
    for c in range(2):
        ok = np.isfinite(root[:, c])
        if ok.any():
            root[:, c] = np.interp(np.arange(len(root)), np.nonzero(ok)[0], root[ok, c])
    F, S = theta.shape
    prox = np.full((F, S, 2), np.nan)
    dist = np.full((F, S, 2), np.nan)
    for i in range(F):
        if np.all(np.isfinite(theta[i])) and np.all(np.isfinite(root[i])):
            prox[i] = tr.joints(root[i], theta[i])
            dist[i] = rig.distal(theta[i], prox[i])
    npz = save_npz(ctx.out / "motion.npz", segment_names=np.array(names), sequence=src["sequence"], timestamp_ns=ts,
                   theta_deg=theta, filled=res.filled, missing=res.missing, joint_names=np.array(jn),
                   joint_angles_deg=ja, root_uv=root, proximal_uv=prox, distal_uv=dist,
                   profile=np.array(prof.name), fps=np.array(fps), above_water=src["above_water"],
                   occluded=src["occluded"],
                   image_size=np.array([model.image_size[1], model.image_size[0]]))
    c1 = write_angles_csv(ctx.out / "segment_angles.csv", names, src["sequence"], ts, theta, {"filled": res.filled})
    c2 = write_csv(ctx.out / "joint_angles.csv", ["sequence"] + jn, [src["sequence"].astype(float)] + [ja[:, k] for k in range(len(jn))])
    header, cols = ["sequence"], [src["sequence"].astype(float)]
    for k, s in enumerate(prof.segments):
        header += [f"{s.joint}_u", f"{s.joint}_v"]
        cols += [prox[:, k, 0], prox[:, k, 1]]
        if not any(c.parent == s.name and c.attach == "distal" for c in prof.segments):
            header += [f"{s.name}_end_u", f"{s.name}_end_v"]
            cols += [dist[:, k, 0], dist[:, k, 1]]
    c3 = write_csv(ctx.out / "joint_positions.csv", header, cols)
    ctx.record(params={"p": p, **ctx.params}, outputs=[npz, c1, c2, c3], filled=int(res.filled.sum()),
               missing=int(res.missing.sum()))
