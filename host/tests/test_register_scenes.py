"""Registration accuracy on rendered scenes, as DESIGN.md §5 measures it.

Front crawl and butterfly from ``poolcap synth`` (bubbles, motion blur, waves; the region above
the surface is not measured) and running from the Dorn 2012 jog (OpenSim .mot), segmented the
way the device does (``poolcap.register.scenes``), registered with the default tracker, then
right/left identification and gap filling as the pipeline does. RMSE is counted on frames where
the segment is under water and not hidden.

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

# segment: RMSE bound (deg). Where the tracker meets the DESIGN target the bound is the target;
# where it does not yet, the bound guards the present accuracy with a margin (target after #).
BOUNDS = {
    "front_crawl": {"hip": 2.5, "trunk": 2.0, "head": 6.0, "thigh_r": 2.0,  # hip: target 2
                    "shank_r": 2.0, "shank_l": 2.0, "foot_r": 4.0, "foot_l": 4.0,
                    # target 2 / 2 / 6: the arms are still lost for a few frames as they leave
                    # the water and after they re-enter
                    "upper_arm_l": 6.5, "forearm_l": 3.5, "hand_l": 6.0,
                    "upper_arm_r": 5.0, "forearm_r": 6.5, "hand_r": 7.5},
    "butterfly": {"hip": 3.0, "trunk": 2.0, "head": 6.0, "thigh": 2.0, "shank": 2.0, "foot": 4.0,  # hip: target 2
                  "upper_arm": 2.5, "forearm": 5.0, "hand": 8.0},  # target 2 / 2 / 6
    "running": {"hip": 2.5, "hat": 2.0, "thigh_r": 2.0, "thigh_l": 2.0, "shank_r": 2.0, "shank_l": 2.0,  # hip: target 2
                "foot_r": 4.0, "foot_l": 5.5},  # foot_l: target 4
}


@pytest.fixture(scope="module")
def scenes(shared_data):
    jog = shared_data("running-dorn2012", "jog_ik.mot")
    return {"front_crawl": segmented_scene("front_crawl", seconds=2.0),
            "butterfly": segmented_scene("butterfly", seconds=2.0),
            "running": segmented_scene("running", seconds=1.5, motion_file=str(jog))}


@pytest.mark.parametrize("name", ["front_crawl", "butterfly", "running"])
def test_accuracy_and_no_swaps(scenes, name):
    sc = scenes[name]
    assert len(sc) > 150
    # the scene is what the method must survive: blobs and holes against the true silhouette
    xor = np.mean([np.count_nonzero(sc.sil[i] ^ (sc.true_mask[i] & sc.valid[i])) for i in range(0, len(sc), 20)])
    assert xor > 100
    k = key_frame(sc)
    reg = register_sequence(sc.sil, sc.valid, clicked_model(sc, k), key_index=k)
    est = finish(reg, sc, k)
    mask = ~sc.above_water & ~sc.occluded
    rows = {r["segment"]: r for r in segment_table(est, sc.angles, sc.names, mask)}
    bad = {n: round(rows[n]["rmse"], 2) for n, b in BOUNDS[name].items() if not rows[n]["rmse"] <= b}
    assert not bad, f"RMSE over bound: {bad}"
    assert count_swaps(est, sc.angles, sc.names, mask) == 0
    # ICC(3,1) >= 0.95 wherever the range of motion exceeds 10° (the DESIGN target)
    # (not yet: the butterfly's hip, ICC ~0.946 over its 16° — guarded at 0.90)
    floor = {"hip": 0.90} if name == "butterfly" else {}
    low = {n: round(r["icc"], 3) for n, r in rows.items()
           if r["rom"] > 10 and r["frames"] and not r["icc"] >= floor.get(n, 0.95)}
    assert not low, f"ICC below 0.95: {low}"
    # flags: what the truth calls above water is mostly flagged (and then filled)
    aw = sc.above_water & np.isfinite(reg.theta)
    if aw.sum() > 20:
        assert (reg.above_water & aw).sum() >= 0.6 * aw.sum()


def test_faithful_pso_mode_tracks_a_few_frames(scenes):
    sc = scenes["butterfly"]
    k = key_frame(sc)
    sl = slice(k, k + 5)
    reg = register_sequence(sc.sil[sl], sc.valid[sl], clicked_model(sc, k), key_index=0, mode="pso")
    err = np.abs((reg.theta - sc.angles[sl] + 180) % 360 - 180)
    names = sc.names
    core = [names.index(n) for n in ("trunk", "thigh", "shank")]
    assert err[:, core].max() < 8, err.round(1)
