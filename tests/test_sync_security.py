"""What nobody else may do to the device: read without the token, walk out of the store, follow a
symlink, send huge requests or hold every connection."""

from __future__ import annotations

import json
import os
import socket
import time

import httpx
import pytest

from poolcap.sync import AuthError, DeviceClient
from poolcap.sync.testing import Syncd, write_session

NAME = "20261212T100000Z-aaaaa1"


@pytest.fixture(scope="module")
def device(tmp_path_factory, build_dir):
    base = tmp_path_factory.mktemp("sec-device")
    outside = base / "outside"
    outside.mkdir()
    (outside / "secret.txt").write_text("root:x:0:0:SECRET-OUTSIDE-THE-STORE\n")
    d = Syncd(build_dir / "syncd" / "poolcap-syncd", base / "sessions", base,
              extra=["--max-connections", "2", "--max-queued", "1", "--keep-alive", "3"])
    d.store.mkdir(parents=True)
    s = write_session(d.store, NAME, frames=50, raw_bytes=300_000, seed=1)
    # A session whose raw stream is a symlink out of the store, listed in its manifest as if real.
    evil = write_session(d.store, "20261212T110000Z-bbbbb2", frames=10, seed=2)
    (evil / "raw.v4l2rec").symlink_to(outside / "secret.txt")
    m = json.loads((evil / "manifest.json").read_text())
    m["files"].append({"path": "raw.v4l2rec", "size": 36, "sha256": "0" * 64})
    (evil / "manifest.json").write_text(json.dumps(m))
    # A session directory that is itself a symlink to a directory outside.
    (outside / "manifest.json").write_text(json.dumps({"files": [{"path": "secret.txt", "size": 36,
                                                                  "sha256": "0" * 64}]}))
    (d.store / "20261212T120000Z-ccccc3").symlink_to(outside, target_is_directory=True)
    with d:
        d.session = s
        yield d


def raw_get(device: Syncd, target: str, token: str | None, extra: str = "") -> tuple[int, bytes]:
    """A request sent byte for byte as written (httpx would normalise the path)."""
    status, _, body = raw_exchange(device, target, token, extra)
    return status, body


def raw_exchange(device: Syncd, target: str, token: str | None, extra: str = "") -> tuple[int, bytes, bytes]:
    """Status, header block and body of a GET sent as written; ``extra`` holds more header lines."""
    with socket.create_connection(("127.0.0.1", device.port), timeout=5) as s:
        auth = f"Authorization: Bearer {token}\r\n" if token else ""
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: x\r\n{auth}{extra}Connection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), head, body


ROUTES = ["/v1/status", "/v1/sessions", f"/v1/sessions/{NAME}", f"/v1/sessions/{NAME}/manifest",
          f"/v1/sessions/{NAME}/files/session.sqlite", f"/v1/sessions/{NAME}/files/raw.v4l2rec",
          "/v1/nonexistent"]


@pytest.mark.parametrize("token", [None, "wrong", "0" * 64, "TOKEN-PREFIX"])
def test_without_the_right_token_there_is_401_and_no_data(device, token):
    if token == "TOKEN-PREFIX":
        token = device.token[:-1]  # all but one character
    data = (device.session / "session.sqlite").read_bytes()
    for route in ROUTES:
        status, body = raw_get(device, route, token)
        assert status == 401, route
        assert NAME.encode() not in body and data[:64] not in body and b"sha256" not in body
    r = httpx.post(f"{device.url}/v1/sessions/{NAME}/ack", json={"manifest_sha256": "0" * 64},
                   headers={"Authorization": f"Bearer {token}"} if token else {})
    assert r.status_code == 401 and not (device.session / ".acked").exists()


@pytest.mark.parametrize("token", [None, "wrong"])
@pytest.mark.parametrize("rng", ["items=0-1", "bytes=5-2", "bytes=abc", "bytes=99999999999999999999-",
                                 "bytes=0-1,5-6", "bytes=0-9", "bytes=-10"])
def test_the_token_is_checked_before_any_range_handling(device, token, rng):
    # cpp-httplib rejects a Range it cannot parse before any route runs; without the token that
    # must still be the 401 (nothing about the file, not even that it exists), with the whole JSON
    # error and no Content-Range: the range applies to nothing.
    for route in ROUTES:
        status, head, body = raw_exchange(device, route, token, f"Range: {rng}\r\n")
        assert status == 401, (route, rng, status, body[:100])
        assert b"www-authenticate: bearer" in head.lower() and b"content-range" not in head.lower()
        assert json.loads(body)["error"] == "unauthorized", (route, rng)


def test_a_malformed_range_with_the_token_gets_416_and_no_data(device):
    for rng in ["items=0-1", "bytes=5-2", "bytes=abc"]:
        status, _, body = raw_exchange(device, f"/v1/sessions/{NAME}/files/raw.v4l2rec", device.token,
                                       f"Range: {rng}\r\n")
        assert status == 416 and body == b"", rng


