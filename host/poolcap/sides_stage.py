"""Analysis stage ``sides``: right/left identification by continuity (thesis 2.2.4, 4.2.4).

Whole limbs by continuity first (:func:`poolcap.sides.identify`: a label exchange shows as a
jump), then the thighs or upper arms that the registration made bounce off each other where they
crossed (:func:`poolcap.sides.untangle_crossings`: no jump, only the slopes tell).

Parameters (section ``[sides]``): ``crossings`` (true), ``crossing_near_deg`` (6.0),
``velocity_weight`` (1.0), ``margin_deg`` (2.0).
Outputs: ``sides.npz`` (the registration's arrays with right and left limbs relabelled where
continuity says so, ``crossed`` and ``swapped`` per frame and limb pair), ``segment_angles.csv``.
"""

from __future__ import annotations

NAME = "sides"
REQUIRES = ["register"]


def run(ctx) -> None:
    import numpy as np

    from . import body
    from .register.outputs import load_npz, save_npz, write_angles_csv
    from .sides import identify, relabel, untangle_crossings

    reg = load_npz(ctx.input("register") / "registration.npz", "registration")
    prof = body.profile(str(reg["profile"]))
    out = dict(reg)
    per_segment = ("under_water", "fit", "exposed", "confidence", "above_water", "occluded", "proximal_uv", "distal_uv")
    key_frame = int(reg["key_index"])

    def follow(exchanged, first_only):
        # every per-segment array follows its limb's new label (the fill stage recomputes the
        # joint positions from the angles)
        for name in per_segment:
            out[name] = relabel(out[name], exchanged, prof, first_only=first_only)

    seen = ~(reg["above_water"] | reg["occluded"]) & np.isfinite(reg["theta_deg"])
    theta, swapped = identify(reg["theta_deg"], seen, prof, key_index=key_frame,
                              velocity_weight=float(ctx.params.get("velocity_weight", 1.0)),
                              margin_deg=float(ctx.params.get("margin_deg", 2.0)))
    follow(swapped, False)
    crossed = np.zeros_like(swapped)
    if ctx.params.get("crossings", True):
        seen = ~(out["above_water"] | out["occluded"]) & np.isfinite(theta)
        theta, crossed = untangle_crossings(theta, seen, prof, key_index=key_frame,
                                            near_deg=float(ctx.params.get("crossing_near_deg", 6.0)))
        follow(crossed, True)
    out["theta_deg"] = theta
    out["swapped"] = swapped
    out["crossed"] = crossed
    npz = save_npz(ctx.out / "sides.npz", **out)
    csv = write_angles_csv(ctx.out / "segment_angles.csv", list(reg["segment_names"]), reg["sequence"],
                           reg["timestamp_ns"], theta, {"above_water": out["above_water"], "occluded": out["occluded"]})
    ctx.record(params=ctx.params, outputs=[npz, csv], swaps=int(np.count_nonzero(np.diff(swapped.astype(int), axis=0))))
