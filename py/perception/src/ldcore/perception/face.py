"""Faces: MediaPipe's BlazeFace short-range detector run by OpenCV's DNN module.

The 230 KB ``face_detection_short_range.tflite`` comes out of the mediapipe 0.10.21 wheel
(``python -m ldcore.perception models fetch face``); mediapipe itself is never installed.
``ld-cli eval`` / ``compare`` and ``ldcore.eval`` use it to find when a partial painting
shows the photo's face (the rule is ld-core's ``evaluation::face``).

The pre- and post-processing are MediaPipe's graph options (google-ai-edge/mediapipe):

* ``mediapipe/modules/face_detection/face_detection.pbtxt`` (ImageToTensorCalculator): the RGB
  image letterboxed (aspect ratio kept, black bars) into 128x128, values mapped to [-1, 1];
  ``mediapipe/calculators/tensor/image_to_tensor_converter_opencv.cc`` pads with 0 before the
  mapping, so the bars are -1.
* ``face_detection_short_range.pbtxt`` and ``calculators/tflite/ssd_anchors_calculator.cc``:
  896 anchors, strides 8 (16x16 cells, 2 anchors each) and 16 (8x8 cells, 6 anchors each),
  centres at the cells' middles, fixed size 1.
* ``calculators/tensor/tensors_to_detections_calculator.cc``: 16 values per anchor (box
  ``dx, dy, w, h`` then six keypoints, in 128 px units), linear decoding around the anchor,
  logits clipped to [-100, 100], sigmoid score, kept from 0.5.
* ``calculators/util/non_max_suppression_calculator.cc``: weighted NMS, IoU > 0.3, the
  score-weighted mean of the overlapping boxes with the top box's score.

cv2.dnn takes the input as NCHW, one image per forward pass: OpenCV 5.1 does run a batch of N,
but hands back each output head's anchors for all N images in turn (the graph's reshape folds
the batch into the anchor axis), and a batch is no faster per image (measured on 2 cores: 2.8 ms
an image at N = 1, 2.9 at 4, 3.1 at 16, 4.3 at 101). A second OpenCV thread is no faster either,
so the sidecar's ``face detect`` runs OpenCV on one thread (:func:`single_threaded`).
Faces narrower than about 12 % of the image's longer side are missed (the model is for faces
near the camera).

``face detect -`` reads the images from stdin as they are painted (:func:`read_frames`, the
frame format :data:`FRAME_HEADER`), so ``ld-cli eval`` streams its partial paintings while it
replays the plan.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any, BinaryIO

import cv2
import numpy as np

from . import ops, registry
from .errors import BackendUnavailableError, BadInputError

INPUT_SIZE = 128
MIN_SCORE = 0.5
NMS_IOU = 0.3
# (stride, anchors per cell) after merging the layers of equal stride (ssd_anchors_calculator).
ANCHOR_LAYERS = ((8, 2), (16, 6))

Box = tuple[float, float, float, float, float]  # x0, y0, x1, y1 (photo px), score

# A frame of ``face detect -``: this header (width and height in px, little-endian uint32),
# then height x width x 3 bytes of RGB, row-major. The stream ends where a header would start.
# ld-cli writes the same (crates/ld-cli/src/perception.rs, ``write_frame``).
FRAME_HEADER = struct.Struct("<II")
# Largest frame accepted (px): the Rust side's pixel budget is far below.
MAX_FRAME_PX = 1 << 28


def missing_model_message(models_dir: str | None = None) -> str:
    where = registry.models_dirs(models_dir)[0] / "face"
    return (
        f"no face detector weights: run `{registry.FACE_FETCH}` (needs internet) "
        f"or put {registry.FACE_FILE} in {where}"
    )


def model_path(models_dir: str | None = None) -> Path:
    """The detector's weights, or a :class:`BackendUnavailableError` naming the fetch."""
    found = registry.locate_face_model(models_dir)
    if found is None:
        raise BackendUnavailableError(missing_model_message(models_dir))
    return found


@lru_cache(maxsize=4)
def _load_net(path: str) -> Any:
    return ops.load_tflite(path, "face")


@lru_cache(maxsize=1)
def anchors() -> np.ndarray:
    """The 896 anchor centres (x, y) in [0, 1], in the model's output order."""
    out = []
    for stride, per_cell in ANCHOR_LAYERS:
        n = INPUT_SIZE // stride
        for y in range(n):
            for x in range(n):
                out.extend([((x + 0.5) / n, (y + 0.5) / n)] * per_cell)
    return np.asarray(out, dtype=np.float64)


def _letterbox(rgb: np.ndarray) -> tuple[np.ndarray, float, int, int]:
    """The NCHW [-1, 1] input, the scale and the pad offsets (x, y) in tensor px."""
    h, w = rgb.shape[:2]
    s = INPUT_SIZE / max(h, w)
    nw, nh = max(1, round(w * s)), max(1, round(h * s))
    small = cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_AREA)
    px, py = (INPUT_SIZE - nw) // 2, (INPUT_SIZE - nh) // 2
    x = np.full((INPUT_SIZE, INPUT_SIZE, 3), -1.0, dtype=np.float32)
    x[py : py + nh, px : px + nw] = small.astype(np.float32) * (2.0 / 255.0) - 1.0
    return x.transpose(2, 0, 1)[None], s, px, py


