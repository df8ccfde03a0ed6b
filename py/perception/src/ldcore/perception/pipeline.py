"""Photo -> :class:`PerceivedScene`: backend choice (``auto``), running, smoothing, metadata."""

from __future__ import annotations

import importlib.util
import os
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from . import registry
from .classic import classic_depth, classic_segment
from .coco import category_name
from .errors import BackendUnavailableError, BadInputError
from .loading import DEFAULT_MAX_SIDE, LoadedImage, load_image, prepare_array
from .results import DepthMap, Segmentation
from .scene import SCENE_VERSION, PerceivedScene, save_scene

SEG_BACKENDS = ("auto", "classic", "person", "mask2former", "detectron2")
DEPTH_BACKENDS = ("auto", "classic", "midas", "depth-anything")
DEVICES = ("auto", "cpu", "cuda", "mps")
# auto preference, best first
SEG_AUTO_ORDER = ("mask2former", "detectron2", "person", "classic")
DEPTH_AUTO_ORDER = ("depth-anything", "midas", "classic")
# backends that need the models extra (torch + transformers)
TORCH_BACKENDS = ("mask2former", "detectron2", "midas", "depth-anything")
# Gaussian smoothing of the depth map: sigma as a fraction of the longer image side.
DEFAULT_SIGMA_FRAC = 0.005
GENERATOR = "ldcore.perception"


@dataclass
class Choice:
    backend: str
    located: registry.Located | None
    reasons: list[str] = field(default_factory=list)


def _torch_present() -> bool:
    return all(importlib.util.find_spec(m) is not None for m in ("torch", "transformers"))


def choose_seg(requested: str, model: str | None, models_dir: str | None) -> Choice:
    """Pick the segmentation backend; ``auto`` takes the best one usable offline."""
    if requested not in SEG_BACKENDS:
        raise BadInputError(f"--seg must be one of {', '.join(SEG_BACKENDS)}, got {requested!r}")
    if requested != "auto":
        if requested == "classic":
            return Choice("classic", None)
        if requested == "detectron2" and importlib.util.find_spec("detectron2") is None:
            raise BackendUnavailableError(registry.DETECTRON2_HINT)
        if requested in ("mask2former", "detectron2"):
            _require_models_extra(requested)
        loc = registry.locate(requested, model, models_dir)
        if requested == "person" and loc is None:
            raise BackendUnavailableError(
                registry.missing_weights_message("person", model, models_dir)
            )
        if requested == "mask2former" and loc is None:
            loc = _hub_located("mask2former", model, models_dir)
        return Choice(requested, loc)

    return _choose_auto("seg", SEG_AUTO_ORDER, model, models_dir)


def choose_depth(requested: str, model: str | None, models_dir: str | None) -> Choice:
    if requested not in DEPTH_BACKENDS:
        raise BadInputError(
            f"--depth must be one of {', '.join(DEPTH_BACKENDS)}, got {requested!r}"
        )
    if requested != "auto":
        if requested == "classic":
            return Choice("classic", None)
        _require_models_extra(requested)
        loc = registry.locate(requested, model, models_dir)
        return Choice(requested, loc or _hub_located(requested, model, models_dir))
    return _choose_auto("depth", DEPTH_AUTO_ORDER, model, models_dir)


def _choose_auto(
    kind: str, order: tuple[str, ...], model: str | None, models_dir: str | None
) -> Choice:
    """``auto``: the first backend of ``order`` whose packages and weights are here (the
    last, ``classic``, always is); the reasons the better ones were passed over."""
    if model is not None and _model_backend(model) is None:
        raise BadInputError(f"--{kind}-model {model}: give the backend too (--{kind} ...)")
    reasons: list[str] = []
    for cand in order:
        if cand == "classic":
            return Choice("classic", None, reasons)
        if cand in TORCH_BACKENDS and not _torch_present():
            reasons.append(f"{cand}: torch/transformers not installed")
            continue
        if cand == "detectron2" and importlib.util.find_spec("detectron2") is None:
            reasons.append("detectron2: not installed")
            continue
        loc = registry.locate(cand, model if cand == _model_backend(model) else None, models_dir)
        if loc is None:
            reasons.append(f"{cand}: no local weights")
            continue
        return Choice(cand, loc, reasons)
    raise AssertionError("unreachable: every order ends with classic")


