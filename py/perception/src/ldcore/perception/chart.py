"""The calibration chart's vision: the ArUco markers' bits as OpenCV makes them, and the pens'
colours measured from a photo of the chart.

``ld-cli pens chart`` asks for :func:`marker_bits` (``python -m ldcore.perception chart
markers``) and draws them; ``ld-cli pens measure`` passes the chart's layout (where the
markers, the pens' patches and the paper patches lie, mm, y down; ld-core's ``chart`` module
decides it) and the photo to :func:`measure` (``python -m ldcore.perception chart measure
PHOTO --layout LAYOUT.json``). The measurement:

1. finds the four markers with ``cv2.aruco.ArucoDetector`` (sub-pixel corners); all four
   must be there;
2. maps the chart to the photo with the homography of the markers' 16 corners;
3. samples each patch's inner half (and each paper patch's) through that map, in linear
   light;
4. fits the light over the sheet, per channel, as an affine function of the position
   through the paper patches, and divides it out so that the paper becomes the layout's paper
   colour (white balance and uneven light in one);
5. takes each pen patch's per-channel median, after checking that the patch is one colour and
   that the paper just around it is bare (a hand, a shadow or a sheet over it is refused).

Failures are :class:`BadInputError` (exit 2) with one line naming what was not found.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .errors import BadInputError

DICTIONARY = "DICT_4X4_50"
MARKER_IDS = (0, 1, 2, 3)
CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
# Sample points across a patch's inner part (per side).
SAMPLES = 24
# The inner part of a patch that is measured: this fraction of its side, centred.
INNER = 0.5
# The paper around a patch that must be bare: from this far outside its edge to that far, mm.
RING_MM = (1.0, 2.5)
# A sample farther than this (CIE76, after balance) from its patch's median is "off".
OFF_DE = 12.0
# A patch with more than this fraction of its inner samples off is covered or smudged.
MAX_OFF_INNER = 0.15
# A patch whose surrounding paper has more than this fraction of samples off is covered.
MAX_OFF_RING = 0.25
# A paper patch whose light differs from the fitted light by more than this is covered.
MAX_PAPER_RESIDUAL = 0.12


def _aruco() -> tuple[Any, Any]:
    import cv2

    d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, DICTIONARY))
    return cv2, d


def marker_bits() -> list[dict[str, Any]]:
    """The markers' cells as ``cv2.aruco.generateImageMarker`` draws them (one pixel a cell,
    a one-cell border): ``[{"id": 0, "bits": [[1, 1, ...], ...]}, ...]``, 1 for black."""
    cv2, d = _aruco()
    out = []
    for mid in MARKER_IDS:
        img = cv2.aruco.generateImageMarker(d, mid, 6, borderBits=1)
        out.append({"id": mid, "bits": (img < 128).astype(int).tolist()})
    return out


def _srgb_to_linear(c: np.ndarray) -> np.ndarray:
    c = c / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _linear_to_srgb8(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    s = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.clip(np.round(s * 255.0), 0, 255).astype(int)


def _lab(linear: np.ndarray) -> np.ndarray:
    """Linear sRGB (..., 3) -> CIELAB (D65)."""
    m = np.array(
        [
            [0.4124564, 0.3575761, 0.1804375],
            [0.2126729, 0.7151522, 0.0721750],
            [0.0193339, 0.1191920, 0.9503041],
        ]
    )
    xyz = np.clip(linear, 0.0, None) @ m.T / np.array([0.95047, 1.0, 1.08883])
    d = 6.0 / 29.0
    f = np.where(xyz > d**3, np.cbrt(xyz), xyz / (3 * d * d) + 4.0 / 29.0)
    return np.stack(
        [116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])],
        axis=-1,
    )


def _grid(rect: dict[str, float], frac: float) -> np.ndarray:
    """SAMPLES x SAMPLES points (mm) over the centred ``frac`` of ``rect``'s side."""
    cx, cy = rect["x_mm"] + rect["w_mm"] / 2, rect["y_mm"] + rect["h_mm"] / 2
    t = (np.arange(SAMPLES) + 0.5) / SAMPLES - 0.5
    xs, ys = cx + t * rect["w_mm"] * frac, cy + t * rect["h_mm"] * frac
    gx, gy = np.meshgrid(xs, ys)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def _ring(rect: dict[str, float]) -> np.ndarray:
    """Points (mm) in the band RING_MM outside ``rect``'s edges."""
    pts = []
    for d in np.linspace(*RING_MM, 3):
        x0, y0 = rect["x_mm"] - d, rect["y_mm"] - d
        x1, y1 = rect["x_mm"] + rect["w_mm"] + d, rect["y_mm"] + rect["h_mm"] + d
        t = np.linspace(0, 1, SAMPLES, endpoint=False)
        pts += [np.stack([x0 + (x1 - x0) * t, np.full_like(t, y0)], 1)]
        pts += [np.stack([np.full_like(t, x1), y0 + (y1 - y0) * t], 1)]
        pts += [np.stack([x1 - (x1 - x0) * t, np.full_like(t, y1)], 1)]
        pts += [np.stack([np.full_like(t, x0), y1 - (y1 - y0) * t], 1)]
    return np.concatenate(pts)


def _find_markers(gray: np.ndarray) -> dict[int, np.ndarray]:
    cv2, d = _aruco()
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    corners, ids, _ = cv2.aruco.ArucoDetector(d, params).detectMarkers(gray)
    found: dict[int, np.ndarray] = {}
    for c, i in zip(corners, [] if ids is None else ids.ravel(), strict=False):
        if int(i) in MARKER_IDS and int(i) not in found:
            found[int(i)] = np.asarray(c, np.float64).reshape(4, 2)
    return found


