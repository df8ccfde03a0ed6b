"""Errors of the perception sidecar, each with the exit code the command line uses.

Exit codes (stable; ``ld-cli plan`` relies on them):

* 0 - scene written.
* 1 - a backend, a Python package or model weights are missing; the message names the fix
  (a pip extra or ``python -m ldcore.perception models fetch NAME``).
* 2 - bad input: unreadable, corrupt, empty or zero-size image, bad arguments, an output path
  that cannot be written.
* 3 - internal error (a bug): the message says so.
"""

from __future__ import annotations


class PerceptionError(Exception):
    """Base class; ``exit_code`` is what ``python -m ldcore.perception`` exits with."""

    exit_code: int = 3
    kind: str = "internal"


class BadInputError(PerceptionError, ValueError):
    """The photo (or an argument) cannot be used."""

    exit_code = 2
    kind = "bad_input"


class BackendUnavailableError(PerceptionError, RuntimeError):
    """A backend cannot run here: a package or model weights are missing."""

    exit_code = 1
    kind = "missing_backend"


def _bindings_scene_error() -> tuple[type[Exception], ...]:
    """``ldcore.errors.SceneError`` when the ``ldcore`` bindings are installed, else nothing.

    ``ldcore.errors`` is pure Python and never loads the native module, so it imports
    whenever the bindings' distribution is installed, built or not. Installed alone, this
    package has no ``ldcore/__init__.py`` (``ldcore`` is then a namespace package holding only
    ``perception``) and the import fails.
    """
    try:
        from ldcore.errors import SceneError as bindings_scene_error
    except ImportError:
        return ()
    return (bindings_scene_error,)


class SceneError(PerceptionError, *_bindings_scene_error(), ValueError):  # type: ignore[misc]
    """A scene that breaks contract 1 (``scene.npz``; see ARCHITECTURE.md): the message names
    the key, and so does ``key`` (``None`` when a file as a whole cannot be read); ``path`` is
    the file, when there is one.

    With the ``ldcore`` bindings installed this is also an ``ldcore.SceneError`` (so an
    ``ldcore.LdError``): one ``except ldcore.SceneError`` catches a broken scene whether the
    native module or the sidecar found it. Alone, it is a ``PerceptionError`` and a
    ``ValueError`` with the same fields.
    """

    exit_code = 3
    kind = "contract"

    def __init__(self, message: str, *, key: str | None = None, path: str | None = None) -> None:
        super().__init__(message)
        self.key = key
        self.path = path


MODELS_EXTRA_HINT = (
    "install the models extra of ldcore-perception (torch + transformers): "
    "pip install './py/perception[models]' in the project checkout"
)
