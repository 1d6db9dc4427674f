"""Benchmark: `poolcap sync` against plain `curl` downloading the same files from the same
poolcap-syncd on loopback, in the same run.

    python firmware/syncd/bench/bench_sync.py BUILD_DIR [--mb 200] [--repeat 9]

The session is written fresh (SQLite + raw stream, ~MB megabytes). The baseline is one curl
process fetching every file of the session over one kept-alive connection into files in a fresh
directory on the same file system as the library (what curl does by itself: no verification, no
fsync; a second curl run followed by an fsync of its files is printed for context). The two
sides alternate, `repeat` times each, into empty directories. The ratio is best
against best (on a shared machine the best run is the one least disturbed by others; the page
cache is warm for both); the median of the ratios of neighbouring runs is printed beside it.

The sync side does everything it does for real: listing, manifest, SHA-256 of every byte, fsync of
every file and folder, rename into the library, acknowledgement. To show where its time goes, the
parts are also timed alone (best of three): reading the bodies from the device and throwing them
away, SHA-256 of the same bytes in memory, writing them to a file, and the fsync of that file; and
a diagnostic sync without its fsyncs. CPU seconds of the client and of poolcap-syncd are printed
(medians): the sync needs about twice the CPU of curl (SHA-256 alone is as much as curl's whole
work), which is why the ratio drops when other work loads the machine.

Last line: ``sync: bytes=… rate_ratio_vs_curl=… verified=1``.
"""

from __future__ import annotations

import argparse
import contextlib
import filecmp
import hashlib
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from poolcap.library import Library
from poolcap.sync import DeviceClient, sync_once
from poolcap.sync.testing import Syncd, write_session


@contextlib.contextmanager
def _without_fsync(on: bool):
    """For the diagnostic run only: how much of the time is the durability wait."""
    if not on:
        yield
        return
    import poolcap.library as library
    import poolcap.sync.engine as engine
    import poolcap.sync.transfer as transfer

    saved = transfer._quiet_fdatasync, engine._fsync_path, library._fsync_dir
    transfer._quiet_fdatasync = engine._fsync_path = library._fsync_dir = lambda *a: None
    try:
        yield
    finally:
        transfer._quiet_fdatasync, engine._fsync_path, library._fsync_dir = saved


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _own_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)  # every thread: the hasher and flushers too
    return r.ru_utime + r.ru_stime


def _process_cpu(pid: int) -> float:
    """CPU seconds of another process (the device) so far, from /proc (0 where there is none)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _clean(path: Path) -> None:
    """Removes a run's output and waits until the file system is done with it (the journal
    commit, and the discards of a `discard` mount), so that the next run, whichever side, does
    not pay for this one's clean-up in its own fsync."""
    shutil.rmtree(path)
    os.sync()


class Runs:
    """Wall and CPU seconds of each run of one side."""

    def __init__(self):
        self.wall: list[float] = []
        self.cpu: list[float] = []
        self.device_cpu: list[float] = []

    @contextlib.contextmanager
    def timed(self, cpu_clock, device_pid: int):
        c0, d0, t0 = cpu_clock(), _process_cpu(device_pid), time.perf_counter()
        yield
        self.wall.append(time.perf_counter() - t0)
        self.cpu.append(cpu_clock() - c0)
        self.device_cpu.append(_process_cpu(device_pid) - d0)

    @property
    def best(self) -> float:
        return min(self.wall)

    def summary(self, total: int) -> str:
        return (f"best {self.best:.3f} s ({total / self.best / 1e6:.0f} MB/s), median "
                f"{statistics.median(self.wall):.3f} s; CPU {statistics.median(self.cpu):.3f} s, device "
                f"{statistics.median(self.device_cpu):.2f} s")


