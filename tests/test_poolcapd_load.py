"""poolcapd warns when its measured load leaves no headroom (issue 3, "make the daemon warn").

The daemon measures its own CPU (process CPU time over wall time, per core) and the per-stage
costs every status period; above ``daemon.load_warn`` it reports ``cpu.headroom = false`` with a
warning naming the load, the limit and what to change, in ``poolcapctl status`` (JSON and text)
and once a minute in its log. A 720p120 stream segmented at 640x360 needs well over a tenth of
this machine's two cores, so ``load_warn = 0.1`` (the lowest allowed) must trip it.
"""

from __future__ import annotations

import subprocess

import pytest

from poolcapd_harness import Daemon, scene_path, write_config

pytestmark = pytest.mark.timeout(120)


def test_a_load_above_load_warn_is_reported_as_no_headroom(build_dir, tmp_path):
    scene = scene_path(build_dir).with_suffix(".v4l2rec")
    conf = write_config(tmp_path / "poolcapd.conf", tmp_path, daemon={"load_warn": "0.1"})
    d = Daemon(build_dir, tmp_path, scene, conf, pace="timestamps", loop="1")
    try:
        d.wait_camera()
        st = d.wait_for(lambda s: s["cpu"]["headroom"] is False, 20, "the no-headroom warning")
        cpu = st["cpu"]
        assert cpu["load"] > 0.1, cpu
        w = cpu["warning"]
        assert f"CPU load {cpu['load']:g} of " in w, w
        assert "daemon.load_warn 0.1" in w and "no headroom" in w, w
        assert "processing.size" in w  # says what to change
        # The measured per-stage costs behind it are in the same status.
        per = cpu["ms_per_frame"]
        assert per["decode"] > 0 and per["model"] > 0 and per["total"] >= per["decode"] + per["model"]
        text = subprocess.run([str(d.bin["poolcapctl"]), "--socket", str(d.socket), "status"],
                              capture_output=True, text=True, timeout=30).stdout
        assert "WARNING:" in text and "no headroom" in text, text
        d.wait_for(lambda s: "no headroom" in d.log_path.read_text(errors="replace"), 10, "the warning in the log")
    finally:
        assert d.stop() == 0
