"""The image and label operations the offline backends need, on OpenCV and NumPy alone.

The sidecar runs once per ``ld-cli plan PHOTO``, so its import time is part of every plan:
SciPy's ``ndimage`` / ``sparse`` and scikit-image's SLIC cost about 0.45 s to import
(SciPy 1.17 rewrites hundreds of docstrings at import), more than the segmentation itself.
These functions do the same jobs with the libraries already loaded; the tests check each one
against SciPy's and scikit-image's own results (``py/tests/test_perception_ops.py``).
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from .errors import BackendUnavailableError

CONTRIB_MISSING = (
    "classic: OpenCV without its contrib modules (no cv2.ximgproc for SLIC); another OpenCV "
    "wheel shadows opencv-contrib-python-headless: pip uninstall opencv-python "
    "opencv-python-headless opencv-contrib-python-headless, then "
    "pip install opencv-contrib-python-headless"
)


def load_tflite(path: str, what: str) -> Any:
    """``cv2.dnn.readNetFromTFLite(path)``; a missing cv2.dnn or a file OpenCV cannot load is
    a :class:`BackendUnavailableError` naming ``models fetch {what}``."""
    if not hasattr(cv2, "dnn") or not hasattr(cv2.dnn, "readNetFromTFLite"):
        raise BackendUnavailableError(
            f"this OpenCV ({cv2.__version__}) has no cv2.dnn.readNetFromTFLite; "
            "pip install 'opencv-python-headless>=4.9'"
        )
    try:
        return cv2.dnn.readNetFromTFLite(path)
    except cv2.error as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else repr(exc)
        raise BackendUnavailableError(
            f"OpenCV cannot load the {what} model {path}: {msg}; "
            f"re-run `python -m ldcore.perception models fetch {what}`"
        ) from exc


# SLIC: the iteration count and the connectivity rule of scikit-image's defaults
# (``max_num_iter=10``, segments under half the mean size merged into a neighbour).
SLIC_ITERATIONS = 10
SLIC_MIN_SIZE_PERCENT = 50


def slic_superpixels(lab: np.ndarray, n_segments: int, compactness: float) -> np.ndarray:
    """SLIC superpixels of a float32 CIELAB image (L in 0..100): int32 labels 0..n-1.

    OpenCV's SLIC (``cv2.ximgproc``) on a grid of ``n_segments`` cells, ``compactness`` the
    weight of the spatial distance against the colour distance (scikit-image's meaning),
    every superpixel connected. Labels are renumbered to be contiguous from 0.
    """
    h, w = lab.shape[:2]
    if h == 0 or w == 0:
        raise ValueError("an empty image has no superpixels")
    if not hasattr(cv2, "ximgproc"):
        raise BackendUnavailableError(CONTRIB_MISSING)
    region_px = max(2, round(float(np.sqrt(h * w / max(n_segments, 1)))))
    slic = cv2.ximgproc.createSuperpixelSLIC(
        np.ascontiguousarray(lab, dtype=np.float32),
        algorithm=cv2.ximgproc.SLIC,
        region_size=region_px,
        ruler=float(compactness),
    )
    slic.iterate(SLIC_ITERATIONS)
    slic.enforceLabelConnectivity(SLIC_MIN_SIZE_PERCENT)
    labels = slic.getLabels()
    _, dense = np.unique(labels, return_inverse=True)
    return dense.reshape(h, w).astype(np.int32)


def fill_holes(mask: np.ndarray) -> np.ndarray:
    """``mask`` with every background region that does not reach the border filled.

    Background connectivity is 4 (``scipy.ndimage.binary_fill_holes``' default structure).
    """
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return m.copy()
    h, w = m.shape
    # One pixel of background around the image joins every border-touching region.
    canvas = np.zeros((h + 2, w + 2), dtype=np.uint8)
    canvas[1:-1, 1:-1] = m
    flood_mask = np.zeros((h + 4, w + 4), dtype=np.uint8)
    cv2.floodFill(canvas, flood_mask, (0, 0), 2, flags=4)
    return canvas[1:-1, 1:-1] != 2


def label_components(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """4-connected components of ``mask``: int32 labels (0 = background, 1..n) and n."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    if m.size == 0:
        return np.zeros(m.shape, dtype=np.int32), 0
    n, labels = cv2.connectedComponents(m, connectivity=4, ltype=cv2.CV_32S)
    return labels, int(n) - 1


def distance_to_zero(mask: np.ndarray) -> np.ndarray:
    """Exact Euclidean distance of every pixel to the nearest pixel where ``mask`` is False.

    float32; 0 on the False pixels (``scipy.ndimage.distance_transform_edt``). ``mask`` must
    have at least one False pixel.
    """
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    return cv2.distanceTransform(m, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)


def nearest_valid_index(invalid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of a nearest valid pixel for every pixel (valid ones map to themselves).

    OpenCV's labelled distance transform (a 5 x 5 chamfer mask: the chosen pixel is nearest
    to within about 2 % of the distance). At least one pixel must be valid.
    """
    inv = np.asarray(invalid, dtype=bool)
    src = np.ascontiguousarray(inv, dtype=np.uint8)
    _, owner = cv2.distanceTransformWithLabels(src, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    # Each valid (zero) pixel carries its own label; look its position up by label.
    vy, vx = np.nonzero(~inv)
    rows = np.zeros(int(owner.max()) + 1, dtype=np.intp)
    cols = np.zeros_like(rows)
    own = owner[vy, vx]
    rows[own] = vy
    cols[own] = vx
    return rows[owner], cols[owner]


def labeled_max(values: np.ndarray, labels: np.ndarray, n: int) -> np.ndarray:
    """Maximum of ``values`` over each label 0..n-1 (float64; -inf for an empty label)."""
    out = np.full(n, -np.inf)
    np.maximum.at(out, labels.ravel(), values.ravel().astype(np.float64))
    return out


def labeled_mean(values: np.ndarray, labels: np.ndarray, index: list[int]) -> np.ndarray:
    """Mean of ``values`` over each label in ``index`` (NaN for an empty label)."""
    flat = labels.ravel()
    n = max(int(flat.max()) + 1, max(index) + 1) if index else int(flat.max()) + 1
    sums = np.bincount(flat, weights=values.ravel().astype(np.float64), minlength=n)
    counts = np.bincount(flat, minlength=n).astype(np.float64)
    idx = np.asarray(index, dtype=np.intp)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums[idx] / counts[idx]


def labeled_percentile(
    values: np.ndarray, labels: np.ndarray, n: int, pct: float, empty: float = 0.0
) -> np.ndarray:
    """``numpy.percentile(values[labels == i], pct)`` (linear) for each label 0..n-1."""
    flat_l = labels.ravel()
    flat_v = values.ravel().astype(np.float64)
    order = np.lexsort((flat_v, flat_l))
    v_sorted = flat_v[order]
    counts = np.bincount(flat_l, minlength=n)[:n]
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    out = np.full(n, empty, dtype=np.float64)
    has = counts > 0
    pos = (counts[has] - 1) * (pct / 100.0)
    lo = np.floor(pos).astype(np.intp)
    hi = np.minimum(lo + 1, counts[has] - 1)
    frac = pos - lo
    base = starts[has]
    a, b = v_sorted[base + lo], v_sorted[base + hi]
    out[has] = a + (b - a) * frac
    return out


def all_pairs_shortest(weights: np.ndarray) -> np.ndarray:
    """Shortest path lengths between all nodes of an undirected graph.

    ``weights`` is a dense n x n matrix: edge length where an edge is, ``inf`` where none;
    the diagonal is ignored. Floyd-Warshall, one vectorised relaxation per node: O(n^3), meant
    for the superpixel graphs here (45 ms for the default 300 superpixels, 0.4 s for 600).
    Unreachable pairs stay ``inf``.
    """
    d = np.array(weights, dtype=np.float64, copy=True)
    n = d.shape[0]
    np.fill_diagonal(d, 0.0)
    for k in range(n):
        np.minimum(d, d[:, k : k + 1] + d[k : k + 1, :], out=d)
    return d
