"""The offline ``classic`` backends on scikit-image's photos."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from ldcore.perception import check_scene, perceive
from ldcore.perception.classic import classic_depth, classic_segment
from scipy.stats import spearmanr


def _check_segmentation(seg, shape):
    assert seg.panoptic.shape == shape and seg.panoptic.dtype == np.int32
    ids = [s.id for s in seg.segments]
    assert len(ids) == len(set(ids)) and min(ids) > 0
    assert set(np.unique(seg.panoptic).tolist()) == set(ids)


def test_classic_portrait_has_the_person_as_a_thing_and_stuff_around(astronaut):
    seg = classic_segment(astronaut)
    _check_segmentation(seg, astronaut.shape[:2])
    assert 4 <= len(seg.segments) <= 40  # a handful to a few dozen, not hundreds
    things = [s for s in seg.segments if s.isthing]
    assert 1 <= len(things) <= 4
    assert any(not s.isthing for s in seg.segments)
    thing_mask = np.isin(seg.panoptic, [s.id for s in things])
    # The astronaut: the suit's chest (centre-bottom) and her face are inside a thing,
    # the grey wall at the top left and the flag's top are not.
    assert thing_mask[330:420, 150:300].mean() > 0.8  # chest
    assert thing_mask[110:170, 200:260].mean() > 0.5  # face
    assert thing_mask[:60, 60:160].mean() < 0.2  # wall
    assert 0.15 < thing_mask.mean() < 0.75
    for s in things:
        assert 0.0 <= s.score <= 1.0 and s.score > 0.5


def test_classic_landscape_like_photo_gives_a_few_stuff_regions():
    from skimage import data

    img = data.rocket()
    seg = classic_segment(img)
    _check_segmentation(seg, img.shape[:2])
    assert 4 <= len(seg.segments) <= 40
    assert sum(not s.isthing for s in seg.segments) >= 3


def test_classic_depth_direction_and_range(astronaut):
    seg = classic_segment(astronaut)
    d = classic_depth(astronaut, seg.panoptic, {s.id: s.isthing for s in seg.segments}).depth
    assert d.shape == astronaut.shape[:2] and d.dtype == np.float32
    assert np.isfinite(d).all() and d.min() >= 0 and d.max() <= 1
    # lower in the frame and on the person = nearer than the wall at the top
    assert d[400:, 150:300].mean() > d[:60, 60:160].mean() + 0.3


def test_classic_depth_against_stereo_motorcycle_ground_truth():
    from skimage import data

    left, _right, disparity = data.stereo_motorcycle()
    scene = perceive(left, seg="classic", depth="classic")
    ok = np.isfinite(disparity) & (disparity > 0)
    rho = spearmanr(scene.depth[ok], disparity[ok]).statistic
    print(
        f"\nclassic depth vs stereo_motorcycle disparity: Spearman rho = {rho:.3f}", file=sys.stderr
    )
    assert rho >= 0.5


@pytest.mark.parametrize("shape", [(64, 64, 3), (40, 300, 3), (300, 40, 3)])
def test_classic_on_small_and_elongated_images(shape):
    rng = np.random.default_rng(5)
    img = (rng.random(shape) * 40).astype(np.uint8)
    img[shape[0] // 4 : shape[0] // 2, shape[1] // 4 : shape[1] // 2] = [220, 40, 30]
    scene = perceive(img, seg="classic", depth="classic")
    assert scene.panoptic.shape == shape[:2]
    assert scene.num_segments >= 1


def test_uniform_image_still_gives_a_valid_scene():
    img = np.full((50, 80, 3), 128, np.uint8)
    scene = perceive(img, seg="classic", depth="classic")
    assert scene.num_segments >= 1
    assert check_scene(scene)  # contract 1, checked by the native module


def test_classic_is_deterministic_within_a_process(coffee):
    a = perceive(coffee, seg="classic", depth="classic")
    b = perceive(coffee, seg="classic", depth="classic")
    assert (a.panoptic == b.panoptic).all() and (a.depth == b.depth).all()