def _model_backend(model: str | None) -> str | None:
    if model is None:
        return None
    spec = registry.BY_NAME.get(model) or registry.BY_SOURCE.get(model)
    return spec.backend if spec else None


def _require_models_extra(backend: str) -> None:
    if not _torch_present():
        from .errors import MODELS_EXTRA_HINT

        missing = [m for m in ("torch", "transformers") if importlib.util.find_spec(m) is None]
        raise BackendUnavailableError(
            f"--{'depth' if backend in ('midas', 'depth-anything') else 'seg'} {backend} needs "
            f"{' and '.join(missing)}: {MODELS_EXTRA_HINT}"
        )


def _hub_located(backend: str, model: str | None, models_dir: str | None) -> registry.Located:
    """An explicit transformers backend without local weights: load from the hub."""
    spec = registry.BY_NAME.get(model or "") or registry.BY_SOURCE.get(model or "")
    if spec is None and model is None:
        spec = registry.default_model(backend)
    ref = spec.source if spec is not None else str(model)
    if os.environ.get("HF_HUB_OFFLINE", "").strip().lower() in ("1", "true", "yes", "on"):
        raise BackendUnavailableError(
            registry.missing_weights_message(backend, model, models_dir)
            + " (HF_HUB_OFFLINE is set, so nothing is downloaded)"
        )
    return registry.Located(spec, ref, None, "hub")


def prepare_backends(seg_choice: Choice, depth_choice: Choice, device: str) -> None:
    """Load every model the chosen backends need (cached for the process)."""
    for choice in (seg_choice, depth_choice):
        if choice.backend in ("mask2former", "midas", "depth-anything"):
            from .hf import prepare

            assert choice.located is not None
            prepare(choice.backend, choice.located, device)
        elif choice.backend == "person":
            from .person import _load_net

            assert choice.located is not None and choice.located.path is not None
            _load_net(str(choice.located.path))


def run_segmentation(
    rgb: np.ndarray, choice: Choice, *, model: str | None, device: str, models_dir: str | None
) -> Segmentation:
    b = choice.backend
    if b == "classic":
        return classic_segment(rgb)
    if b == "person":
        from .person import person_segment

        assert choice.located is not None and choice.located.path is not None
        return person_segment(rgb, choice.located.path)
    if b == "mask2former":
        from .hf import mask2former_segment, require_torch

        require_torch()
        assert choice.located is not None
        return mask2former_segment(rgb, choice.located, device)
    if b == "detectron2":
        from .d2 import detectron2_segment

        return detectron2_segment(rgb, choice.located, device)
    raise BadInputError(f"unknown segmentation backend {b!r}")


def run_depth(
    rgb: np.ndarray, seg: Segmentation, choice: Choice, *, model: str | None, device: str
) -> DepthMap:
    b = choice.backend
    if b == "classic":
        far = {s.id for s in seg.segments if s.name == "backdrop" or s.category == 187}
        return classic_depth(rgb, seg.panoptic, {s.id: s.isthing for s in seg.segments}, far=far)
    from .hf import hf_depth, require_torch

    require_torch()
    assert choice.located is not None
    return hf_depth(rgb, choice.located, device, b)


def smooth_depth(depth: np.ndarray, sigma_px: float) -> np.ndarray:
    """Gaussian smoothing (the paper smooths MiDaS's depth), renormalised to [0, 1]."""
    d: np.ndarray = depth.astype(np.float32)
    if sigma_px > 0:
        d = cv2.GaussianBlur(d, (0, 0), sigmaX=sigma_px, borderType=cv2.BORDER_REPLICATE)
    lo, hi = float(d.min()), float(d.max())
    if hi - lo > 1e-9:
        d = (d - lo) / (hi - lo)
    else:
        d = np.full_like(d, 0.5)
    return np.clip(np.nan_to_num(d, nan=0.5), 0.0, 1.0).astype(np.float32)


