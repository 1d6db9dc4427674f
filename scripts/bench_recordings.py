"""make bench-recordings — the registration's accuracy on device recordings of several scenes.

`make bench-register` measures the tracker on silhouettes rendered at 640x360; the demo measures
the whole chain (MJPEG camera, poolcapd's background model, sync, every analysis stage) on one
scene, seed 1, which is the one the tracker's settings were tuned on. This runs the demo
(`scripts/demo.sh`) on other seeds of the same scene too, then compares each session's filled
segment angles with its scene's truth (`demo_accuracy.segment_errors`): the chain on scenes it
was not tuned on. The baseline is the first seed's recording, made in the same run: the ratios
say how much worse the others are. A recording takes about two minutes (its capture runs in real
time: about a minute each here).

To judge a change to the tracker on recordings, compare it on the same ones: the recordings
differ from run to run (the daemon's background model, the timing): three recordings of seed 2's
scene read 10, 18 and about 47° for the arms' pooled RMSE. ``--again PARAMS.toml`` re-analyses the
recordings the last run left (model, register, sides, fill; calib and kinematics for the coach's
numbers) with the demo's parameters, overridden section by section by those in PARAMS.toml (say
``[register]`` and a tracker setting, or ``[model]`` and ``shapes``), into a copy of each session,
and prints the same tables. Seeds 1-5 are the ones
settings were chosen on; judge a change on others too (``SEEDS="6 7 ..."``): a stroke-rate prior
for the arms that helped on all of 1-5 was worse on six of eight others.

Usage: bench_recordings.py [--again PARAMS.toml] [SEED ...] (default seeds 1-5).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np

from demo_accuracy import coach_numbers, exchanged_stretches, segment_errors

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "out" / "bench-recordings"
GROUPS = {"core": ("hip", "trunk"), "legs": ("thigh", "shank"), "arms": ("upper_arm", "forearm")}


def record(seed: int) -> tuple[Path, Path]:
    """The demo on scene ``seed``: its library session and the scene's truth."""
    out = OUT / f"seed-{seed}"
    env = dict(os.environ, DEMO_SEED=str(seed), DEMO_OUT=str(out))
    log = OUT / f"seed-{seed}.log"
    OUT.mkdir(parents=True, exist_ok=True)
    with open(log, "w") as f:
        r = subprocess.run([str(ROOT / "scripts" / "demo.sh")], cwd=ROOT, env=env, stdout=f, stderr=subprocess.STDOUT)
    sessions = sorted((out / "library").glob("20*")) if (out / "library").is_dir() else []
    if r.returncode != 0 or not sessions or not (sessions[-1] / "analysis" / "fill" / "motion.npz").is_file():
        raise SystemExit(f"bench-recordings: the demo on seed {seed} did not finish (exit {r.returncode}): see {log}")
    return sessions[-1], out / "scene.truth.npz"


