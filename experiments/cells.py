"""The key of a results cell: (team size, speed ratio, method)."""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["Cell", "cell_of"]

#: A cell of a sweep's grid: (n_pursuers, speed_ratio, method).
Cell = tuple[int, float, str]


def cell_of(row: Mapping[str, object]) -> Cell:
    """Return the cell of a result row (CSV strings or a worker's typed values alike)."""
    return (int(str(row["n_pursuers"])), float(str(row["speed_ratio"])), str(row["method"]))
