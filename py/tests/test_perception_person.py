"""The ``person`` backend: MediaPipe selfie segmentation run by cv2.dnn on a real photo."""

from __future__ import annotations

import numpy as np
import pytest
from ldcore.perception import check_scene, perceive
from ldcore.perception.coco import PERSON_CATEGORY_ID
from ldcore.perception.person import INPUT_SIZE, person_probability


def test_person_model_is_the_mediapipe_tflite_and_opencv_runs_it(person_model):
    import cv2

    assert person_model.name == "selfie_segmentation.tflite"
    assert 200_000 < person_model.stat().st_size < 300_000
    net = cv2.dnn.readNetFromTFLite(str(person_model))
    net.setInput(np.zeros((1, 3, INPUT_SIZE, INPUT_SIZE), np.float32))
    assert net.forward().shape == (1, 1, INPUT_SIZE, INPUT_SIZE)


def test_person_mask_on_the_astronaut_has_plausible_size_and_place(astronaut, person_model):
    prob = person_probability(astronaut, person_model)
    assert prob.shape == astronaut.shape[:2] and prob.dtype == np.float32
    mask = prob > 0.5
    assert 0.25 < mask.mean() < 0.75
    assert mask[110:170, 200:260].mean() > 0.9  # her face
    assert mask[330:450, 150:300].mean() > 0.9  # her chest
    assert mask[:80, :80].mean() < 0.05  # flag / wall, top left
    assert mask[:150, 420:].mean() < 0.2  # the rocket, top right
    ys, xs = np.nonzero(mask)
    assert 180 < xs.mean() < 330 and ys.mean() > 220  # centred, lower half


def test_person_backend_scene(astronaut, person_model):
    scene = perceive(
        astronaut, seg="person", depth="classic", models_dir=person_model.parent.parent
    )
    assert check_scene(scene)  # contract 1, checked by the native module
    persons = scene.segment_category == PERSON_CATEGORY_ID
    assert persons.sum() >= 1
    assert (scene.segment_isthing[persons] == 1).all()
    assert (scene.segment_score[persons] > 0.8).all()
    assert (scene.segment_isthing[~persons] == 0).all()  # the rest is stuff
    assert 3 <= (~persons).sum() <= 40
    assert scene.meta["segmentation"]["backend"] == "person"
    assert scene.meta["categories"]["1"] == {"name": "person", "isthing": True}
    assert "Apache-2.0" in scene.meta["segmentation"]["licence"]


@pytest.mark.parametrize("name", ["coffee", "chelsea", "rocket"])
def test_no_person_in_photos_without_one(name, person_model):
    from skimage import data

    # The selfie model paints the cat and the cup "person" with lower confidence: rejected.
    img = getattr(data, name)()
    scene = perceive(img, seg="person", depth="classic", models_dir=person_model.parent.parent)
    assert not (scene.segment_category == PERSON_CATEGORY_ID).any()
    assert any("no person found" in w for w in scene.meta["warnings"])
    assert scene.segment_isthing.sum() <= 4  # classic found things as usual
