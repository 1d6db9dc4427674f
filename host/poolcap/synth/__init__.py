"""Synthetic scenes with ground truth: ``poolcap synth``.

An articulated body of one of the thesis's profiles (:mod:`poolcap.body`) moves by a known motion
(parametric front crawl or butterfly, running from OpenSim joint angles, or any table of segment
angles) through a rendered side view (underwater pool lane, or running track), written as a
recorded V4L2 stream (:mod:`poolcap.v4l2rec`) plus a ground-truth file (:mod:`.truth`).

>>> from poolcap.synth import render_scene, SceneConfig          # doctest: +SKIP
>>> render_scene("out/crawl", SceneConfig(profile="front_crawl", seconds=6, seed=1))
"""

# Names resolve on first use (PEP 562): the renderer pulls in scipy, which ``poolcap --help``
# and the light commands should not wait for.
from .._lazy import lazy_attributes

_WHERE = {"SceneConfig": "render", "iter_frames": "render", "render_scene": "render", "Truth": "truth",
          "load": "truth"}
__all__ = list(_WHERE)

__getattr__ = lazy_attributes(__name__, _WHERE)
