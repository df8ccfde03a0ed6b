"""Contract 1 (scene.npz, version 1): build, validate, write atomically, read.

One NumPy .npz archive, all arrays C-order, H x W the image size:

==================  ==============  ==================================================
key                 dtype, shape    meaning
==================  ==============  ==================================================
version             int32, ()       1
image               uint8 (H,W,3)   the input photo, RGB
depth               float32 (H,W)   smoothed relative depth in [0,1]; 1 = nearest
panoptic            int32 (H,W)     segment id of each pixel (every id is listed)
segment_id          int32 (S,)      unique ids > 0
segment_isthing     uint8 (S,)      1 = thing, 0 = stuff
segment_category    int32 (S,)      COCO-panoptic category id, -1 if none
segment_score       float32 (S,)    confidence in [0,1]
meta_json           uint8 (B,)      UTF-8 JSON object
==================  ==============  ==================================================
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import BadInputError, SceneContractError

SCENE_VERSION = 1

SCENE_KEYS: tuple[str, ...] = (
    "version",
    "image",
    "depth",
    "panoptic",
    "segment_id",
    "segment_isthing",
    "segment_category",
    "segment_score",
    "meta_json",
)

_DTYPES: dict[str, np.dtype] = {
    "version": np.dtype(np.int32),
    "image": np.dtype(np.uint8),
    "depth": np.dtype(np.float32),
    "panoptic": np.dtype(np.int32),
    "segment_id": np.dtype(np.int32),
    "segment_isthing": np.dtype(np.uint8),
    "segment_category": np.dtype(np.int32),
    "segment_score": np.dtype(np.float32),
    "meta_json": np.dtype(np.uint8),
}


@dataclass
class Scene:
    """The arrays of one scene.npz plus its decoded ``meta`` dictionary."""

    image: np.ndarray
    depth: np.ndarray
    panoptic: np.ndarray
    segment_id: np.ndarray
    segment_isthing: np.ndarray
    segment_category: np.ndarray
    segment_score: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])

    @property
    def num_segments(self) -> int:
        return int(self.segment_id.shape[0])

    def arrays(self) -> dict[str, np.ndarray]:
        """The archive's arrays exactly as contract 1 wants them (validated)."""
        arrays = _coerce(
            image=self.image,
            depth=self.depth,
            panoptic=self.panoptic,
            segment_id=self.segment_id,
            segment_isthing=self.segment_isthing,
            segment_category=self.segment_category,
            segment_score=self.segment_score,
            meta=self.meta,
        )
        validate_scene(arrays)
        return arrays


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def encode_meta(meta: Mapping[str, Any]) -> np.ndarray:
    """``meta`` as the uint8 (B,) array of its UTF-8 JSON text."""
    text = json.dumps(dict(meta), default=_json_default, ensure_ascii=False, allow_nan=False)
    return np.frombuffer(text.encode("utf-8"), dtype=np.uint8).copy()


def decode_meta(meta_json: np.ndarray) -> dict[str, Any]:
    try:
        text = np.asarray(meta_json, dtype=np.uint8).tobytes().decode("utf-8")
        meta = json.loads(text)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise SceneContractError(f"meta_json: not UTF-8 JSON ({exc})") from exc
    if not isinstance(meta, dict):
        raise SceneContractError("meta_json: must hold a JSON object")
    return meta


def _cast_exact(key: str, value: Any, dtype: np.dtype) -> np.ndarray:
    """Cast to ``dtype`` only when no value changes (e.g. int64 ids -> int32)."""
    arr = np.asarray(value)
    if arr.dtype == dtype:
        return np.ascontiguousarray(arr)
    if arr.dtype == np.bool_ and dtype.kind in "ui":
        return np.ascontiguousarray(arr.astype(dtype))
    if dtype.kind == "f":
        if arr.dtype.kind not in "fiub":
            raise SceneContractError(f"{key}: dtype {arr.dtype} is not numeric")
        return np.ascontiguousarray(arr.astype(dtype))
    if arr.dtype.kind not in "iub":
        raise SceneContractError(f"{key}: dtype must be {dtype}, got {arr.dtype}")
    cast = arr.astype(dtype)
    if not np.array_equal(cast.astype(np.int64), arr.astype(np.int64)):
        raise SceneContractError(f"{key}: values do not fit in {dtype}")
    return np.ascontiguousarray(cast)