def test_client_says_clearly_that_the_token_is_wrong(device):
    with pytest.raises(AuthError, match="refused the sync token.*poolcapctl pair"):
        with DeviceClient(device.url, "f" * 64) as c:
            c.sessions()


TRAVERSALS = [
    f"/v1/sessions/{NAME}/files/../../../../etc/passwd",
    f"/v1/sessions/{NAME}/files/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
    f"/v1/sessions/{NAME}/files/..%2f..%2f..%2fetc%2fpasswd",
    f"/v1/sessions/{NAME}/files/%2E%2E%2F%2E%2E%2Foutside%2Fsecret.txt",
    f"/v1/sessions/{NAME}/files/%252e%252e%252fetc%252fpasswd",
    f"/v1/sessions/{NAME}/files//etc/passwd",
    f"/v1/sessions/{NAME}/files/%2fetc%2fpasswd",
    f"/v1/sessions/{NAME}/files/session.sqlite%00.jpg",
    f"/v1/sessions/{NAME}/files/.acked",
    f"/v1/sessions/{NAME}/files/manifest.json/../../x",
    f"/v1/sessions/{NAME}/files/session.sqlite-wal",
    "/v1/sessions/../../../etc/files/passwd",
    "/v1/sessions/%2e%2e/files/outside/secret.txt",
    "/v1/sessions/..%2f..%2foutside/files/secret.txt",
    "/v1/sessions/%2Fetc/files/passwd",
    "/v1/sessions/20261212T100000Z-aaaaa1%2f..%2f..%2foutside/files/secret.txt",
    "/v1/sessions/20261212T110000Z-bbbbb2/files/raw.v4l2rec",    # symlink inside a session
    "/v1/sessions/20261212T120000Z-ccccc3/files/secret.txt",     # session dir is a symlink
    "/v1/sessions/20261212T120000Z-ccccc3/manifest",
    "/../../etc/passwd",
    "/v1/../../etc/passwd",
]


@pytest.mark.parametrize("target", TRAVERSALS)
def test_traversal_and_symlinks_get_4xx_and_nothing_from_outside(device, target):
    status, body = raw_get(device, target, device.token)
    assert 400 <= status < 500, (target, status, body[:200])
    assert b"root:" not in body and b"SECRET-OUTSIDE" not in body


def test_symlinked_sessions_are_not_listed(device):
    with DeviceClient(device.url, device.token) as c:
        names = [s["name"] for s in c.sessions()]
    assert "20261212T120000Z-ccccc3" not in names
    status, body = raw_get(device, "/v1/sessions/20261212T110000Z-bbbbb2/files/raw.v4l2rec", device.token)
    assert status == 403 and b"not a regular file" in body


def test_ranges_are_checked(device):
    size = (device.session / "raw.v4l2rec").stat().st_size
    h = {"Authorization": f"Bearer {device.token}"}
    url = f"{device.url}/v1/sessions/{NAME}/files/raw.v4l2rec"
    data = (device.session / "raw.v4l2rec").read_bytes()
    r = httpx.get(url, headers={**h, "Range": "bytes=100-199"})
    assert r.status_code == 206 and r.content == data[100:200] and r.headers["content-range"] == f"bytes 100-199/{size}"
    r = httpx.get(url, headers={**h, "Range": "bytes=-10"})
    assert r.status_code == 206 and r.content == data[-10:]
    for bad in [f"bytes={size}-", "bytes=5-2", "bytes=0-1,5-6", "items=0-1", "bytes=99999999999999999999-"]:
        r = httpx.get(url, headers={**h, "Range": bad})
        assert r.status_code == 416 and r.content == b"", bad


def test_request_body_is_limited(device):
    r = httpx.post(f"{device.url}/v1/sessions/{NAME}/ack", content=b"{" + b" " * 100_000 + b"}",
                   headers={"Authorization": f"Bearer {device.token}", "Content-Type": "application/json"})
    assert r.status_code == 413
    assert not (device.session / ".acked").exists()


def test_connections_beyond_the_limit_get_503_and_the_device_recovers(device):
    # Two served and one waiting (--max-connections 2 --max-queued 1): hold them open, idle.
    held = [socket.create_connection(("127.0.0.1", device.port)) for _ in range(3)]
    try:
        time.sleep(0.2)
        r = httpx.get(f"{device.url}/v1/status", headers={"Authorization": f"Bearer {device.token}"})
        assert r.status_code == 503 and r.headers.get("retry-after")
    finally:
        for s in held:
            s.close()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        r = httpx.get(f"{device.url}/v1/status", headers={"Authorization": f"Bearer {device.token}"})
        if r.status_code == 200:
            break
        time.sleep(0.2)
    assert r.status_code == 200


def test_token_file_is_private(device):
    assert os.stat(device.state / "sync-token").st_mode & 0o077 == 0
