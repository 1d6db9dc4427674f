"""make bench-capture: CPU per frame of the whole capture pipeline at the camera's real rate.

For each case (1920x1080 at 60 fps with MOG2, 1280x720 at 120 fps with CNT, and last 1280x720 at
120 fps with the default MOG2, whose line closes the run):

1. ``poolcap-segbench --baseline-only`` on the recording: the **floor** (libjpeg-turbo's scaled
   decode of every frame, nothing else, one frame every 1/fps as the camera delivers them; median
   of 3 passes of 3 s, measured before and after step 2 and averaged), the same decode back to
   back (**floor_hot**, printed beside it: the decoder never leaves the core, which no paced
   pipeline gets on this machine), and the **naive** pipeline (full decode, cvtColor, MOG2 at
   full size, back to back: it cannot keep up with the camera), CPU from getrusage;
2. **ours**: the real poolcapd under the replay device (LD_PRELOAD), the recording looped and
   paced by its timestamps, recording for BENCH_SECONDS (default 60) after a poolcapctl start;
   CPU of the daemon process from /proc/PID/stat (utime + stime: the times() accounting) over
   that window, per frame received. This is capture + decode + model + clean-up + encoding +
   store, everything the device does.

If poolcapd or the replay library is not built, step 2 falls back to the library harness
(``poolcap-segbench`` paced, without capture and store) and the line says ``via=library``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[4]
sys.path.insert(0, str(ROOT / "tests"))


def render(out: Path, size: str, fps: int) -> Path:
    if not (out.with_suffix(".v4l2rec").exists() and out.with_suffix(".truth.npz").exists()):
        print(f"bench-capture: rendering {out.name} ({size} at {fps} fps, 5 s)", file=sys.stderr)
        from poolcap.cli import main as poolcap_main

        rc = poolcap_main(["synth", "--profile", "front_crawl", "--seconds", "5", "--empty-seconds", "1",
                           "--fps", str(fps), "--size", size, "--format", "mjpeg", "--seed", "2", "-q",
                           "-o", str(out)])
        if rc != 0:
            raise SystemExit("bench-capture: poolcap synth failed")
    return out


def water_y(stem: Path) -> int:
    import numpy as np

    return int(round(float(np.load(stem.with_suffix(".truth.npz"))["water_line_v_mean"])))


def kv(line: str) -> dict[str, str]:
    return dict(x.split("=", 1) for x in line.split()[1:] if "=" in x)


def proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime


def thread_cpu_s(pid: int) -> dict[str, float]:
    """CPU seconds per thread kind: poolcapd names its threads (pcd-capture, pcd-engine,
    pcd-store, seg-worker); the main thread has the pid; an unnamed other thread is the replay
    device's pacer, the stand-in for the camera (its driver runs in the kernel on a device)."""
    out: dict[str, float] = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        try:
            raw = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
        except OSError:
            continue
        name = raw[raw.index("(") + 1:raw.rindex(")")]
        f = raw.rsplit(")", 1)[1].split()
        kind = "main" if int(tid) == pid else ("camera" if name == "poolcapd" else name)
        out[kind] = out.get(kind, 0.0) + (int(f[11]) + int(f[12])) / os.sysconf("SC_CLK_TCK")
    return out


def baseline(build: Path, stem: Path, fps: int, naive_frames: int = 300) -> dict[str, str]:
    # --surface-y only sets the rows of the pipeline's own decode (floor_needed_ms); the floor
    # itself decodes every row of every plane.
    out = subprocess.run([str(build / "lib/segment/poolcap-segbench"), str(stem.with_suffix(".v4l2rec")),
                          "--baseline-only", "--naive-frames", str(naive_frames), "--fps", str(fps),
                          "--surface-y", str(water_y(stem))],
                         check=True, capture_output=True, text=True).stdout
    return kv(out.strip().splitlines()[-1])


