"""The body model: one key frame's segments, their pixels, centroids and joints (thesis 2.2.2).

A model is what registration transforms (eq. 1-5). It is made once per session by any of the
three makers (:mod:`.labels`, :mod:`.joints`, :mod:`.template`) and stored as one ``.npz`` file,
the contract documented in ``README.md`` beside this file.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import body
from ..errors import UserError

FORMAT = "poolcap-body-model"
VERSION = 1


@dataclass
class Model:
    """A body model in key-frame pixel coordinates.

    Attributes
    ----------
    profile : str
        Body profile name (``body.PROFILES``); segments follow its order.
    image_size : (H, W)
        Size of the key frame the model was made on (the session's processing size).
    height_px : float
        Athlete's standing height in pixels at the key frame's scale.
    points : list of (N_i, 2) float arrays
        Pixel centres ``(u, v)`` of each segment. Segments may overlap at their joints: a joint is
        the centroid of that overlap (thesis 2.2.2).
    proximal, distal : (S, 2)
        Each segment's proximal joint and distal end (the child's joint, or the segment's tip).
    labels : (H, W) uint8
        0 background, ``i + 1`` for segment ``i`` (display, and the label-image round trip).
    source : str
        ``labels``, ``joints`` or ``template``: how the model was made.
    key_sequence : int
        Sequence number of the key frame in its session (-1 when unknown).
    notes : dict
        What the maker noted: ``shapes`` (``template``: every segment the profile's capsule
        between its joints, so right and left limbs have like shapes; ``silhouette``: split from
        the key frame's outline), ``hidden_at_key_frame``, the template fit's objective.
    """

    profile: str
    image_size: tuple[int, int]
    height_px: float
    points: list[np.ndarray]
    proximal: np.ndarray
    distal: np.ndarray
    labels: np.ndarray
    source: str = "labels"
    key_sequence: int = -1
    notes: dict = field(default_factory=dict)

    @property
    def prof(self) -> body.Profile:
        return body.profile(self.profile)

    @property
    def capsule_shapes(self) -> bool:
        """Whether every segment is its profile's capsule between its joints (made from clicked
        joints with template shapes, or by the template fit): like limbs have like shapes, and the
        model can be drawn again anywhere."""
        return self.notes.get("shapes") == "template" or self.source == "template"

    @property
    def names(self) -> list[str]:
        return self.prof.names

    @property
    def centroids(self) -> np.ndarray:
        """Centroid g^i of every segment's pixels."""
        return np.array([p.mean(axis=0) if len(p) else np.full(2, np.nan) for p in self.points])

    @property
    def rest_deg(self) -> np.ndarray:
        """Each segment's angle to the horizontal in the key frame (body.py convention)."""
        d = self.distal - self.proximal
        return np.rad2deg(np.arctan2(-d[:, 1], d[:, 0]))

    def joints(self) -> dict[str, tuple[float, float]]:
        """Joint name -> (u, v): every segment's proximal joint (``body.Segment.joint``)."""
        out = {}
        for s, p in zip(self.prof.segments, self.proximal):
            out.setdefault(s.joint, (float(p[0]), float(p[1])))
        return out

    def validate(self) -> None:
        prof = self.prof
        n = len(prof.segments)
        if len(self.points) != n or self.proximal.shape != (n, 2) or self.distal.shape != (n, 2):
            raise UserError(f"body model for {prof.name} needs {n} segments, got {len(self.points)}")
        empty = [s.name for s, p in zip(prof.segments, self.points) if len(p) < 3]
        if empty:
            raise UserError(f"body model: segment(s) {', '.join(empty)} have no pixels: every segment "
                            f"must be visible in the key frame (choose another key frame)")
        if not np.all(np.isfinite(self.proximal)) or not np.all(np.isfinite(self.distal)):
            raise UserError("body model: a joint could not be placed (two segments that should touch "
                            "do not): check the label image or the clicked joints")

    # ---- file -------------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        path = Path(path)
        self.validate()
        counts = np.array([len(p) for p in self.points], np.int64)
        meta = {"format": FORMAT, "version": VERSION, "profile": self.profile, "source": self.source,
                "key_sequence": int(self.key_sequence), "height_px": float(self.height_px),
                "image_size": [int(self.image_size[0]), int(self.image_size[1])],
                "segment_names": self.names, "joints": self.joints(), "notes": self.notes}
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez_compressed(
            tmp, meta=np.array(json.dumps(meta)), segment_names=np.array(self.names),
            points=np.concatenate(self.points).astype(np.float32), point_counts=counts,
            proximal_uv=self.proximal.astype(np.float64), distal_uv=self.distal.astype(np.float64),
            centroid_uv=self.centroids, rest_deg=self.rest_deg, labels=self.labels.astype(np.uint8))
        tmp.replace(path)
        return path


def load(path: str | Path) -> Model:
    """Read a model file; a clear error when it is not one."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
        meta = json.loads(str(z["meta"]))
    except (OSError, KeyError, ValueError) as exc:
        raise UserError(f"{path} is not a poolcap body model ({exc}); make one with 'poolcap model'") from exc
    if meta.get("format") != FORMAT:
        raise UserError(f"{path} is not a poolcap body model (format {meta.get('format')!r})")
    if meta.get("version", 0) > VERSION:
        raise UserError(f"{path} is body model version {meta['version']}; this poolcap reads up to "
                        f"{VERSION}: update poolcap")
    counts = z["point_counts"]
    pts = np.split(z["points"].astype(np.float64), np.cumsum(counts)[:-1])
    m = Model(profile=meta["profile"], image_size=tuple(meta["image_size"]), height_px=meta["height_px"],
              points=pts, proximal=z["proximal_uv"], distal=z["distal_uv"], labels=z["labels"],
              source=meta["source"], key_sequence=meta["key_sequence"], notes=meta.get("notes", {}))
    m.validate()
    return m
