"""poolcapd under faults: power cut (SIGKILL), dropped and corrupt frames, a camera that vanishes,
a full disk. Each runs the real daemon under the replay device and reads the store back."""

from __future__ import annotations

import signal
import subprocess
import time

import numpy as np
import pytest

from poolcap.session import Session
from poolcapd_harness import Daemon, scene_path, write_config


@pytest.fixture(scope="module")
def scene(build_dir):
    return scene_path(build_dir).with_suffix(".v4l2rec")


def test_sigkill_mid_recording_recovers_with_at_most_half_a_second_lost(build_dir, scene, tmp_path):
    """After SQLite's crash tests: kill at several points, recover and check each time."""
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path)
    kills = []  # (session name, kill time)
    for after_s in (0.7, 1.6, 2.5):
        d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", loop="1")
        d.wait_camera()
        name = d.ctl("start")["session"]
        time.sleep(after_s)
        kills.append((name, d.kill()))
    # A last start-up (no camera needed) recovers the last one; earlier ones were recovered by the
    # start-up that followed each kill.
    d = Daemon(build_dir, tmp_path, None, conf)
    status = d.status()
    d.stop()
    assert [r["session"] for r in status["recovered_at_start"]] == [kills[-1][0]]
    for name, killed_at in kills:
        s = Session(tmp_path / "store" / name)
        assert s.state == "recovered", name
        s.verify()  # manifest written, every file's SHA-256 right
        frames = list(s.frames())
        assert len(frames) > 0
        last = frames[-1].receive_ns
        signalled, gone = killed_at
        lost_s = (signalled - last) / 1e9
        print(f"\nkilled {name}: {len(frames)} frames kept, last received {lost_s * 1000:.0f} ms before the kill")
        assert last <= gone and lost_s <= 0.5  # nothing after the process died; at most 0.5 s before the signal lost
        seqs = np.array([f.sequence for f in frames])
        assert np.all(np.diff(seqs) > 0)
        # Every sequence up to the last kept frame is a frame or accounted for by an event (an
        # event for a frame that did not make the last commit may be there too).
        drops = sum(e.detail["count"] for e in s.events("drop") if e.sequence <= seqs[-1])
        corrupt = sum(1 for e in s.events("corrupt_frame") if e.sequence <= seqs[-1])
        assert len(frames) + drops + corrupt == seqs[-1] + 1
        assert [e.kind for e in s.events()][-1] == "recovered"


def test_injected_drops_are_counted_exactly(build_dir, scene, tmp_path):
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, recording={"pre_trigger_s": 30},
                        processing={"queue_capacity": 1024})
    injected = {50, 51, 52, 200, 333}
    d = Daemon(build_dir, tmp_path, scene, conf, pace="unpaced", drop="at:" + ",".join(map(str, sorted(injected))))
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        end = d.wait_stream_end()
        d.ctl("stop")
    finally:
        d.stop()
    assert end["drops"] == len(injected) and end["overruns"] == 0
    s = Session(tmp_path / "store" / name)
    seqs = {f.sequence for f in s.frames()}
    assert set(range(480)) - seqs == injected
    drops = s.events("drop")
    assert sum(e.detail["count"] for e in drops) == len(injected)
    assert all(e.detail["reason"] == "driver" for e in drops)
    assert {e.sequence for e in drops} == {53, 201, 334}  # the first frame after each gap


def _record_through_freezes(build_dir, scene, root, buffers: str, freezes: int, freeze_s: float):
    """Record while the whole daemon is frozen (SIGSTOP) now and then, as a virtual machine or a
    board under load deschedules it: the replay camera's frames keep falling due meanwhile and
    fill the buffers queued to it, as a real camera's DMA does. Returns the session."""
    root.mkdir()
    conf = write_config(root / "poolcapd.conf", root, camera={"buffers": buffers})
    d = Daemon(build_dir, root, scene, conf, pace="timestamps", loop="1")
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        time.sleep(0.5)
        for _ in range(freezes):
            d.proc.send_signal(signal.SIGSTOP)
            time.sleep(freeze_s)
            d.proc.send_signal(signal.SIGCONT)
            time.sleep(0.6)
        d.ctl("stop")
    finally:
        d.proc.send_signal(signal.SIGCONT)
        assert d.stop() == 0
    return Session(root / "store" / name)