def _coerce(
    *,
    image: Any,
    depth: Any,
    panoptic: Any,
    segment_id: Any,
    segment_isthing: Any,
    segment_category: Any,
    segment_score: Any,
    meta: Mapping[str, Any] | None,
) -> dict[str, np.ndarray]:
    return {
        "version": np.array(SCENE_VERSION, dtype=np.int32),
        "image": _cast_exact("image", image, _DTYPES["image"]),
        "depth": _cast_exact("depth", depth, _DTYPES["depth"]),
        "panoptic": _cast_exact("panoptic", panoptic, _DTYPES["panoptic"]),
        "segment_id": _cast_exact("segment_id", segment_id, _DTYPES["segment_id"]),
        "segment_isthing": _cast_exact(
            "segment_isthing", segment_isthing, _DTYPES["segment_isthing"]
        ),
        "segment_category": _cast_exact(
            "segment_category", segment_category, _DTYPES["segment_category"]
        ),
        "segment_score": _cast_exact("segment_score", segment_score, _DTYPES["segment_score"]),
        "meta_json": encode_meta(meta or {}),
    }


def validate_scene(scene: Mapping[str, Any] | Scene | str | os.PathLike[str]) -> dict[str, Any]:
    """Check arrays (a mapping, a :class:`Scene` or a path to an .npz) against contract 1.

    Raises :class:`SceneContractError` naming the offending key; returns the decoded meta.
    """
    if isinstance(scene, Scene):
        scene.arrays()
        return scene.meta
    if isinstance(scene, (str, os.PathLike)):
        try:
            with np.load(scene, allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as exc:
            raise SceneContractError(f"cannot read {os.fspath(scene)} as .npz: {exc}") from exc
        return validate_scene(arrays)

    keys = set(scene.keys())
    for key in SCENE_KEYS:
        if key not in keys:
            raise SceneContractError(f"{key}: missing key")
    extra = sorted(keys - set(SCENE_KEYS))
    if extra:
        raise SceneContractError(f"{extra[0]}: unexpected key (contract 1 has exactly 9 keys)")

    arr: dict[str, np.ndarray] = {}
    for key in SCENE_KEYS:
        a = scene[key]
        if not isinstance(a, np.ndarray):
            raise SceneContractError(f"{key}: must be a numpy array, got {type(a).__name__}")
        if a.dtype != _DTYPES[key]:
            raise SceneContractError(f"{key}: dtype must be {_DTYPES[key]}, got {a.dtype}")
        if not a.flags.c_contiguous:
            raise SceneContractError(f"{key}: must be C-order")
        arr[key] = a

    if arr["version"].shape != ():
        raise SceneContractError(f"version: shape must be (), got {arr['version'].shape}")
    if int(arr["version"]) != SCENE_VERSION:
        raise SceneContractError(f"version: must be {SCENE_VERSION}, got {int(arr['version'])}")

    image = arr["image"]
    if image.ndim != 3 or image.shape[2] != 3:
        raise SceneContractError(f"image: shape must be (H,W,3), got {image.shape}")
    h, w = image.shape[:2]
    if h == 0 or w == 0:
        raise SceneContractError(f"image: zero-size image {image.shape}")
    for key in ("depth", "panoptic"):
        if arr[key].shape != (h, w):
            raise SceneContractError(f"{key}: shape must be {(h, w)}, got {arr[key].shape}")
    depth = arr["depth"]
    if not np.isfinite(depth).all():
        raise SceneContractError("depth: must be finite everywhere")
    if float(depth.min()) < 0.0 or float(depth.max()) > 1.0:
        raise SceneContractError(
            f"depth: must lie in [0,1], got [{float(depth.min())}, {float(depth.max())}]"
        )

    ids = arr["segment_id"]
    if ids.ndim != 1 or ids.shape[0] == 0:
        raise SceneContractError(f"segment_id: shape must be (S,) with S >= 1, got {ids.shape}")
    s = ids.shape[0]
    for key in ("segment_isthing", "segment_category", "segment_score"):
        if arr[key].shape != (s,):
            raise SceneContractError(f"{key}: shape must be ({s},), got {arr[key].shape}")
    if (ids <= 0).any():
        raise SceneContractError("segment_id: ids must be > 0")
    if np.unique(ids).shape[0] != s:
        raise SceneContractError("segment_id: ids must be unique")
    if not np.isin(arr["segment_isthing"], (0, 1)).all():
        raise SceneContractError("segment_isthing: values must be 0 or 1")
    if (arr["segment_category"] < -1).any():
        raise SceneContractError("segment_category: values must be a category id or -1")
    score = arr["segment_score"]
    if not np.isfinite(score).all() or (score < 0).any() or (score > 1).any():
        raise SceneContractError("segment_score: values must lie in [0,1]")

    used = np.unique(arr["panoptic"])
    unlisted = used[~np.isin(used, ids)]
    if unlisted.size:
        raise SceneContractError(
            f"panoptic: ids {unlisted[:5].tolist()} are not listed in segment_id"
        )

    if arr["meta_json"].ndim != 1:
        raise SceneContractError(f"meta_json: shape must be (B,), got {arr['meta_json'].shape}")
    return decode_meta(arr["meta_json"])


def _write_atomic(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInputError(f"cannot create output folder {parent}: {exc.strerror}") from exc
    if path.is_dir():
        raise BadInputError(f"output {path} is a folder, not a file")
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise BadInputError(f"cannot write to {parent}: {exc.strerror}") from exc
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "wb") as f:
            payload: dict[str, Any] = dict(arrays)
            np.savez_compressed(f, **payload)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_scene(
    path: str | os.PathLike[str],
    *,
    image: Any,
    depth: Any,
    panoptic: Any,
    segment_id: Any,
    segment_isthing: Any,
    segment_category: Any | None = None,
    segment_score: Any | None = None,
    meta: Mapping[str, Any] | None = None,
) -> Path:
    """Write a scene.npz that satisfies contract 1, atomically (temp file + rename).

    Lossless casts are applied (int64 ids -> int32, bool -> uint8, float64 -> float32);
    anything else that breaks the contract raises :class:`SceneContractError` and nothing is
    written. ``segment_category`` defaults to -1 and ``segment_score`` to 1.0 for every segment.
    """
    ids = np.asarray(segment_id)
    if segment_category is None:
        segment_category = np.full(ids.shape, -1, dtype=np.int32)
    if segment_score is None:
        segment_score = np.ones(ids.shape, dtype=np.float32)
    arrays = _coerce(
        image=image,
        depth=depth,
        panoptic=panoptic,
        segment_id=segment_id,
        segment_isthing=segment_isthing,
        segment_category=segment_category,
        segment_score=segment_score,
        meta=meta,
    )
    validate_scene(arrays)
    out = Path(path)
    _write_atomic(out, arrays)
    return out


def save_scene(path: str | os.PathLike[str], scene: Scene) -> Path:
    """Write a :class:`Scene` (see :func:`write_scene`)."""
    arrays = scene.arrays()
    out = Path(path)
    _write_atomic(out, arrays)
    return out


def read_scene(path: str | os.PathLike[str]) -> Scene:
    """Load and validate a scene.npz."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError) as exc:
        raise SceneContractError(f"cannot read {os.fspath(path)} as .npz: {exc}") from exc
    meta = validate_scene(arrays)
    return Scene(
        image=arrays["image"],
        depth=arrays["depth"],
        panoptic=arrays["panoptic"],
        segment_id=arrays["segment_id"],
        segment_isthing=arrays["segment_isthing"],
        segment_category=arrays["segment_category"],
        segment_score=arrays["segment_score"],
        meta=meta,
    )
