"""Analysis stage ``sides``: right/left identification by continuity (thesis 2.2.4, 4.2.4).

Whole limbs by continuity first (:func:`poolcap.sides.identify`: a label exchange shows as a
jump), then the segments the registration made bounce off each other where they crossed, level by
level: thighs, then shanks (:func:`poolcap.sides.untangle_limbs`: no jump, only the slopes tell;
the legs only, ``sides.UNTANGLED_LIMBS``: arms turning the same way round have alike slopes), then
the stretches where a shank still goes with the other leg's thigh, or a foot with the other leg's
shank (:func:`poolcap.leg_pairing.pair_legs`: the kick's coordination, learnt around the key frame).

Parameters (section ``[sides]``): ``crossings`` (true), ``crossing_near_deg`` (6.0),
``crossing_max_s`` (1.0: a longer exchanged stretch is left as registered, see
:func:`poolcap.sides.untangle_crossings`), ``pair_legs`` (true), ``velocity_weight`` (1.0), ``margin_deg`` (2.0), ``continue_deg`` (20.0: an exchange must continue
both limbs within this per segment, see :data:`poolcap.sides.CONTINUE_DEG`).
Outputs: ``sides.npz`` (the registration's arrays with right and left limbs relabelled where
continuity says so; ``swapped`` (F, limb pairs): whole limbs exchanged; ``crossed`` (F, limb pairs,
levels): segments at that level of the limb exchanged, by either step), ``segment_angles.csv``.
"""

from __future__ import annotations

NAME = "sides"
REQUIRES = ["register"]


def run(ctx) -> None:
    import numpy as np

    from . import body
    from .register.outputs import frame_rate, load_npz, save_npz, write_angles_csv
    from .leg_pairing import pair_legs
    from .sides import CONTINUE_DEG, identify, relabel, untangle_limbs

    reg = load_npz(ctx.input("register") / "registration.npz", "registration")
    prof = body.profile(str(reg["profile"]))
    out = dict(reg)
    per_segment = ("under_water", "fit", "exposed", "confidence", "above_water", "occluded", "proximal_uv", "distal_uv")
    per_segment += ("pinned",) if "pinned" in reg else ()  # registrations before it lack it
    key_frame = int(reg["key_index"])

    def follow(exchanged, level=None):
        # every per-segment array follows its limb's new label (the fill stage recomputes the
        # joint positions from the angles)
        for name in per_segment:
            out[name] = relabel(out[name], exchanged, prof, level=level)

    ts = reg["timestamp_ns"]
    fps = frame_rate(ts, default=120.0)
    seen = ~(reg["above_water"] | reg["occluded"]) & np.isfinite(reg["theta_deg"])
    theta, swapped = identify(reg["theta_deg"], seen, prof, key_index=key_frame,
                              velocity_weight=float(ctx.params.get("velocity_weight", 1.0)),
                              margin_deg=float(ctx.params.get("margin_deg", 2.0)),
                              continue_deg=float(ctx.params.get("continue_deg", CONTINUE_DEG)))
    follow(swapped)
    crossed = np.zeros(swapped.shape + (0,), bool)
    if ctx.params.get("crossings", True):
        theta, crossed = untangle_limbs(theta, lambda th: ~(out["above_water"] | out["occluded"]) & np.isfinite(th),
                                        prof, key_index=key_frame,
                                        near_deg=float(ctx.params.get("crossing_near_deg", 6.0)), follow=follow,
                                        max_frames=max(1, int(round(float(ctx.params.get("crossing_max_s", 1.0)) * fps))))
    if ctx.params.get("pair_legs", True):
        # stretches where a shank went with the other leg's thigh, or a foot with the other
        # leg's shank, from the kick's coordination
        theta, paired = pair_legs(theta, ~(out["above_water"] | out["occluded"]) & np.isfinite(theta), prof,
                                  key_index=key_frame, fps=fps)
        for level in range(paired.shape[2]):
            follow(paired[:, :, level], level)
        both = np.zeros(paired.shape[:2] + (max(crossed.shape[2], paired.shape[2]),), bool)
        both[:, :, :crossed.shape[2]] = crossed
        both[:, :, :paired.shape[2]] ^= paired
        crossed = both
    out["theta_deg"] = theta
    out["swapped"] = swapped
    out["crossed"] = crossed
    npz = save_npz(ctx.out / "sides.npz", **out)
    csv = write_angles_csv(ctx.out / "segment_angles.csv", list(reg["segment_names"]), reg["sequence"],
                           reg["timestamp_ns"], theta, {"above_water": out["above_water"], "occluded": out["occluded"]})
    ctx.record(params=ctx.params, outputs=[npz, csv], swaps=int(np.count_nonzero(np.diff(swapped.astype(int), axis=0))))
