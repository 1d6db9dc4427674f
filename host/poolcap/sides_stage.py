"""Analysis stage ``sides``: right/left identification by continuity (thesis 2.2.4, 4.2.4).

Whole limbs by continuity first (:func:`poolcap.sides.identify`: a label exchange shows as a
jump), then the segments the registration made bounce off each other where they crossed, level by
level: thighs, then shanks (:func:`poolcap.sides.untangle_limbs`: no jump, only the slopes tell;
the legs only, ``sides.UNTANGLED_LIMBS``: arms turning the same way round have alike slopes), then
the stretches, however long, where a leg's thigh, shank or foot, or all three, repeat the other
leg's a cycle earlier (:func:`poolcap.leg_period.relabel_by_period`: the kick's period), then the
stretches where a shank still goes with the other leg's thigh, or a foot with the other leg's
shank (:func:`poolcap.leg_pairing.pair_legs`: the kick's coordination, learnt around the key frame).

Parameters (section ``[sides]``): ``crossings`` (true), ``crossing_near_deg`` (6.0),
``crossing_max_s`` (1.0: a longer exchanged stretch is left as registered, see
:func:`poolcap.sides.untangle_crossings`), ``leg_period`` (true), ``period_levels`` ([0, 1, 2]: thighs,
shanks, feet), ``period_follow_parent`` ([2]: the feet start from their shanks' labels), ``period_margin_deg`` (1.0), ``period_near_deg`` (20.0), ``period_min_autocorrelation``
(0.5; see :mod:`poolcap.leg_period`), ``pair_legs`` (true), ``velocity_weight`` (1.0), ``margin_deg`` (2.0), ``continue_deg`` (20.0: an exchange must continue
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
    from .sides import relabel

    reg = load_npz(ctx.input("register") / "registration.npz", "registration")
    prof = body.profile(str(reg["profile"]))
    out = dict(reg)
    per_segment = ("under_water", "fit", "exposed", "confidence", "above_water", "occluded", "proximal_uv", "distal_uv")
    per_segment += ("pinned",) if "pinned" in reg else ()  # registrations before it lack it
    key_frame = int(reg["key_index"])

    def follow(exchanged, level):
        # every per-segment array follows its limb's new label (the fill stage recomputes the
        # joint positions from the angles)
        for name in per_segment:
            out[name] = relabel(out[name], exchanged, prof, level=level)

    fps = frame_rate(reg["timestamp_ns"], default=120.0)
    theta, swapped, crossed = right_left(
        reg["theta_deg"], lambda th: ~(out["above_water"] | out["occluded"]) & np.isfinite(th), prof,
        key_index=key_frame, fps=fps, follow=follow, params=ctx.params)
    out["theta_deg"] = theta
    out["swapped"] = swapped
    out["crossed"] = crossed
    npz = save_npz(ctx.out / "sides.npz", **out)
    csv = write_angles_csv(ctx.out / "segment_angles.csv", list(reg["segment_names"]), reg["sequence"],
                           reg["timestamp_ns"], theta, {"above_water": out["above_water"], "occluded": out["occluded"]})
    ctx.record(params=ctx.params, outputs=[npz, csv], swaps=int(np.count_nonzero(np.diff(swapped.astype(int), axis=0))))


def right_left(theta, seen_of, prof, *, key_index: int, fps: float, follow, params: dict):
    """The whole right/left chain on registered angles: :func:`poolcap.sides.identify`, then
    :func:`poolcap.sides.untangle_limbs`, then :func:`poolcap.leg_period.relabel_by_period`, then
    :func:`poolcap.leg_pairing.pair_legs`, with the stage's ``params``. ``seen_of(theta)`` gives the frames each segment was measured in as the
    labels stand; ``follow(exchanged, level)`` (level None: whole limbs) relabels the caller's
    per-segment arrays after each step. Returns the angles, ``swapped`` and ``crossed``. The bench
    (:func:`poolcap.register.bench.finish`) runs the same chain."""
    import numpy as np

    from .leg_pairing import pair_legs
    from .sides import CONTINUE_DEG, identify, untangle_limbs

    theta, swapped = identify(theta, seen_of(theta), prof, key_index=key_index,
                              velocity_weight=float(params.get("velocity_weight", 1.0)),
                              margin_deg=float(params.get("margin_deg", 2.0)),
                              continue_deg=float(params.get("continue_deg", CONTINUE_DEG)))
    follow(swapped, None)
    crossed = np.zeros(swapped.shape + (0,), bool)
    if params.get("crossings", True):
        theta, crossed = untangle_limbs(theta, seen_of, prof, key_index=key_index,
                                        near_deg=float(params.get("crossing_near_deg", 6.0)), follow=follow,
                                        max_frames=max(1, int(round(float(params.get("crossing_max_s", 1.0)) * fps))))
    if params.get("leg_period", True):
        # stretches where a leg (or one of its segments) has the other's labels, from the kick's
        # period: a leg repeats itself a cycle later, the other is half a cycle off
        from .leg_period import FOLLOW_PARENT, MARGIN_DEG, MIN_AUTOCORRELATION, NEAR_DEG, PARENT_PRICE_DEG, relabel_by_period

        theta, periodic = relabel_by_period(
            theta, seen_of(theta), prof, key_index=key_index, fps=fps,
            levels=tuple(int(x) for x in params.get("period_levels", (0, 1, 2))),
            margin_deg=float(params.get("period_margin_deg", MARGIN_DEG)),
            near_deg=float(params.get("period_near_deg", NEAR_DEG)),
            min_autocorrelation=float(params.get("period_min_autocorrelation", MIN_AUTOCORRELATION)),
            follow_parent=tuple(int(x) for x in params.get("period_follow_parent", FOLLOW_PARENT)),
            parent_price_deg=float(params.get("period_parent_price_deg", PARENT_PRICE_DEG)))
        crossed = _exchanged_too(crossed, periodic, follow)
    if params.get("pair_legs", True):
        # stretches where a shank went with the other leg's thigh, or a foot with the other
        # leg's shank, from the kick's coordination
        theta, paired = pair_legs(theta, seen_of(theta), prof, key_index=key_index, fps=fps)
        crossed = _exchanged_too(crossed, paired, follow)
    return theta, swapped, crossed


def _exchanged_too(crossed, more, follow):
    """``crossed`` (F, limb pairs, levels) with a later step's exchanges ``more`` added (an
    exchange undoes an earlier one), each level's first passed to ``follow``."""
    import numpy as np

    for level in range(more.shape[2]):
        follow(more[:, :, level], level)
    both = np.zeros(more.shape[:2] + (max(crossed.shape[2], more.shape[2]),), bool)
    both[:, :, :crossed.shape[2]] = crossed
    both[:, :, :more.shape[2]] ^= more
    return both