def daemon_run(build: Path, stem: Path, model: str, seconds: float, size: str, fps: int,
               overrides: list[str]) -> dict[str, float]:
    from poolcapd_harness import Daemon, write_config
    from stall_probe import StallProbe, attribute, read_drop_log, write_evidence

    w = int(size.split("x")[0])
    surface = f"0,{water_y(stem)} {w - 1},{water_y(stem)}"
    sections = {"processing": {"model": model, "surface": surface}, "store": {"reserve_mb": 64},
                "camera": {"size": size, "fps": fps, "retry_ms": 100}}
    for o in overrides:  # --set section.key=value
        key, value = o.split("=", 1)
        sec, name = key.split(".", 1)
        sections.setdefault(sec, {})[name] = value
    with tempfile.TemporaryDirectory(prefix="bench-capture-") as tmp:
        root = Path(tmp)
        conf = write_config(root / "poolcapd.conf", root, **sections)
        drop_log = root / "replay-drops.log"
        d = Daemon(build, root, stem.with_suffix(".v4l2rec"), conf, pace="timestamps", loop="1",
                   drop_log=str(drop_log))
        try:
            d.wait_camera()
            time.sleep(2.0)  # past warm-up, the pre-trigger ring full
            d.ctl("start", "--athlete", "bench")
            with StallProbe() as probe:
                s0, c0, t0 = d.ctl("status"), proc_cpu_s(d.proc.pid), time.monotonic()
                th0 = thread_cpu_s(d.proc.pid)
                time.sleep(seconds)
                s1, c1, t1 = d.ctl("status"), proc_cpu_s(d.proc.pid), time.monotonic()
                th1 = thread_cpu_s(d.proc.pid)
            d.ctl("stop")
        finally:
            d.stop()
        drops = read_drop_log(drop_log)
        causes = attribute(drops, probe, (t0 * 1e3, t1 * 1e3))
        if causes["unexplained"]:
            evidence = build / "bench-capture" / f"drops-{stem.name}-{model}.txt"
            write_evidence(evidence, drops, probe)
            causes["evidence"] = str(evidence)
    frames = s1["frames_in"] - s0["frames_in"]
    losses = {k: s1[k] - s0[k] for k in ("drops", "overruns", "not_segmented")}
    lost = losses["drops"] + losses["not_segmented"]  # drops = sequence gaps + overruns (engine.cpp)
    segmented = frames - (s1["not_segmented"] - s0["not_segmented"])
    # Per-stage CPU per frame over the measured window, from the daemon's cumulative counters
    # (cpu.ms_per_frame_since_start); cpu.ms_per_frame would be the last status period only.
    a, b = s0["cpu"]["ms_per_frame_since_start"], s1["cpu"]["ms_per_frame_since_start"]
    ms = {}
    for k in ("capture", "decode", "model", "cleanup", "encode", "engine", "store"):
        na, nb = (a["segmented"], b["segmented"]) if k in ("decode", "model", "cleanup", "encode") else (a["frames"], b["frames"])
        ms[k] = round((b[k] * nb - a[k] * na) / max(1, nb - na), 3)
    # CPU per frame that went all the way through (a refused frame costs only capture and store,
    # so dividing by every frame received would flatter a pipeline that drops).
    threads = {f"thread_{k}": round(1e3 * (th1.get(k, 0.0) - v) / max(1, segmented), 3) for k, v in th0.items()}
    return {"fps_in": frames / (t1 - t0), "fps_out": segmented / (t1 - t0), "dropped": lost,
            "cpu_ms": 1e3 * (c1 - c0) / max(1, segmented), "stages": {**ms, **losses, **threads},
            "camera_ms": threads.get("thread_camera", 0.0), "via": "poolcapd", "causes": causes,
            "buffers": overrides_value(overrides, "camera.buffers", "auto")}


def overrides_value(overrides: list[str], key: str, default: str) -> str:
    return next((o.split("=", 1)[1] for o in overrides if o.split("=", 1)[0] == key), default)


