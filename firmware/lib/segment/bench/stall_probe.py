"""A probe of the machine's own scheduling stalls, for ``make bench-capture``.

A thread at a higher priority than poolcapd's capture thread (nice -10 against its -5, when
allowed) sleeps 1 ms at a time and records every wake-up later than ``min_gap_ms``. When the probe
itself could not run for 60 ms, neither could the daemon: the machine was not giving this
process's CPUs to anyone (a shared virtual machine is descheduled whole). Alone, on an idle
machine: ``python3 firmware/lib/segment/bench/stall_probe.py [SECONDS]`` (its last line:
``stall-probe: seconds=… raised=… gaps_over_20ms=… max_ms=…``). The benchmark matches each frame the replay device lost (its drop log) against these gaps, so a
drop the machine caused is told apart from one the daemon caused. cyclictest (rt-tests) measures
the same latency, but as a histogram; matching needs each gap's time.
"""

from __future__ import annotations

import os
import threading
import time


class StallProbe:
    def __init__(self, min_gap_ms: float = 20.0, nice: int = -10):
        self.min_gap_ms = min_gap_ms
        self.nice = nice
        self.gaps: list[tuple[float, float]] = []  # (end, length) in CLOCK_MONOTONIC ms
        self.raised = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="stall-probe", daemon=True)

    def __enter__(self) -> "StallProbe":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        try:  # per thread on Linux; without CAP_SYS_NICE the probe runs at the default priority
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.nice)
            self.raised = True
        except OSError:
            pass
        last = time.monotonic_ns()
        while not self._stop.is_set():
            time.sleep(0.001)
            now = time.monotonic_ns()
            gap = (now - last) / 1e6
            if gap >= self.min_gap_ms:
                self.gaps.append((now / 1e6, gap))
            last = now

    def overlapping(self, start_ms: float, end_ms: float) -> list[tuple[float, float]]:
        """The gaps that overlap [start_ms, end_ms]."""
        return [(e, g) for e, g in self.gaps if e >= start_ms and e - g <= end_ms]


def read_drop_log(path) -> list[dict[str, float]]:
    """The replay device's POOLCAP_REPLAY_DROP_LOG lines (firmware/replay/README.md)."""
    out = []
    try:
        text = open(path).read()
    except FileNotFoundError:
        return out
    for line in text.splitlines():
        try:
            out.append({k: float(v) for k, v in (x.split("=", 1) for x in line.split())})
        except ValueError:
            continue  # a line cut by the process's end
    return out


def attribute(drops: list[dict[str, float]], probe: StallProbe, window: tuple[float, float]) -> dict:
    """Of the frames lost in ``window`` (monotonic ms), how many the machine's stalls explain: the
    client had been idle through a gap of the probe's (it could not have run either)."""
    lo, hi = window
    mine = [d for d in drops if lo <= d["t_ms"] <= hi]
    unexplained = [d for d in mine if not probe.overlapping(d["t_ms"] - d["client_idle_ms"], d["t_ms"])]
    gaps = [g for e, g in probe.gaps if lo <= e <= hi]
    return {"lost_for_want_of_a_buffer": len(mine), "in_machine_stalls": len(mine) - len(unexplained),
            "machine_stalls": len(gaps), "machine_stall_max_ms": max(gaps, default=0.0),
            "probe_raised": "yes" if probe.raised else "no", "unexplained": unexplained}


def write_evidence(path, drops: list[dict[str, float]], probe: StallProbe) -> None:
    """The drop log and the probe's gaps side by side in time, for a look at the ones left over."""
    rows = [(d["t_ms"], "drop " + " ".join(f"{k}={v:g}" for k, v in d.items() if k != "t_ms")) for d in drops]
    rows += [(e, f"machine stall {g:.1f} ms (from {e - g:.1f})") for e, g in probe.gaps]
    with open(path, "w") as out:
        for t, what in sorted(rows):
            out.write(f"{t:.1f} {what}\n")


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description="the machine's scheduling stalls alone, for a baseline")
    ap.add_argument("seconds", nargs="?", type=float, default=20.0)
    args = ap.parse_args(argv)
    with StallProbe() as probe:
        time.sleep(args.seconds)
    lengths = [g for _, g in probe.gaps]
    print(f"stall-probe: seconds={args.seconds:g} raised={'yes' if probe.raised else 'no'} "
          f"gaps_over_{probe.min_gap_ms:g}ms={len(lengths)} max_ms={max(lengths, default=0.0):.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
