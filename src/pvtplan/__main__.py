"""``python -m pvtplan``: the same command line as ``pvtplan``."""

from __future__ import annotations

from .cli import main

if __name__ == "__main__":
    main()
