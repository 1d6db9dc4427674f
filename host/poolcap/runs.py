"""Runs of True in a per-frame mask: the stretches a segment was hidden, filled, exchanged."""

from __future__ import annotations

import numpy as np


def true_runs(mask) -> list[tuple[int, int]]:
    """(start, stop) index pairs, stop exclusive, of the True runs of a bool array."""
    d = np.diff(np.r_[False, np.asarray(mask, bool), False].astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))
