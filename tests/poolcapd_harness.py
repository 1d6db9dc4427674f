"""Run poolcapd for real under the replay device (LD_PRELOAD) and talk to it with poolcapctl.

Used by tests/test_poolcapd_*.py. Nothing is mocked: the daemon opens "/dev/video0", which the
replay library answers from a .v4l2rec; sessions are real SQLite files read back with
poolcap.session.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest


def binaries(build_dir: Path) -> dict[str, Path]:
    b = {
        "poolcapd": build_dir / "poolcapd" / "poolcapd",
        "poolcapctl": build_dir / "poolcapd" / "poolcapctl",
        "replay": build_dir / "replay" / "libpoolcap-v4l2replay.so",
    }
    for name, p in b.items():
        if not p.exists():
            pytest.fail(f"{name} not built ({p}): run 'make build'")
    return b


def write_config(path: Path, root: Path, **sections: dict) -> Path:
    """A config whose store, state and socket live under ``root``; ``sections`` override keys."""
    cfg = {
        "store": {"root": str(root / "store"), "reserve_mb": 8, "commit_interval_ms": 100},
        "daemon": {"state_dir": str(root / "state"), "control_socket": str(root / "ctl.sock"),
                   "device_id": "test-device", "status_interval_ms": 200},
        "camera": {"retry_ms": 100},
    }
    for sec, kv in sections.items():
        cfg.setdefault(sec, {}).update(kv)
    lines = []
    for sec, kv in cfg.items():
        lines.append(f"[{sec}]")
        lines += [f"{k} = {v}" for k, v in kv.items()]
    path.write_text("\n".join(lines) + "\n")
    return path


class Daemon:
    """One poolcapd process serving a recording as /dev/video0."""

    def __init__(self, build_dir: Path, root: Path, recording: Path | None, config: Path, **replay_env: str):
        self.bin = binaries(build_dir)
        self.root = root
        self.config = config
        self.socket = root / "ctl.sock"
        env = dict(os.environ)
        if recording is not None:
            env.update({
                "LD_PRELOAD": str(self.bin["replay"]),
                "POOLCAP_REPLAY_FILE": str(recording),
                "POOLCAP_REPLAY_DEVICE": "/dev/video0",
            })
            env.update({f"POOLCAP_REPLAY_{k.upper()}": str(v) for k, v in replay_env.items()})
        self.log_path = root / f"poolcapd-{time.monotonic_ns()}.log"
        self._log = open(self.log_path, "wb")
        self.proc = subprocess.Popen([str(self.bin["poolcapd"]), "--config", str(config)], env=env,
                                     stdout=self._log, stderr=subprocess.STDOUT)
        self.wait_for(lambda s: True, timeout=20, what="the control socket")

    # -- control ----------------------------------------------------------------------------
    def ctl(self, *args: str, check: bool = True) -> dict:
        r = subprocess.run([str(self.bin["poolcapctl"]), "--socket", str(self.socket), "--json", *args],
                           capture_output=True, text=True, timeout=90)
        out = r.stdout.strip().splitlines()
        reply = json.loads(out[-1]) if out else {"ok": False, "error": r.stderr}
        if check and (r.returncode != 0 or not reply.get("ok")):
            raise AssertionError(f"poolcapctl {' '.join(args)} failed ({r.returncode}): {r.stderr}{self.log()}")
        return reply

    def status(self) -> dict | None:
        if not self.socket.exists():
            return None
        try:
            return self.ctl("status", check=False)
        except (ValueError, subprocess.TimeoutExpired):
            return None

    def wait_for(self, cond, timeout: float, what: str) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"poolcapd exited ({self.proc.returncode}) waiting for {what}{self.log()}")
            s = self.status()
            if s and s.get("ok") and cond(s):
                return s
            time.sleep(0.1)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}; last status {self.status()}{self.log()}")

    def wait_camera(self, timeout: float = 20) -> dict:
        return self.wait_for(lambda s: s["camera"]["ok"] and s["frames_in"] > 0, timeout, "the camera")

    def wait_stream_end(self, timeout: float = 60) -> dict:
        """Until the recording has been served (no new frames for 1 s) and every frame processed."""
        last, since = -1, time.monotonic()
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            s = self.wait_for(lambda s: True, 10, "status")
            done = s["frames_in"] == s["segmenter"]["submitted"] + s["not_segmented"] and s["segmenter"]["queued"] == 0
            if s["frames_in"] != last:
                last, since = s["frames_in"], time.monotonic()
            elif done and time.monotonic() - since > 1.0:
                return s
            time.sleep(0.1)
        raise AssertionError(f"stream did not end within {timeout} s{self.log()}")

    # -- lifetime ----------------------------------------------------------------------------
    def stop(self, timeout: float = 30) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f"poolcapd did not stop on SIGTERM within {timeout} s{self.log()}")
        self._log.close()
        return self.proc.returncode

    def kill(self) -> tuple[int, int]:
        """SIGKILL: what a power cut does to the process (the page cache survives, see session.md).
        Returns the monotonic times just before the signal and once the process is gone: on a busy
        machine it may still receive a frame between the two."""
        t = time.monotonic_ns()
        self.proc.send_signal(signal.SIGKILL)
        self.proc.wait()
        self._log.close()
        return t, time.monotonic_ns()

    def log(self) -> str:
        try:
            return "\n--- poolcapd log ---\n" + self.log_path.read_text(errors="replace")[-4000:]
        except OSError:
            return ""

    def sessions(self) -> list[Path]:
        store = self.root / "store"
        return sorted(p for p in store.iterdir() if p.is_dir()) if store.exists() else []


def scene_path(build_dir: Path, seconds: float = 4.0, seed: int = 3, size: str = "1280x720") -> Path:
    """A rendered front-crawl scene with bubbles, cached in the build directory.

    The renderer is deterministic (same seed, same bytes); the cache key includes a hash of the
    renderer's source so a changed renderer renders again.
    """
    import hashlib

    import poolcap.synth as synth_pkg
    from poolcap.cli import main as poolcap_main

    h = hashlib.sha256()
    for f in sorted(Path(synth_pkg.__file__).parent.glob("*.py")):
        h.update(f.read_bytes())
    key = f"front_crawl-{size}-{seconds:g}s-seed{seed}-{h.hexdigest()[:12]}"
    cache = build_dir / "test-cache" / "poolcapd"
    out = cache / key
    if not (out.with_suffix(".v4l2rec").exists() and out.with_suffix(".truth.npz").exists()):
        cache.mkdir(parents=True, exist_ok=True)
        rc = poolcap_main(["synth", "--profile", "front_crawl", "--seconds", str(seconds), "--fps", "120",
                           "--size", size, "--format", "mjpeg", "--seed", str(seed), "--bubbles", "-o", str(out), "-q"])
        assert rc == 0, "poolcap synth failed"
    return out
