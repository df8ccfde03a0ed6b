"""The sidecar's OpenCV/NumPy label operations against SciPy's and scikit-image's own.

The sidecar imports neither SciPy nor scikit-image (their import alone cost about 0.45 s of
every ``ld-cli plan PHOTO``); the tests have both, so each replacement is checked here
against the function it replaces, on random masks and on real photos.
"""

from __future__ import annotations

import subprocess
import sys

import cv2
import numpy as np
import pytest
from ldcore.perception import ops
from ldcore.perception.classic import WORK_SIDE, _working_copy, rgb_to_lab
from scipy import ndimage as ndi
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path


def _blobs(seed: int, shape: tuple[int, int] = (61, 47), density: float = 0.5) -> np.ndarray:
    """A random mask with blobs and holes of several sizes."""
    rng = np.random.default_rng(seed)
    noise = rng.random(shape).astype(np.float32)
    smooth = cv2.GaussianBlur(noise, (0, 0), sigmaX=1.0 + seed % 3)
    return smooth > np.quantile(smooth, 1.0 - density)


@pytest.mark.parametrize("seed", range(12))
def test_fill_holes_is_scipys(seed: int) -> None:
    mask = _blobs(seed, density=0.3 + 0.05 * (seed % 8))
    expected = ndi.binary_fill_holes(mask)
    got = ops.fill_holes(mask)
    assert got.dtype == bool
    assert np.array_equal(got, expected)
    assert (got & ~mask).any() or np.array_equal(expected, mask)


def test_fill_holes_fills_an_enclosed_hole_and_leaves_a_bay_open() -> None:
    square = np.zeros((9, 9), dtype=bool)
    square[1:8, 1:8] = True
    square[3, 3] = False  # a hole: filled
    square[5, 5:8] = False  # a bay, open to the outside through (5, 7): stays open
    square[6, 4] = False  # joined to the bay only diagonally: a hole (4-connected background)
    got = ops.fill_holes(square)
    assert got[3, 3] and got[6, 4]
    assert not got[5, 5:8].any()
    assert np.array_equal(got, ndi.binary_fill_holes(square))
    assert not ops.fill_holes(np.zeros((0, 0), dtype=bool)).size


@pytest.mark.parametrize("seed", range(8))
def test_components_are_scipys_4_connected_ones(seed: int) -> None:
    mask = _blobs(seed + 100)
    expected, n_expected = ndi.label(mask)
    got, n = ops.label_components(mask)
    assert n == n_expected
    assert np.array_equal(got == 0, expected == 0)
    # The same partition: each component of one is exactly one component of the other.
    pairs = np.unique(np.stack([got[mask], expected[mask]]), axis=1)
    assert pairs.shape[1] == n


def test_diagonal_neighbours_are_separate_components() -> None:
    mask = np.eye(4, dtype=bool)
    _, n = ops.label_components(mask)
    assert n == 4


@pytest.mark.parametrize("seed", range(6))
def test_distance_to_zero_is_the_exact_euclidean_transform(seed: int) -> None:
    mask = _blobs(seed + 200, density=0.7)
    expected = ndi.distance_transform_edt(mask)
    got = ops.distance_to_zero(mask)
    assert got.dtype == np.float32
    np.testing.assert_allclose(got, expected, atol=1e-3)


@pytest.mark.parametrize("seed", range(6))
def test_nearest_valid_index_points_at_a_nearest_valid_pixel(seed: int) -> None:
    invalid = _blobs(seed + 300, density=0.6)
    iy, ix = ops.nearest_valid_index(invalid)
    assert not invalid[iy, ix].any(), "every pixel maps to a valid one"
    vy, vx = np.nonzero(~invalid)
    assert np.array_equal(iy[vy, vx], vy) and np.array_equal(ix[vy, vx], vx)
    true_d = ndi.distance_transform_edt(invalid)
    ys, xs = np.mgrid[0 : invalid.shape[0], 0 : invalid.shape[1]]
    got_d = np.hypot(iy - ys, ix - xs)
    # A 5 x 5 chamfer mask: nearest to within a few per cent (and a pixel's rounding).
    assert (got_d <= true_d * 1.03 + 0.5).all()


