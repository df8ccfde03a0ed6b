"""``detectron2`` segmentation (the paper's choice): Panoptic FPN R101 from the model zoo.

Runs only where detectron2 is importable (it is not on PyPI); otherwise the error says how
to get it. The conversion of Detectron2's ``(panoptic_seg, segments_info)`` to contract 1 is
:func:`from_detectron2_panoptic`.
"""

from __future__ import annotations

import importlib.util
from functools import lru_cache
from typing import Any

import numpy as np

from .coco import COCO_PANOPTIC_CATEGORIES, NUM_THING_CLASSES, category_from_name
from .errors import BackendUnavailableError
from .hf import finish_panoptic, require_torch, resolve_device
from .registry import DETECTRON2_CONFIG, DETECTRON2_HINT, Located
from .results import Segmentation, SegmentInfo


def detectron2_available() -> bool:
    return importlib.util.find_spec("detectron2") is not None


def _category(
    isthing: bool, contiguous: int, thing_classes: list[str], stuff_classes: list[str]
) -> tuple[int, str]:
    """COCO id and name of Detectron2's contiguous class index.

    Things index ``thing_classes`` (0..79); stuff indexes ``stuff_classes``, whose entry 0 is
    the catch-all "things" class in the COCO panoptic-separated metadata (so 1..53).
    """
    names = thing_classes if isthing else stuff_classes
    if 0 <= contiguous < len(names):
        cat = category_from_name(names[contiguous])
        if cat is not None:
            return cat[0], cat[1]
    if isthing and 0 <= contiguous < NUM_THING_CLASSES:
        c = COCO_PANOPTIC_CATEGORIES[contiguous]
        return c[0], c[1]
    if not isthing and 1 <= contiguous <= len(COCO_PANOPTIC_CATEGORIES) - NUM_THING_CLASSES:
        c = COCO_PANOPTIC_CATEGORIES[NUM_THING_CLASSES + contiguous - 1]
        return c[0], c[1]
    return -1, str(contiguous)


def from_detectron2_panoptic(
    panoptic_seg: np.ndarray,
    segments_info: list[dict[str, Any]],
    *,
    thing_classes: list[str] | None = None,
    stuff_classes: list[str] | None = None,
) -> tuple[np.ndarray, list[SegmentInfo]]:
    """Detectron2's panoptic output -> (label map with 0 = unlabeled, segments)."""
    seg = np.asarray(panoptic_seg).astype(np.int32)
    out: list[SegmentInfo] = []
    seen: set[int] = set()
    for info in segments_info:
        sid = int(info["id"])
        if sid <= 0 or sid in seen:
            continue
        seen.add(sid)
        isthing = bool(info.get("isthing", False))
        cat, name = _category(
            isthing, int(info["category_id"]), thing_classes or [], stuff_classes or []
        )
        score = float(np.clip(info.get("score", 1.0), 0.0, 1.0))
        out.append(SegmentInfo(sid, isthing, cat, score, name))
    listed = {s.id for s in out}
    seg[~np.isin(seg, list(listed))] = 0
    return seg, out


@lru_cache(maxsize=1)
def _predictor(weights: str, device: str) -> tuple[Any, Any]:
    from detectron2 import model_zoo
    from detectron2.config import get_cfg
    from detectron2.data import MetadataCatalog
    from detectron2.engine import DefaultPredictor

    cfg = get_cfg()
    cfg.merge_from_file(model_zoo.get_config_file(DETECTRON2_CONFIG))
    cfg.MODEL.WEIGHTS = weights
    cfg.MODEL.DEVICE = device
    predictor = DefaultPredictor(cfg)
    meta = MetadataCatalog.get(
        cfg.DATASETS.TEST[0] if cfg.DATASETS.TEST else "coco_2017_val_panoptic_separated"
    )
    return predictor, meta


def detectron2_segment(rgb: np.ndarray, loc: Located | None, device: str) -> Segmentation:
    if not detectron2_available():
        raise BackendUnavailableError(DETECTRON2_HINT)
    require_torch()
    dev = resolve_device(device)
    if dev == "mps":
        dev = "cpu"
    if loc is not None and loc.path is not None:
        weights = str(loc.path)
    else:
        from detectron2 import model_zoo

        weights = model_zoo.get_checkpoint_url(DETECTRON2_CONFIG)
    try:
        predictor, meta = _predictor(weights, dev)
    except Exception as exc:
        raise BackendUnavailableError(f"detectron2 could not load {weights}: {exc}") from exc
    bgr = np.ascontiguousarray(rgb[..., ::-1]) if predictor.input_format == "BGR" else rgb
    outputs = predictor(bgr)
    panoptic_seg, segments_info = outputs["panoptic_seg"]
    small, segments = from_detectron2_panoptic(
        panoptic_seg.cpu().numpy(),
        segments_info,
        thing_classes=list(getattr(meta, "thing_classes", []) or []),
        stuff_classes=list(getattr(meta, "stuff_classes", []) or []),
    )
    h, w = rgb.shape[:2]
    panoptic, segments, unlabeled = finish_panoptic(small, segments, (w, h))
    return Segmentation(
        panoptic,
        segments,
        "detectron2",
        loc.spec.name
        if loc is not None and loc.spec is not None
        else "detectron2-panoptic-fpn-r101",
        {
            "config": DETECTRON2_CONFIG,
            "weights": weights,
            "unlabeled_fraction": round(unlabeled, 4),
        },
    )
