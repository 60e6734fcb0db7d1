"""The QP's answer from a guessed active set, certified by the KKT conditions.

For ``min 1/2 ||v - v_nom||^2  s.t.  l <= A v <= u`` (``P = I``, :mod:`safety.settings`)
and a guess of the active rows ``S`` with their bounds ``b_S`` (``u`` where the guess's
multiplier is positive, ``l`` where negative), the equality-constrained minimiser is

    v = v_nom - A_S^T y_S,   (A_S A_S^T) y_S = A_S v_nom - b_S,

one small dense solve.  It is the QP's optimum (unique: the cost is strictly convex) if and
only if it satisfies every row (primal feasibility) and each multiplier has the sign of its
bound (dual feasibility); stationarity and complementarity hold by construction.  This is
OSQP's polishing step done from a known active set.

The filter uses it twice: before OSQP, with the previous call's active set (in a closed loop
the active set rarely changes, so most calls need no iterative solve at all), and after
OSQP, with OSQP's active set (which makes OSQP's answer exact to rounding).  A guess that
fails the certificate is simply discarded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.linalg.lapack import dposv

__all__ = ["ActiveSetSolution", "active_set_solve"]

_DUAL_TOL = 1e-9  # multiplier sign tolerance [row units]: rounding only


@dataclass(frozen=True, eq=False, kw_only=True)
class ActiveSetSolution:
    """A KKT-certified optimum from a guessed active set.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
        The optimum.
    y : numpy.ndarray, shape (m,)
        Row multipliers (nonzero on the active rows).
    primal_residual : float
        Largest row violation at ``x`` (``<= tol``, never negative) [row units].
    """

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    primal_residual: float


def active_set_solve(
    A: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    v_nom: NDArray[np.float64],
    y_guess: NDArray[np.float64],
    tol: float,
    a_nom: NDArray[np.float64] | None = None,
) -> ActiveSetSolution | None:
    """Certified optimum for the active set of ``y_guess``, or None.

    Parameters
    ----------
    A : numpy.ndarray, shape (m, n)
        Constraint matrix (dense: the filter's problems are small).
    lower, upper : numpy.ndarray, shape (m,)
        Row bounds.
    v_nom : numpy.ndarray, shape (n,)
        Unconstrained minimiser.
    y_guess : numpy.ndarray, shape (m,)
        Multipliers whose nonzero entries name the guessed active rows (and sides).
    tol : float
        Accepted row violation (row units).
    a_nom : numpy.ndarray or None, optional
        ``A @ v_nom`` if the caller has it.

    Returns
    -------
    ActiveSetSolution or None
        The optimum when certified, else None.
    """
    active = y_guess.nonzero()[0]
    k = active.size
    if k == 0 or k > v_nom.size:
        return None
    rows = A.take(active, axis=0)
    sign = np.sign(y_guess.take(active))
    # Bound of each active row: u where its multiplier is positive, l where negative.
    bound = np.where(sign > 0.0, upper.take(active), lower.take(active))
    rhs = rows @ v_nom if a_nom is None else a_nom.take(active)
    rhs -= bound
    if k == 1:
        gram = float(rows[0] @ rows[0])
        if not gram > 0.0:
            return None
        y_act = rhs / gram
    else:
        # Cholesky solve of the Gram system (LAPACK dposv); info != 0: not positive definite,
        # i.e. the guessed active rows are linearly dependent.
        _, y_act, info = dposv(rows @ rows.T, rhs)
        if info != 0:
            return None
    # Dual feasibility: upper-bound rows push with y >= 0, lower-bound rows with y <= 0
    # (a NaN from an infinite bound fails too).
    if not (sign * y_act).min() >= -_DUAL_TOL:
        return None
    v = v_nom - y_act @ rows
    av = A @ v
    residual = max(float((av - upper).max()), float((lower - av).max()))
    if not residual <= tol:
        return None
    y = np.zeros(y_guess.size)
    y[active] = y_act
    return ActiveSetSolution(x=v, y=y, primal_residual=max(residual, 0.0))
