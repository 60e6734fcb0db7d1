"""Zero-sum matrix games: the value and both optimal strategies from one LP and its duals.

A 2x2 game with a unique equilibrium is solved in closed form instead
(:mod:`gutopt.games.closed_form`), verified by the same certificate as the LP's answer.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._strategies import clean_distribution, first_occurrences
from gutopt.games._validation import as_payoff_matrix
from gutopt.games.certificates import certificate_tol, nash_regrets
from gutopt.games.closed_form import solve_2x2
from gutopt.games.equilibrium import Equilibrium
from gutopt.games.lp import LinearProgram, LPStatus, SolverError, resolve_backend, solve_lp


def solve_zero_sum(A: ArrayLike, *, backend: str = "auto", closed_form: bool = True) -> Equilibrium:
    """Solve the zero-sum game with row payoff ``A`` (row maximises, column minimises ``A``).

    The row player's maximin LP, on ``M = A / max|A|`` (scale-free tolerances)::

        maximise  v   over x in R^m, v in R
        s.t.      M^T x >= v 1,   1^T x = 1,   x >= 0

    Its duals on the ``n`` rows ``M^T x >= v 1`` are the column player's minimax strategy
    (LP duality), so one LP gives both strategies. The answer is verified before it is
    returned: the value must equal the row strategy's worst case ``min_j (x^T A)_j`` and
    the column strategy's worst case ``max_i (A y)_i`` within ``tol``.

    A 2x2 game whose equilibrium is unique (a strict pure saddle point, or no pure saddle
    point at all) is solved in closed form when ``closed_form`` is true
    (:func:`gutopt.games.closed_form.solve_2x2`; ``method="zero-sum-2x2"``,
    ``backend="closed-form"``): the same strategies as the LP's up to rounding, verified by
    the same certificate (an answer failing it falls back to the LP). The other 2x2 games
    (ties) and all larger ones are solved by the LP.

    Ties: exactly equal rows (columns) are merged before solving and the merged strategy's
    probability goes to the first of them, so equal strategies never split their mass and
    the earlier label wins. Other non-unique optima (e.g. weakly dominated strategies
    that are still optimal) get the simplex method's basic solution, deterministic for a
    given backend.

    Parameters
    ----------
    A : array_like
        Row player's payoff, shape ``(m, n)`` [payoff units]; the column player receives ``-A``.
    backend : str
        LP backend: ``"auto"``, ``"highspy"`` or ``"scipy"`` (see :mod:`gutopt.games.lp`).
    closed_form : bool
        Solve 2x2 games with a unique equilibrium by formula (default) rather than the LP.

    Returns
    -------
    Equilibrium
        ``row_value`` is the game value ``x^T A y``, ``col_value = -row_value``. When several
        optimal strategies exist, the one returned is the simplex method's basic solution
        (deterministic for a given backend).

    Raises
    ------
    ValueError
        If ``A`` is empty, not 2-D or not finite.
    SolverError
        If HiGHS does not report an optimal solution or the answer fails its certificate.
    """
    start = time.perf_counter()
    a = as_payoff_matrix(A, "A")
    backend = resolve_backend(backend)  # a bad name fails whichever path solves the game
    if closed_form and a.shape == (2, 2):
        eq = _closed_form(a, start)
        if eq is not None:
            return eq
    rows = first_occurrences(a)
    cols = first_occurrences(a.T)
    sub = a[np.ix_(rows, cols)]
    m, n = sub.shape
    scale = float(np.max(np.abs(sub)))
    M = sub / scale if scale > 0 else sub
    c = np.zeros(m + 1)
    c[-1] = -1.0
    G = np.hstack([-M.T, np.ones((n, 1))])
    A_eq = np.zeros((1, m + 1))
    A_eq[0, :m] = 1.0
    lb = np.zeros(m + 1)
    lb[-1] = -np.inf
    problem = LinearProgram(c=c, A_ub=G, b_ub=np.zeros(n), A_eq=A_eq, b_eq=np.ones(1), lower=lb)
    sol = solve_lp(problem, backend=backend)
    if not sol.success:
        raise SolverError(f"zero-sum LP ({m}x{n}) failed: HiGHS status {sol.describe()!r}")
    x = np.zeros(a.shape[0])
    y = np.zeros(a.shape[1])
    x[rows] = clean_distribution(sol.x[:m])
    y[cols] = clean_distribution(sol.z)
    value = float(x @ a @ y)
    tol = certificate_tol(a)
    row_regret, col_regret = nash_regrets(a, -a, x, y)
    lp_value = -sol.objective * (scale if scale > 0 else 1.0)
    # written as "not <=" so that a NaN anywhere fails the certificate
    if not (row_regret <= tol and col_regret <= tol and abs(lp_value - value) <= tol):
        raise SolverError(
            f"zero-sum LP ({m}x{n}) answer failed its certificate: value {value:.12g}, "
            f"LP value {lp_value:.12g}, row worst case {float((x @ a).min()):.12g}, column worst "
            f"case {float((a @ y).max()):.12g}, tolerance {tol:.3g}"
        )
    return _certified(x, y, value, tol, sol.status, start, "zero-sum-lp", sol.backend)


def _closed_form(a: np.ndarray, start: float) -> Equilibrium | None:
    """Return the closed-form equilibrium of the 2x2 game ``a``, certified (None: use the LP)."""
    answer = solve_2x2(a)
    if answer is None:
        return None
    x, y, formula_value = answer
    ay = a @ y
    xa = x @ a
    value = float(xa @ y)
    tol = certificate_tol(a)
    # the LP path's certificate: no pure deviation gains more than tol, and the value
    # agrees with the formula's (written as "not <=" so that a NaN fails it)
    row_regret = float(ay.max()) - value
    col_regret = value - float(xa.min())
    if not (row_regret <= tol and col_regret <= tol and abs(formula_value - value) <= tol):
        return None
    return _certified(x, y, value, tol, LPStatus.OPTIMAL, start, "zero-sum-2x2", "closed-form")


def _certified(
    x: np.ndarray,
    y: np.ndarray,
    value: float,
    tol: float,
    status: LPStatus,
    start: float,
    method: str,
    backend: str,
) -> Equilibrium:
    """Return the certified zero-sum equilibrium ``(x, y)`` of row value ``value``."""
    return Equilibrium(
        row_strategy=x,
        col_strategy=y,
        row_value=value,
        col_value=-value,
        status=status,
        solve_time=time.perf_counter() - start,
        method=method,
        degenerate=False,
        row_tol=tol,
        col_tol=tol,
        backend=backend,
    )
