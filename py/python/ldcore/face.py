"""The face detector in-process, for ``ldcore.eval(plan, scene)``'s face onset.

``boxes(images, models_dir)`` runs the perception sidecar's detector
(:func:`ldcore.perception.face.detect_faces`, BlazeFace short range by cv2.dnn) on the photo
and the partial paintings ld-core hands over, in this process. When the detector cannot run
here (``ldcore.perception`` or OpenCV not installed, the model not fetched) it returns the
reason as a string instead, and the evaluation reports ``{"status": "no detector", "why": ...}``.
"""

from __future__ import annotations

from typing import Any

Box = tuple[float, float, float, float, float]


def boxes(images: list[Any], models_dir: str | None = None) -> list[list[Box]] | str:
    """The faces in each image (``(x0, y0, x1, y1, score)``, best first), or why none can be
    looked for."""
    try:
        from ldcore.perception.errors import BackendUnavailableError
        from ldcore.perception.face import detect_faces, model_path
    except ImportError as exc:
        return f"the face detector needs ldcore.perception and OpenCV ({exc})"
    try:
        model = model_path(models_dir)
        return [detect_faces(im, model) for im in images]
    except BackendUnavailableError as exc:
        return str(exc)
