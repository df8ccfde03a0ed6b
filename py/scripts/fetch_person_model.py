#!/usr/bin/env python3
"""Extract MediaPipe's selfie-segmentation model for the ``person`` backend.

Runs ``pip download --no-deps mediapipe==0.10.21`` into a temporary folder (a wheel for
this platform, else any manylinux x86_64 wheel: the .tflite inside is the same), extracts
only ``mediapipe/modules/selfie_segmentation/selfie_segmentation.tflite`` and writes it to

    DEST/selfie_segmentation.tflite

with DEST = ``--dest``, else ``$LD_MODELS_DIR/person`` (its first folder), else
``~/.cache/layered-depth/models/person``. mediapipe is never installed. Then checks that
OpenCV loads the model and runs it on a 256x256 input.

Same as ``python -m ldcore.perception models fetch person``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

try:
    from ldcore.perception.registry import fetch_person_model, models_dirs
except ImportError:  # run from a source checkout, the sidecar not installed
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "perception" / "src"))
    from ldcore.perception.registry import fetch_person_model, models_dirs


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--dest", type=Path, help="folder to write selfie_segmentation.tflite into")
    ap.add_argument("--no-check", action="store_true", help="skip the OpenCV load/run check")
    args = ap.parse_args()
    dest = args.dest or models_dirs()[0] / "person"
    try:
        path = fetch_person_model(dest)
    except Exception as exc:  # noqa: BLE001 - report any failure in one line
        print(f"fetch_person_model: error: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {path} ({path.stat().st_size} bytes)")
    if not args.no_check:
        import cv2
        import numpy as np

        net = cv2.dnn.readNetFromTFLite(str(path))
        net.setInput(np.zeros((1, 3, 256, 256), np.float32))
        out = net.forward()
        print(f"cv2 {cv2.__version__}: readNetFromTFLite ok, output {tuple(out.shape)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
