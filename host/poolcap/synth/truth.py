"""The ground-truth file of a synthetic scene (``OUT.truth.npz``): what was rendered, frame by frame.

Read it with :func:`load`; the keys are documented in ``README.md`` beside this file.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError

SCHEMA = 1


@dataclass
class Truth:
    """Ground truth of one rendered scene. Arrays are indexed by frame first."""

    path: Path
    profile: str
    segment_names: list[str]
    fps: float
    width: int
    height: int
    sequence: np.ndarray  # (F,)
    timestamp_ns: np.ndarray  # (F,)
    angles_deg: np.ndarray  # (F, S) wrapped into (-180, 180]
    angles_unwrapped_deg: np.ndarray  # (F, S) continuous over time
    root_uv: np.ndarray  # (F, 2)
    proximal_uv: np.ndarray  # (F, S, 2)
    distal_uv: np.ndarray  # (F, S, 2)
    above_water: np.ndarray  # (F, S) bool
    occluded: np.ndarray  # (F, S) bool
    visible_fraction: np.ndarray  # (F, S)
    in_frame: np.ndarray  # (F, S) bool
    width_scale: np.ndarray  # (F, S)
    swimmer_present: np.ndarray  # (F,) bool
    height_px: float
    px_per_m: float
    water_line_v: np.ndarray  # (F, W) surface row per column; all -1 when there is no water
    water_line_v_mean: float
    mask_packed: np.ndarray  # (F, H, ceil(W/8)) uint8
    params: dict = field(default_factory=dict)
    segment_widths: np.ndarray | None = None  # (S, 2) proximal/distal depth, fraction of height
    joint_names: list[str] = field(default_factory=list)  # (S,) the joint at each proximal_uv

    def __len__(self) -> int:
        return len(self.sequence)

    @property
    def time_s(self) -> np.ndarray:
        """Seconds since the first frame, from the buffers' timestamps."""
        return (self.timestamp_ns - self.timestamp_ns[0]) / 1e9

    def mask(self, i: int) -> np.ndarray:
        """True silhouette (H, W) bool of frame ``i`` (including parts above the water)."""
        return np.unpackbits(self.mask_packed[i], axis=-1, count=self.width).astype(bool)

    def valid(self, i: int) -> np.ndarray:
        """The under-water region (H, W) bool of frame ``i``: where a silhouette can be measured."""
        v = np.arange(self.height)[:, None]
        return v >= self.water_line_v[i][None, :]

    def index(self, name: str) -> int:
        return self.segment_names.index(name)

    def body_profile(self, i: int | None = None):
        """The :mod:`poolcap.body` profile the scene used (with frame ``i``'s body-roll widths)."""
        from .. import body

        prof = body.profile(self.profile)
        if self.segment_widths is not None:
            prof = prof.with_widths({n: float(w) for n, w in zip(self.segment_names,
                                                                  self.segment_widths[:, 0])})
        if i is not None:
            ws = self.width_scale[i]
            prof = prof.with_widths({s.name: s.width_proximal * float(k)
                                     for s, k in zip(prof.segments, ws)})
        return prof


