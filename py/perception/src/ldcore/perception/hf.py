"""transformers backends: ``midas`` (DPT), ``depth-anything`` and ``mask2former``.

torch and transformers are imported only inside these functions; without them the error
names the pip extra. Models load with ``from_pretrained`` from a local folder (models dir or
HF cache snapshot) or, for an explicitly requested backend, from the hub (which honours
``HF_HUB_OFFLINE`` / ``HF_HOME``).
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import cv2
import numpy as np

from .coco import NUM_THING_CLASSES, category_from_contiguous, category_from_name
from .errors import MODELS_EXTRA_HINT, BackendUnavailableError
from .registry import Located
from .results import DepthMap, Segmentation, SegmentInfo, fill_from_nearest, upsample_labels

MASK_SIDE = 512  # Mask2Former label maps are computed at most this large, then upsampled


def require_torch() -> tuple[Any, Any]:
    """Import torch and transformers, or say how to get them."""
    missing = [m for m in ("torch", "transformers") if importlib.util.find_spec(m) is None]
    if missing:
        raise BackendUnavailableError(f"{' and '.join(missing)} not installed: {MODELS_EXTRA_HINT}")
    try:
        import torch
        import transformers
    except ImportError as exc:  # pragma: no cover - broken installs
        raise BackendUnavailableError(
            f"cannot import torch/transformers ({exc}): {MODELS_EXTRA_HINT}"
        ) from exc
    transformers.utils.logging.set_verbosity_error()
    transformers.utils.logging.disable_progress_bar()
    try:
        from huggingface_hub.utils import logging as hub_logging

        hub_logging.set_verbosity_error()  # no "Retrying in 1s" lines on stderr
    except ImportError:  # pragma: no cover
        pass
    return torch, transformers


def _hub_reachable(timeout: float = 3.0) -> bool:
    """Can the Hugging Face endpoint be reached at all? (Skipped behind a proxy.)"""
    import os
    import socket
    from urllib.parse import urlparse

    if any(os.environ.get(v) for v in ("HTTPS_PROXY", "https_proxy", "ALL_PROXY", "all_proxy")):
        return True
    host = urlparse(os.environ.get("HF_ENDPOINT", "https://huggingface.co")).hostname
    try:
        with socket.create_connection((host or "huggingface.co", 443), timeout=timeout):
            return True
    except OSError:
        return False


def resolve_device(device: str) -> str:
    """``auto`` -> cuda, else mps, else cpu; an explicit device must be available."""
    torch, _ = require_torch()
    cuda = torch.cuda.is_available()
    mps = bool(getattr(torch.backends, "mps", None)) and torch.backends.mps.is_available()
    if device == "auto":
        return "cuda" if cuda else "mps" if mps else "cpu"
    if device == "cuda" and not cuda:
        raise BackendUnavailableError("--device cuda: torch sees no CUDA device (use --device cpu)")
    if device == "mps" and not mps:
        raise BackendUnavailableError("--device mps: torch has no MPS device (use --device cpu)")
    return device


def _processor_kwargs() -> dict[str, Any]:
    # Without torchvision, ask for the PIL image processors directly (no fallback warning).
    return {} if importlib.util.find_spec("torchvision") else {"backend": "pil"}


def _load_error(loc: Located, exc: Exception) -> BackendUnavailableError:
    what = loc.load_from
    hint = (
        f"python -m ldcore.perception models fetch {loc.spec.name}"
        if loc.spec is not None
        else "check the folder holds a save_pretrained model"
    )
    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return BackendUnavailableError(f"cannot load {what}: {first} (fix: {hint})")


@lru_cache(maxsize=6)
def _load_pretrained(
    model_class: str, load_from: str, device: str, local_only: bool
) -> tuple[Any, Any]:
    """The image processor and the model (transformers' class ``model_class``) of a folder or
    hub id, on ``device``; cached for the process."""
    _, transformers = require_torch()
    kw = {"local_files_only": True} if local_only else {}
    processor = transformers.AutoImageProcessor.from_pretrained(
        load_from, **kw, **_processor_kwargs()
    )
    model = getattr(transformers, model_class).from_pretrained(load_from, **kw)
    model.to(device).eval()
    return processor, model


def _load_depth(load_from: str, device: str, local_only: bool) -> tuple[Any, Any]:
    return _load_pretrained("AutoModelForDepthEstimation", load_from, device, local_only)


def _load_mask2former(load_from: str, device: str, local_only: bool) -> tuple[Any, Any]:
    return _load_pretrained("Mask2FormerForUniversalSegmentation", load_from, device, local_only)


def _load(loader: Any, loc: Located, device: str) -> tuple[Any, Any]:
    if loc.path is None and not _hub_reachable():
        fix = f"models fetch {loc.spec.name}" if loc.spec is not None else "models fetch"
        raise BackendUnavailableError(
            f"{loc.ref} is not present locally and huggingface.co cannot be reached: run "
            f"`python -m ldcore.perception {fix}` where there is internet, or copy the model "
            "folder into a models dir"
        )
    try:
        return loader(loc.load_from, device, loc.path is not None)
    except BackendUnavailableError:
        raise
    except Exception as exc:  # OSError, ValueError, hub errors ...
        raise _load_error(loc, exc) from exc


def prepare(backend: str, loc: Located, device: str) -> str:
    """Load (and cache) a backend's model before any work is done; returns the device."""
    dev = resolve_device(device)
    _load(_load_mask2former if backend == "mask2former" else _load_depth, loc, dev)
    return dev


def inverse_depth_to_contract(pred: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Relative inverse depth (bigger = nearer) at any size -> contract-1 depth at ``size``.

    Resized bicubically to ``size`` = (width, height), then normalised between its 0.5 and
    99.5 percentiles to [0, 1]: 1 = nearest, 0 = farthest.
    """
    a: np.ndarray = np.asarray(pred, dtype=np.float32)
    a = np.where(
        np.isfinite(a), a, np.nanmedian(a[np.isfinite(a)]) if np.isfinite(a).any() else 0.0
    )
    w, h = size
    if a.shape != (h, w):
        a = cv2.resize(a.astype(np.float32), (w, h), interpolation=cv2.INTER_CUBIC)
    lo, hi = (float(v) for v in np.percentile(a, [0.5, 99.5]))
    if hi - lo < 1e-12:
        return np.full((h, w), 0.5, dtype=np.float32)
    return np.clip((a - lo) / (hi - lo), 0.0, 1.0).astype(np.float32)


@dataclass
class _Forward:
    """One forward pass of a loaded model on a photo."""

    model: Any
    inputs: Any  # the processor's output (pixel_values, pixel_mask, ...)
    pixel_values: Any  # the network input, on the device
    out: Any  # the model's output
    device: str


def _forward(loader: Any, loc: Located, device: str, rgb: np.ndarray) -> _Forward:
    """Load (cached) the model ``loader`` gives for ``loc``, preprocess ``rgb`` and run it."""
    torch, _ = require_torch()
    dev = resolve_device(device)
    processor, model = _load(loader, loc, dev)
    inputs = processor(images=rgb, return_tensors="pt")
    pixel_values = inputs["pixel_values"].to(dev)
    with torch.inference_mode():
        out = model(pixel_values=pixel_values)
    return _Forward(model, inputs, pixel_values, out, dev)


def hf_depth(rgb: np.ndarray, loc: Located, device: str, backend: str) -> DepthMap:
    """Monocular depth with a transformers depth model (DPT / Depth Anything)."""
    run = _forward(_load_depth, loc, device, rgb)
    pixel_values, model, dev = run.pixel_values, run.model, run.device
    pred = run.out.predicted_depth
    if pred.ndim == 4:
        pred = pred[:, 0]
    raw = pred[0].float().cpu().numpy()
    h, w = rgb.shape[:2]
    depth = inverse_depth_to_contract(raw, (w, h))
    info = {
        "input_size": list(pixel_values.shape[-2:][::-1]),
        "output": "relative inverse depth, normalised between its 0.5/99.5 percentiles",
        "architecture": type(model).__name__,
        "device": dev,
    }
    return DepthMap(depth, backend, loc.spec.name if loc.spec else loc.ref, info)


def _label_category(
    label_id: int, id2label: dict[int, str], num_labels: int
) -> tuple[int, bool, str]:
    """(COCO category id or -1, isthing, name) of a model's label id."""
    name = id2label.get(label_id, str(label_id))
    cat = category_from_name(name)
    if cat is None and num_labels == 133:
        cat = category_from_contiguous(label_id)
    if cat is not None:
        return cat[0], bool(cat[2]), cat[1]
    return -1, label_id < NUM_THING_CLASSES, name


def panoptic_from_queries(
    class_logits: np.ndarray,
    mask_logits: np.ndarray,
    id2label: dict[int, str],
    *,
    threshold: float = 0.5,
    mask_threshold: float = 0.5,
    overlap_mask_area_threshold: float = 0.8,
) -> tuple[np.ndarray, list[SegmentInfo]]:
    """Mask2Former query outputs -> (label map, segments), one entry per segment id.

    ``class_logits`` (Q, C+1) with the last column "no object"; ``mask_logits`` (Q, h, w) at
    the resolution the label map is wanted in. Follows Mask2Former's own panoptic inference
    (score-weighted mask argmax, a pixel kept only where the winning mask is >= the mask
    threshold, the overlap test, stuff of one class fused into one segment). transformers'
    ``post_process_panoptic_segmentation`` differs in two ways avoided here: it drops the
    mask-threshold test (so no pixel is ever unlabeled), and after a fused stuff segment it
    can hand a new segment the id of an earlier one. Unclaimed pixels get label 0.
    """
    num_labels = class_logits.shape[-1] - 1
    z = class_logits - class_logits.max(-1, keepdims=True)
    probs = np.exp(z)
    probs /= probs.sum(-1, keepdims=True)
    labels = probs.argmax(-1)
    scores = probs.max(-1)
    keep = (labels != num_labels) & (scores > threshold)
    h, w = mask_logits.shape[-2:]
    seg = np.zeros((h, w), dtype=np.int32)
    segments: list[SegmentInfo] = []
    if not keep.any():
        return seg, segments
    mprob = 1.0 / (1.0 + np.exp(-mask_logits[keep].astype(np.float32)))
    lab_k, sc_k = labels[keep], scores[keep]
    weighted = mprob * sc_k[:, None, None]
    owner = weighted.argmax(0)
    stuff_ids: dict[int, int] = {}
    next_id = 0
    for k in range(lab_k.shape[0]):
        won = owner == k
        above = mprob[k] >= mask_threshold
        area = int(won.sum())
        original = int(above.sum())
        mask_k = won & above
        if area == 0 or original == 0 or not mask_k.any():
            continue
        if area / original < overlap_mask_area_threshold:
            continue
        label = int(lab_k[k])
        cat, isthing, name = _label_category(label, id2label, num_labels)
        if not isthing and label in stuff_ids:
            sid = stuff_ids[label]
            seg[mask_k] = sid
            for s in segments:  # a fused segment keeps the best score of its parts
                if s.id == sid:
                    s.score = max(s.score, float(sc_k[k]))
            continue
        next_id += 1
        seg[mask_k] = next_id
        segments.append(SegmentInfo(next_id, isthing, cat, float(sc_k[k]), name))
        if not isthing:
            stuff_ids[label] = next_id
    return seg, segments


def mask2former_segment(
    rgb: np.ndarray,
    loc: Located,
    device: str,
    *,
    threshold: float = 0.8,
    mask_threshold: float = 0.5,
    overlap_mask_area_threshold: float = 0.8,
) -> Segmentation:
    """COCO panoptic segmentation with Mask2Former.

    The thresholds are Mask2Former's own panoptic test settings (object score 0.8, overlap
    0.8); pixels no kept segment claims become one "unlabeled" stuff segment.
    """
    torch, _ = require_torch()
    run = _forward(_load_mask2former, loc, device, rgb)
    inputs, out, model, dev = run.inputs, run.out, run.model, run.device
    ph, pw = run.pixel_values.shape[-2:]
    # Valid (unpadded) part of the network input.
    vh, vw = ph, pw
    if "pixel_mask" in inputs:
        pm = inputs["pixel_mask"][0].cpu().numpy().astype(bool)
        rows, cols = np.flatnonzero(pm.any(1)), np.flatnonzero(pm.any(0))
        if rows.size and cols.size:
            vh, vw = int(rows[-1]) + 1, int(cols[-1]) + 1
    class_logits_t = out.class_queries_logits[0].float()
    probs = class_logits_t.softmax(-1)
    scores, labels = probs.max(-1)
    keep = (labels != probs.shape[-1] - 1) & (scores > threshold)
    class_logits = class_logits_t[keep].cpu().numpy()
    mask_logits = out.masks_queries_logits[0].float()[keep]  # (K, ph/4, pw/4)
    mh, mw = mask_logits.shape[-2:]
    # Crop the padding away, then work at <= MASK_SIDE px (the label map is upsampled later).
    ch, cw = max(1, round(mh * vh / ph)), max(1, round(mw * vw / pw))
    s = min(1.0, MASK_SIDE / float(max(vh, vw)))
    th, tw = max(1, round(vh * s)), max(1, round(vw * s))
    if mask_logits.shape[0]:
        masks = torch.nn.functional.interpolate(
            mask_logits[None, :, :ch, :cw], size=(th, tw), mode="bilinear", align_corners=False
        )[0]
        masks_np = masks.cpu().numpy()
    else:
        masks_np = np.zeros((0, th, tw), dtype=np.float32)
    id2label = {int(k): str(v) for k, v in model.config.id2label.items()}
    small, segments = panoptic_from_queries(
        class_logits,
        masks_np,
        id2label,
        threshold=threshold,
        mask_threshold=mask_threshold,
        overlap_mask_area_threshold=overlap_mask_area_threshold,
    )
    h, w = rgb.shape[:2]
    panoptic, segments, unlabeled = finish_panoptic(small, segments, (w, h))
    info = {
        "input_size": [int(pw), int(ph)],
        "threshold": threshold,
        "queries": int(out.class_queries_logits.shape[1]),
        "queries_kept": int(class_logits.shape[0]),
        "unlabeled_fraction": round(unlabeled, 4),
        "device": dev,
    }
    warnings = []
    if not any(s.name != "unlabeled" for s in segments):
        warnings.append("mask2former: no segment above the score threshold; one stuff segment")
    return Segmentation(
        panoptic, segments, "mask2former", loc.spec.name if loc.spec else loc.ref, info, warnings
    )


def finish_panoptic(
    small: np.ndarray, segments: list[SegmentInfo], size: tuple[int, int]
) -> tuple[np.ndarray, list[SegmentInfo], float]:
    """Upsample a label map to ``size`` and fold label-0 pixels into an "unlabeled" stuff
    segment of its own (unless they are slivers, which take the nearest label)."""
    w, h = size
    panoptic = upsample_labels(small, (w, h))
    zero = panoptic == 0
    frac = float(zero.mean())
    if zero.any():
        if frac < 0.001 and not zero.all():
            panoptic = fill_from_nearest(panoptic, zero)
        else:
            uid = max((s.id for s in segments), default=0) + 1
            panoptic[zero] = uid
            segments = segments + [SegmentInfo(uid, False, -1, 1.0, "unlabeled")]
    present = set(np.unique(panoptic).tolist())
    segments = [s for s in segments if s.id in present]
    return panoptic.astype(np.int32), segments, frac
