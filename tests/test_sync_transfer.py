"""Sync end to end against the real poolcap-syncd on loopback: sessions arrive byte-identical,
a second sync transfers nothing, faults on the way (cut, flipped byte, device restart) are
survived, two laptops sync at once, and the device deletes only acknowledged sessions and only
when it needs the space."""

from __future__ import annotations

import filecmp
import os
import subprocess
import threading
import time
from pathlib import Path

import pytest

from poolcap.library import Library
from poolcap.sync import DeviceClient, sync_once
from poolcap.sync.testing import FaultPlan, FaultProxy, Syncd, write_session
from poolcap.sync.transfer import LibraryWriteError, RetryPolicy

FAST_RETRY = RetryPolicy(attempts=20, backoff_s=0.05, max_backoff_s=0.5)


@pytest.fixture
def syncd_bin(build_dir) -> Path:
    p = build_dir / "syncd" / "poolcap-syncd"
    if not p.is_file():
        pytest.fail(f"{p} is missing: build the firmware (cmake --build {build_dir})")
    return p


@pytest.fixture
def device(tmp_path, syncd_bin):
    d = Syncd(syncd_bin, tmp_path / "device" / "sessions", tmp_path / "device")
    d.store.mkdir(parents=True)
    yield d
    d.stop()


def assert_identical(device_dir: Path, library_dir: Path) -> None:
    names = sorted(p.name for p in device_dir.iterdir() if not p.name.startswith("."))
    assert sorted(p.name for p in library_dir.iterdir() if p.name != "analysis") == names
    for n in names:
        assert filecmp.cmp(device_dir / n, library_dir / n, shallow=False), n


def test_sessions_arrive_identical_and_a_second_sync_transfers_nothing(tmp_path, device):
    a = write_session(device.store, "20261212T100000Z-aaaaa1", frames=300, raw_bytes=3 << 20, seed=1)
    b = write_session(device.store, "20261212T101000Z-bbbbb2", frames=200, seed=2, state="recovered")
    write_session(device.store, "20261212T102000Z-ccccc3", frames=50, complete=False)  # still recording
    device.start()
    lib = Library(tmp_path / "lib")
    with FaultProxy(device.port) as proxy, DeviceClient(proxy.url, device.token) as c:
        r = sync_once(c, lib)
        assert r.new == [a.name, b.name] and r.acknowledged == r.new and not r.failed
        assert_identical(a, lib.session_dir(a.name))
        assert_identical(b, lib.session_dir(b.name))
        assert not (lib.root / ".partial" / a.name).exists()
        assert all(s["acknowledged"] for s in c.sessions())
        assert [s["state"] for s in c.sessions()] == ["complete", "recovered"]  # both are served
        files_before = sum("/files/" in q for q in proxy.log.requests)

        again = sync_once(c, lib)
        assert again.new == [] and again.bytes_received == 0 and sorted(again.already) == [a.name, b.name]
        assert sum("/files/" in q for q in proxy.log.requests) == files_before  # not one file request
    assert lib.sessions() == [a.name, b.name]  # the recording one is neither served nor synced
    # Sync never changes a session on the device (apart from the acknowledgement beside it).
    assert (a / ".acked").is_file()


