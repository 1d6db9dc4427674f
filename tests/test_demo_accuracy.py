"""The accuracy scripts' own logic (scripts/demo_accuracy.py), on made-up angles."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "scripts"))
from demo_accuracy import exchanged_runs  # noqa: E402


def test_exchanged_stretches_are_found_across_frames_that_cannot_tell():
    t = np.arange(300) / 120.0
    true_r = 180 + 20 * np.sin(2 * np.pi * 1.8 * t)
    true_l = 180 - 20 * np.sin(2 * np.pi * 1.8 * t)  # the legs cross every 33 frames
    est_r, est_l = true_r + 1.0, true_l - 1.0
    est_r[100:200], est_l[100:200] = true_l[100:200], true_r[100:200]  # labels exchanged
    est_r[250:255], est_l[250:255] = true_l[250:255], true_r[250:255]  # too short to report
    runs = exchanged_runs(est_r, est_l, true_r, true_l)
    assert len(runs) == 1
    a, b = runs[0]
    # the stretch's ends are where the truth can tell, within a crossing of the exchange's
    assert 100 <= a <= 110 and 190 <= b <= 200, runs
    assert exchanged_runs(true_r, true_l, true_r, true_l) == []
    nan = np.full(300, np.nan)
    assert exchanged_runs(est_r, est_l, nan, true_l) == []  # no truth: nothing to say
