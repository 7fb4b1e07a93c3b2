"""Small array helpers shared by the task layer, the detector and the methods."""

from __future__ import annotations

import numpy as np


def wrap(a: np.ndarray) -> np.ndarray:
    """Angles to (-pi, pi]."""
    return np.arctan2(np.sin(a), np.cos(a))


def nearest(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Column and value of each row's minimum (inf rows: column 0, value inf).

    ``dist`` is (B, K) with masked entries already set to inf; K may be 0.
    """
    b = dist.shape[0]
    if dist.shape[1] == 0:
        return np.zeros(b, dtype=np.int64), np.full(b, np.inf)
    j = np.argmin(dist, axis=1)
    return j, dist[np.arange(b), j]


def in_cone(offset: np.ndarray, dist: np.ndarray, heading: np.ndarray, cos_half: float) -> np.ndarray:
    """Offsets (B, K, 2) within the cone of half-angle acos(cos_half) around heading (B, 2)."""
    along = offset[..., 0] * heading[:, 0:1] + offset[..., 1] * heading[:, 1:2]
    return along >= dist * cos_half
