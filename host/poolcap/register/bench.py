"""``make bench-register``: accuracy and speed of both registration modes on rendered scenes.

Scenes (``poolcap synth``, segmented as the device would, :mod:`.scenes`): front crawl and
butterfly with bubbles, motion blur and the surface hiding what is above it, each rendered with
nine seeds (``--seeds``; the table pools them: mean RMSE with its range, lowest ICC; with three
the near forearm's mean moved by ±0.3° from one set of renderings to the next); running from the Dorn
2012 jog and sprint motions (OpenSim .mot), with the first three seeds (``RUNNING_SEEDS``). The model comes from joint positions clicked on
the key frame (here: the truth's joints, as a careful operator would click them, with the
profile's template shapes). Both modes run on the same frames: the default tracker on every
frame, the thesis-faithful PSO on a contiguous stretch from the key frame (it is the baseline
for speed; its accuracy is reported on those frames). Accuracy is counted on under-water frames
where the segment is not hidden, after right/left identification and gap filling, as the
pipeline delivers it.

Speed is per-frame CPU time, the least of ``--speed-runs`` runs (2) of each mode on the same
frames: the machine is shared and its speed moves by a third within minutes (timeit's rule: the
least time is the code's; the first runs' speed is printed beside it).

The last line is ``register: fps_default=... fps_pso=... segments=15 size=640x360 rmse_max_deg=... swaps=...``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

# the thesis's numbers beside ours: Table 4.1 (front crawl: ICC, RMSE), 3.2 (butterfly: R),
# 2.1 (running: R against manual matching)
THESIS = {
    "front_crawl": {"head": (0.629, 3.49), "trunk": (0.812, 0.46), "hip": (0.941, 0.26), "thigh_r": (0.984, 0.83),
                    "thigh_l": (0.994, 1.06), "shank_r": (0.997, 0.88), "shank_l": (0.991, 1.33),
                    "foot_r": (0.974, 3.30), "foot_l": (0.978, 4.55), "upper_arm_r": (0.998, 6.74),
                    "upper_arm_l": (0.999, 1.70), "forearm_r": (0.969, 28.30), "forearm_l": (0.914, 48.17),
                    "hand_r": (0.983, 19.95), "hand_l": (0.966, 29.65)},
    "butterfly": {"head": (0.789, None), "trunk": (0.929, None), "hip": (0.784, None), "thigh": (0.974, None),
                  "shank": (0.942, None), "foot": (0.784, None), "upper_arm": (0.984, None),
                  "forearm": (0.985, None), "hand": (0.950, None)},
    "running": {"hat": (1.0, None), "hip": (1.0, None), "thigh_r": (0.996, None), "thigh_l": (0.995, None),
                "shank_r": (0.989, None), "shank_l": (0.992, None), "foot_r": (0.991, None), "foot_l": (0.977, None)},
}
THESIS_TABLE = {"front_crawl": "Table 4.1 (ICC, RMSE)", "butterfly": "Table 3.2 (R)", "running": "Table 2.1 (R)"}


def key_frame(scene) -> int:
    bad = scene.above_water.sum(1) + scene.occluded.sum(1)
    half = max(len(scene) // 2, 1)
    return int(np.argmin(bad[:half]))


def clicked_model(scene, k: int):
    from .. import body
    from ..model import from_joints

    prof = body.profile(scene.profile)
    joints = {}
    for i, s in enumerate(prof.segments):
        joints.setdefault(s.joint, [float(x) for x in scene.proximal[k, i]])
        joints[f"{s.name}_end"] = [float(x) for x in scene.distal[k, i]]
    return from_joints({"joints": joints}, scene.sil[k], profile=scene.profile, height_px=scene.height_px,
                       shapes="template", key_sequence=k)


def finish(reg, scene, k: int):
    """Right/left identification and gap filling, as the sides and fill stages do."""
    from .. import body
    from ..fill import MAX_END_HOLD_S, fill_angles, measured_at_key_frame, not_measured, outliers, time_unit_hz
    from ..sides import relabel
    from ..sides_stage import right_left

    prof = body.profile(scene.profile)
    flagged = not_measured(prof, theta=reg.theta, above_water=reg.above_water, occluded=reg.occluded,
                           confidence=reg.confidence, fit=reg.fit, under_water=reg.under_water, pinned=reg.pinned)

    def follow(exchanged, level):  # the flags move with their segments
        nonlocal flagged
        flagged = relabel(flagged, exchanged, prof, level=level)

    theta, _, _ = right_left(reg.theta, lambda th: ~flagged, prof, key_index=k, fps=scene.fps, follow=follow,
                             params={"pair_legs": PAIR_LEGS})
    if OUTLIERS:
        flagged = flagged | outliers(theta, flagged)
    flagged = measured_at_key_frame(flagged, theta, k)
    return fill_angles(theta, flagged, fps=scene.fps, unit_hz=time_unit_hz(prof.name),
                       max_end_hold=int(round(MAX_END_HOLD_S * scene.fps))).theta


OUTLIERS = True  # as the fill stage does by default
# Running scenes rendered with this many of the seeds (sensor noise; the motion is the same): one
# alone read the sprint's hip ICC anywhere from 0.934 to 0.959 with the same tracker.
RUNNING_SEEDS = 3
PAIR_LEGS = True  # as the sides stage does by default



def evaluate_scene(scene, *, pso_frames: int = 0, pso_params: dict | None = None, params: dict | None = None,
                   speed_runs: int = 1):
    from .evaluate import count_swaps, segment_table
    from .pipeline import register_sequence

    k = key_frame(scene)
    model = clicked_model(scene, k)
    mask = ~scene.above_water & ~scene.occluded
    out = {}
    _warm_up(scene, model, k, params)
    reg = register_sequence(scene.sil, scene.valid, model, key_index=k, mode="default", params=params)
    est = finish(reg, scene, k)
    tracked = np.delete(reg.cpu_s, k)  # the key frame is fitted from the model's own pose, once
    first = float(np.nanmean(tracked))
    best = first
    for _ in range(speed_runs - 1):
        # the same registration again (it is deterministic): this machine is shared, and its speed
        # moves by a third within minutes; the least CPU of the runs is the code's (timeit's rule)
        again = register_sequence(scene.sil, scene.valid, model, key_index=k, mode="default", params=params)
        best = min(best, float(np.nanmean(np.delete(again.cpu_s, k))))
    out["default"] = {"rows": segment_table(est, scene.angles, scene.names, mask),
                      "swaps": count_swaps(est, scene.angles, scene.names, mask),
                      "cpu_per_frame": best, "cpu_per_frame_first": first, "frames": len(scene)}
    if pso_frames:
        sl = slice(k, min(k + pso_frames, len(scene)))
        sub = _Sub(scene, sl)
        regp = register_sequence(sub.sil, sub.valid, model, key_index=0, mode="pso", params=pso_params)
        estp = finish(regp, sub, 0)
        mp = ~sub.above_water & ~sub.occluded
        cpu_p = float(np.nanmean(regp.cpu_s[1:]))
        for _ in range(speed_runs - 1):  # timed as the default mode is, for a fair ratio
            again = register_sequence(sub.sil, sub.valid, model, key_index=0, mode="pso", params=pso_params)
            cpu_p = min(cpu_p, float(np.nanmean(again.cpu_s[1:])))
        out["pso"] = {"rows": segment_table(estp, sub.angles, sub.names, mp),
                      "swaps": count_swaps(estp, sub.angles, sub.names, mp),
                      "cpu_per_frame": cpu_p, "frames": len(sub.sil)}
        # the default mode on the same frames, for a like-for-like accuracy comparison
        regd = register_sequence(sub.sil, sub.valid, model, key_index=0, mode="default", params=params)
        estd = finish(regd, sub, 0)
        out["default_same_frames"] = {"rows": segment_table(estd, sub.angles, sub.names, mp),
                                      "cpu_per_frame": float(np.nanmean(regd.cpu_s[1:]))}
    return out


def _pooled(runs: list[dict]) -> dict:
    """One table from several renderings: per segment the mean RMSE, the largest error, the lowest
    ICC, the frames summed; speed and the PSO comparison from the first."""
    out = dict(runs[0])
    rows = []
    for i, r in enumerate(runs[0]["default"]["rows"]):
        rs = [run["default"]["rows"][i] for run in runs if run["default"]["rows"][i]["frames"]]
        if not rs:
            rows.append(r)
            continue
        rows.append({"segment": r["segment"], "frames": sum(x["frames"] for x in rs),
                     "rmse": float(np.mean([x["rmse"] for x in rs])), "max": max(x["max"] for x in rs),
                     "rom": max(x["rom"] for x in rs), "icc": min(x["icc"] for x in rs),
                     "rmse_range": (min(x["rmse"] for x in rs), max(x["rmse"] for x in rs))})
    out["default"] = dict(runs[0]["default"], rows=rows, swaps=sum(run["default"]["swaps"] for run in runs),
                          frames=sum(run["default"]["frames"] for run in runs),
                          cpu_per_frame=float(np.mean([run["default"]["cpu_per_frame"] for run in runs])),
                          cpu_per_frame_first=float(np.mean([run["default"].get("cpu_per_frame_first", run["default"]["cpu_per_frame"])
                                                             for run in runs])))
    out["seeds"] = len(runs)
    return out


_WARM: set = set()


def _warm_up(scene, model, k: int, params) -> None:
    """Run the tracker once on a few frames before timing it: the compiled kernels' one-time
    start-up in a process (numba loading them, ~0.5 s in all) is not per-frame work, and counted
    in the first scene's frames it read 95 frames/s where the tracking runs at ~120."""
    from .pipeline import register_sequence

    if scene.profile in _WARM:
        return
    lo = max(k - 4, 0)
    register_sequence(scene.sil[lo:lo + 12], scene.valid[lo:lo + 12], model, key_index=k - lo, params=params)
    _WARM.add(scene.profile)


