"""``python -m ldcore.perception``: see :mod:`ldcore.perception.cli`."""

from ldcore.perception.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