def test_the_driver_queue_rides_out_a_150_ms_freeze_of_the_whole_daemon(build_dir, scene, tmp_path):
    """camera.buffers = auto is 250 ms of frames (30 at 120 fps): the development machine's own
    stalls reached 218 ms, and 125 ms of buffers lost frames in them (make bench-capture)."""
    s = _record_through_freezes(build_dir, scene, tmp_path / "auto", "auto", freezes=4, freeze_s=0.15)
    seqs = np.array([f.sequence for f in s.frames()])
    assert s.drops() == 0 and not s.events("drop")
    assert np.all(np.diff(seqs) == 1) and len(seqs) > 3 * 120  # 2 s pre-trigger + 2.5 s, every frame


def test_a_short_driver_queue_loses_frames_in_the_same_freezes_and_counts_them(build_dir, scene, tmp_path):
    # The control for the test above: the freezes are real, and what a short queue loses is
    # counted as drop events, never silent.
    s = _record_through_freezes(build_dir, scene, tmp_path / "short", "8", freezes=4, freeze_s=0.15)
    seqs = np.array([f.sequence for f in s.frames()])
    lost = int(np.sum(np.diff(seqs) - 1))
    assert lost > 0
    assert sum(e.detail["count"] for e in s.events("drop")) == lost
    assert all(e.detail["reason"] == "driver" for e in s.events("drop"))


def test_corrupt_mjpeg_frames_are_skipped_and_counted(build_dir, scene, tmp_path):
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, recording={"pre_trigger_s": 30},
                        processing={"queue_capacity": 1024})
    injected = {100, 101, 250, 400}
    d = Daemon(build_dir, tmp_path, scene, conf, pace="unpaced", corrupt="at:" + ",".join(map(str, sorted(injected))))
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        end = d.wait_stream_end()
        d.ctl("stop")
        assert d.proc.poll() is None  # no crash
    finally:
        assert d.stop() == 0
    assert end["corrupt"] == len(injected)
    s = Session(tmp_path / "store" / name)
    assert {e.sequence for e in s.events("corrupt_frame")} == injected
    seqs = {f.sequence for f in s.frames()}
    assert set(range(480)) - seqs == injected and s.drops() == 0


def test_camera_vanishing_closes_the_session_with_an_error(build_dir, scene, tmp_path):
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, recording={"pre_trigger_s": 30})
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", vanish_after="300")
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        st = d.wait_for(lambda s: s["state"] == "waiting_for_camera" and s["session"] is None, 30, "the camera loss")
        assert st["camera"]["losses"] == 1 and not st["camera"]["ok"] and st["last_stop_reason"] == "camera_lost"
        assert not d.ctl("start", check=False)["ok"]  # nothing to record from
        assert d.proc.poll() is None
    finally:
        assert d.stop() == 0
    s = Session(tmp_path / "store" / name)
    s.verify()
    assert s.state == "complete"
    # The device delivered 300 buffers before it vanished: each is a frame or a corrupt-frame event.
    assert len(s) + len(s.events("corrupt_frame")) == 300
    err = s.events("error")
    assert len(err) == 1 and err[0].detail["error"] == "camera_lost"
    assert s.events()[-1].kind == "stop" and s.events()[-1].detail["reason"] == "camera_lost"


