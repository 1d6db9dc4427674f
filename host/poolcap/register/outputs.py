"""Files the register, sides and fill stages write: NPZ (machine) and CSV (people, spreadsheets).

Angles in CSVs are wrapped into (-180, 180] (``poolcap.body`` convention); the NPZ files keep the
continuous angles too (``theta_deg``), since arms turn through whole circles. Column names are
the profile's segment names; flags have a suffix (``_above_water``, ``_occluded``, ``_filled``).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .. import body


def wrap(a):
    return 180.0 - np.mod(180.0 - np.asarray(a, float), 360.0)


def joint_angles(prof: body.Profile, theta: np.ndarray) -> tuple[list[str], np.ndarray]:
    """Joint angle = child's segment angle minus its parent's (thesis 2.4: knee = shank - thigh),
    wrapped; one per non-root segment, named by the child's proximal joint."""
    par = prof.parent_index()
    names, cols = [], []
    for i, s in enumerate(prof.segments):
        if par[i] < 0:
            continue
        names.append(s.joint)
        cols.append(wrap(theta[:, i] - theta[:, par[i]]))
    return names, np.stack(cols, axis=1)


def write_csv(path: Path, header: list[str], columns: list[np.ndarray], fmt: str = "{:.3f}") -> Path:
    rows = np.column_stack(columns) if columns else np.zeros((0, 0))
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow(["" if (isinstance(x, float) and not np.isfinite(x)) else
                        (fmt.format(x) if isinstance(x, float) and not float(x).is_integer() else
                         str(int(x)) if isinstance(x, (float, np.floating)) and np.isfinite(x) else str(x))
                        for x in r.tolist()])
    return path


def write_angles_csv(path: Path, names, sequence, timestamp_ns, theta, flags: dict[str, np.ndarray] | None = None):
    header = ["sequence", "time_s"] + list(names)
    t = (np.asarray(timestamp_ns, np.int64) - int(timestamp_ns[0])) / 1e9 if len(timestamp_ns) else np.zeros(0)
    cols = [np.asarray(sequence, float), t] + [wrap(theta[:, i]) for i in range(len(names))]
    for suffix, arr in (flags or {}).items():
        header += [f"{n}_{suffix}" for n in names]
        cols += [arr[:, i].astype(float) for i in range(len(names))]
    return write_csv(path, header, cols)


def frame_rate(timestamp_ns, default: float) -> float:
    """Frames per second of a stage's track from its timestamps (``default`` with fewer than two)."""
    ts = np.asarray(timestamp_ns)
    if len(ts) < 2:
        return default
    return (len(ts) - 1) / max((ts[-1] - ts[0]) / 1e9, 1e-9)


def save_npz(path: Path, **arrays) -> Path:
    tmp = path.with_name(path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    tmp.replace(path)
    return path


def load_npz(path: Path, what: str) -> dict:
    from ..errors import UserError

    try:
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise UserError(f"cannot read {what} {path}: {exc}; re-run that stage") from exc
