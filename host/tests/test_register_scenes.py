"""Registration accuracy on rendered scenes, as DESIGN.md §5 measures it.

Front crawl and butterfly from ``poolcap synth`` (bubbles, motion blur, waves; the region above
the surface is not measured) and running from the Dorn 2012 jog (OpenSim .mot), segmented the
way the device does (``poolcap.register.scenes``), registered with the default tracker, then
right/left identification and gap filling as the pipeline does. RMSE is counted on frames where
the segment is under water and not hidden; the front crawl is rendered with three seeds and the
bounds hold for the mean RMSE over them.

The bounds below are the DESIGN targets where the tracker meets them; where it does not yet,
they guard the present accuracy with a margin (the target is named beside it) so that a
regression fails.
``make bench-register`` prints the full tables.
"""

import numpy as np
import pytest

from poolcap.register.bench import clicked_model, finish, key_frame
from poolcap.register.evaluate import count_swaps, segment_table
from poolcap.register.pipeline import register_sequence
from poolcap.register.scenes import segmented_scene

# segment: bound on the mean RMSE over the scene's renderings (deg). Where the tracker meets the
# DESIGN target the bound is the target; where it does not yet, the bound guards the present
# accuracy with a margin (target after #).
BOUNDS = {
    "front_crawl": {"hip": 2.0, "trunk": 2.0, "head": 6.0, "thigh_r": 2.0, "shank_r": 2.0, "shank_l": 2.0,
                    "foot_r": 4.0, "foot_l": 4.0,
                    # forearm_r: 3.64 until the fill kept the angles the
                    # silhouette pins (register/pinned.py), 2.62 until the near arm was also tracked
                    # the other way in time (register/twoway.py), 1.95 until the mean of the two
                    # tracks gave way where eq. 7 prefers one of them, 1.64 since
                    "upper_arm_r": 2.0, "forearm_r": 2.0, "hand_r": 6.0,
                    "upper_arm_l": 2.0, "forearm_l": 2.0, "hand_l": 6.0},
    # butterfly hip 2.5 and arms 2.5 / 3.3 until its whole body was tracked both ways with a softer waist
    "butterfly": {"hip": 2.0, "trunk": 2.0, "head": 6.0, "thigh": 2.0, "shank": 2.0, "foot": 4.0,
                  "upper_arm": 2.0, "forearm": 2.0, "hand": 6.0},
    # foot_l 4.5 until the runner's model was also tracked at a second sub-pixel phase (register/phases.py)
    "running": {"hip": 2.0, "hat": 2.0, "thigh_r": 2.0, "thigh_l": 2.0, "shank_r": 2.0, "shank_l": 2.0,
                "foot_r": 4.0, "foot_l": 4.0},
}
# ICC(3,1) floors below the 0.95 target (the rest must reach it where the range of motion > 10°).
# None left: front crawl foot_r had 0.80 and butterfly's foot 0.90 (lost for 10 frames in one
# rendering); both read 0.99 on these renderings now (25 December).
ICC_FLOOR: dict = {}
# one rendering can lose a limb for a stretch: the swimming scenes are rendered three times
SEEDS = {"front_crawl": (1, 2, 3), "butterfly": (1,), "running": (1,)}


@pytest.fixture(scope="module")
def scenes(shared_data):
    jog = shared_data("running-dorn2012", "jog_ik.mot")
    out = {name: [segmented_scene(name, seconds=2.0, seed=s) for s in SEEDS[name]]
           for name in ("front_crawl", "butterfly")}
    out["running"] = [segmented_scene("running", seconds=1.5, motion_file=str(jog))]
    return out


@pytest.mark.parametrize("name", ["front_crawl", "butterfly", "running"])
def test_accuracy_and_no_swaps(scenes, name):
    tables = []
    for sc in scenes[name]:
        assert len(sc) > 150
        # the scene is what the method must survive: blobs and holes against the true silhouette
        xor = np.mean([np.count_nonzero(sc.sil[i] ^ (sc.true_mask[i] & sc.valid[i])) for i in range(0, len(sc), 20)])
        assert xor > 100
        k = key_frame(sc)
        reg = register_sequence(sc.sil, sc.valid, clicked_model(sc, k), key_index=k)
        est = finish(reg, sc, k)
        mask = ~sc.above_water & ~sc.occluded
        tables.append({r["segment"]: r for r in segment_table(est, sc.angles, sc.names, mask)})
        assert count_swaps(est, sc.angles, sc.names, mask) == 0
        # flags: what the truth calls above water is mostly flagged (and then filled)
        aw = sc.above_water & np.isfinite(reg.theta)
        if aw.sum() > 20:
            assert (reg.above_water & aw).sum() >= 0.6 * aw.sum()
    rmse = {n: float(np.mean([t[n]["rmse"] for t in tables])) for n in BOUNDS[name]}
    bad = {n: round(v, 2) for n, v in rmse.items() if not v <= BOUNDS[name][n]}
    assert not bad, f"mean RMSE over bound: {bad}"
    # ICC(3,1) >= 0.95 wherever the range of motion exceeds 10° (the DESIGN target), in every rendering
    floor = ICC_FLOOR.get(name, {})
    low = {n: round(r["icc"], 3) for t in tables for n, r in t.items()
           if r["rom"] > 10 and r["frames"] and not r["icc"] >= floor.get(n, 0.95)}
    assert not low, f"ICC below 0.95: {low}"


def test_faithful_pso_mode_tracks_a_few_frames(scenes):
    sc = scenes["butterfly"][0]
    k = key_frame(sc)
    sl = slice(k, k + 5)
    reg = register_sequence(sc.sil[sl], sc.valid[sl], clicked_model(sc, k), key_index=0, mode="pso")
    err = np.abs((reg.theta - sc.angles[sl] + 180) % 360 - 180)
    names = sc.names
    core = [names.index(n) for n in ("trunk", "thigh", "shank")]
    assert err[:, core].max() < 8, err.round(1)
