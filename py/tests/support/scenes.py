"""Synthetic scenes: contract-1 arrays made with NumPy, the astronaut photo on them, the
``scene.npz`` files and ``ldcore.Scene`` / ``ldcore.Plan`` objects the tests plan and run."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def contract_arrays(h: int = 24, w: int = 32) -> dict[str, np.ndarray]:
    """The nine arrays of a scene.npz, as NumPy writes them: a thing (id 5, left half) and
    stuff (id 9, right half), a gradient image, depth growing down the image."""
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.stack([xx * 8 % 256, yy * 10 % 256, (xx + yy) * 4 % 256], -1).astype(np.uint8)
    pan = np.where(xx < w // 2, 5, 9).astype(np.int32)
    meta = json.dumps({"backend": "numpy-test", "categories": {"5": "person"}}).encode()
    return {
        "version": np.int32(1),
        "image": img,
        "depth": (yy / (h - 1)).astype(np.float32),
        "panoptic": pan,
        "segment_id": np.array([5, 9], np.int32),
        "segment_isthing": np.array([1, 0], np.uint8),
        "segment_category": np.array([1, 187], np.int32),
        "segment_score": np.array([0.8, 1.0], np.float32),
        "meta_json": np.frombuffer(meta, np.uint8),
    }


def astronaut(step: int = 1) -> np.ndarray:
    """scikit-image's astronaut (512 x 512), every ``step``-th pixel."""
    from skimage import data

    return data.astronaut()[::step, ::step].copy()


def astronaut_arrays(step: int) -> dict[str, np.ndarray]:
    """:func:`contract_arrays` with the astronaut (every ``step``-th pixel) as the image."""
    img = astronaut(step)
    arrays = contract_arrays(*img.shape[:2])
    arrays["image"] = img
    return arrays


def write_astronaut_npz(path: Path, step: int) -> Path:
    """:func:`astronaut_arrays` saved with ``np.savez_compressed``."""
    np.savez_compressed(path, **astronaut_arrays(step))
    return path


def astronaut_scene(step: int) -> Any:
    """The astronaut arrays as an ``ldcore.Scene`` (defaults for categories, scores, meta)."""
    import ldcore

    a = astronaut_arrays(step)
    return ldcore.Scene.from_arrays(
        a["image"], a["depth"], a["panoptic"], a["segment_id"], a["segment_isthing"]
    )


def astronaut_plan(step: int, **params: Any) -> Any:
    """``ldcore.plan`` of :func:`astronaut_scene` with ``params`` (``n``, ``k``, ``seed``...)."""
    import ldcore

    return ldcore.plan(astronaut_scene(step), **params)