def library_versions() -> dict[str, str]:
    """Versions of the libraries in play (torch / transformers only if already imported)."""
    from importlib import metadata

    out = {"python": platform.python_version(), "numpy": np.__version__, "opencv": cv2.__version__}
    for dist, mod in (
        ("pillow", "PIL"),
        ("torch", "torch"),
        ("transformers", "transformers"),
        ("detectron2", "detectron2"),
    ):
        if mod in ("torch", "transformers", "detectron2") and mod not in sys.modules:
            continue
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            mod_obj = sys.modules.get(mod)
            if mod_obj is not None and hasattr(mod_obj, "__version__"):
                out[dist] = str(mod_obj.__version__)
    return out


def _model_meta(backend: str, loc: registry.Located | None, name: str | None) -> dict[str, Any]:
    spec = loc.spec if loc is not None else None
    return {
        "backend": backend,
        "model": name,
        "model_id": spec.source if spec else (loc.ref if loc else None),
        "licence": spec.licence
        if spec
        else ("none (no weights)" if backend == "classic" else "unknown"),
        "weights": str(loc.path)
        if loc is not None and loc.path is not None
        else (loc.ref if loc is not None else None),
        "weights_from": loc.where if loc is not None else None,
    }


def _licence_warnings(loc: registry.Located | None) -> list[str]:
    if loc is not None and loc.spec is not None and not loc.spec.commercial_use:
        return [f"{loc.spec.name} is licensed {loc.spec.licence}"]
    return []