class _Sub:
    def __init__(self, s, sl):
        self.profile, self.names, self.height_px, self.fps = s.profile, s.names, s.height_px, s.fps
        for k in ("sil", "valid", "angles", "above_water", "occluded", "proximal", "distal"):
            setattr(self, k, getattr(s, k)[sl])


def print_table(name: str, res: dict, file=sys.stdout) -> None:
    from .evaluate import ICC_BOUND, ICC_MIN_ROM, bound_for

    th = THESIS[name]
    p = res.get("pso", {}).get("rows")
    q = res.get("default_same_frames", {}).get("rows")
    seeds = res.get("seeds", 1)
    print(f"\n{name}: default mode on {res['default']['frames']} frames"
          + (f" ({seeds} renderings: mean RMSE and its range over them, largest error, lowest ICC)" if seeds > 1 else "")
          + (f", PSO on {res['pso']['frames']}" if p else "") + f"; thesis: {THESIS_TABLE[name]}", file=file)
    spread = seeds > 1  # one rendering's RMSE can be a limb lost for a stretch: the range shows it
    hdr = (f"{'segment':12s} {'n':>5s} {'RMSE':>6s}" + (f" {'(renderings)':>12s}" if spread else "")
           + f" {'max':>6s} {'ROM':>6s} {'ICC':>6s} {'target':>7s}")
    if p:
        hdr += f" | {'PSO RMSE':>8s} {'PSO ICC':>7s} {'dflt RMSE':>9s}"
    hdr += " | thesis"
    print(hdr, file=file)
    for i, r in enumerate(res["default"]["rows"]):
        ok = r["frames"] == 0 or (r["rmse"] <= bound_for(r["segment"]) and
                                  (r["rom"] <= ICC_MIN_ROM or r["icc"] >= ICC_BOUND))
        rng = r.get("rmse_range")
        line = (f"{r['segment']:12s} {r['frames']:5d} {r['rmse']:6.2f}"
                + ((f" {rng[0]:5.2f}-{rng[1]:<5.2f} " if rng else f" {'':12s}") if spread else "")
                + f" {r['max']:6.1f} {r['rom']:6.1f} "
                f"{r['icc']:6.3f} {'<=' + format(bound_for(r['segment']), 'g'):>5s}{' ok' if ok else ' --'}")
        if p:
            line += f" | {p[i]['rmse']:8.2f} {p[i]['icc']:7.3f} {q[i]['rmse']:9.2f}"
        t = th.get(r["segment"])
        if t:
            line += f" | {t[0]:.3f}" + (f" / {t[1]:.2f}°" if t[1] is not None else "")
        print(line, file=file)
    if p:
        print("(PSO RMSE/ICC and 'dflt RMSE' on the PSO's frames only: the same frames for both modes)", file=file)
    print(f"swaps after identification: default {res['default']['swaps']}"
          + (f", PSO {res['pso']['swaps']}" if p else ""), file=file)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=2.0, help="seconds of motion per scene")
    ap.add_argument("--pso-frames", type=int, default=12, help="frames for the faithful mode per scene")
    ap.add_argument("--dorn", type=Path, default=Path(__file__).resolve().parents[3].parent / "shared" / "data" / "running-dorn2012")
    ap.add_argument("--only", help="comma-separated scenes: front_crawl,butterfly,jog,sprint")
    ap.add_argument("--seeds", default="1,2,3,4,5,6,7,8,9",
                    help="swimming scenes rendered with these seeds (bubbles, waves, noise); the table gives the "
                         "mean RMSE and the lowest ICC over them: one rendering alone can lose a limb for a stretch")
    ap.add_argument("--speed-runs", type=int, default=2,
                    help="the default mode's speed: the least CPU of this many runs per rendering (the machine is shared)")
    ap.add_argument("--params", type=json.loads, default=None,
                    help='tracker parameters to compare against the defaults, as JSON (TrackParams fields), '
                         'e.g. \'{"retrace": false}\'')
    args = ap.parse_args(argv)
    from .scenes import segmented_scene

    scenes = [("front_crawl", {}), ("butterfly", {})]
    for name in ("jog", "sprint"):
        f = args.dorn / f"{name}_ik.mot"
        if f.is_file():
            scenes.append((name, {"motion_file": str(f)}))
        else:
            print(f"bench-register: {f} not found, running scene {name} left out", file=sys.stderr)
    if args.only:
        keep = set(args.only.split(","))
        scenes = [s for s in scenes if s[0] in keep]
    seeds = [int(x) for x in args.seeds.split(",")]
    all_rmse, all_swaps, fps_d, fps_p = [], 0, {}, {}
    for name, kw in scenes:
        prof = "running" if "motion_file" in kw else name
        runs = []
        for seed in (seeds if prof != "running" else seeds[:RUNNING_SEEDS]):
            t0 = time.time()
            sc = segmented_scene(prof, seconds=args.seconds if prof != "running" else min(args.seconds, 1.5),
                                 seed=seed, **kw)
            t1 = time.time()
            runs.append(evaluate_scene(sc, pso_frames=args.pso_frames if not runs else 0, params=args.params,
                                       speed_runs=args.speed_runs))
            print(f"\n[{name} seed {seed}: rendered and segmented {len(sc)} frames in {t1 - t0:.0f} s, registered in "
                  f"{time.time() - t1:.0f} s]")
        res = _pooled(runs)
        print_table(prof, res)
        all_rmse += [r["rmse"] for r in res["default"]["rows"] if r["frames"]]
        all_swaps += res["default"]["swaps"]
        fps_d[name] = 1.0 / res["default"]["cpu_per_frame"]
        if "pso" in res:
            fps_p[name] = 1.0 / res["pso"]["cpu_per_frame"]
            print(f"speed ({name}): default {fps_d[name]:.0f} frames/s (the least CPU of {args.speed_runs} runs per "
                  f"rendering; first runs {1.0 / res['default']['cpu_per_frame_first']:.0f}), PSO {fps_p[name]:.2f} "
                  f"frames/s per core (x{fps_d[name] / fps_p[name]:.0f}); on the PSO's frames default "
                  f"{1.0 / res['default_same_frames']['cpu_per_frame']:.0f} frames/s")
    fc = "front_crawl" if "front_crawl" in fps_d else next(iter(fps_d))
    rmse_max = max(all_rmse, default=float("nan"))
    print(f"\nspeed ratio default/PSO ({fc}, 15 segments, 640x360, per-frame CPU time): "
          f"x{fps_d[fc] / fps_p.get(fc, float('nan')):.0f}")
    print(f"register: fps_default={fps_d[fc]:.0f} fps_pso={fps_p.get(fc, float('nan')):.2f} segments=15 "
          f"size=640x360 rmse_max_deg={rmse_max:.2f} swaps={all_swaps}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