def measure(photo: str | Path, layout: dict[str, Any]) -> dict[str, Any]:
    """The pens' colours on the chart in ``photo``: ``{"pens": [{"name", "rgb"}], "paper":
    [r, g, b], "paper_photo": [r, g, b], "markers": [...], "reprojection_px": e}``."""
    import cv2

    from .loading import load_image

    rgb = load_image(photo, max_side=0).rgb
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    found = _find_markers(gray)
    missing = [m for m in layout["markers"] if int(m["id"]) not in found]
    if len(missing) == len(layout["markers"]):
        raise BadInputError(
            f"no {DICTIONARY} marker of the chart found in {photo} "
            "(the whole sheet, its four corner markers sharp and unglared, must be in the photo)"
        )
    if missing:
        names = ", ".join(
            f"marker {m['id']} ({CORNER_NAMES[MARKER_IDS.index(int(m['id']))]})" for m in missing
        )
        raise BadInputError(
            f"{names} of the chart not found in {photo} "
            f"(found {len(found)} of 4; all four corners must be in the photo and uncovered)"
        )
    chart_pts = np.array([c for m in layout["markers"] for c in m["corners_mm"]], np.float64)
    photo_pts = np.array([p for m in layout["markers"] for p in found[int(m["id"])]], np.float64)
    h, _ = cv2.findHomography(chart_pts, photo_pts, 0)
    if h is None:
        raise BadInputError(f"the chart's markers in {photo} give no perspective (degenerate)")
    back = cv2.perspectiveTransform(chart_pts[None], h)[0]
    reproj = float(np.max(np.linalg.norm(back - photo_pts, axis=1)))

    lin_img = _srgb_to_linear(np.arange(256, dtype=np.float64)).astype(np.float32)

    def sample(pts_mm: np.ndarray) -> np.ndarray:
        p = cv2.perspectiveTransform(pts_mm[None].astype(np.float64), h)[0].astype(np.float32)
        inside = (
            (p[:, 0] >= 0)
            & (p[:, 1] >= 0)
            & (p[:, 0] <= rgb.shape[1] - 1)
            & (p[:, 1] <= rgb.shape[0] - 1)
        )
        if not inside.all():
            raise BadInputError(f"part of the chart lies outside the photo {photo}")
        mapx, mapy = p[:, 0].reshape(-1, 1), p[:, 1].reshape(-1, 1)
        s = cv2.remap(rgb, mapx, mapy, cv2.INTER_LINEAR).reshape(-1, 3)
        return lin_img[s].astype(np.float64)

    w_mm, h_mm = layout["paper_mm"]
    paper_nominal = np.array([int(layout["paper"][i : i + 2], 16) for i in (1, 3, 5)], np.float64)
    paper_lin = _srgb_to_linear(paper_nominal)

    # The light over the sheet: per channel, affine in the position, through the paper.
    centres, values = [], []
    for r in layout["paper_patches"]:
        values.append(np.median(sample(_grid(r, INNER * 1.4)), axis=0))
        centres.append((r["x_mm"] + r["w_mm"] / 2, r["y_mm"] + r["h_mm"] / 2))

    def design(xy: Any) -> np.ndarray:
        """The affine light model's terms at points (mm): 1, x, y (as fractions of the sheet)."""
        xy = np.asarray(xy, np.float64)
        return np.column_stack([np.ones(len(xy)), xy[:, 0] / w_mm, xy[:, 1] / h_mm])

    a = design(centres)
    v = np.array(values)
    coef, *_ = np.linalg.lstsq(a, v, rcond=None)
    fitted = a @ coef
    residual = np.abs(v - fitted) / np.maximum(fitted, 1e-6)
    worst = int(np.argmax(residual.max(axis=1)))
    if residual[worst].max() > MAX_PAPER_RESIDUAL:
        r = layout["paper_patches"][worst]
        raise BadInputError(
            f"paper patch {worst + 1} of the chart (at {r['x_mm']:.0f}, {r['y_mm']:.0f} mm) "
            f"is covered or in shadow in {photo} (its light is {residual[worst].max():.0%} off "
            "the rest of the sheet's)"
        )

    def balanced(pts_mm: np.ndarray) -> np.ndarray:
        light = design(pts_mm) @ coef
        return sample(pts_mm) / np.maximum(light, 1e-6) * paper_lin

    paper_lab = _lab(paper_lin)
    pens = []
    for i, p in enumerate(layout["pens"]):
        who = f'pen[{i + 1}] "{p["name"]}"'
        inner = balanced(_grid(p["rect"], INNER))
        med = np.median(inner, axis=0)
        off = np.linalg.norm(_lab(inner) - _lab(med), axis=1) > OFF_DE
        if off.mean() > MAX_OFF_INNER:
            raise BadInputError(
                f"the patch of {who} is covered or not one colour in {photo} "
                f"({off.mean():.0%} of its inner part differs from the rest)"
            )
        ring = balanced(_ring(p["rect"]))
        ring_off = np.linalg.norm(_lab(ring) - paper_lab, axis=1) > OFF_DE
        if ring_off.mean() > MAX_OFF_RING:
            raise BadInputError(
                f"the patch of {who} is covered in {photo} "
                f"(the paper around it is not bare: {ring_off.mean():.0%} of it differs)"
            )
        pens.append({"name": p["name"], "rgb": _linear_to_srgb8(med).tolist()})
    paper_photo = np.median(np.array(values), axis=0)
    return {
        "ok": True,
        "pens": pens,
        "paper": _linear_to_srgb8(paper_lin).tolist(),
        "paper_photo": _linear_to_srgb8(paper_photo).tolist(),
        "markers": sorted(found),
        "reprojection_px": reproj,
        "light_range": [float(fitted.min()), float(fitted.max())],
    }
