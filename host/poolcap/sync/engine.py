"""One sync pass: every complete session on the device that the library lacks is pulled,
verified, moved into the library in one rename, and only then acknowledged.

Order matters for "nothing is ever lost": the device may delete a session once it is
acknowledged, so the acknowledgement comes after the session is safely (fsync'd, renamed) in the
library, and it names the SHA-256 of the manifest that was verified.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

from ..errors import UserError
from ..library import MANIFEST, Library
from .device import AuthError, DeviceClient, DeviceError, DeviceUnreachable, FileEntry
from .names import valid_file_path, valid_session_name, valid_sha256
from .progress import Progress
from .transfer import LibraryWriteError, RetryPolicy, fetch_file


@dataclass
class SyncReport:
    new: list[str] = field(default_factory=list)           # moved into the library by this pass
    acknowledged: list[str] = field(default_factory=list)  # acknowledged by this pass
    already: list[str] = field(default_factory=list)       # were in the library already
    failed: dict[str, str] = field(default_factory=dict)   # session -> why
    bytes_received: int = 0
    resumed: int = 0       # Range requests that continued a partial file
    refetched: int = 0     # files fetched again after a SHA-256 mismatch


def sync_once(client: DeviceClient, library: Library, *, progress: Progress | None = None,
              retry: RetryPolicy | None = None) -> SyncReport:
    progress = progress or Progress(quiet=True)
    library.ensure()
    report = SyncReport()
    with _library_lock(library):
        listing = client.sessions()
        todo = []
        for s in listing:
            name = s.get("name")
            if not valid_session_name(name):
                progress.message(f"sync: the device lists {name!r}, which is not a session name, ignoring")
                continue
            if library.has(name):
                report.already.append(name)
                if not s.get("acknowledged"):
                    _acknowledge_existing(client, library, name, report, progress)
                continue
            todo.append(s)
        progress.begin([(s["name"], int(s.get("bytes") or 0)) for s in todo])
        for s in todo:
            name = s["name"]
            try:
                _pull(client, library, name, report, progress, retry)
            except (AuthError, DeviceUnreachable):
                raise  # nothing else will work either
            except DeviceError as exc:
                report.failed[name] = str(exc)
                progress.end_session(f"FAILED: {exc}")
    return report


def _pull(client: DeviceClient, library: Library, name: str, report: SyncReport,
          progress: Progress, retry: RetryPolicy | None) -> None:
    manifest_bytes, manifest = client.manifest(name)
    manifest_sha = hashlib.sha256(manifest_bytes).hexdigest()
    entries = _entries(name, manifest)
    progress.start_session(name, sum(e.size for e in entries))
    partial = library.partial_dir(name)
    kept = partial / MANIFEST
    if kept.is_file() and kept.read_bytes() != manifest_bytes:
        shutil.rmtree(partial)  # a different manifest than the one we started with: start over
    partial.mkdir(parents=True, exist_ok=True)
    if not kept.is_file():
        _write_atomic(kept, manifest_bytes)
    for e in entries:
        progress.start_file()
        stats = fetch_file(client, name, e, partial / e.path, retry=retry, on_progress=progress.update)
        report.bytes_received += stats.bytes_received
        report.resumed += len(stats.resumed_from)
        report.refetched += stats.refetched
    try:
        _make_durable(partial)
        library.commit(name)
    except OSError as exc:  # the laptop's disk failed to keep what it was given
        raise LibraryWriteError(f"cannot store {name} in the library {library.root}: {exc.strerror or exc}; "
                                f"it stays on the device, not acknowledged; check that disk and run "
                                f"'poolcap sync' again") from exc
    report.new.append(name)
    client.acknowledge(name, manifest_sha)
    report.acknowledged.append(name)
    progress.end_session(f"{sum(e.size for e in entries) / 1e6:.1f} MB verified, in the library, acknowledged")


def _acknowledge_existing(client: DeviceClient, library: Library, name: str, report: SyncReport,
                          progress: Progress) -> None:
    """In the library but not acknowledged (the last pass stopped between the two): acknowledge it
    if the device's manifest is the one we hold, without transferring anything else."""
    manifest_bytes, _ = client.manifest(name)
    ours = (library.session_dir(name) / MANIFEST).read_bytes()
    if manifest_bytes != ours:
        progress.message(f"sync: {name}: the device's manifest differs from the library's copy; "
                         f"not acknowledging it (check the device)")
        report.failed[name] = "manifest differs from the library's copy"
        return
    client.acknowledge(name, hashlib.sha256(ours).hexdigest())
    report.acknowledged.append(name)


def _entries(name: str, manifest: dict) -> list[FileEntry]:
    files = manifest.get("files") if isinstance(manifest, dict) else None
    if not isinstance(files, list):
        raise DeviceError(f"the manifest of {name} has no file list")
    out = []
    for f in files:
        path, size, sha = (f.get("path"), f.get("size"), f.get("sha256")) if isinstance(f, dict) else (None,) * 3
        if not valid_file_path(path) or not isinstance(size, int) or size < 0 or not valid_sha256(sha):
            raise DeviceError(f"the manifest of {name} lists an unusable file entry {f!r}; not syncing it")
        out.append(FileEntry(path, size, sha))
    return out


def _write_atomic(path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)  # made durable with the whole session (_make_durable)
    os.replace(tmp, path)


def _make_durable(root) -> None:
    """fsync every file and folder of the session, all at once.

    In parallel, because the file system then commits its journal once for all of them rather
    than once per file; this is the wait that makes the library copy survive a power cut before
    the device is told it may delete its own.
    """
    paths = []
    for dirpath, _, filenames in os.walk(root):
        paths.append(dirpath)
        paths.extend(os.path.join(dirpath, f) for f in filenames)
    if os.name != "posix":
        paths = [p for p in paths if os.path.isfile(p)]  # directories cannot be fsync'd there
    with ThreadPoolExecutor(max_workers=min(8, len(paths) or 1)) as pool:
        list(pool.map(_fsync_path, paths))


def _fsync_path(path: str) -> None:
    # POSIX fsyncs a read-only descriptor (and directories); Windows needs a writable handle.
    fd = os.open(path, os.O_RDONLY if os.name == "posix" else os.O_RDWR | getattr(os, "O_BINARY", 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def _library_lock(library: Library):
    """One sync at a time per library (two laptops are two libraries and sync in parallel)."""
    path = library.root / ".sync.lock"
    f = open(path, "a+b")
    try:
        if os.name == "posix":
            import fcntl

            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as exc:
                raise UserError(f"another 'poolcap sync' is writing to the library {library.root}; "
                                f"wait for it to finish") from exc
        yield
    finally:
        f.close()