def test_cut_mid_file_resumes_where_it_stopped(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", raw_bytes=4 << 20, seed=3)
    device.start()
    lib = Library(tmp_path / "lib")
    plan = FaultPlan(cut_after=1_500_000, times=2)
    with FaultProxy(device.port, plan) as proxy, DeviceClient(proxy.url, device.token) as c:
        r = sync_once(c, lib, retry=FAST_RETRY)
        ranges = [line for q in proxy.log.requests for line in q.split("\r\n") if line.lower().startswith("range:")]
    assert r.new == [s.name] and proxy.log.faults == 2
    assert r.resumed >= 1 and ranges, "no Range request after the cut"
    first = int(ranges[0].split("=")[1].rstrip("-"))
    assert 1_000_000 < first < 1_500_000  # resumed near the cut, not from zero
    # Resumed, not re-sent: fewer bytes on the wire than twice the session.
    assert r.bytes_received < 1.2 * sum(p.stat().st_size for p in s.iterdir() if p.name != "manifest.json")
    assert_identical(s, lib.session_dir(s.name))


def test_killed_client_resumes_on_the_next_run(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", raw_bytes=4 << 20, seed=4)
    device.start()
    lib = Library(tmp_path / "lib")
    with FaultProxy(device.port, FaultPlan(cut_after=2_000_000)) as proxy:
        with DeviceClient(proxy.url, device.token) as c:
            r = sync_once(c, lib, retry=RetryPolicy(attempts=0))
        assert s.name in r.failed and not lib.has(s.name)
        with DeviceClient(device.url, device.token) as direct:
            assert not direct.sessions()[0]["acknowledged"]
        parts = list((lib.root / ".partial" / s.name).glob("*.part"))
        assert parts and parts[0].stat().st_size > 0
        with DeviceClient(proxy.url, device.token) as c:
            r2 = sync_once(c, lib)
    assert r2.new == [s.name] and r2.resumed == 1
    assert_identical(s, lib.session_dir(s.name))


def test_flipped_byte_is_detected_and_fetched_again(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", raw_bytes=2 << 20, seed=5)
    device.start()
    lib = Library(tmp_path / "lib")
    with FaultProxy(device.port, FaultPlan(flip_at=900_000)) as proxy, DeviceClient(proxy.url, device.token) as c:
        r = sync_once(c, lib, retry=FAST_RETRY)
    assert proxy.log.faults == 1 and r.refetched == 1 and r.new == [s.name]
    assert_identical(s, lib.session_dir(s.name))


def test_damaged_file_on_the_device_is_never_acknowledged(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", frames=100, seed=6)
    with open(s / "session.sqlite", "r+b") as f:  # bit rot after the manifest was written
        f.seek(5000)
        byte = f.read(1)
        f.seek(5000)
        f.write(bytes([byte[0] ^ 1]))
    device.start()
    lib = Library(tmp_path / "lib")
    with DeviceClient(device.url, device.token) as c:
        r = sync_once(c, lib, retry=FAST_RETRY)
        assert s.name in r.failed and "damaged" in r.failed[s.name]
        assert not lib.has(s.name) and not c.sessions()[0]["acknowledged"]


def test_truncated_file_on_the_device_is_reported_at_once(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", frames=20, raw_bytes=600_000, seed=8)
    os.truncate(s / "raw.v4l2rec", 100_000)  # a card that lost the end of the file
    device.start()
    lib = Library(tmp_path / "lib")
    t0 = time.monotonic()
    with DeviceClient(device.url, device.token) as c:
        r = sync_once(c, lib, retry=FAST_RETRY)
        assert "100000 bytes on the device" in r.failed[s.name] and "damaged" in r.failed[s.name]
        assert not c.sessions()[0]["acknowledged"]
    assert time.monotonic() - t0 < 5 and not lib.has(s.name)


def test_device_restarted_mid_sync_completes(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", raw_bytes=4 << 20, seed=7)
    device.start()
    lib = Library(tmp_path / "lib")
    restarts = []

    def crash_and_restart():
        device.proc.kill()  # a crash, not a polite stop
        device.proc.wait()
        time.sleep(0.3)     # the laptop retries into a dead port meanwhile
        device.start()
        restarts.append(device.proc.pid)

    plan = FaultPlan(hook_after=2_500_000, hook=crash_and_restart)
    with FaultProxy(device.port, plan) as proxy, DeviceClient(proxy.url, device.token) as c:
        r = sync_once(c, lib, retry=FAST_RETRY)
    assert restarts and r.new == [s.name] and r.resumed >= 1
    assert_identical(s, lib.session_dir(s.name))


def test_two_laptops_at_once_both_complete(tmp_path, device):
    sessions = [write_session(device.store, f"20261212T10{i}000Z-aaaaa{i}", raw_bytes=3 << 20, seed=10 + i)
                for i in range(3)]
    device.start()
    libs = [Library(tmp_path / "laptop1"), Library(tmp_path / "laptop2")]
    reports, errors = {}, []

    def one(lib):
        try:
            with DeviceClient(device.url, device.token) as c:
                reports[lib.root.name] = sync_once(c, lib)
        except Exception as exc:  # surfaced below
            errors.append(exc)

    threads = [threading.Thread(target=one, args=(lib,)) for lib in libs]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    assert not errors, errors
    for lib in libs:
        assert reports[lib.root.name].new == [s.name for s in sessions]
        for s in sessions:
            assert_identical(s, lib.session_dir(s.name))


@pytest.fixture
def small_disk(tmp_path):
    """An 8 MiB tmpfs: free space that only sessions change, so retention is deterministic."""
    mnt = tmp_path / "disk"
    mnt.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m,mode=0755", "tmpfs", str(mnt)], check=True)
    yield mnt
    subprocess.run(["umount", "-l", str(mnt)], check=False)


def test_retention_deletes_only_acknowledged_and_only_when_space_is_needed(tmp_path, syncd_bin, small_disk):
    store = small_disk / "sessions"
    store.mkdir()
    names = [f"20261212T1{i}0000Z-abcde{i}" for i in range(3)]
    for i, n in enumerate(names):  # oldest first, about 1.2 MB each
        write_session(store, n, frames=100, key_frame_bytes=1_200_000, seed=20 + i)
    write_session(store, "20261212T190000Z-fffff0", frames=10, complete=False)  # recording
    st = os.statvfs(store)
    free = st.f_bavail * st.f_frsize
    size = sum(p.stat().st_size for p in (store / names[0]).iterdir())
    # Space for one more session is missing: the reserve is reached by deleting two of three.
    reserve = free + int(1.5 * size)
    dev = Syncd(syncd_bin, store, tmp_path / "state", extra=["--reserve", str(reserve)])
    with dev:
        time.sleep(1.5)  # a retention pass or two: nothing is acknowledged, nothing may go
        assert sorted(p.name for p in store.iterdir()) == sorted(names + ["20261212T190000Z-fffff0"])
        lib = Library(tmp_path / "lib")
        with DeviceClient(dev.url, dev.token) as c:
            r = sync_once(c, lib)
        assert r.acknowledged == names
        deadline = time.monotonic() + 10
        while (store / names[1]).exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        left = sorted(p.name for p in store.iterdir())
    # The two oldest acknowledged went; the newest stays (space sufficed), the recording one too.
    assert left == [names[2], "20261212T190000Z-fffff0"]
    for n in names:
        assert lib.has(n)  # ...and every deleted one is safe in the library
    assert "retention: deleted acknowledged session" in dev.log.read_text()


def test_no_deletion_when_space_suffices(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", frames=100, seed=30)
    device.extra = ["--reserve", "0"]
    device.start()
    with DeviceClient(device.url, device.token) as c:
        assert sync_once(c, Library(tmp_path / "lib")).acknowledged == [s.name]
    time.sleep(1.5)  # retention runs every second in the test configuration
    assert s.is_dir() and (s / "manifest.json").is_file()


def test_a_full_laptop_disk_stops_clearly_keeps_what_arrived_and_resumes_once_freed(tmp_path, device):
    s = write_session(device.store, "20261212T100000Z-aaaaa1", raw_bytes=9 << 20, seed=40)
    device.start()
    disk = tmp_path / "laptop"
    disk.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16m,mode=0755", "tmpfs", str(disk)], check=True)
    try:
        filler = disk / "filler"
        filler.write_bytes(b"\0" * (10 << 20))  # leaves about 6 MiB: not enough for the session
        lib = Library(disk / "lib")
        with DeviceClient(device.url, device.token) as c:
            with pytest.raises(LibraryWriteError, match=r"No space left on device.*--library DIR.*resumes it"):
                sync_once(c, lib)
            assert not c.sessions()[0]["acknowledged"] and not lib.has(s.name)
            part = lib.root / ".partial" / s.name / "raw.v4l2rec.part"
            kept = part.read_bytes()
            assert len(kept) > 1 << 20
            assert kept == (s / "raw.v4l2rec").read_bytes()[:len(kept)]  # exactly the device's bytes
            filler.unlink()
            r = sync_once(c, lib)
        assert r.new == [s.name] and r.acknowledged == [s.name] and r.resumed == 1
        assert r.bytes_received < (s / "raw.v4l2rec").stat().st_size  # resumed, not sent again
        assert_identical(s, lib.session_dir(s.name))
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)
