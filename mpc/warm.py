"""Warm starts per robot id: one row per robot, and the last batch's rows as one block.

A robot's warm start is one row ``(plan (N, nu) row-major, lam_x, lam_g)`` of the batch it
was last solved in (the previous input of the rate cost is the plan's first input).  The rows
are kept in a dict by robot id, so any id set can be solved in any order; and, because a
closed loop solves the same ids in the same order every step, the last batch's rows are
also kept as the one ``(M, row)`` array they were written in: when the next batch has the
same ids, that array is the warm start as is (no dict look-ups, no stacking).
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["WarmStarts"]

FloatArray = NDArray[np.float64]


class WarmStarts:
    """The warm-start rows of every robot id (see the module notes)."""

    def __init__(self) -> None:
        self._rows: dict[Hashable, FloatArray] = {}
        # (ids, rows) of the last store: rows[j] is the row of ids[j].  Valid while nothing
        # else was stored or dropped since.
        self._block: tuple[tuple[Hashable, ...], FloatArray] | None = None

    def __getstate__(self) -> dict[str, object]:
        return {"rows": self._rows}

    def __setstate__(self, state: dict[str, object]) -> None:
        self._rows = state["rows"]  # type: ignore[assignment]
        self._block = None

    @property
    def ids(self) -> frozenset[Hashable]:
        """Robot ids that have a warm start."""
        return frozenset(self._rows)

    def clear(self, ids: Sequence[Hashable] | None = None) -> None:
        """Drop the rows of ``ids`` (unknown ids are ignored); None drops all."""
        self._block = None
        if ids is None:
            self._rows.clear()
            return
        for robot in ids:
            self._rows.pop(robot, None)

    def lookup(
        self, ids: tuple[Hashable, ...]
    ) -> tuple[FloatArray | None, NDArray[np.bool_] | None]:
        """Return the stored rows of the warm robots of ``ids`` and which robots are warm.

        Returns
        -------
        rows : numpy.ndarray, shape (K, row), or None
            The rows of the K warm robots, in ``ids`` order (None when K = 0).
        warm : numpy.ndarray of bool, shape (M,), or None
            Which of ``ids`` are warm; None means all of them (then ``rows`` has M rows).
        """
        block = self._block
        if block is not None and block[0] == ids:
            return block[1], None
        found = [self._rows.get(robot) for robot in ids]
        stored = [row for row in found if row is not None]
        if len(stored) == len(ids):
            return np.stack(stored), None
        warm = np.array([row is not None for row in found], dtype=bool)
        return (np.stack(stored) if stored else None), warm

    def store(self, ids: tuple[Hashable, ...], rows: FloatArray) -> None:
        """Keep ``rows[j]`` (a view of ``rows``) as the warm start of ``ids[j]``."""
        for j, robot in enumerate(ids):
            self._rows[robot] = rows[j]
        self._block = (ids, rows)
