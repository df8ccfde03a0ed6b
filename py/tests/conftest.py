"""Shared fixtures: photos from scikit-image, the tiny random transformers models in a
temporary models folder, the person model; and the rule that a test whose requirement is
missing fails under ``LD_STRICT_TESTS=1``. Helpers (ld-cli, synthetic scenes, the model
builders) are in the ``support`` package beside this file."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest
import support.scenes
from support.models import save_tiny_models

HAVE_TORCH = all(importlib.util.find_spec(m) is not None for m in ("torch", "transformers"))

# `make test` (and so CI) sets LD_STRICT_TESTS=1: a test that cannot run there is a failure,
# never a skip counted as a pass. Elsewhere (a base install without torch) it is skipped.
STRICT = os.environ.get("LD_STRICT_TESTS") == "1"


def skip_or_fail(reason: str) -> None:
    """Skip a test whose optional requirement is missing, or fail it under LD_STRICT_TESTS."""
    if STRICT:
        pytest.fail(f"{reason} (LD_STRICT_TESTS=1: required here)")
    pytest.skip(reason)


@pytest.fixture(scope="session")
def astronaut() -> np.ndarray:
    return support.scenes.astronaut()


@pytest.fixture(scope="session")
def coffee() -> np.ndarray:
    from skimage import data

    return data.coffee()


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A models folder laid out as the registry expects, with tiny random models."""
    if not HAVE_TORCH:
        skip_or_fail("torch/transformers not installed (pip install -r requirements-test.txt)")
    return save_tiny_models(tmp_path_factory.mktemp("models"))


@pytest.fixture(scope="session")
def person_model() -> Path:
    """MediaPipe's selfie-segmentation .tflite: found in the models dirs, else extracted
    from the mediapipe wheel with ``pip download`` (PyPI access) into the default cache."""
    from ldcore.perception import registry
    from ldcore.perception.errors import PerceptionError

    loc = registry.locate("person", None)
    if loc is not None and loc.path is not None:
        return loc.path
    try:
        return registry.fetch_person_model(quiet=True)
    except PerceptionError as exc:
        skip_or_fail(f"person model not present and not downloadable: {exc}")


@pytest.fixture(scope="session")
def face_model() -> Path:
    """MediaPipe's BlazeFace short-range .tflite: found in the models dirs, else extracted
    from the mediapipe wheel with ``pip download`` (PyPI access) into the default cache."""
    from ldcore.perception import registry
    from ldcore.perception.errors import PerceptionError

    found = registry.locate_face_model()
    if found is not None:
        return found
    try:
        return registry.fetch_face_model(quiet=True)
    except PerceptionError as exc:
        skip_or_fail(f"face model not present and not downloadable: {exc}")
