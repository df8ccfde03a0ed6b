"""Hiding a name of the native module from ``ldcore``, as a build without it would look."""

from __future__ import annotations

import pytest


def hide_native(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    """``ldcore.<name>`` raises ``AttributeError`` until the test ends, whether or not this
    build of the native module has it (``ldcore`` serves its names lazily from it)."""
    import ldcore
    import ldcore._ldcore

    monkeypatch.delitem(vars(ldcore), name, raising=False)
    monkeypatch.delattr(ldcore._ldcore, name, raising=False)
