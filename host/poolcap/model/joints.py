"""Model maker 2: joint positions clicked in a viewer (a small JSON), the silhouette split by them.

The JSON names each segment's proximal joint as in ``body.py`` (``hip``, ``waist``, ``neck``,
``knee_r``, ...; a side view's ``hip_r``/``hip_l`` default to ``hip`` and ``shoulder_*`` to the
trunk's end) and optionally each leaf segment's tip as ``<segment>_end`` (``head_end``,
``foot_r_end``, ``hand_l_end``, ``hat_end``). A missing tip is extrapolated along the segment's
parent with the profile's proportions.

Each silhouette pixel goes to every segment whose expected capsule (axis between the clicked
joints, the profile's widths) contains it, so limbs that cross in the side view both keep their
full shape; pixels inside none go to the nearest capsule.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .. import body
from ..errors import UserError
from .labels import estimate_height_px, model_from_masks
from .model_file import Model

CAPSULE_SLACK = 1.25  # a pixel this many expected half-widths from an axis still belongs to it


def read_joints_json(path: str | Path) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except OSError as exc:
        raise UserError(f"cannot read the joints file {path}: {exc.strerror}") from exc
    except ValueError as exc:
        raise UserError(f"joints file {path} is not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("joints"), dict):
        raise UserError(f"joints file {path} needs an object {{\"profile\": ..., \"joints\": {{name: [u, v]}}}}")
    return doc


def _axes(prof: body.Profile, pts: dict[str, np.ndarray], height_px: float | None):
    names = prof.names
    n = len(names)
    prox = np.full((n, 2), np.nan)
    for i, s in enumerate(prof.segments):
        key = s.joint
        if key in pts:
            prox[i] = pts[key]
        elif key.startswith("hip_") and "hip" in pts:
            prox[i] = pts["hip"]
        elif s.parent is not None and s.attach == "distal" and key.startswith("shoulder"):
            prox[i] = np.nan  # filled from the trunk's end below
        else:
            raise UserError(f"joints file: joint {key!r} (proximal end of {s.name}) is missing")
    dist = np.full((n, 2), np.nan)
    for i, s in enumerate(prof.segments):
        kids = [k for k, c in enumerate(prof.segments) if c.parent == s.name and c.attach == "distal"]
        if kids:
            dist[i] = prox[kids[0]]
            for k in kids:
                if np.isnan(prox[k, 0]):
                    prox[k] = dist[i]
    h_est = height_px or estimate_height_px(prof, prox, np.where(np.isnan(dist), prox, dist))
    for i, s in enumerate(prof.segments):
        if not np.isnan(dist[i, 0]):
            continue
        end = pts.get(f"{s.name}_end")
        if end is not None:
            dist[i] = end
            continue
        j = names.index(s.parent)
        d = dist[j] - prox[j]
        d = d / max(np.hypot(*d), 1e-9)
        dist[i] = prox[i] + d * s.length * h_est
    return prox, dist, float(h_est)


def capsule_distance(seg: body.Segment, p0, p1, height_px: float, uv: np.ndarray) -> np.ndarray:
    """Distance of pixels from a segment's axis in units of its local half-width."""
    a = np.asarray(p1, float) - np.asarray(p0, float)
    L2 = max(float(a @ a), 1e-9)
    t = np.clip(((uv - p0) @ a) / L2, 0.0, 1.0)
    d = np.hypot(*(uv - (p0 + t[:, None] * a)).T)
    r = 0.5 * height_px * (seg.width_proximal + t * (seg.width_distal - seg.width_proximal))
    return d / np.maximum(r, 0.5)


def split_silhouette(prof: body.Profile, silhouette: np.ndarray, prox: np.ndarray, dist: np.ndarray,
                     height_px: float) -> list[np.ndarray]:
    v, u = np.nonzero(silhouette)
    uv = np.stack([u, v], axis=1).astype(float)
    d = np.stack([capsule_distance(s, prox[i], dist[i], height_px, uv) for i, s in enumerate(prof.segments)])
    member = d <= CAPSULE_SLACK
    nearest = d.argmin(axis=0)
    orphan = ~member.any(axis=0)
    member[nearest[orphan], np.nonzero(orphan)[0]] = True
    masks = []
    for i in range(len(prof.segments)):
        m = np.zeros(silhouette.shape, bool)
        m[v[member[i]], u[member[i]]] = True
        masks.append(m)
    return masks


def capsule_masks(prof: body.Profile, prox: np.ndarray, dist: np.ndarray, height_px: float,
                  shape: tuple[int, int]) -> list[np.ndarray]:
    """Every segment drawn as the profile's tapered capsule between its joints (``body.py``).

    OpenCV's fill takes every pixel the outline touches, ~0.4 px fatter all round than the capsule
    (a runner's foot at 180 px tall: 14 % more pixels). Tried (25 December 2026): only the pixels
    the capsule covers half of (drawn 4x finer and averaged), nearer a camera's silhouette; on the
    bench's renderings worse (three front crawl: hip 1.45-1.52 -> 1.55-1.83°, thighs 0.67-0.93 ->
    1.03-1.13°; two butterfly: hip 2.21 / 2.22 -> 2.46 / 2.45°), the feet better (butterfly 2.66 /
    1.76 -> 0.76 / 1.21°): the tracker's settings were found with these shapes."""
    import cv2

    out = []
    for i, s in enumerate(prof.segments):
        m = np.zeros(shape, np.uint8)
        poly = body.segment_polygon(s, prox[i], dist[i], height_px)
        cv2.fillPoly(m, [np.round(poly * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
        out.append(m > 0)
    return out


def from_joints(doc: dict, silhouette: np.ndarray, *, profile: str | None = None,
                height_px: float | None = None, key_sequence: int = -1, shapes: str = "silhouette") -> Model:
    """Model from clicked joints (``doc["joints"]``: name -> [u, v]) and the key frame's silhouette.

    ``shapes="silhouette"`` splits the silhouette's pixels among the segments (the athlete's own
    outline); ``shapes="template"`` draws the profile's capsules between the clicked joints (for a
    key frame where some part is above the surface or hidden, so its outline is incomplete).
    """
    prof = body.profile(profile or doc.get("profile", ""))
    try:
        pts = {k: np.asarray(v, float).reshape(2) for k, v in doc["joints"].items()}
    except (TypeError, ValueError) as exc:
        raise UserError(f"joints file: every joint must be [u, v] in pixels ({exc})") from exc
    height_px = height_px or doc.get("height_px")
    prox, dist, h = _axes(prof, pts, height_px)
    if not silhouette.any():
        raise UserError("the key frame's silhouette is empty: choose a frame with the swimmer in view")
    if shapes == "template":
        masks = capsule_masks(prof, prox, dist, h, silhouette.shape)
    elif shapes == "silhouette":
        masks = split_silhouette(prof, silhouette, prox, dist, h)
    else:
        raise UserError(f"model shapes {shapes!r}: use 'silhouette' or 'template'")
    m = model_from_masks(prof, masks, proximal=prox, distal=dist, height_px=h, source="joints",
                         key_sequence=key_sequence, caps=False)
    m.notes["shapes"] = shapes  # the tracker exchanges legs only between like shapes (register.track)
    return m
