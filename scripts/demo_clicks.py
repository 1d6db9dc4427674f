"""Stand in for the coach's clicks on the key frame: joint positions from the scene's truth.

In the field the coach clicks the joints of one key frame in a viewer (the thesis made its model
by hand); the demo has no coach, so it reads the rendered scene's true joints for that frame.
Usage: demo_clicks.py SCENE.truth.npz KEY_SEQUENCE SCALE > joints.json
(SCALE: processing size / camera size, e.g. 0.5 for 640x360 masks of 1280x720 frames.)
"""

import json
import sys

from poolcap import body
from poolcap.synth import truth as synth_truth


def main(path: str, key: int, scale: float) -> None:
    t = synth_truth.load(path)
    prof = body.profile(str(t.profile))
    i = int(list(t.sequence).index(key))
    joints = {}
    for s_i, seg in enumerate(prof.segments):
        joints.setdefault(seg.joint, synth_truth.to_processing_px(t.proximal_uv[i, s_i], scale).tolist())
        if not any(c.parent == seg.name and c.attach == "distal" for c in prof.segments):
            joints[f"{seg.name}_end"] = synth_truth.to_processing_px(t.distal_uv[i, s_i], scale).tolist()
    json.dump({"profile": prof.name, "height_px": float(t.height_px) * scale, "joints": joints}, sys.stdout, indent=1)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]))