def again(seed: int, extra: Path) -> tuple[Path, Path]:
    """The recording of ``seed`` from the last run, re-analysed with ``extra`` parameters."""
    out = OUT / f"seed-{seed}"
    sessions = sorted((out / "library").glob("20*")) if (out / "library").is_dir() else []
    if not sessions or not (out / "params.toml").is_file():
        raise SystemExit(f"bench-recordings: no recording of seed {seed} in {out}: run make bench-recordings first")
    if not extra.is_file():
        raise SystemExit(f"bench-recordings: {extra} does not exist: give a TOML file of analysis parameters")
    copy = out / f"again-{extra.stem}" / sessions[-1].name
    shutil.rmtree(copy.parent, ignore_errors=True)
    shutil.copytree(sessions[-1], copy)
    # the extra settings over the demo's, section by section (a [model] of its own must not repeat
    # the demo's table, which TOML refuses): written as JSON, which analyze reads too
    merged = tomllib.loads((out / "params.toml").read_text())
    try:
        more = tomllib.loads(extra.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SystemExit(f"bench-recordings: {extra} is not TOML ({exc}): give sections of analysis parameters") from None
    for section, values in more.items():
        merged.setdefault(section, {}).update(values)
    params = copy.parent / "params.json"
    params.write_text(json.dumps(merged, indent=1))
    log = copy.parent / "analyze.log"
    with open(log, "w") as f:
        r = subprocess.run([str(ROOT / ".venv" / "bin" / "poolcap"), "analyze", str(copy), "--stages",
                            "model,register,sides,fill,calib,kinematics", "--params", str(params)], cwd=ROOT, stdout=f,
                           stderr=subprocess.STDOUT)
    # a later stage that did not succeed (kinematics finding no two cycles) is reported with the
    # recording's numbers; without the filled angles there is nothing to compare
    if r.returncode != 0 and not (copy / "analysis" / "fill" / "motion.npz").is_file():
        raise SystemExit(f"bench-recordings: re-analysing seed {seed} failed: see {log}")
    return copy, out / "scene.truth.npz"


def rmse(d: np.ndarray) -> float:
    return float(np.sqrt(np.mean(d ** 2))) if len(d) else float("nan")


def pooled(errors: dict[str, np.ndarray], group: tuple[str, ...]) -> float:
    """RMSE over every frame of the segments whose names start with one of ``group``."""
    parts = [d for name, d in errors.items() if name.rsplit("_", 1)[0] in group or name in group]
    return rmse(np.concatenate(parts)) if parts else float("nan")


def _failed_stages(session: Path) -> list[tuple[str, str]]:
    """The analysis stages that recorded an error (a kinematics stage that found no two cycles)."""
    import json

    out = []
    for f in sorted((session / "analysis").glob("*/stage.json")):
        err = json.loads(f.read_text()).get("error")
        if err:
            out.append((f.parent.name, err))
    return out


def main(seeds: list[int], extra: Path | None) -> int:
    results, coach, swaps = {}, {}, {}
    for seed in seeds:
        session, truth = record(seed) if extra is None else again(seed, extra)
        results[seed] = dict(segment_errors(session, truth))
        coach[seed] = coach_numbers(session, truth)
        swaps[seed] = exchanged_stretches(session, truth)
        failed = _failed_stages(session)
        print(f"[seed {seed}: {session.relative_to(ROOT)}]" + "".join(f"\n  {name} did not succeed: {why}"
                                                                      for name, why in failed), flush=True)
    names = list(results[seeds[0]])
    head = " ".join(f"{'seed ' + str(s):>14s}" for s in seeds)
    print(f"\nfilled segment angles against the truth, median / RMSE (degrees), per recording\n{'segment':12s} {head}")
    for name in names:
        cells = []
        for s in seeds:
            d = results[s].get(name, np.array([]))
            cells.append(f"{np.median(d):6.1f} / {rmse(d):5.1f}" if len(d) else f"{'-':>14s}")
        print(f"{name:12s} " + " ".join(f"{c:>14s}" for c in cells))
    print("\nright and left exchanged against the truth (frames; stretches of 10 or more)")
    for s in seeds:
        parts = [f"{seg} " + ",".join(f"{a}-{b}" for a, b in runs) for seg, runs in swaps[s].items() if runs]
        print(f"  seed {s}: " + ("; ".join(parts) if parts else "none"))
    base, rest = seeds[0], seeds[1:]
    summary = {}
    print(f"\npooled RMSE (degrees) and ratio to seed {base}'s")
    for g, members in GROUPS.items():
        b = pooled(results[base], members)
        o = [pooled(results[s], members) for s in rest]
        worst = max(o) if o else b
        print(f"  {g:5s} seed {base}: {b:5.1f}" + "".join(f"  seed {s}: {v:5.1f} (x{v / b:.1f})" for s, v in zip(rest, o)))
        summary[f"{g}_rmse_deg_seed{base}"] = round(b, 1)
        summary[f"{g}_rmse_deg_worst"] = round(worst, 1)
        summary[f"{g}_ratio_worst"] = round(worst / b, 2) if b > 0 else float("nan")
    print("\nthe coach's numbers, measured / true")
    for key in coach[base]:
        print(f"  {key:16s}" + "".join(f"  seed {s}: {coach[s][key][0]:.2f} / {coach[s][key][1]:.2f}" for s in seeds))
        # a recording whose kinematics did not succeed counts as missing here (its line above
        # names the reason), not as the worst
        errs = [abs(coach[s][key][0] / coach[s][key][1] - 1) for s in seeds if np.isfinite(coach[s][key][0])]
        summary[f"{key.rsplit('_', 1)[0]}_err_pct_worst"] = round(max(errs) * 100, 1) if errs else float("nan")
    summary["coach_numbers_missing"] = sum(not np.isfinite(coach[s]["stroke_rate_cpm"][0]) for s in seeds)
    print("recordings: seeds=" + ",".join(map(str, seeds)) + " " + " ".join(f"{k}={v}" for k, v in summary.items()))
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("seeds", nargs="*", type=int, default=[1, 2, 3, 4, 5])
    ap.add_argument("--again", type=Path, help="re-analyse the last run's recordings with these extra parameters")
    a = ap.parse_args()
    sys.exit(main(a.seeds, a.again.resolve() if a.again else None))