def _parts(dev: Syncd, session: str, files: list[Path], scratch: Path) -> dict[str, float]:
    """Each part of a verified sync alone, best of three: network, SHA-256, write, fsync."""
    best = {"network read": float("inf"), "SHA-256": float("inf"), "write": float("inf"),
            "fsync": float("inf")}
    data = [p.read_bytes() for p in files]
    buf = memoryview(bytearray(1 << 20))
    for _ in range(3):
        with DeviceClient(dev.url, dev.token) as c:
            t0 = time.perf_counter()
            for p in files:
                with c.open_file(session, p.name) as r:
                    while r.readinto(buf):
                        pass
            best["network read"] = min(best["network read"], time.perf_counter() - t0)
        t0 = time.perf_counter()
        for d in data:
            hashlib.sha256(d).hexdigest()
        best["SHA-256"] = min(best["SHA-256"], time.perf_counter() - t0)
        scratch.mkdir()
        fds, t0 = [], time.perf_counter()
        for p, d in zip(files, data):
            fd = os.open(scratch / p.name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            view = memoryview(d)
            for i in range(0, len(d), 1 << 20):
                os.write(fd, view[i:i + (1 << 20)])
            fds.append(fd)
        t1 = time.perf_counter()
        for fd in fds:
            os.fsync(fd)
            os.close(fd)
        best["write"] = min(best["write"], t1 - t0)
        best["fsync"] = min(best["fsync"], time.perf_counter() - t1)
        _clean(scratch)
    return best


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("build", type=Path)
    ap.add_argument("--mb", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=9)
    args = ap.parse_args()
    binary = args.build / "syncd" / "poolcap-syncd"
    if not shutil.which("curl"):
        print("bench-sync: curl is not installed (scripts/apt-packages.txt)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="bench-sync-") as tmp:
        tmp = Path(tmp)
        dev = Syncd(binary, tmp / "dev" / "sessions", tmp / "dev", extra=["--reserve", "0"])
        dev.store.mkdir(parents=True)
        raw = (args.mb - 10) << 20
        s = write_session(dev.store, "20261212T100000Z-be0c11", frames=2000, key_frame_bytes=8 << 20, raw_bytes=raw)
        files = sorted(p for p in s.iterdir() if p.name != "manifest.json" and not p.name.startswith("."))
        total = sum(p.stat().st_size for p in files)
        runs = {"curl": Runs(), "curl_fsync": Runs(), "sync": Runs(), "nosync": Runs()}
        verified = True
        with dev:
            pid = dev.proc.pid
            for i in range(args.repeat):
                # The sides alternate so that a disturbance from elsewhere hits them alike.
                out = tmp / f"curl{i}"
                out.mkdir()
                cmd = ["curl", "-sS", "--fail", "-H", f"Authorization: Bearer {dev.token}"]
                for p in files:
                    cmd += [f"{dev.url}/v1/sessions/{s.name}/files/{p.name}", "-o", str(out / p.name)]
                with runs["curl"].timed(_children_cpu, pid):
                    subprocess.run(cmd, check=True)
                verified &= all(filecmp.cmp(p, out / p.name, shallow=False) for p in files)  # a fair baseline
                _clean(out)
                # For context only: curl plus the fsync of what it wrote (the durability sync adds).
                out.mkdir()
                with runs["curl_fsync"].timed(_children_cpu, pid):
                    subprocess.run(cmd, check=True)
                    for p in [*(out / f.name for f in files), out]:
                        fd = os.open(p, os.O_RDONLY)
                        os.fsync(fd)
                        os.close(fd)
                _clean(out)
                for side in ("sync", "nosync"):
                    # Fresh device state each time: the session unacknowledged, the library empty.
                    (s / ".acked").unlink(missing_ok=True)
                    lib = Library(tmp / f"{side}{i}")
                    with _without_fsync(side == "nosync"), runs[side].timed(_own_cpu, pid):
                        with DeviceClient(dev.url, dev.token) as c:
                            r = sync_once(c, lib)
                    verified &= r.new == [s.name] and r.acknowledged == [s.name] and all(
                        filecmp.cmp(p, lib.session_dir(s.name) / p.name, shallow=False) for p in files)
                    _clean(lib.root)
            parts = _parts(dev, s.name, files, tmp / "parts")
        curl, sync, nosync = runs["curl"], runs["sync"], runs["nosync"]
        ratio = curl.best / sync.best
        neighbours = statistics.median(c / w for c, w in zip(curl.wall, sync.wall))
        print(f"{len(files)} files, {total / 1e6:.1f} MB, {args.repeat} runs per side")
        print(f"curl (plain download into files, no verification, no fsync): {curl.summary(total)}")
        print(f"  for context, curl and then an fsync of its files:          {runs['curl_fsync'].summary(total)}")
        print(f"poolcap sync (SHA-256, fsync, rename, ack):                  {sync.summary(total)}")
        print(f"  diagnostic, the same without its fsyncs (not what sync does): {nosync.summary(total)}")
        print("  parts alone (best of 3): " + ", ".join(
            f"{k} {v:.3f} s ({total / v / 1e6:.0f} MB/s)" for k, v in parts.items()))
        print(f"  median ratio of neighbouring runs: {neighbours:.2f}")
        print(f"sync: bytes={total} rate_ratio_vs_curl={ratio:.2f} median_ratio={neighbours:.2f} "
              f"verified={int(verified)}")
        return 0 if verified else 1


if __name__ == "__main__":
    sys.exit(main())
