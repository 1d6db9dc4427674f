"""One file from the device into a partial session folder: resumable, verified.

The bytes go to ``<path>.part``; a cut connection (or a killed laptop) leaves it, and the next
attempt hashes what is there and asks for the rest with ``Range: bytes=N-``. When the size is
reached the SHA-256 must equal the manifest's; only then is the file renamed to ``<path>`` (and checked
again if a later run finds it there before the session was made durable). A mismatch deletes the part
file and fetches the whole file again (a flipped bit on the way is caught here, not by the coach).
"""

from __future__ import annotations

import hashlib
import os
import queue
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from .device import DeviceClient, DeviceError, DeviceUnreachable, FileEntry, TransientError

READ_CHUNK = 1 << 20


class IntegrityError(DeviceError):
    """A file kept arriving with the wrong size or SHA-256."""


class LibraryWriteError(UserError):
    """The library's disk refused a write (full, read-only): no other session would fare better."""


@dataclass
class RetryPolicy:
    attempts: int = 8               # connection failures in a row before giving up
    integrity_attempts: int = 3     # whole-file refetches after a hash mismatch
    backoff_s: float = 0.25         # doubled after each failure, up to max_backoff_s
    max_backoff_s: float = 4.0


@dataclass
class FileStats:
    bytes_received: int = 0         # over the network for this file
    resumed_from: list[int] = field(default_factory=list)   # offsets of Range requests
    refetched: int = 0              # hash mismatches that forced a fresh download


def fetch_file(client: DeviceClient, session: str, entry: FileEntry, dest: Path, *,
               retry: RetryPolicy | None = None, on_progress=lambda done: None) -> FileStats:
    """Makes ``dest`` hold the verified file; returns what it took.

    ``on_progress(done)`` is told how many bytes of this file are in hand (it may go down after a
    refetch).
    """
    retry = retry or RetryPolicy()
    stats = FileStats()
    part = dest.with_name(dest.name + ".part")
    if dest.is_file():
        # Verified and renamed by an earlier run that stopped before the session was made
        # durable: check it again (a crash may have lost what was not yet on the disk).
        if dest.stat().st_size == entry.size and _file_sha256(dest) == entry.sha256:
            on_progress(entry.size)
            return stats
        dest.unlink()
    dest.parent.mkdir(parents=True, exist_ok=True)
    failures = 0
    while True:
        try:
            digest = _download(client, session, entry, part, stats, on_progress)
        except (TransientError, DeviceUnreachable) as exc:
            failures += 1
            if failures > retry.attempts:
                raise DeviceError(f"{session}/{entry.path}: gave up after {failures} broken connections "
                                  f"({exc}); run 'poolcap sync' again to resume from byte "
                                  f"{_size(part)}") from exc
            time.sleep(min(retry.backoff_s * 2 ** (failures - 1), retry.max_backoff_s))
            continue
        if digest == entry.sha256:
            os.replace(part, dest)  # made durable with the whole session (engine._make_durable)
            return stats
        stats.refetched += 1
        part.unlink(missing_ok=True)
        if stats.refetched >= retry.integrity_attempts:
            raise IntegrityError(
                f"{session}/{entry.path} arrived {stats.refetched} times with SHA-256 {digest}, not the "
                f"manifest's {entry.sha256}: the copy on the device is damaged. It stays on the device "
                f"(not acknowledged); check the device's storage")
        on_progress(0)


def _download(client: DeviceClient, session: str, entry: FileEntry, part: Path, stats: FileStats,
              on_progress) -> str:
    """Continues ``part`` up to the manifest size; returns the SHA-256 of the whole file."""
    h = hashlib.sha256()
    have = _hash_existing(part, entry.size, h)
    on_progress(have)
    if have == entry.size:
        return h.hexdigest()
    if have:
        stats.resumed_from.append(have)
    with client.open_file(session, entry.path, start=have) as r:
        if r.status_code == 416 or (have and r.status_code == 200):
            # The device does not accept the range (the file is shorter than our part, or the
            # range was ignored): start again from zero rather than splice wrong bytes.
            part.unlink(missing_ok=True)
            on_progress(0)
            raise TransientError(f"{session}/{entry.path}: resume refused, restarting the file")
        device_size = _total_size(r)
        if device_size is not None and device_size != entry.size:
            # Not a network fault: the device's file itself differs from its manifest.
            raise IntegrityError(
                f"{session}/{entry.path} is {device_size} bytes on the device but {entry.size} in its "
                f"manifest: the copy on the device is damaged. It stays on the device (not "
                f"acknowledged); check the device's storage")
        try:
            got = _receive(r, part, have, entry.size, h, stats, on_progress)
        except OSError as exc:  # the laptop's disk (the network's errors are TransientError)
            raise LibraryWriteError(
                f"cannot write {part}: {exc.strerror or exc}. Free space there or choose another library "
                f"(--library DIR); {session} stays on the device, not acknowledged, and the next "
                f"'poolcap sync' resumes it from byte {_size(part)}") from exc
    if got < entry.size:
        raise TransientError(f"{session}/{entry.path}: the device sent {got} of {entry.size} bytes")
    return h.hexdigest()


def _receive(r, part: Path, have: int, size: int, h, stats: FileStats, on_progress) -> int:
    """Appends the body to ``part`` (which holds ``have`` bytes, already in ``h``); returns the
    length of ``part`` afterwards."""
    with open(part, "r+b" if have else "wb") as f:
        f.seek(have)
        got = have
        pipe = _Pipeline(h, f)
        try:
            with pipe:
                while got < size:
                    buf = pipe.buffer()
                    want = min(len(buf), size - got)  # never more than the manifest says
                    n = r.readinto(buf[:want])
                    if n == 0:
                        break
                    pipe.write(buf, n)
                    got += n
                    stats.bytes_received += n
                    on_progress(got)
        finally:
            f.truncate(have + pipe.written)  # what is in the file is exactly what was hashed
            _start_writeback(f)
    return have + pipe.written


