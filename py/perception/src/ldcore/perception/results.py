"""What backends return: a segmentation and a depth map, plus what produced them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from . import ops


@dataclass
class SegmentInfo:
    """One segment of a panoptic label map."""

    id: int
    isthing: bool
    category: int = -1
    score: float = 1.0
    name: str = ""


@dataclass
class Segmentation:
    """A panoptic label map (int32, H x W) and the list of its segments."""

    panoptic: np.ndarray
    segments: list[SegmentInfo]
    backend: str
    model: str | None = None
    info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def num_things(self) -> int:
        return sum(1 for s in self.segments if s.isthing)


@dataclass
class DepthMap:
    """Relative depth in [0, 1], 1 = nearest (before the sidecar's Gaussian smoothing)."""

    depth: np.ndarray
    backend: str
    model: str | None = None
    info: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def normalise01(x: np.ndarray, lo_pct: float = 0.0, hi_pct: float = 100.0) -> np.ndarray:
    """Map to [0, 1] (optionally between percentiles), float32, finite everywhere."""
    a = np.asarray(x, dtype=np.float32)
    finite = np.isfinite(a)
    if not finite.all():
        fill = float(np.median(a[finite])) if finite.any() else 0.0
        a = np.where(finite, a, fill).astype(np.float32)
    if lo_pct <= 0.0 and hi_pct >= 100.0:
        lo, hi = float(a.min()), float(a.max())
    else:
        lo, hi = (float(v) for v in np.percentile(a, [lo_pct, hi_pct]))
    if hi - lo < 1e-12:
        return np.full(a.shape, 0.5, dtype=np.float32)
    return np.clip((a - lo) / (hi - lo), 0.0, 1.0).astype(np.float32)


def fill_from_nearest(labels: np.ndarray, invalid: np.ndarray) -> np.ndarray:
    """Give each ``invalid`` pixel the label of the nearest valid pixel."""
    if not invalid.any():
        return labels
    if invalid.all():
        raise ValueError("no valid pixel to fill from")
    iy, ix = ops.nearest_valid_index(invalid)
    return labels[iy, ix]


def upsample_labels(labels: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Resize an integer label map to ``size`` = (width, height) with smooth boundaries.

    Each label's mask is resized bilinearly and the pixel takes the label whose mask is
    largest there, which avoids the staircase of nearest-neighbour upsampling.
    """
    w, h = size
    if labels.shape == (h, w):
        return labels.astype(np.int32, copy=False)
    ids = np.unique(labels)
    if ids.size == 1:
        return np.full((h, w), ids[0], dtype=np.int32)
    best = np.zeros((h, w), dtype=np.uint8)
    out = np.full((h, w), ids[0], dtype=np.int32)
    for k in ids:
        m = (labels == k).astype(np.uint8) * 255
        up = cv2.resize(m, (w, h), interpolation=cv2.INTER_LINEAR)
        better = up > best
        out[better] = k
        np.maximum(best, up, out=best)
    return out
