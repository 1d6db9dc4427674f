"""The model drawn at more than one sub-pixel phase: one track each, averaged.

A model is a set of pixels drawn at the key frame. Where a segment is small and mostly hidden,
where its pixels fall against the grid there decides part of the fit: a runner's pelvis (18 px
long, 22 px wide at 180 px tall, between the trunk and the thighs) came out with a mean error of
-0.8° from the capsules drawn at the clicked joints and +0.9° from the same capsules drawn half a
pixel down and to the right (three sprint renderings: -0.8 / -0.6 / -0.5° against +0.9 / +0.7 /
+1.1°), and the tracks' errors hardly correlate. The mean of the two tracks is the pose a model
drawn finer than the pixels would give, as supersampling is to one sample: sprint hip RMSE 1.61 /
1.28 / 1.55 -> 0.96 / 0.90 / 1.03°, ICC 0.940 / 0.959 / 0.934 -> 0.969 / 0.973 / 0.969, every other
segment better too (hat 0.48 / 0.42 / 0.46 -> 0.21°). It costs a track per phase
(``TrackParams.model_phases``, per profile ``track.PHASES``: a runner's two; a swimmer's one, where
the 120 frames/s target is, and butterfly's hip bias came from the waist's stiffness instead:
with the near arm both ways and the waist at 0.3, hip 2.21 / 2.22 -> 2.47 / 2.44°).

Only a model whose segments are the profile's capsules (made from clicked joints with template
shapes, or by the template fit) can be drawn again exactly at another phase; one split from a
silhouette or imported from a label image is a set of pixels with nothing finer to draw from, and
is tracked at its one phase.
"""

from __future__ import annotations

import numpy as np

from ..errors import UserError
from ..model.model_file import Model


def shifted_models(model: Model, phases: int):
    """``(shift, model)`` for each phase after the first: the same capsules drawn ``shift`` (u, v)
    pixels off, ``j / phases`` of a pixel both ways for phase ``j``. Nothing for a model that is
    not drawn from capsules."""
    from ..model.joints import capsule_masks
    from ..model.labels import model_from_masks

    if phases < 2 or not model.capsule_shapes:
        return
    prof = model.prof
    for j in range(1, int(phases)):
        shift = np.full(2, j / phases)
        prox, dist = model.proximal + shift, model.distal + shift
        masks = capsule_masks(prof, prox, dist, model.height_px, model.image_size)
        try:
            m = model_from_masks(prof, masks, proximal=prox, distal=dist, height_px=model.height_px,
                                 source=model.source, key_sequence=model.key_sequence, caps=False)
        except UserError:
            # a segment at the frame's edge that has its few pixels at one phase and none at the
            # other: that phase is left out, the registration stands on the others
            continue
        m.notes = dict(model.notes)
        yield shift, m