class _Pipeline:
    """Receives, writes and hashes at the same time, each on a thread of its own.

    The calling thread fills one of eight 1 MiB buffers from the socket and hands it on; a writer
    thread puts it into the file, then a hasher thread adds it to the SHA-256, and the buffer is
    free again. Socket reads, file writes and hashlib all release the GIL, so the three overlap
    on two cores, and no thread has more to do than curl's one: SHA-256 (about 0.7 ms per MiB
    with SHA extensions) is as much work as receiving and writing together, and done one after
    the other they made a verified sync half as fast as curl (make bench-sync prints the parts).
    1 MiB buffers rather than smaller: every hand-over costs a lock round trip and a wake-up.
    Every 16 MiB a background fdatasync starts the disk writing, so the fsync before the
    acknowledgement has little left to do.

    A failed write (disk full) stops the pipeline; it is raised on the calling thread, and
    ``written`` says how much reached the file (and the hash) before it.
    """

    BUFFERS = 8
    SIZE = 1 << 20
    FLUSH_EVERY = 16 << 20

    def __init__(self, h, f):
        self._h, self._f = h, f
        self._free: queue.SimpleQueue = queue.SimpleQueue()
        for _ in range(self.BUFFERS):
            self._free.put(memoryview(bytearray(self.SIZE)))
        self._to_write: queue.SimpleQueue = queue.SimpleQueue()
        self._to_hash: queue.SimpleQueue = queue.SimpleQueue()
        self._writer = threading.Thread(target=self._write_loop, daemon=True)
        self._hasher = threading.Thread(target=self._hash_loop, daemon=True)
        self._flusher: threading.Thread | None = None
        self._unflushed = 0
        self._error: BaseException | None = None
        self.written = 0

    def __enter__(self) -> "_Pipeline":
        self._writer.start()
        self._hasher.start()
        return self

    def buffer(self) -> memoryview:
        self._raise_if_failed()
        return self._free.get()

    def write(self, buf: memoryview, n: int) -> None:
        """Hands ``buf[:n]`` on; the buffer comes back through :meth:`buffer` when done with."""
        self._raise_if_failed()
        self._to_write.put((buf, n))

    def _raise_if_failed(self) -> None:
        if self._error is not None:
            raise self._error

    def _write_loop(self) -> None:
        while (item := self._to_write.get()) is not None:
            buf, n = item
            if self._error is None:
                try:
                    self._f.write(buf[:n])
                    self.written += n
                    self._flush_now_and_then(n)
                except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
                    self._error = exc
            if self._error is None:
                self._to_hash.put(item)
            else:
                self._free.put(buf)  # never block the caller waiting for a buffer
        self._to_hash.put(None)

    def _hash_loop(self) -> None:
        while (item := self._to_hash.get()) is not None:
            buf, n = item
            self._h.update(buf[:n])
            self._free.put(buf)

    def _flush_now_and_then(self, n: int) -> None:
        self._unflushed += n
        if self._unflushed >= self.FLUSH_EVERY and not (self._flusher and self._flusher.is_alive()):
            self._unflushed = 0
            self._f.flush()
            self._flusher = threading.Thread(target=_quiet_fdatasync, args=(self._f.fileno(),), daemon=True)
            self._flusher.start()

    def __exit__(self, exc_type, *exc) -> None:
        self._to_write.put(None)
        self._writer.join()
        self._hasher.join()  # the digest covers everything written once this returns
        if self._flusher:
            self._flusher.join()  # it uses our descriptor, which closes after this
        self._f.flush()
        if exc_type is None:
            self._raise_if_failed()


def _start_writeback(f) -> None:
    """Starts writing the rest of ``f`` to the disk now, in the background, while the next file
    downloads; the fsync of the whole session before the acknowledgement (engine._make_durable)
    then has little left to wait for. The thread owns a duplicate of the descriptor, so ``f``
    may close at once. Only a head start: durability is _make_durable's job."""
    f.flush()
    fd = os.dup(f.fileno())

    def run() -> None:
        try:
            _quiet_fdatasync(fd)
        finally:
            os.close(fd)

    threading.Thread(target=run, daemon=True).start()


def _quiet_fdatasync(fd: int) -> None:
    try:
        os.fdatasync(fd)
    except (OSError, AttributeError):  # AttributeError: no fdatasync (macOS, Windows)
        pass


def _total_size(r) -> int | None:
    """The file's full size as the device states it (Content-Length, or Content-Range's total)."""
    try:
        if r.status_code == 206:
            return int(r.headers.get("Content-Range", "").rsplit("/", 1)[1])
        return int(r.headers.get("Content-Length"))
    except (TypeError, ValueError, IndexError):
        return None


def _hash_existing(part: Path, size: int, h) -> int:
    try:
        n = part.stat().st_size
    except FileNotFoundError:
        return 0
    if n > size:
        part.unlink()
        return 0
    with open(part, "rb") as f:
        while chunk := f.read(READ_CHUNK):
            h.update(chunk)
    return n


def _size(p: Path) -> int:
    try:
        return p.stat().st_size
    except FileNotFoundError:
        return 0


def _file_sha256(p: Path) -> str:
    h = hashlib.sha256()
    with open(p, "rb") as f:
        while chunk := f.read(READ_CHUNK):
            h.update(chunk)
    return h.hexdigest()