def test_recording_resumes_in_a_new_session_when_the_camera_returns(build_dir, scene, tmp_path):
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, recording={"pre_trigger_s": 30})
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", vanish_after="300", return_after_ms="1500")
    try:
        d.wait_camera()
        first = d.ctl("start")["session"]
        # unplugged while recording: the session closes; plugged back in: a new one starts by itself
        st = d.wait_for(lambda s: s["camera"]["losses"] == 1 and s["camera"]["ok"] and s["state"] == "recording"
                        and s["session"] is not None and s["session"]["name"] != first, 30, "the camera's return")
        second = st["session"]["name"]
        d.wait_for(lambda s: s["session"]["frames_committed"] > 60, 10, "frames in the new session")
        d.ctl("stop")
    finally:
        assert d.stop() == 0
    a, b = Session(tmp_path / "store" / first), Session(tmp_path / "store" / second)
    a.verify()
    b.verify()
    assert a.state == "complete" and b.state == "complete"
    assert a.events()[-1].detail["reason"] == "camera_lost"
    assert len(b) > 60  # it records again (the stream plays on from where it stopped)
    ts = [f.timestamp_ns for f in b.frames()]
    assert all(x < y for x, y in zip(ts, ts[1:]))
    assert min(f.sequence for f in b.frames()) >= 0


@pytest.fixture
def small_disk(tmp_path):
    """A 48 MiB tmpfs the test mounts (the test runs as root) and unmounts."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=48m,mode=0755", "tmpfs", str(mnt)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.fail(f"cannot mount a tmpfs for the full-disk test (needs root): {r.stderr}")
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_full_disk_stops_cleanly(build_dir, scene, tmp_path, small_disk):
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path,
                        store={"root": str(small_disk / "store"), "reserve_mb": 24},
                        recording={"raw_stream": "true"})  # ~10 MB/s: the disk fills in seconds
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", loop="1")
    d.root = small_disk  # sessions live on the small disk
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        st = d.wait_for(lambda s: s["session"] is None and s["state"] == "idle", 30, "the reserve to stop the recording")
        assert st["disk"]["low"] and st["last_stop_reason"] == "disk_low"
        refused = d.ctl("start", check=False)
        assert not refused["ok"] and "disk low" in refused["error"]
    finally:
        assert d.stop() == 0
    s = Session(small_disk / "store" / name)
    s.verify()
    assert s.state == "complete" and len(s) > 100
    assert s.events("error")[0].detail["error"] == "disk_low"
    assert s.events()[-1].kind == "stop"
    # The raw stream beside it is intact up to its last frame and indexed.
    from poolcap.v4l2rec import Reader

    idx = s.raw_index()
    assert len(idx) == len(s)
    n = sum(1 for _ in Reader(small_disk / "store" / name / "raw.v4l2rec"))
    assert n == len(idx)


def test_disk_filled_behind_our_back_loses_nothing_committed(build_dir, scene, tmp_path, small_disk):
    """Another writer fills the disk at once (the reserve cannot help): the write fails, the daemon
    keeps running, and once space is back the session is closed with every committed frame."""
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path,
                        store={"root": str(small_disk / "store"), "reserve_mb": 2},
                        recording={"key_frame_interval_s": 0.2})
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", loop="1")
    filler = small_disk / "filler.bin"
    try:
        d.wait_camera()
        name = d.ctl("start")["session"]
        st = d.wait_for(lambda s: s["session"] and s["session"]["frames_committed"] > 200, 30, "frames committed")
        committed = st["session"]["frames_committed"]
        # Fill every free byte (dd stops with ENOSPC).
        subprocess.run(["dd", "if=/dev/zero", f"of={filler}", "bs=1M"], capture_output=True)
        st = d.wait_for(lambda s: s["session"] is None and s["state"] == "idle", 30, "the recording to stop")
        assert st["last_stop_reason"] in ("disk_low", "store_error")
        assert d.proc.poll() is None
        filler.unlink()  # space is back: the daemon closes what it could not close before
        d.wait_for(lambda s: (small_disk / "store" / name / "manifest.json").exists(), 40, "the late close")
    finally:
        assert d.stop() == 0
    s = Session(small_disk / "store" / name)
    s.verify()
    assert s.state in ("complete", "recovered")
    assert len(s) >= committed
    seqs = [f.sequence for f in s.frames()]
    assert seqs == sorted(set(seqs))
