"""Closed-form solution of 2x2 zero-sum games whose equilibrium is unique.

A 2x2 zero-sum game ``A = [[a, b], [c, d]]`` (row maximises, column minimises) has a unique
equilibrium in exactly two cases, both solved here without an LP:

- a *strict* pure saddle point: an entry strictly below the other entry of its row and
  strictly above the other entry of its column; both players play it;
- no pure saddle point at all, not even a weak one (an entry ``<=`` the other of its row
  and ``>=`` the other of its column): the equilibrium is completely mixed, with the
  indifference solution::

      x = (d - c, a - b) / (a - b - c + d),   y = (d - b, a - c) / (a - b - c + d),
      value = (a d - b c) / (a - b - c + d).

Every other 2x2 game (a weak saddle point that is not strict: equal entries, equal rows
or columns) has several optimal strategies; :func:`solve_2x2` returns ``None`` for it and the
caller solves the LP, whose basic solution picks one of them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["solve_2x2"]


def _pure(a: float, b: float, c: float, d: float) -> tuple[int, int] | bool | None:
    """Return the strict saddle point ``(i, j)``, ``None`` if none, ``False`` if degenerate.

    Degenerate: some entry is a weak saddle point that is not strict (several equilibria).
    """
    rows = ((a, b), (c, d))
    strict = None
    for i in (0, 1):
        for j in (0, 1):
            v = rows[i][j]
            other_in_row = rows[i][1 - j]
            other_in_col = rows[1 - i][j]
            if v <= other_in_row and v >= other_in_col:
                if v < other_in_row and v > other_in_col:
                    strict = (i, j)
                else:
                    return False
    return strict


def solve_2x2(A: np.ndarray) -> tuple[np.ndarray, np.ndarray, float] | None:
    """Return the unique equilibrium of the 2x2 zero-sum game ``A`` (``None`` if not unique).

    Parameters
    ----------
    A : numpy.ndarray
        Finite row payoff, shape ``(2, 2)`` [payoff units] (not validated here).

    Returns
    -------
    tuple or None
        ``(x, y, value)``: the row and column strategies (shape ``(2,)``, on the simplex)
        and the game value ``x^T A y`` predicted by the formula [payoff units]; ``None``
        when the game has several equilibria (a non-strict weak saddle point).
    """
    a, b = float(A[0, 0]), float(A[0, 1])
    c, d = float(A[1, 0]), float(A[1, 1])
    saddle = _pure(a, b, c, d)
    if saddle is False:
        return None
    x = np.zeros(2)
    y = np.zeros(2)
    if saddle is not None:
        i, j = saddle
        x[i] = 1.0
        y[j] = 1.0
        return x, y, float(A[i, j])
    # No weak saddle point: (d - c) and (a - b) have the same sign, as do (d - b), (a - c),
    # so the denominators are nonzero and every probability is strictly inside (0, 1).
    x_total = (d - c) + (a - b)
    y_total = (d - b) + (a - c)
    x[0], x[1] = (d - c) / x_total, (a - b) / x_total
    y[0], y[1] = (d - b) / y_total, (a - c) / y_total
    return x, y, (a * d - b * c) / x_total
