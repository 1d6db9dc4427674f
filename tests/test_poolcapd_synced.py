"""poolcapd shows "synced" once the laptop has acknowledged every complete session.

poolcap-syncd writes ``<session>/.acked`` when the laptop confirms a session
(firmware/docs/sync-api.yaml); poolcapd turns that into ``DeviceStatus.synced``, which drives the
button box's amber LINK LED (hardware/docs/protocol.md §7: slow blink ``S`` = not synced, ``0``
= all well) and the ``synced`` field of ``poolcapctl status``. Here the real daemon records from
the replay device and talks to a box over a real pty: a small box written against the protocol
document (HELLO, heartbeats, ACKs), which records every LED line the daemon sends.
"""

from __future__ import annotations

import os
import pty
import threading
import time
import tty
from pathlib import Path

import pytest

from poolcap.box.protocol import LineReceiver, encode
from poolcapd_harness import Daemon, scene_path, write_config

pytestmark = pytest.mark.timeout(120)


class ProtocolBox:
    """A box on a pty: says HELLO when asked (SYNC), beats every second, ACKs what it gets."""

    def __init__(self, link: Path) -> None:
        self.master, self.slave = pty.openpty()
        tty.setraw(self.slave)
        link.unlink(missing_ok=True)
        link.symlink_to(os.ttyname(self.slave))
        self.link = link
        self.leds: list[tuple[float, list[str]]] = []  # (monotonic time, [ready, rec, amber])
        self.hello_acked = threading.Event()
        self._rx = LineReceiver()
        self._seq = 0
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._hello_seq: int | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _send(self, type_: str, args: list[str]) -> int:
        seq = self._seq
        self._seq = (self._seq + 1) % 256
        os.write(self.master, encode(seq, type_, args))
        return seq

    def _uptime(self) -> str:
        return str(int((time.monotonic() - self._t0) * 1000))

    def _run(self) -> None:
        next_hb = time.monotonic()
        os.set_blocking(self.master, False)
        while not self._stop.is_set():
            try:
                data = os.read(self.master, 4096)
            except BlockingIOError:
                data = b""
            except OSError:
                return
            for m in self._rx.feed(data):
                if m.type == "SYNC":
                    self._hello_seq = self._send("HELLO", ["1", "1.0.0", "0000BEEF", self._uptime()])
                elif m.type in ("LED", "PING", "BUZ"):
                    self._send("ACK", [str(m.seq)])
                    if m.type == "LED":
                        self.leds.append((time.monotonic(), m.args))
                elif m.type == "ACK" and self._hello_seq is not None and int(m.args[0]) == self._hello_seq:
                    self.hello_acked.set()
            if time.monotonic() >= next_hb:
                self._send("HB", [self._uptime(), "0"])
                next_hb += 1.0
            if not data:
                time.sleep(0.01)

    def amber(self) -> str | None:
        return self.leds[-1][1][2] if self.leds else None

    def wait_amber(self, mode: str, timeout: float, what: str) -> None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.amber() == mode:
                return
            time.sleep(0.05)
        raise AssertionError(f"the box's amber LED never went to {mode!r} ({what}); LED lines: {self.leds[-5:]}")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5)
        self.link.unlink(missing_ok=True)
        os.close(self.master)
        os.close(self.slave)


def test_acknowledged_sessions_turn_the_box_and_the_status_synced(build_dir, tmp_path):
    scene = scene_path(build_dir).with_suffix(".v4l2rec")
    box = ProtocolBox(tmp_path / "poolcap-box")
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, trigger={"serial_box": str(box.link)},
                        processing={"size": "320x180"})
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", loop="1")
    try:
        d.wait_camera()
        assert box.hello_acked.wait(15), f"the daemon never acknowledged the box's HELLO{d.log()}"
        # Nothing recorded yet: nothing waits for the laptop.
        assert d.ctl("status")["synced"] is True
        box.wait_amber("0", 10, "an empty store is synced")

        first = d.ctl("start")["session"]
        time.sleep(1.0)
        d.ctl("stop")
        st = d.wait_for(lambda s: s["synced"] is False, 10, "the new session to count as not synced")
        assert st["state"] != "recording"
        box.wait_amber("S", 10, "a complete session the laptop has not acknowledged")
        session_dir = tmp_path / "store" / first
        assert (session_dir / "manifest.json").exists()

        # What poolcap-syncd does when the laptop confirms the session.
        (session_dir / ".acked").write_text("{}\n")
        d.wait_for(lambda s: s["synced"] is True, 10, "the acknowledgement to be seen")
        box.wait_amber("0", 10, "every session acknowledged")

        # A second session is again waiting for the laptop: not synced until it, too, is acked.
        second = d.ctl("start")["session"]
        time.sleep(0.5)
        d.ctl("stop")
        d.wait_for(lambda s: s["synced"] is False, 10, "the second session")
        box.wait_amber("S", 10, "the second session is not acknowledged")
        (tmp_path / "store" / second / ".acked").write_text("{}\n")
        d.wait_for(lambda s: s["synced"] is True, 10, "the second acknowledgement")
        box.wait_amber("0", 10, "both sessions acknowledged")
    finally:
        assert d.stop() == 0
        box.close()
