"""The ``ld-cli`` binary the tests run: ``$LD_CLI``, else the release or debug build in Cargo's
target folder (``$CARGO_TARGET_DIR``, else target/ in the checkout)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[3]


def target_dir() -> Path:
    """Cargo's target folder, as cargo finds it from the checkout's root."""
    given = os.environ.get("CARGO_TARGET_DIR")
    return (REPO / given) if given else REPO / "target"


def find_ld_cli(profiles: tuple[str, ...] = ("release", "debug")) -> str | None:
    """The ``ld-cli`` to run (``$LD_CLI``, else the first of ``profiles`` built), or ``None``."""
    for cand in (os.environ.get("LD_CLI"), *(target_dir() / p / "ld-cli" for p in profiles)):
        if cand and Path(cand).is_file():
            return str(cand)
    return None


def ld_cli() -> str:
    """The ``ld-cli`` to run; fails the test (never skips it) when none is built."""
    import pytest

    found = find_ld_cli()
    if found is None:
        pytest.fail("ld-cli is not built: run `cargo build --release -p ld-cli` or set LD_CLI")
    return found


def run_cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """``ld-cli ARGS...`` with its output captured as text."""
    return subprocess.run([ld_cli(), *args], capture_output=True, text=True, env=env)


def run_cli_ok(*args: str) -> subprocess.CompletedProcess[str]:
    """``ld-cli ARGS...``, which must succeed (the assertion shows its stderr)."""
    r = run_cli(*args)
    assert r.returncode == 0, r.stderr
    return r


def run_cli_json(*args: str) -> dict[str, Any]:
    """``ld-cli ARGS... --json``, which must succeed: its JSON summary."""
    return json.loads(run_cli_ok(*args, "--json").stdout)
