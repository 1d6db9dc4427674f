"""How far the demo's registered angles are from the rendered scene's truth, per segment.

The demo's session is a rendering, so its truth is known: this compares the analysis's filled
segment angles (``analysis/fill/motion.npz``) with the truth at the same sequence numbers, on
the frames where the truth has the segment under water, not hidden and in view — the numbers
the README quotes. Usage: demo_accuracy.py SESSION_DIR SCENE.truth.npz
"""

import sys
from pathlib import Path

import numpy as np

from poolcap.register.evaluate import angle_diff
from poolcap.runs import true_runs
from poolcap.synth import truth as synth_truth


def segment_errors(session, truth_path) -> list[tuple[str, np.ndarray]]:
    """Per segment, the absolute errors (degrees) of the filled angles on the frames where the
    truth has it under water, not hidden and in view."""
    motion = np.load(Path(session) / "analysis" / "fill" / "motion.npz")
    truth = synth_truth.load(truth_path)
    seq = motion["sequence"]
    at = np.searchsorted(truth.sequence, seq)
    ok = (at < len(truth.sequence)) & (truth.sequence[np.minimum(at, len(truth.sequence) - 1)] == seq)
    ti = at[ok]
    est = motion["theta_deg"][ok]
    true = truth.angles_deg[ti]
    seen = ~truth.above_water[ti] & ~truth.occluded[ti] & truth.in_frame[ti] & np.isfinite(true) & np.isfinite(est)
    return [(str(name), np.abs(angle_diff(est[seen[:, i], i], true[seen[:, i], i])))
            for i, name in enumerate(motion["segment_names"])]


def exchanged_runs(est_r, est_l, true_r, true_l, *, min_frames: int = 10, apart_deg: float = 10.0) -> list[tuple[int, int]]:
    """Stretches (first, last + 1) where one pair's estimated angles match the truth better with
    the labels exchanged, by more than ``apart_deg`` over both. Frames where the true angles are
    within ``apart_deg`` of each other (or unknown) cannot tell and do not end a stretch; a
    stretch of fewer than ``min_frames`` is left out."""
    own = np.abs(angle_diff(est_r, true_r)) + np.abs(angle_diff(est_l, true_l))
    other = np.abs(angle_diff(est_r, true_l)) + np.abs(angle_diff(est_l, true_r))
    tells = np.abs(angle_diff(true_r, true_l)) > apart_deg
    tells &= np.isfinite(own) & np.isfinite(other)
    exchanged = tells & (other + apart_deg < own)
    runs = []
    for a, b in true_runs(exchanged | ~tells):  # frames that cannot tell bridge a stretch ...
        hit = np.flatnonzero(exchanged[a:b])
        if len(hit) and hit[-1] + 1 - hit[0] >= min_frames:  # ... but neither start nor end one
            runs.append((a + int(hit[0]), a + int(hit[-1]) + 1))
    return runs


def exchanged_stretches(session, truth_path, *, min_frames: int = 10) -> dict[str, list[tuple[int, int]]]:
    """Per paired segment (``thigh``, ``upper_arm``, ...), the frames of the session where the
    filled angles have right and left exchanged against the truth (:func:`exchanged_runs`): the
    lost labels behind a large RMSE, which a median hides."""
    motion = np.load(Path(session) / "analysis" / "fill" / "motion.npz")
    truth = synth_truth.load(truth_path)
    names = [str(n) for n in motion["segment_names"]]
    at = np.clip(np.searchsorted(truth.sequence, motion["sequence"]), 0, len(truth.sequence) - 1)
    true = np.where(truth.in_frame[at], truth.angles_deg[at], np.nan)
    out = {}
    for name in names:
        if name.endswith("_r") and name[:-2] + "_l" in names:
            r, l_ = names.index(name), names.index(name[:-2] + "_l")
            out[name[:-2]] = exchanged_runs(motion["theta_deg"][:, r], motion["theta_deg"][:, l_], true[:, r],
                                            true[:, l_], min_frames=min_frames)
    return out


def coach_numbers(session, truth_path) -> dict[str, tuple[float, float]]:
    """What a coach reads first, as the kinematics stage measured it and as the scene's truth has
    it: mean speed (m/s, the root's drift) and stroke rate (cycles/min, the arms' period)."""
    import json

    from poolcap.kinematics.cycles import rotation_period

    truth = np.load(truth_path)
    names = list(truth["segment_names"])
    t = (truth["timestamp_ns"] - truth["timestamp_ns"][0]) / 1e9
    here = truth["swimmer_present"]
    arms = [truth["angles_deg"][here, names.index(a)] for a in ("upper_arm_r", "upper_arm_l")]
    rate_true = 60.0 / rotation_period(t[here], arms)
    speed_true = abs(np.polyfit(t[here], truth["root_uv"][here, 0], 1)[0]) / float(truth["px_per_m"])
    stage = json.loads((Path(session) / "analysis" / "kinematics" / "stage.json").read_text())
    # a kinematics stage that did not succeed has no summary: its numbers are missing (NaN), and
    # the reason is in its stage.json, which the report shows
    summary = stage.get("summary", {})
    nan = float("nan")
    return {"mean_speed_mps": (summary.get("mean_speed_mps", nan), speed_true),
            "stroke_rate_cpm": (summary.get("stroke_rate_cpm", nan), rate_true)}


def main(session: str, truth_path: str) -> int:
    print(f"{'segment':12s} {'frames':>6s} {'median':>7s} {'p90':>6s} {'RMSE':>6s}  (degrees, against the scene's truth)")
    for name, d in segment_errors(session, truth_path):
        if len(d):
            print(f"{name:12s} {len(d):6d} {np.median(d):7.1f} {np.percentile(d, 90):6.1f} "
                  f"{np.sqrt(np.mean(d ** 2)):6.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2]))