def library_run(build: Path, stem: Path, model: str, seconds: float, fps: int) -> dict[str, float]:
    out = subprocess.run([str(build / "lib/segment/poolcap-segbench"), str(stem.with_suffix(".v4l2rec")),
                          "--seconds", str(seconds), "--fps", str(fps), "--model", model,
                          "--surface-y", str(water_y(stem)), "--naive-frames", "1"],
                         check=True, capture_output=True, text=True).stdout.strip().splitlines()
    c, st = kv(out[-1]), kv(out[-2])
    return {"fps_in": float(c["fps_in"]), "fps_out": float(c["fps_out"]), "dropped": int(c["dropped"]),
            "cpu_ms": float(c["cpu_ms_per_frame"]), "stages": st, "via": "library"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=float(os.environ.get("BENCH_SECONDS", 60)))
    ap.add_argument("--build", type=Path, default=Path(os.environ.get("POOLCAP_BUILD", ROOT / "build")))
    ap.add_argument("--library", action="store_true", help="measure the library harness, not poolcapd")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a poolcapd config key (experiments; the defaults are what is measured)")
    ap.add_argument("--cases", default="capture-1080p60,capture-cnt,capture",
                    help="comma-separated subset of the cases, for quick experiments")
    args = ap.parse_args()
    build = args.build.resolve()
    cache = build / "bench-capture"
    cache.mkdir(parents=True, exist_ok=True)
    have_daemon = all((build / p).exists() for p in ("poolcapd/poolcapd", "poolcapd/poolcapctl",
                                                      "replay/libpoolcap-v4l2replay.so"))
    cases = [("capture-1080p60", render(cache / "crawl1080", "1920x1080", 60), 60, "mog2"),
             ("capture-cnt", render(cache / "crawl720", "1280x720", 120), 120, "cnt"),
             ("capture", render(cache / "crawl720", "1280x720", 120), 120, "mog2")]
    cases = [c for c in cases if c[0] in args.cases.split(",")]
    for name, stem, fps, model in cases:
        print(f"bench-capture: {name}: {model}, {fps} fps, {args.seconds:g} s", file=sys.stderr)
        base = baseline(build, stem, fps)
        if have_daemon and not args.library:
            r = daemon_run(build, stem, model, args.seconds, base["source"], fps, args.set)
        else:
            r = library_run(build, stem, model, args.seconds, fps)
        # The floor again after our window (the machine is shared): the mean of the two medians.
        after = baseline(build, stem, fps, naive_frames=1)
        mean = lambda key: 0.5 * (float(base[key]) + float(after[key]))  # noqa: E731
        floor, floor_hot = mean("floor_ms"), mean("floor_hot_ms")
        naive = float(base["naive_ms"])
        stages = " ".join(f"{k}={v}" for k, v in r["stages"].items())
        # The replay device's pacing thread runs inside poolcapd's process because it *is* the
        # camera: it copies each payload into the buffer and raises POLLIN, the work a UVC
        # driver does in the kernel (URB completion, its own workqueue), which no process pays
        # for. So "ours" is the process minus that thread, measured per thread from /proc and
        # printed beside the ratios, with the ratio that keeps it in.
        cam = r.get("camera_ms", 0.0)
        ours = r["cpu_ms"] - cam
        print(f"stages-{name}: {stages} floor_ms={floor:.3f} (before {base['floor_ms']}, after "
              f"{after['floor_ms']}, every plane and row, paced) floor_hot_ms={floor_hot:.3f} "
              f"our_decode_alone_ms={mean('floor_needed_ms'):.3f} (back to back "
              f"{mean('floor_needed_hot_ms'):.3f}) naive_ms={naive:.3f} process_cpu_ms_per_frame={r['cpu_ms']:.3f} "
              f"floor_ratio_with_camera_standin={r['cpu_ms'] / floor:.2f}")
        if "causes" in r:
            # Frames the replay device lost for want of a queued buffer, and how many of them
            # the machine's own stalls explain (stall_probe.py): the daemon's capture thread was
            # idle through a gap in which a higher-priority probe could not run either.
            c = r["causes"]
            print(f"drops-{name}: buffers={r['buffers']} lost_for_want_of_a_buffer={c['lost_for_want_of_a_buffer']} "
                  f"in_machine_stalls={c['in_machine_stalls']} machine_stalls_over_20ms={c['machine_stalls']} "
                  f"machine_stall_max_ms={c['machine_stall_max_ms']:.0f} probe_raised={c['probe_raised']}"
                  + (f" (the other {len(c['unexplained'])}, beside the machine's stalls: {c['evidence']})"
                     if c["unexplained"] else ""))
        print(f"{name}: fps_in={r['fps_in']:.1f} fps_out={r['fps_out']:.1f} dropped={r['dropped']} "
              f"cpu_ms_per_frame={ours:.3f} floor_ratio={ours / floor:.2f} "
              f"floor_ratio_hot={ours / floor_hot:.2f} naive_ratio={naive / ours:.2f} camera_standin_ms={cam:.3f} "
              f"dropped_in_machine_stalls={r['causes']['in_machine_stalls'] if 'causes' in r else 'na'} model={model} "
              f"source={base['source']}@{fps} via={r['via']}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
