"""Perception sidecar: photo -> ``scene.npz`` (contract 1 of ARCHITECTURE.md).

Panoptic segmentation (things and stuff) and monocular depth (1 = nearest), offline by
default and with pretrained models when their weights are present.

Python API::

    from ldcore.perception import perceive, run, save_scene, write_scene, read_scene

    scene = perceive("photo.jpg", seg="auto", depth="auto")   # -> PerceivedScene
    save_scene("scene.npz", scene)                            # checked, atomic write
    summary = run("photo.jpg", "scene.npz", seg="classic")    # perceive + write, JSON summary
    write_scene("mine.npz", image=..., depth=..., panoptic=..., segment_id=...,
                segment_isthing=...)                          # hand-made scenes

    import ldcore                                             # the bindings, if installed
    ldcore.Scene.from_perception(scene)                       # the native scene, to plan

Backends: segmentation ``classic`` | ``person`` | ``mask2former`` | ``detectron2``; depth
``classic`` | ``midas`` | ``depth-anything``; ``auto`` picks the best one whose weights are
present locally. torch and transformers are imported only by the model backends (the
``models`` extra: ``pip install './py/perception[models]'``). Command line:
``python -m ldcore.perception --help``.

This package is its own distribution, ``ldcore-perception`` (py/perception), pure Python: it
installs without the native ``ldcore`` bindings. Where they are installed, scenes are checked
by them (see :mod:`ldcore.perception.scene`).
"""

from __future__ import annotations

from .errors import BackendUnavailableError, BadInputError, PerceptionError, SceneError
from .loading import DEFAULT_MAX_SIDE, LoadedImage, load_image, prepare_array
from .pipeline import DEPTH_BACKENDS, SEG_BACKENDS, perceive, run, summary
from .registry import MODELS, ModelSpec, fetch, locate, models_dirs
from .scene import (
    SCENE_VERSION,
    PerceivedScene,
    check_scene,
    read_scene,
    save_scene,
    write_scene,
)

__all__ = [
    "DEFAULT_MAX_SIDE",
    "DEPTH_BACKENDS",
    "MODELS",
    "SCENE_VERSION",
    "SEG_BACKENDS",
    "BackendUnavailableError",
    "BadInputError",
    "LoadedImage",
    "ModelSpec",
    "PerceivedScene",
    "PerceptionError",
    "SceneError",
    "check_scene",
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
    "write_scene",
]
