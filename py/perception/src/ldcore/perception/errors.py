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


class SceneContractError(PerceptionError, ValueError):
    """Arrays that break contract 1 (scene.npz, version 1); the message names the key."""

    exit_code = 3
    kind = "contract"


MODELS_EXTRA_HINT = "pip install 'ldcore[models]' (torch + transformers)"