def _iou(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    x0 = np.maximum(box[0], others[:, 0])
    y0 = np.maximum(box[1], others[:, 1])
    x1 = np.minimum(box[2], others[:, 2])
    y1 = np.minimum(box[3], others[:, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area = (box[2] - box[0]) * (box[3] - box[1])
    areas = (others[:, 2] - others[:, 0]) * (others[:, 3] - others[:, 1])
    union = area + areas - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def weighted_nms(boxes: np.ndarray, scores: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """MediaPipe's weighted NMS: the top box and every box with IoU > 0.3 against it become
    their score-weighted mean, with the top score; repeat on the rest."""
    order = np.argsort(-scores, kind="stable")
    boxes, scores = boxes[order], scores[order]
    out = []
    while len(scores):
        ious = _iou(boxes[0], boxes)
        group = ious > NMS_IOU
        group[0] = True
        wts = scores[group]
        mean = (boxes[group] * wts[:, None]).sum(axis=0) / wts.sum()
        out.append((mean, float(scores[0])))
        boxes, scores = boxes[~group], scores[~group]
    return out


def detect_faces(rgb: np.ndarray, model: str | Path | None = None) -> list[Box]:
    """Faces in ``rgb`` (H x W x 3 uint8, RGB), best first: ``(x0, y0, x1, y1, score)`` in
    the image's pixels. ``model``: the .tflite (default: found in the models dirs)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.shape[0] < 1 or rgb.shape[1] < 1:
        raise BadInputError(f"detect_faces needs an H x W x 3 image, got shape {rgb.shape}")
    net = _load_net(str(model if model is not None else model_path()))
    blob, s, px, py = _letterbox(np.ascontiguousarray(rgb, dtype=np.uint8))
    net.setInput(blob)
    reg, logit = net.forward(["regressors", "classificators"])
    reg = np.asarray(reg, dtype=np.float64).reshape(-1, 16)
    logit = np.clip(np.asarray(logit, dtype=np.float64).reshape(-1), -100.0, 100.0)
    score = 1.0 / (1.0 + np.exp(-logit))
    keep = score >= MIN_SCORE
    if not keep.any():
        return []
    a = anchors()[keep]
    r = reg[keep]
    cx, cy = r[:, 0] / INPUT_SIZE + a[:, 0], r[:, 1] / INPUT_SIZE + a[:, 1]
    w, h = r[:, 2] / INPUT_SIZE, r[:, 3] / INPUT_SIZE
    boxes = np.stack([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2], axis=1)
    out: list[Box] = []
    for box, sc in weighted_nms(boxes, score[keep]):
        x = (box[[0, 2]] * INPUT_SIZE - px) / s
        y = (box[[1, 3]] * INPUT_SIZE - py) / s
        out.append((float(x[0]), float(y[0]), float(x[1]), float(y[1]), sc))
    return out


def detect_many(images: Any, model: str | Path | None = None) -> list[list[Box]]:
    """:func:`detect_faces` on each image of ``images`` (an N x H x W x 3 stack or a list)."""
    path = model if model is not None else model_path()
    return [detect_faces(np.asarray(im), path) for im in images]


def single_threaded() -> None:
    """OpenCV on one thread: BlazeFace's forward pass is no faster on two (see the module doc),
    and ``ld-cli eval`` replays the plan on the other core meanwhile."""
    cv2.setNumThreads(1)


def _read_exactly(stream: BinaryIO, buf: memoryview) -> int:
    """Fills ``buf`` from ``stream``; the bytes read (fewer only at the end of the stream)."""
    got = 0
    while got < len(buf):
        n = stream.readinto(buf[got:])  # type: ignore[attr-defined]
        if not n:
            break
        got += n
    return got


def read_frames(stream: BinaryIO) -> Iterator[np.ndarray]:
    """The H x W x 3 uint8 images of a frame stream (:data:`FRAME_HEADER`), read into one buffer
    reused while the size stays the same: each image is valid until the next is read. A stream
    cut inside a frame, or a frame of no or too many pixels, is a :class:`BadInputError`."""
    header = bytearray(FRAME_HEADER.size)
    buf = np.empty(0, dtype=np.uint8)
    index = 0
    while True:
        got = _read_exactly(stream, memoryview(header))
        if got == 0:
            return
        if got < len(header):
            raise BadInputError(f"the frame stream ends inside frame {index}'s header")
        w, h = FRAME_HEADER.unpack(header)
        if w < 1 or h < 1 or w * h > MAX_FRAME_PX:
            raise BadInputError(f"frame {index} is {w} x {h} px (needs 1 to {MAX_FRAME_PX} px)")
        if buf.size != h * w * 3:
            buf = np.empty(h * w * 3, dtype=np.uint8)
        if _read_exactly(stream, buf.data) < buf.size:
            raise BadInputError(f"the frame stream ends inside frame {index} ({w} x {h} px)")
        yield buf.reshape(h, w, 3)
        index += 1


def read_stack(path: str | Path) -> np.ndarray:
    """An N x H x W x 3 uint8 stack from a .npy file (the partial paintings ld-cli writes)."""
    try:
        stack = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise BadInputError(f"cannot read the image stack {path}: {exc}") from exc
    if stack.dtype != np.uint8 or stack.ndim != 4 or stack.shape[3] != 3 or 0 in stack.shape:
        raise BadInputError(
            f"{path}: an image stack is N x H x W x 3 uint8, got {stack.dtype} {stack.shape}"
        )
    return stack
