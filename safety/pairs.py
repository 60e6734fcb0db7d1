"""Pair rows: their terms, and which pairs provably cannot bind (screening).

Screening bound.  For a pair ``i < j`` with ``e = p_i - p_j`` the left side of its row is
``L(v) = 2 e^T (v_j - v_i)``, so ``|L(v)| <= 2 ||e|| (||v_i|| + ||v_j||)`` (Cauchy-Schwarz),
with equality at ``v_i = -m_i e/||e||``, ``v_j = m_j e/||e||``.  A pair with

    gamma h_ij^3 >= 2 ||e|| (m_i + m_j)                                  (*)

therefore holds for every velocity with ``||v_i|| <= m_i`` and ``||v_j|| <= m_j``.

* Octagon rows present: every feasible ``v_i`` lies in an octagon inside the disc of
  radius ``m_i``, so a pair meeting (*) is implied by the octagon rows.  Leaving it out
  changes neither the feasible set nor the optimum: a proof, no check needed.
* Prescale only: the nominal is speed-limited but the QP's answer is not (the filter may
  speed a robot up to get it out of the way), so (*) is only a screening.  The filter then
  checks every dropped row at the answer; a violated one is added and the QP solved again
  (after two rounds with all pairs).  An answer that satisfies the dropped rows is feasible
  for the full QP and optimal for a relaxation of it, hence the full QP's optimum.

* Wheel rows (unicycles with :class:`safety.settings.WheelLimits`) only shrink the feasible
  set.  A pair implied by the octagon rows is still implied when more rows are added, and
  an answer of the smaller QP that satisfies the dropped rows is still its optimum.  So the
  bound (*), computed without the wheel rows, stays valid with them, in both modes.

A pair inside the safety radius (``h < 0``) always fails (*) and is kept.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

__all__ = ["binding_candidates", "pair_indices", "pair_lhs", "pair_terms", "with_margin"]


@lru_cache(maxsize=16)
def _pair_indices_cached(num_robots: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    i, j = np.triu_indices(num_robots, 1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def pair_indices(num_robots: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """All pairs ``i < j`` in the Robotarium's row order (read-only arrays).

    Parameters
    ----------
    num_robots : int
        Number of robots N.

    Returns
    -------
    tuple of numpy.ndarray
        ``(I, J)``, each of length N(N-1)/2.
    """
    return _pair_indices_cached(int(num_robots))


def pair_terms(
    points: NDArray[np.float64],
    i: NDArray[np.intp],
    j: NDArray[np.intp],
    safety_radius: float,
    barrier_gain: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Differences, distances and right sides of the pair rows.

    Parameters
    ----------
    points : numpy.ndarray, shape (2, N)
        Point positions [m].
    i, j : numpy.ndarray of int
        Pair index arrays (``i < j``).
    safety_radius : float
        ``Ds`` [m].
    barrier_gain : float
        ``gamma`` [1/(m^4 s)].

    Returns
    -------
    e : numpy.ndarray, shape (2, P)
        ``p_i - p_j`` [m].
    dist : numpy.ndarray, shape (P,)
        ``||p_i - p_j||`` [m].
    rhs : numpy.ndarray, shape (P,)
        ``gamma h^3`` [m^2/s] with ``h = dist^2 - Ds^2``.
    """
    e = points.take(i, axis=1) - points.take(j, axis=1)
    d2 = e[0] * e[0] + e[1] * e[1]
    h = d2 - safety_radius * safety_radius
    return e, np.sqrt(d2), barrier_gain * (h * h * h)


def binding_candidates(
    dist: NDArray[np.float64], rhs: NDArray[np.float64], speed_sum: NDArray[np.float64] | float
) -> NDArray[np.bool_]:
    """Pairs that may bind: those failing the screening bound (*) of the module docstring.

    Parameters
    ----------
    dist : numpy.ndarray, shape (P,)
        Pair distances [m].
    rhs : numpy.ndarray, shape (P,)
        Right sides ``gamma h^3`` [m^2/s].
    speed_sum : numpy.ndarray or float
        ``S_ij`` [m/s], a bound on ``||v_i|| + ||v_j||`` valid for the QP's answers.

    Returns
    -------
    numpy.ndarray of bool, shape (P,)
        True where the row must be kept.
    """
    return rhs < 2.0 * dist * speed_sum


def with_margin(
    dist: NDArray[np.float64],
    speed_sum: NDArray[np.float64] | float,
    safety_radius: float,
    barrier_gain: float,
    margin: float,
) -> NDArray[np.bool_]:
    """Pairs that would be candidates if they were ``margin`` metres closer (hysteresis).

    Parameters
    ----------
    dist : numpy.ndarray, shape (P,)
        Pair distances [m].
    speed_sum : numpy.ndarray or float
        ``S_ij`` [m/s] as in :func:`binding_candidates`.
    safety_radius : float
        ``Ds`` [m].
    barrier_gain : float
        ``gamma`` [1/(m^4 s)].
    margin : float
        Distance margin [m] (>= 0).

    Returns
    -------
    numpy.ndarray of bool, shape (P,)
        A superset of :func:`binding_candidates` at the same distances.
    """
    closer = np.maximum(dist - margin, 0.0)
    h = closer * closer - safety_radius * safety_radius
    return barrier_gain * (h * h * h) < 2.0 * dist * speed_sum


def pair_lhs(
    e: NDArray[np.float64],
    i: NDArray[np.intp],
    j: NDArray[np.intp],
    velocities: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Left sides ``2 (p_i - p_j)^T (v_j - v_i)`` [m^2/s] of the pair rows.

    Parameters
    ----------
    e : numpy.ndarray, shape (2, P)
        ``p_i - p_j`` [m].
    i, j : numpy.ndarray of int
        Pair index arrays.
    velocities : numpy.ndarray, shape (2, N)
        Point velocities [m/s].

    Returns
    -------
    numpy.ndarray, shape (P,)
        The left sides.
    """
    dv = velocities.take(j, axis=1) - velocities.take(i, axis=1)
    return 2.0 * (e[0] * dv[0] + e[1] * dv[1])
