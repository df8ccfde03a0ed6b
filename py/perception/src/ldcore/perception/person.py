"""``person`` segmentation: MediaPipe's selfie-segmentation model run by OpenCV's DNN module.

The 250 KB ``selfie_segmentation.tflite`` (general model, 256x256 RGB input in [0, 1], one
sigmoid output channel) comes out of the mediapipe wheel (see ``models fetch person`` and
``py/scripts/fetch_person_model.py``); mediapipe itself is never installed. Each compact
connected component of the person mask becomes a thing of COCO category ``person``; the
``classic`` backend splits the rest of the image into stuff (and finds things as usual when
the photo holds no person).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from . import ops
from .classic import ClassicParams, classic_segment
from .coco import PERSON_CATEGORY_ID
from .results import Segmentation, SegmentInfo, fill_from_nearest

INPUT_SIZE = 256


@lru_cache(maxsize=4)
def _load_net(path: str) -> Any:
    return ops.load_tflite(path, "person")


def person_probability(rgb: np.ndarray, model_path: str | Path) -> np.ndarray:
    """Per-pixel person probability (float32, H x W, in [0, 1])."""
    net = _load_net(str(model_path))
    h, w = rgb.shape[:2]
    x = cv2.resize(rgb, (INPUT_SIZE, INPUT_SIZE), interpolation=cv2.INTER_AREA)
    blob = cv2.dnn.blobFromImage(x.astype(np.float32) / 255.0)  # NCHW, RGB kept
    net.setInput(blob)
    out = np.asarray(net.forward(), dtype=np.float32).reshape(INPUT_SIZE, INPUT_SIZE)
    prob = cv2.resize(out, (w, h), interpolation=cv2.INTER_LINEAR)
    return np.clip(prob, 0.0, 1.0)


def person_segment(
    rgb: np.ndarray,
    model_path: str | Path,
    *,
    threshold: float = 0.5,
    min_person_frac: float = 0.01,
    min_confidence: float = 0.96,
    max_persons: int = 8,
    classic_params: ClassicParams | None = None,
) -> Segmentation:
    """Persons as things (category 1), everything else from the classic backend."""
    prob = person_probability(rgb, model_path)
    h, w = prob.shape
    mask = prob >= threshold
    k = max(3, round(min(h, w) / 128)) | 1
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k))
    mask = cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel) > 0
    mask = ops.fill_holes(mask)
    comp, n = ops.label_components(mask)
    areas = np.bincount(comp.ravel(), minlength=n + 1)
    big = [i for i in range(1, n + 1) if areas[i] >= min_person_frac * h * w]
    # The selfie model assumes a person is in view and paints cats and cups "person" too,
    # but less confidently: a component counts as a person only if its mean probability is
    # high (persons in portraits score > 0.98; chelsea the cat 0.945, a coffee cup 0.86).
    mean_prob = ops.labeled_mean(prob, comp, big) if big else []
    keep = [i for i, mp in zip(big, np.atleast_1d(mean_prob), strict=True) if mp >= min_confidence]
    rejected = len(big) - len(keep)
    keep = sorted(keep, key=lambda i: -areas[i])[:max_persons]
    taken = np.isin(comp, keep) if keep else np.zeros((h, w), dtype=bool)

    warnings: list[str] = []
    info: dict[str, Any] = {
        "threshold": threshold,
        "person_fraction": round(float(taken.mean()), 4),
        "input_size": INPUT_SIZE,
        "min_confidence": min_confidence,
        "rejected_components": rejected,
    }
    if not keep:
        warnings.append("person: no person found; the classic backend segmented the whole image")
        seg = classic_segment(rgb, params=classic_params)
        seg.backend = "person"
        seg.info = {**info, "persons": 0, "classic": seg.info}
        seg.warnings.extend(warnings)
        return seg

    # Persons are the things; the rest is stuff (classic's saliency things next to a person
    # were as often wrong as right on portraits).
    rest_params = dataclasses.replace(classic_params or ClassicParams(), find_things=False)
    rest = classic_segment(rgb, taken=taken, params=rest_params)
    panoptic = np.zeros((h, w), dtype=np.int32)
    segments: list[SegmentInfo] = []
    for new_id, i in enumerate(keep, start=1):
        m = comp == i
        panoptic[m] = new_id
        score = float(np.clip(prob[m].mean(), 0.0, 1.0))
        segments.append(SegmentInfo(new_id, True, PERSON_CATEGORY_ID, score, "person"))
    offset = len(keep)
    others = ~taken & (rest.panoptic > 0)
    panoptic[others] = rest.panoptic[others] + offset
    unlabeled = panoptic == 0
    if unlabeled.any():  # slivers classic could not cover: nearest label
        panoptic = fill_from_nearest(panoptic, unlabeled)
    for s in rest.segments:
        segments.append(SegmentInfo(s.id + offset, s.isthing, s.category, s.score, s.name))
    present = set(np.unique(panoptic).tolist())
    segments = [s for s in segments if s.id in present]
    info["persons"] = len(keep)
    info["classic"] = rest.info
    return Segmentation(panoptic, segments, "person", "person", info, warnings + rest.warnings)
