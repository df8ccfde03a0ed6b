"""Perception sidecar: photo -> ``scene.npz`` (contract 1, version 1).

Panoptic segmentation (things and stuff) and monocular depth (1 = nearest), offline by
default and with pretrained models when their weights are present.

Python API::

    from ldcore.perception import perceive, run, write_scene, read_scene, validate_scene

    scene = perceive("photo.jpg", seg="auto", depth="auto")   # -> Scene (validated)
    save_scene("scene.npz", scene)                            # atomic write
    summary = run("photo.jpg", "scene.npz", seg="classic")    # perceive + write, JSON summary
    write_scene("mine.npz", image=..., depth=..., panoptic=..., segment_id=...,
                segment_isthing=...)                          # hand-made scenes

Backends: segmentation ``classic`` | ``person`` | ``mask2former`` | ``detectron2``; depth
``classic`` | ``midas`` | ``depth-anything``; ``auto`` picks the best one whose weights are
present locally. torch and transformers are imported only by the model backends
(``pip install 'ldcore[models]'``). Command line: ``python -m ldcore.perception --help``.
"""

from __future__ import annotations

from .errors import (
    BackendUnavailableError,
    BadInputError,
    PerceptionError,
    SceneContractError,
)
from .loading import DEFAULT_MAX_SIDE, LoadedImage, load_image, prepare_array
from .pipeline import DEPTH_BACKENDS, SEG_BACKENDS, perceive, run, summary
from .registry import MODELS, ModelSpec, fetch, locate, models_dirs
from .scene import (
    SCENE_KEYS,
    SCENE_VERSION,
    Scene,
    read_scene,
    save_scene,
    validate_scene,
    write_scene,
)

__all__ = [
    "DEFAULT_MAX_SIDE",
    "DEPTH_BACKENDS",
    "MODELS",
    "SCENE_KEYS",
    "SCENE_VERSION",
    "SEG_BACKENDS",
    "BackendUnavailableError",
    "BadInputError",
    "LoadedImage",
    "ModelSpec",
    "PerceptionError",
    "Scene",
    "SceneContractError",
    "fetch",
    "load_image",
    "locate",
    "models_dirs",
    "perceive",
    "prepare_array",
    "read_scene",
    "run",
    "save_scene",
    "summary",
    "validate_scene",
    "write_scene",
]