class TruthWriter:
    """Writes the truth ``.npz`` while a scene renders.

    The masks, by far the largest part (a minute at 1280x720, 120 fps is 0.8 GB packed), go
    straight into the archive frame by frame; the small per-frame arrays are kept and written
    at :meth:`close`. The file appears under its name only when complete.
    """

    def __init__(self, path: os.PathLike | str, *, frames: int, profile, segment_names, joint_names,
                 fps, width, height, height_px, px_per_m, params: dict, segment_widths: np.ndarray):
        import zipfile

        self.path = Path(path)
        self.frames = int(frames)
        self.meta = dict(profile=profile, segment_names=list(segment_names),
                         joint_names=list(joint_names), fps=float(fps),
                         width=int(width), height=int(height), height_px=float(height_px),
                         px_per_m=float(px_per_m), params=params)
        self.segment_widths = np.asarray(segment_widths, float)
        self.rows: dict[str, list] = {k: [] for k in (
            "sequence", "timestamp_ns", "angles_deg", "root_uv", "proximal_uv", "distal_uv",
            "above_water", "occluded", "visible_fraction", "in_frame", "width_scale", "swimmer_present",
            "water_line_v")}
        self._mask_shape = (int(height), (int(width) + 7) // 8)
        self._tmp = self.path.with_name(self.path.name + ".tmp.npz")
        # zlib level 1: the masks are mostly zeros; level 1 packs them nearly as small, much faster
        self._zip = zipfile.ZipFile(self._tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1)
        self._masks = self._zip.open("mask_packed.npy", "w", force_zip64=True)
        np.lib.format.write_array_header_1_0(
            self._masks, {"descr": "|u1", "fortran_order": False, "shape": (self.frames, *self._mask_shape)})
        self._written = 0

    def add(self, *, mask_packed: np.ndarray, **row) -> None:
        if mask_packed.shape != self._mask_shape or mask_packed.dtype != np.uint8:
            raise ValueError(f"mask_packed must be {self._mask_shape} uint8, got {mask_packed.shape}")
        if self._written >= self.frames:
            raise ValueError(f"{self.path}: more than the {self.frames} frames announced")
        self._masks.write(np.ascontiguousarray(mask_packed).tobytes())
        self._written += 1
        for k, v in row.items():
            self.rows[k].append(v)

    def close(self) -> Path:
        if self._written != self.frames:
            self.abort()
            raise ValueError(f"{self.path}: {self._written} frames written, {self.frames} announced")
        self._masks.close()
        arr = {k: np.asarray(v) for k, v in self.rows.items()}
        arr["sequence"] = arr["sequence"].astype(np.uint32)
        arr["timestamp_ns"] = arr["timestamp_ns"].astype(np.int64)
        arr["angles_deg"] = arr["angles_deg"].astype(np.float64)
        arr["angles_unwrapped_deg"] = np.unwrap(arr["angles_deg"], period=360.0, axis=0)
        arr["water_line_v"] = arr["water_line_v"].astype(np.float32)
        for k in ("above_water", "occluded", "in_frame", "swimmer_present"):
            arr[k] = arr[k].astype(bool)
        m = self.meta
        wl = arr["water_line_v"]
        arr.update(
            schema=np.int32(SCHEMA), profile=np.str_(m["profile"]),
            segment_names=np.array(m["segment_names"]), joint_names=np.array(m["joint_names"]),
            fps=np.float64(m["fps"]), size=np.array([m["width"], m["height"]], np.int32),
            height_px=np.float64(m["height_px"]), px_per_m=np.float64(m["px_per_m"]),
            water_line_v_mean=np.float64(wl.mean() if wl.size else -1.0),
            segment_widths=self.segment_widths, params_json=np.str_(json.dumps(m["params"])))
        for name, a in arr.items():
            with self._zip.open(name + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(a), allow_pickle=False)
        self._zip.close()
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the unfinished file."""
        try:
            self._masks.close()
        except Exception:  # noqa: BLE001 - already broken: only the clean-up matters now
            pass
        try:
            self._zip.close()
        except Exception:  # noqa: BLE001
            pass
        self._tmp.unlink(missing_ok=True)


def to_processing_px(uv: np.ndarray, k: float) -> np.ndarray:
    """Render-size pixel coordinates at the processing size, ``k`` times smaller or larger.

    Pixel centres sit at whole coordinates (OpenCV's drawing and resizing agree on that), so a
    pixel of the halved image is the mean of render pixels 2i and 2i + 1 and its centre is at
    render coordinate 2i + 0.5: u' = (u + 0.5) k - 0.5. Scaling by k alone put every truth joint a
    quarter pixel right of and below its silhouette, and a model clicked at those joints (the
    bench's, the demo's) a quarter pixel off its own key frame.
    """
    return (np.asarray(uv, float) + 0.5) * k - 0.5


def load(path: os.PathLike | str) -> Truth:
    """Read a ``.truth.npz`` written by ``poolcap synth``."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise UserError(f"{path}: not a readable ground-truth file ({exc}); "
                        "make one with 'poolcap synth ... -o OUT'") from None
    with z:
        if "schema" not in z or int(z["schema"]) != SCHEMA:
            raise UserError(f"{path}: ground-truth schema {z.get('schema', '?')} not supported "
                            f"(this poolcap reads {SCHEMA}); re-render the scene")
        w, h = (int(x) for x in z["size"])
        return Truth(
            path=path, profile=str(z["profile"]), segment_names=[str(s) for s in z["segment_names"]],
            fps=float(z["fps"]), width=w, height=h, sequence=z["sequence"],
            timestamp_ns=z["timestamp_ns"], angles_deg=z["angles_deg"],
            angles_unwrapped_deg=z["angles_unwrapped_deg"], root_uv=z["root_uv"],
            proximal_uv=z["proximal_uv"], distal_uv=z["distal_uv"], above_water=z["above_water"],
            occluded=z["occluded"], visible_fraction=z["visible_fraction"], in_frame=z["in_frame"],
            width_scale=z["width_scale"], swimmer_present=z["swimmer_present"],
            height_px=float(z["height_px"]), px_per_m=float(z["px_per_m"]),
            water_line_v=z["water_line_v"], water_line_v_mean=float(z["water_line_v_mean"]),
            mask_packed=z["mask_packed"], params=json.loads(str(z["params_json"])),
            segment_widths=z["segment_widths"], joint_names=[str(s) for s in z["joint_names"]])