def perceive(
    image: str | os.PathLike[str] | np.ndarray | LoadedImage,
    *,
    seg: str = "auto",
    depth: str = "auto",
    seg_model: str | None = None,
    depth_model: str | None = None,
    models_dir: str | os.PathLike[str] | None = None,
    device: str = "auto",
    depth_sigma: float | None = None,
    max_side: int = DEFAULT_MAX_SIDE,
    progress: Callable[[str], None] | None = None,
) -> PerceivedScene:
    """Segment and estimate depth for one photo; returns its :class:`PerceivedScene`.

    ``image`` is a path, an RGB array (H,W), (H,W,3) or (H,W,4), or a :class:`LoadedImage`.
    ``depth_sigma`` is the Gaussian smoothing of the depth in pixels (default: 0.5 % of the
    longer side). Raises :class:`BadInputError` / :class:`BackendUnavailableError`.
    """
    if device not in DEVICES:
        raise BadInputError(f"--device must be one of {', '.join(DEVICES)}, got {device!r}")
    if depth_sigma is not None and (not np.isfinite(depth_sigma) or depth_sigma < 0):
        raise BadInputError(f"--depth-sigma must be a number >= 0, got {depth_sigma}")
    mdir = os.fspath(models_dir) if models_dir is not None else None
    say = progress or (lambda _msg: None)
    t0 = time.perf_counter()
    timings: dict[str, float] = {}

    seg_choice = choose_seg(seg, seg_model, mdir)
    depth_choice = choose_depth(depth, depth_model, mdir)
    timings["select"] = time.perf_counter() - t0
    # Load the models first: a missing or broken model fails before any work is done.
    t = time.perf_counter()
    prepare_backends(seg_choice, depth_choice, device)
    timings["model_load"] = time.perf_counter() - t

    t = time.perf_counter()
    if isinstance(image, LoadedImage):
        loaded = image
    elif isinstance(image, np.ndarray):
        loaded = prepare_array(image, max_side=max_side)
    else:
        loaded = load_image(image, max_side=max_side)
    timings["load"] = time.perf_counter() - t
    rgb = loaded.rgb
    h, w = rgb.shape[:2]
    auto_notes: list[str] = []
    if seg == "auto":
        why = "; ".join(seg_choice.reasons)
        auto_notes.append(f"seg auto -> {seg_choice.backend}" + (f" ({why})" if why else ""))
    if depth == "auto":
        why = "; ".join(depth_choice.reasons)
        auto_notes.append(f"depth auto -> {depth_choice.backend}" + (f" ({why})" if why else ""))

    say(f"segmentation: {seg_choice.backend}")
    t = time.perf_counter()
    segmentation = run_segmentation(
        rgb, seg_choice, model=seg_model, device=device, models_dir=mdir
    )
    timings["segmentation"] = time.perf_counter() - t
    if not segmentation.segments:
        raise BackendUnavailableError(f"{seg_choice.backend} produced no segment")

    say(f"depth: {depth_choice.backend}")
    t = time.perf_counter()
    depth_map = run_depth(rgb, segmentation, depth_choice, model=depth_model, device=device)
    timings["depth"] = time.perf_counter() - t

    sigma = (
        float(depth_sigma) if depth_sigma is not None else round(DEFAULT_SIGMA_FRAC * max(h, w), 3)
    )
    t = time.perf_counter()
    depth_arr = smooth_depth(depth_map.depth, sigma)
    timings["smoothing"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    segs = segmentation.segments
    ids = np.array([s.id for s in segs], dtype=np.int32)
    categories: dict[str, dict[str, Any]] = {}
    for s in segs:
        if s.category >= 0:
            categories[str(s.category)] = {
                "name": category_name(s.category) or s.name,
                "isthing": bool(s.isthing),
            }
    warnings = list(loaded.warnings) + segmentation.warnings + depth_map.warnings
    warnings += _licence_warnings(seg_choice.located) + _licence_warnings(depth_choice.located)
    seg_loc = seg_choice.located
    depth_loc = depth_choice.located
    device_used = segmentation.info.get("device") or depth_map.info.get("device") or "cpu"
    meta: dict[str, Any] = {
        "scene_version": SCENE_VERSION,
        "generator": GENERATOR,
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "source": {
            "file": os.path.basename(loaded.source) if loaded.source else None,
            "size": list(loaded.source_size),
            "mode": loaded.source_mode,
            "size_used": [w, h],
        },
        "segmentation": {
            **_model_meta(segmentation.backend, seg_loc, segmentation.model),
            "requested": seg,
            "info": segmentation.info,
        },
        "depth": {
            **_model_meta(depth_map.backend, depth_loc, depth_map.model),
            "requested": depth,
            "direction": "1 = nearest, 0 = farthest",
            "smoothing": "gaussian",
            "sigma_px": sigma,
            "info": depth_map.info,
        },
        "category_id_space": "coco-panoptic",
        "categories": categories,
        "segment_names": {str(s.id): s.name for s in segs},
        "device": device_used,
        "auto": auto_notes,
        "warnings": warnings,
        "timings_s": {k: round(v, 4) for k, v in timings.items()},
        "versions": library_versions(),
    }
    return PerceivedScene(
        image=np.ascontiguousarray(rgb),
        depth=depth_arr,
        panoptic=np.ascontiguousarray(segmentation.panoptic.astype(np.int32)),
        segment_id=ids,
        segment_isthing=np.array([1 if s.isthing else 0 for s in segs], dtype=np.uint8),
        segment_category=np.array([s.category for s in segs], dtype=np.int32),
        segment_score=np.array([min(max(s.score, 0.0), 1.0) for s in segs], dtype=np.float32),
        meta=meta,
    )


def summary(scene: PerceivedScene, output: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The one-line JSON summary the command line prints with ``--json``."""
    m = scene.meta
    return {
        "ok": True,
        "scene": os.fspath(output) if output is not None else None,
        "size": [scene.width, scene.height],
        "source_size": m["source"]["size"],
        "seg": {
            "backend": m["segmentation"]["backend"],
            "model": m["segmentation"]["model"],
            "segments": scene.num_segments,
            "things": int(scene.segment_isthing.sum()),
        },
        "depth": {
            "backend": m["depth"]["backend"],
            "model": m["depth"]["model"],
            "sigma_px": m["depth"]["sigma_px"],
        },
        "device": m["device"],
        "auto": m["auto"],
        "warnings": m["warnings"],
        "timings_s": m["timings_s"],
    }


def run(
    photo: str | os.PathLike[str] | np.ndarray,
    output: str | os.PathLike[str],
    **kwargs: Any,
) -> dict[str, Any]:
    """:func:`perceive` + write ``output`` atomically; returns the JSON summary."""
    out = Path(output)
    if out.exists() and out.is_dir():
        raise BadInputError(f"output {out} is a folder, not a file")
    scene = perceive(photo, **kwargs)
    t = time.perf_counter()
    save_scene(out, scene)
    scene.meta["timings_s"]["write"] = round(time.perf_counter() - t, 4)
    return summary(scene, out)
