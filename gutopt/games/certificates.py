"""Certificates that check solver answers: Nash regrets and correlated obedience.

The solvers in :mod:`gutopt.games` call these on every answer before returning it
(Nashpy style); users can call them on any strategy pair.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._validation import (
    as_mixed_strategy,
    as_payoff_matrix,
    as_payoff_pair,
    as_tolerance,
)

#: Relative tolerance of the solvers' own certificate check: an answer is accepted when no
#: pure deviation gains a player more than ``CERTIFICATE_RTOL`` times that player's largest
#: absolute payoff (each player in its own payoff units: a player whose payoffs are 1e10
#: cannot loosen the check of one whose payoffs are 1, and payoffs of 1e-10 are checked at
#: 1e-19, not at an absolute 1e-9 that would certify anything).
CERTIFICATE_RTOL = 1e-9


def certificate_tol(payoff: np.ndarray) -> float:
    """Certificate tolerance of one player, ``CERTIFICATE_RTOL * max|payoff|`` (its units).

    Parameters
    ----------
    payoff : numpy.ndarray
        That player's payoff matrix (finite).

    Returns
    -------
    float
        The tolerance (0 for an all-zero payoff, whose regrets are exactly 0).
    """
    return CERTIFICATE_RTOL * float(np.max(np.abs(payoff)))


def nash_regrets(A: ArrayLike, B: ArrayLike, x: ArrayLike, y: ArrayLike) -> tuple[float, float]:
    """Largest gain of a pure deviation for each player.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units].
    x, y : array_like
        Row and column mixed strategies, shapes ``(m,)`` and ``(n,)``.

    Returns
    -------
    tuple of float
        ``(max_i (A y)_i - x^T A y, max_j (x^T B)_j - x^T B y)`` [payoff units], each ``>= 0``
        up to rounding when ``x`` and ``y`` are distributions.
    """
    a, b = as_payoff_pair(A, B)
    xv = as_mixed_strategy(x, a.shape[0], "x")
    yv = as_mixed_strategy(y, a.shape[1], "y")
    ay = a @ yv
    xb = xv @ b
    return float(ay.max() - xv @ ay), float(xb.max() - xb @ yv)


def _is_distribution(p: np.ndarray, tol: float) -> bool:
    return bool(np.all(p >= -tol) and abs(p.sum() - 1.0) <= tol)


def is_nash(A: ArrayLike, B: ArrayLike, x: ArrayLike, y: ArrayLike, tol: float = 1e-9) -> bool:
    """Certify a Nash equilibrium: no pure deviation gains more than ``tol``.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units].
    x, y : array_like
        Candidate mixed strategies, shapes ``(m,)`` and ``(n,)``.
    tol : float
        Absolute tolerance [payoff units] on the regrets and on the simplex conditions
        (``x >= -tol``, ``|sum(x) - 1| <= tol``).

    Returns
    -------
    bool
        ``True`` if ``x`` and ``y`` are distributions within ``tol`` and both regrets of
        :func:`nash_regrets` are at most ``tol``.

    Raises
    ------
    ValueError
        On invalid payoffs, wrong strategy shapes, non-finite values or ``tol < 0``.
    """
    tol = as_tolerance(tol, "tol")
    a, b = as_payoff_pair(A, B)
    xv = as_mixed_strategy(x, a.shape[0], "x")
    yv = as_mixed_strategy(y, a.shape[1], "y")
    if not (_is_distribution(xv, tol) and _is_distribution(yv, tol)):
        return False
    row_regret, col_regret = nash_regrets(a, b, xv, yv)
    return row_regret <= tol and col_regret <= tol


def obedience_violations(A: ArrayLike, B: ArrayLike, P: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Gains from disobeying a correlated recommendation.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units].
    P : array_like
        Joint distribution over strategy pairs, shape ``(m, n)``.

    Returns
    -------
    row_gain : numpy.ndarray
        ``row_gain[i, k] = sum_j P[i, j] (A[k, j] - A[i, j])``, shape ``(m, m)``: expected
        gain of playing ``k`` when told ``i`` (weighted by the probability of being told ``i``).
    col_gain : numpy.ndarray
        ``col_gain[j, l] = sum_i P[i, j] (B[i, l] - B[i, j])``, shape ``(n, n)``.
        Obedience holds when every entry of both is ``<= 0``.
    """
    a, b = as_payoff_pair(A, B)
    p = as_payoff_matrix(P, "P")
    if p.shape != a.shape:
        raise ValueError(f"P must have the payoff shape {a.shape}, got {p.shape}")
    # row_gain[i, k] = (P A^T)[i, k] - (P * A).sum(1)[i]
    row_gain = p @ a.T - (p * a).sum(axis=1)[:, None]
    col_gain = p.T @ b - (p * b).sum(axis=0)[:, None]
    return row_gain, col_gain


def is_correlated_equilibrium(A: ArrayLike, B: ArrayLike, P: ArrayLike, tol: float = 1e-9) -> bool:
    """Certify a correlated equilibrium: ``P`` is a distribution and every obedience holds.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units].
    P : array_like
        Candidate joint distribution, shape ``(m, n)``.
    tol : float
        Absolute tolerance (payoff units for obedience, probability for the simplex).

    Returns
    -------
    bool
        ``True`` if ``P >= -tol``, ``|sum(P) - 1| <= tol`` and no obedience gain exceeds ``tol``.
    """
    tol = as_tolerance(tol, "tol")
    row_gain, col_gain = obedience_violations(A, B, P)
    p = np.asarray(P, dtype=float)
    if not _is_distribution(p.ravel(), tol):
        return False
    return bool(row_gain.max() <= tol and col_gain.max() <= tol)
