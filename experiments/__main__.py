"""``python -m experiments``: the ``gutopt-experiments`` command line."""

from __future__ import annotations

from experiments.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
