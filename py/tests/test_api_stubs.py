"""The checked-in type stubs (`ldcore/_ldcore.pyi`) describe the built native module: the same
names (module level and per class), and mypy's stubtest finds no signature mismatch."""

from __future__ import annotations

import ast
import inspect
import os
import subprocess
import sys
from pathlib import Path

from ldcore import _ldcore

PY_ROOT = Path(__file__).resolve().parents[1]
STUB = PY_ROOT / "python/ldcore/_ldcore.pyi"


def stub_names() -> tuple[set[str], dict[str, set[str]]]:
    tree = ast.parse(STUB.read_text())
    top: set[str] = set()
    classes: dict[str, set[str]] = {}
    for node in tree.body:
        if isinstance(node, ast.ClassDef):
            top.add(node.name)
            classes[node.name] = {
                n.name for n in node.body if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef)
            }
        elif isinstance(node, ast.FunctionDef):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            top.add(node.target.id)
        elif isinstance(node, ast.Assign):
            top.update(t.id for t in node.targets if isinstance(t, ast.Name))
    top -= {"_Path"}  # a private alias of the stub
    return top, classes


def public(names: object) -> set[str]:
    return {n for n in dir(names) if not n.startswith("_")} | (
        {"__version__", "__all__", "__len__"} & set(dir(names))
    )


def test_stub_names_match_the_module():
    top, classes = stub_names()
    assert top == public(_ldcore), "stub and module differ at module level"
    assert set(_ldcore.__all__) | {"__all__"} == top
    for name, members in classes.items():
        cls = getattr(_ldcore, name)
        # a constructor and the context-manager methods are dunders dir() lists on every class
        members -= {"__new__", "__enter__", "__exit__"}
        assert members == public(cls) - {"__all__"}, name
    # every native callable carries a text signature, which stubtest compares
    assert inspect.signature(_ldcore.plan).parameters["n"].default == 2000


def test_stubtest_finds_no_mismatch():
    env = {**os.environ, "PYTHONPATH": str(PY_ROOT / "python")}
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "ldcore._ldcore", "--mypy-config-file", os.devnull],
        capture_output=True,
        text=True,
        cwd=PY_ROOT,
        env=env,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Success" in r.stdout