def test_labeled_reductions_are_scipys() -> None:
    rng = np.random.default_rng(7)
    labels = rng.integers(0, 9, size=(40, 30))
    labels[labels == 5] = 6  # label 5 empty
    values = rng.random((40, 30)).astype(np.float32)
    idx = list(range(9))
    present = [0, 1, 2, 3, 4, 6, 7, 8]
    np.testing.assert_allclose(
        ops.labeled_max(values, labels, 9)[present],
        ndi.maximum(values, labels=labels, index=present),
        rtol=1e-6,
    )
    assert ops.labeled_max(values, labels, 9)[5] == -np.inf
    with np.errstate(invalid="ignore"):
        expected_mean = np.asarray(ndi.mean(values, labels=labels, index=idx))
    got_mean = ops.labeled_mean(values, labels, idx)
    np.testing.assert_allclose(got_mean[present], expected_mean[present])
    assert np.isnan(got_mean[5])
    for pct in (0.0, 37.5, 95.0, 100.0):
        expected_pct = ndi.labeled_comprehension(
            values, labels, idx, lambda v, p=pct: np.percentile(v, p), np.float64, -1.0
        )
        np.testing.assert_allclose(
            ops.labeled_percentile(values, labels, 9, pct, empty=-1.0), expected_pct, rtol=1e-6
        )


@pytest.mark.parametrize("seed", range(4))
def test_all_pairs_shortest_is_dijkstras(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 40
    a = rng.integers(0, n, size=90)
    b = rng.integers(0, n, size=90)
    keep = a != b
    a, b = a[keep], b[keep]
    w = rng.random(a.size) + 0.01
    dense = np.full((n, n), np.inf)
    # Parallel edges: the shorter one counts, as in a sparse graph's minimum.
    for i, j, wij in zip(a, b, w, strict=True):
        dense[i, j] = dense[j, i] = min(dense[i, j], wij)
    sparse = coo_matrix((dense[np.isfinite(dense)], np.nonzero(np.isfinite(dense))), shape=(n, n))
    expected = shortest_path(sparse.tocsr(), method="D", directed=False)
    got = ops.all_pairs_shortest(dense)
    assert np.array_equal(np.isinf(got), np.isinf(expected))
    finite = np.isfinite(expected)
    np.testing.assert_allclose(got[finite], expected[finite], rtol=1e-12)


@pytest.mark.parametrize("photo", ["astronaut", "coffee", "chelsea"])
def test_superpixels_fit_colour_as_well_as_scikit_images(photo: str) -> None:
    from skimage import data
    from skimage.segmentation import slic

    small = _working_copy(getattr(data, photo)(), WORK_SIDE)
    lab = rgb_to_lab(small)
    ours = ops.slic_superpixels(lab, 300, 10.0)
    ref = slic(
        small, n_segments=300, compactness=10.0, convert2lab=True, channel_axis=-1, start_label=0
    )
    n = int(ours.max()) + 1
    assert ours.shape == small.shape[:2] and ours.dtype == np.int32
    assert np.array_equal(np.unique(ours), np.arange(n)), "labels are 0..n-1"
    assert 150 <= n <= 450
    for k in range(n):  # every superpixel one 4-connected piece
        assert ops.label_components(ours == k)[1] == 1

    def colour_variance(labels: np.ndarray) -> float:
        flat = labels.ravel()
        m = int(flat.max()) + 1
        count = np.maximum(np.bincount(flat, minlength=m), 1)
        total = 0.0
        for c in range(3):
            v = lab[..., c].ravel().astype(np.float64)
            mean = np.bincount(flat, weights=v, minlength=m) / count
            total += float(((v - mean[flat]) ** 2).mean())
        return total

    assert colour_variance(ours) <= 1.05 * colour_variance(ref)


def test_the_sidecar_imports_neither_scipy_nor_scikit_image() -> None:
    code = (
        "import sys, numpy as np\n"
        "from ldcore.perception import pipeline, person, classic\n"
        "rgb = (np.random.default_rng(0).random((96, 128, 3)) * 255).astype(np.uint8)\n"
        "seg = classic.classic_segment(rgb)\n"
        "classic.classic_depth(rgb, seg.panoptic, {s.id: s.isthing for s in seg.segments})\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('scipy', 'skimage'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "", f"imported: {out.stdout.strip()[:200]}"


def test_opencv_without_contrib_names_the_fix(monkeypatch: pytest.MonkeyPatch) -> None:
    from ldcore.perception.errors import BackendUnavailableError

    monkeypatch.delattr(cv2, "ximgproc")
    lab = np.zeros((8, 8, 3), np.float32)
    with pytest.raises(BackendUnavailableError, match="pip install opencv-contrib-python-headless"):
        ops.slic_superpixels(lab, 4, 10.0)
