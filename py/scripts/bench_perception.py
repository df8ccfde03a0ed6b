#!/usr/bin/env python3
"""Benchmark of the perception backends; prints medians (and ``--json`` a JSON line).

* classic segmentation + classic depth on 512x512 photos (target: <= 1.0 s)
* the person model (MediaPipe selfie segmentation via cv2.dnn; target: <= 100 ms)
* Depth Anything V2 Small, DPT-Hybrid (MiDaS v3) and Mask2Former Swin-T (COCO panoptic) on
  the CPU, built from hand-written copies of the released configs (py/tests/support/models.py)
  with *random weights of the real size* (the time does not depend on the weights; nothing is
  downloaded)

Usage: ``.venv/bin/python py/scripts/bench_perception.py [--repeat 7] [--no-models]`` (the
test environment: ``make venv-test``; ``make bench`` runs it).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from ldcore.perception.errors import MODELS_EXTRA_HINT

# The model builders are shared with the tests (py/tests/support/models.py).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support import models  # noqa: E402


def median_time(fn: Callable[[], Any], repeat: int, warmup: int = 1) -> tuple[float, list[float]]:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), times


def photos_512() -> dict[str, np.ndarray]:
    from skimage import data

    out = {"astronaut": data.astronaut()}
    for name in ("coffee", "chelsea"):
        img = getattr(data, name)()
        out[name] = cv2.resize(img, (512, 512), interpolation=cv2.INTER_AREA)
    return out


def bench_classic(repeat: int) -> dict[str, Any]:
    from ldcore.perception.classic import classic_depth, classic_segment
    from ldcore.perception.pipeline import smooth_depth

    res: dict[str, Any] = {}
    for name, img in photos_512().items():
        seg_holder: dict[str, Any] = {}

        def seg_only(img: np.ndarray = img, holder: dict[str, Any] = seg_holder) -> None:
            holder["seg"] = classic_segment(img)

        def both(img: np.ndarray = img) -> None:
            seg = classic_segment(img)
            d = classic_depth(img, seg.panoptic, {s.id: s.isthing for s in seg.segments})
            smooth_depth(d.depth, 2.56)

        t_seg, _ = median_time(seg_only, repeat)
        t_both, _ = median_time(both, repeat)
        res[name] = {
            "seg_s": round(t_seg, 4),
            "seg_depth_s": round(t_both, 4),
            "segments": len(seg_holder["seg"].segments),
        }
    return res


def bench_person(repeat: int) -> dict[str, Any]:
    from ldcore.perception import registry
    from ldcore.perception.person import _load_net, person_probability, person_segment

    loc = registry.locate("person", None)
    if loc is None or loc.path is None:
        return {
            "skipped": "person model not present: python -m ldcore.perception models fetch person"
        }
    img = photos_512()["astronaut"]
    path = loc.path
    net = _load_net(str(path))
    blob = cv2.dnn.blobFromImage(np.zeros((256, 256, 3), np.float32))

    def forward() -> None:
        net.setInput(blob)
        net.forward()

    t_fwd, _ = median_time(forward, max(repeat, 20), warmup=3)
    t_prob, _ = median_time(lambda: person_probability(img, path), max(repeat, 20), warmup=3)
    t_seg, _ = median_time(lambda: person_segment(img, path), repeat)
    return {
        "model_forward_256_s": round(t_fwd, 4),
        "person_mask_512_s": round(t_prob, 4),
        "person_backend_512_s": round(t_seg, 4),
    }


def bench_models(repeat: int) -> dict[str, Any]:
    import torch

    torch.manual_seed(0)
    img = photos_512()["astronaut"]
    res: dict[str, Any] = {"torch_threads": torch.get_num_threads(), "device": "cpu"}

    def run(model: Any, proc: Any, label: str) -> None:
        params = sum(p.numel() for p in model.parameters()) / 1e6
        pv = proc(images=img, return_tensors="pt")["pixel_values"]

        def fwd() -> None:
            with torch.inference_mode():
                model(pixel_values=pv)

        t, times = median_time(fwd, repeat)
        t_pre, _ = median_time(lambda: proc(images=img, return_tensors="pt"), repeat)
        res[label] = {
            "params_M": round(params, 1),
            "input": list(pv.shape[-2:][::-1]),
            "forward_s": round(t, 3),
            "forward_min_s": round(min(times), 3),
            "preprocess_s": round(t_pre, 3),
        }

    run(
        models.depth_anything_v2_small(),
        models.depth_anything_processor(518),
        "depth_anything_v2_small",
    )
    run(models.dpt_hybrid_midas(), models.midas_processor(384), "dpt_hybrid_midas")
    m2f = models.mask2former_swin_tiny()
    for short in (384, 800):
        run(m2f, models.mask2former_processor(short, 1333), f"mask2former_swin_tiny_{short}")
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--model-repeat", type=int, default=5, help="runs per torch model")
    ap.add_argument("--no-models", action="store_true", help="skip the torch models")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    os.environ.setdefault("TRANSFORMERS_VERBOSITY", "error")
    out: dict[str, Any] = {
        "cpu_count": os.cpu_count(),
        "opencv": cv2.__version__,
        "repeat": args.repeat,
        "model_repeat": args.model_repeat,
        "load_average_1min": round(os.getloadavg()[0], 2),
    }
    out["classic_512"] = bench_classic(args.repeat)
    out["person"] = bench_person(args.repeat)
    if not args.no_models:
        try:
            out["models_random_weights"] = bench_models(args.model_repeat)
        except ImportError as exc:
            out["models_random_weights"] = {"skipped": f"{exc} ({MODELS_EXTRA_HINT})"}
    if args.json:
        print(json.dumps(out))
        return 0
    print(
        f"CPU cores: {out['cpu_count']}, OpenCV {out['opencv']}; medians of {args.repeat} runs",
        end="",
    )
    print(f" (load average at start {out['load_average_1min']}: other jobs skew the figures)")
    print("classic segmentation + depth, 512x512 (target <= 1.0 s):")
    for name, r in out["classic_512"].items():
        seg_ms, both_ms = r["seg_s"] * 1000, r["seg_depth_s"] * 1000
        print(f"  {name:10s} seg {seg_ms:6.0f} ms   seg+depth {both_ms:6.0f} ms", end="")
        print(f"   ({r['segments']} segments)")
    p = out["person"]
    if "skipped" in p:
        print(f"person: skipped ({p['skipped']})")
    else:
        fwd, mask = p["model_forward_256_s"] * 1000, p["person_mask_512_s"] * 1000
        whole = p["person_backend_512_s"] * 1000
        print(f"person model (target <= 100 ms): forward 256x256 {fwd:.1f} ms, ", end="")
        print(f"mask at 512x512 {mask:.1f} ms, whole person backend {whole:.0f} ms")
    m = out.get("models_random_weights")
    if m:
        if "skipped" in m:
            print(f"models: skipped ({m['skipped']})")
        else:
            print(f"torch CPU ({m['torch_threads']} threads), random weights of the real size:")
            for k, v in m.items():
                if isinstance(v, dict):
                    size = f"{v['input'][0]}x{v['input'][1]}"
                    print(f"  {k:28s} {v['params_M']:6.1f}M params  input {size:9s}", end="")
                    print(f"  forward median {v['forward_s']:.2f} s", end="")
                    print(
                        f" (min {v['forward_min_s']:.2f} s), preprocess {v['preprocess_s']:.3f} s"
                    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
