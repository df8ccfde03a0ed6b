"""Helpers shared by the tests (py/tests) and the benchmark scripts (py/scripts), once:

* :mod:`support.cli` - the ``ld-cli`` binary under test and running it;
* :mod:`support.scenes` - synthetic scenes (arrays, ``scene.npz`` files, ``ldcore.Scene``,
  plans of them);
* :mod:`support.models` - transformers models built from configs without weights (tiny ones for
  the tests, the released architectures for the benchmarks).

The tests import them as ``support.*`` (pytest puts py/tests on ``sys.path``); a script adds
py/tests to ``sys.path`` first. Nothing here imports torch or the native module at import time.
"""
