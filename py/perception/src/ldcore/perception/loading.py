"""Reading a photo into 8-bit RGB, converting what needs converting and saying so."""

from __future__ import annotations

import os
import warnings as _warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .errors import BadInputError

# Images whose longer side exceeds this are downscaled (and a warning says so).
DEFAULT_MAX_SIDE = 2048
# Smallest side accepted: below this there is nothing to segment.
MIN_SIDE = 16


@dataclass
class LoadedImage:
    """An image ready for perception: ``rgb`` is uint8 (H, W, 3), C-order."""

    rgb: np.ndarray
    source: str | None
    source_size: tuple[int, int]  # (width, height) as stored in the file / array
    source_mode: str
    warnings: list[str] = field(default_factory=list)

    @property
    def size(self) -> tuple[int, int]:
        return int(self.rgb.shape[1]), int(self.rgb.shape[0])


def _scale_to_uint8(arr: np.ndarray, what: str, notes: list[str]) -> np.ndarray:
    """Any numeric array -> uint8, with a note on what was done."""
    if arr.dtype == np.uint8:
        return arr
    if arr.dtype == np.bool_:
        notes.append(f"converted a 1-bit {what} image to 8-bit")
        return arr.astype(np.uint8) * 255
    if arr.dtype == np.uint16:
        notes.append(f"converted 16-bit {what} to 8-bit")
        return ((arr.astype(np.uint32) + 128) // 257).astype(np.uint8)
    if arr.dtype.kind in "iu":
        lo, hi = int(arr.min()), int(arr.max())
        if lo >= 0 and hi <= 255:
            notes.append(f"converted {arr.dtype} {what} to 8-bit")
            return arr.astype(np.uint8)
        if lo >= 0 and hi <= 65535:
            notes.append(f"converted 16-bit {what} to 8-bit")
            return ((arr.astype(np.int64) + 128) // 257).astype(np.uint8)
        notes.append(f"rescaled {arr.dtype} {what} from [{lo}, {hi}] to 8-bit")
        span = max(hi - lo, 1)
        return ((arr.astype(np.float64) - lo) * (255.0 / span) + 0.5).astype(np.uint8)
    if arr.dtype.kind == "f":
        finite = np.isfinite(arr)
        if not finite.any():
            raise BadInputError("image holds no finite pixel values")
        a = np.where(finite, arr, 0.0).astype(np.float64)
        flo, fhi = float(a[finite].min()), float(a[finite].max())
        if flo >= 0.0 and fhi <= 1.0:
            notes.append(f"converted floating-point {what} in [0,1] to 8-bit")
            return (a * 255.0 + 0.5).astype(np.uint8)
        if flo >= 0.0 and fhi <= 255.0:
            notes.append(f"converted floating-point {what} in [0,255] to 8-bit")
            return (a + 0.5).astype(np.uint8)
        notes.append(f"rescaled floating-point {what} from [{flo:.4g}, {fhi:.4g}] to 8-bit")
        fspan = max(fhi - flo, 1e-12)
        return ((a - flo) * (255.0 / fspan) + 0.5).clip(0, 255).astype(np.uint8)
    raise BadInputError(f"unsupported pixel type {arr.dtype}")


def _composite_over_white(rgb: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    a = alpha.astype(np.float32)[..., None] / 255.0
    out = rgb.astype(np.float32) * a + 255.0 * (1.0 - a)
    return (out + 0.5).astype(np.uint8)


def to_rgb8(arr: np.ndarray, notes: list[str], *, label: str = "") -> np.ndarray:
    """Greyscale / grey+alpha / RGB / RGBA arrays of any depth -> uint8 RGB (H, W, 3)."""
    a = np.asarray(arr)
    if a.ndim == 3 and a.shape[2] == 1:
        a = a[..., 0]
    if a.ndim not in (2, 3):
        raise BadInputError(f"image array must be (H,W) or (H,W,C), got shape {a.shape}")
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise BadInputError(f"zero-size image ({a.shape[1]}x{a.shape[0]})")
    if a.ndim == 3 and a.shape[2] not in (2, 3, 4):
        raise BadInputError(f"image must have 1-4 channels, got {a.shape[2]}")

    if a.ndim == 2:
        grey = _scale_to_uint8(a, "greyscale", notes)
        notes.append(f"converted greyscale{label} to RGB")
        return np.ascontiguousarray(np.repeat(grey[..., None], 3, axis=2))

    channels = a.shape[2]
    if channels == 2:
        la = _scale_to_uint8(a, "grey+alpha", notes)
        grey, alpha = la[..., 0], la[..., 1]
        rgb = np.repeat(grey[..., None], 3, axis=2)
        notes.append("converted greyscale+alpha to RGB")
    elif channels == 4:
        rgba = _scale_to_uint8(a, "RGBA", notes)
        rgb, alpha = rgba[..., :3], rgba[..., 3]
    else:
        return np.ascontiguousarray(_scale_to_uint8(a, "RGB", notes))

    if (alpha == 255).all():
        notes.append("dropped an opaque alpha channel (RGBA -> RGB)")
        return np.ascontiguousarray(rgb)
    notes.append("composited the alpha channel over white (RGBA -> RGB)")
    return _composite_over_white(rgb, alpha)


def downscale(rgb: np.ndarray, max_side: int, notes: list[str]) -> np.ndarray:
    """Shrink so that the longer side is at most ``max_side`` (0 = no limit)."""
    h, w = rgb.shape[:2]
    if max_side <= 0 or max(h, w) <= max_side:
        return rgb
    scale = max_side / float(max(h, w))
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    notes.append(f"downscaled from {w}x{h} to {nw}x{nh} (limit {max_side} px on the longer side)")
    return np.ascontiguousarray(cv2.resize(rgb, (nw, nh), interpolation=cv2.INTER_AREA))


def _check_min_size(rgb: np.ndarray, what: str) -> None:
    h, w = rgb.shape[:2]
    if h == 0 or w == 0:
        raise BadInputError(f"zero-size image ({w}x{h}): {what}")
    if min(h, w) < MIN_SIDE:
        raise BadInputError(
            f"image too small ({w}x{h}) in {what}: need at least {MIN_SIDE} px on each side"
        )


def prepare_array(
    arr: Any, *, max_side: int = DEFAULT_MAX_SIDE, source: str | None = None
) -> LoadedImage:
    """An in-memory image (numpy array, RGB channel order) -> :class:`LoadedImage`."""
    a = np.asarray(arr)
    notes: list[str] = []
    if a.ndim >= 2 and (a.shape[0] == 0 or a.shape[1] == 0):
        raise BadInputError(f"zero-size image ({a.shape[1]}x{a.shape[0]})")
    if a.ndim < 2:
        raise BadInputError(f"image array must be (H,W) or (H,W,C), got shape {a.shape}")
    src_size = (int(a.shape[1]), int(a.shape[0]))
    mode = f"array {a.dtype} {tuple(a.shape)}"
    rgb = to_rgb8(a, notes)
    _check_min_size(rgb, source or "the array")
    rgb = downscale(rgb, max_side, notes)
    return LoadedImage(
        rgb=rgb, source=source, source_size=src_size, source_mode=mode, warnings=notes
    )


def _is_16bit_tile(im: Any) -> bool:
    """Pillow reads 48/64-bit RGB(A) as 8-bit silently; its tile raw mode says ';16'."""
    try:
        for tile in im.tile:
            args = tile[3] if len(tile) > 3 else getattr(tile, "args", None)
            raw = args[0] if isinstance(args, tuple) and args else args
            if isinstance(raw, str) and ";16" in raw and not im.mode.startswith("I;16"):
                return True
    except (AttributeError, IndexError, TypeError):
        return False
    return False


def _png_header_size(path: Path) -> tuple[int, int] | None:
    """(width, height) from a PNG's IHDR, or None (Pillow refuses 0-size PNGs unnamed)."""
    try:
        with open(path, "rb") as f:
            head = f.read(24)
    except OSError:
        return None
    if len(head) == 24 and head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR":
        return int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
    return None


def load_image(path: str | os.PathLike[str], *, max_side: int = DEFAULT_MAX_SIDE) -> LoadedImage:
    """Read a photo file into 8-bit RGB; every conversion is listed in ``warnings``.

    Raises :class:`BadInputError` for a missing, unreadable, corrupt, empty, zero-size or
    too-small image.
    """
    from PIL import Image, ImageOps, UnidentifiedImageError

    p = Path(path)
    name = str(p)
    if not p.exists():
        raise BadInputError(f"no such file: {name}")
    if p.is_dir():
        raise BadInputError(f"{name} is a folder, not an image file")
    try:
        size_bytes = p.stat().st_size
    except OSError as exc:
        raise BadInputError(f"cannot read {name}: {exc.strerror}") from exc
    if size_bytes == 0:
        raise BadInputError(f"{name} is an empty file (0 bytes)")

    notes: list[str] = []
    try:
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im: Image.Image = Image.open(p)
            fmt = im.format or "?"
            w0, h0 = im.size
            if w0 == 0 or h0 == 0:
                raise BadInputError(f"zero-size image ({w0}x{h0}): {name}")
            n_frames = int(getattr(im, "n_frames", 1) or 1)
            if n_frames > 1:
                notes.append(f"used the first of {n_frames} frames")
            sixteen = _is_16bit_tile(im)
            # JPEG can decode at 1/2, 1/4, 1/8 size directly: cheap for huge photos.
            if fmt == "JPEG" and max_side > 0 and max(w0, h0) > 2 * max_side:
                k = max_side / float(max(w0, h0))
                im.draft("RGB", (int(np.ceil(w0 * k)), int(np.ceil(h0 * k))))
            im.load()
            wd, hd = im.size
            im = ImageOps.exif_transpose(im)
            rotated = im.size != (wd, hd)
            if rotated:
                notes.append("rotated as the EXIF orientation tag says")
            mode = im.mode
    except BadInputError:
        raise
    except PermissionError as exc:
        raise BadInputError(f"cannot read {name}: permission denied") from exc
    except UnidentifiedImageError as exc:
        dims = _png_header_size(p)
        if dims is not None and 0 in dims:
            raise BadInputError(f"zero-size image ({dims[0]}x{dims[1]}): {name}") from exc
        raise BadInputError(
            f"{name} is not an image Pillow can read (corrupt or unknown format)"
        ) from exc
    except Image.DecompressionBombError as exc:
        raise BadInputError(f"{name} is too large to decode safely: {exc}") from exc
    except (OSError, ValueError, SyntaxError, EOFError, MemoryError) as exc:
        raise BadInputError(f"cannot decode {name} (corrupt or truncated?): {exc}") from exc

    if mode == "P":
        im = im.convert("RGBA" if "transparency" in im.info else "RGB")
        notes.append("converted a palette image to RGB")
    elif mode == "PA":
        im = im.convert("RGBA")
    elif mode in ("CMYK", "YCbCr", "LAB", "HSV"):
        im = im.convert("RGB")
        notes.append(f"converted {mode} to RGB")
    elif mode in ("RGBa", "La"):
        im = im.convert("RGBA" if mode == "RGBa" else "LA")

    try:
        arr = np.asarray(im)
    except (OSError, ValueError) as exc:
        raise BadInputError(f"cannot decode {name}: {exc}") from exc
    if im.mode == "I" and arr.dtype != np.int32:
        arr = arr.astype(np.int32)
    if sixteen:
        notes.append("converted 16-bit RGB to 8-bit")
    rgb = to_rgb8(arr, notes)
    _check_min_size(rgb, name)
    ow, oh = (h0, w0) if rotated else (w0, h0)
    rgb = downscale(rgb, max_side, [])
    final = (rgb.shape[1], rgb.shape[0])
    if final != (ow, oh):
        notes.append(
            f"downscaled from {ow}x{oh} to {final[0]}x{final[1]} "
            f"(limit {max_side} px on the longer side)"
        )
    return LoadedImage(
        rgb=rgb, source=name, source_size=(w0, h0), source_mode=f"{fmt} {mode}", warnings=notes
    )
