"""`make demo`'s script end to end: render → replay → poolcapd → syncd → sync → analyze → report.

Every stage must either succeed or record a clear reason; the session must arrive verified.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_demo_runs_the_main_job_end_to_end(build_dir):
    r = subprocess.run([str(ROOT / "scripts" / "demo.sh")], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "POOLCAP_BUILD": str(build_dir)}, timeout=600)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    lib = ROOT / "out" / "demo" / "library"
    sessions = sorted(p for p in lib.iterdir() if p.is_dir() and p.name.startswith("20"))
    assert len(sessions) == 1
    s = sessions[0]
    manifest = json.loads((s / "manifest.json").read_text())
    assert manifest["state"] == "complete" and manifest["frames"] > 600  # ~10 s at 120 fps
    for f in manifest["files"]:
        assert (s / f["path"]).stat().st_size == f["size"]
    stages = {p.name: json.loads((p / "stage.json").read_text()) for p in (s / "analysis").iterdir()}
    assert {"model", "register", "sides", "fill", "calib", "kinematics", "swum", "report"} <= set(stages)
    for name, rec in stages.items():
        assert rec.get("outputs") or rec.get("error") or rec.get("skipped"), name
    assert stages["register"].get("frames", 0) > 300
    assert (s / "analysis" / "report" / "report.html").stat().st_size > 10_000
    # the whole chain ran: registration through the SWUM mapping to the force plots in both modes
    for name in ("model", "register", "sides", "fill", "calib", "kinematics", "swum"):
        assert not stages[name].get("error") and not stages[name].get("skipped"), (name, stages[name])
    for mode in ("free", "measured"):
        for plot in ("force_by_segment.png", "force_by_term.png", "com_and_attitude.png", "joint_torques.png"):
            assert (s / "analysis" / "swum" / mode / plot).stat().st_size > 5_000, (mode, plot)
    # what a coach reads first, against the rendered scene's truth
    sys.path.insert(0, str(ROOT / "scripts"))
    from demo_accuracy import coach_numbers

    for name, (measured, true) in coach_numbers(s, ROOT / "out" / "demo" / "scene.truth.npz").items():
        assert abs(measured / true - 1) < 0.15, (name, measured, true)
    # the per-segment comparison the README quotes runs on it
    acc = subprocess.run([sys.executable, str(ROOT / "scripts" / "demo_accuracy.py"), str(s),
                          str(ROOT / "out" / "demo" / "scene.truth.npz")], capture_output=True, text=True, timeout=120)
    assert acc.returncode == 0, acc.stderr
    rows = {line.split()[0]: line.split()[1:] for line in acc.stdout.splitlines()[1:]}
    assert {"hip", "trunk", "upper_arm_r", "thigh_r"} <= set(rows) and int(rows["hip"][0]) > 300
    print(r.stdout[-1500:])
    print(acc.stdout)
