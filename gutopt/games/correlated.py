"""Correlated equilibria as one LP over the joint distribution of strategy pairs."""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from gutopt.games._strategies import clean_distribution
from gutopt.games._validation import as_payoff_matrix, as_payoff_pair
from gutopt.games.certificates import certificate_tol, obedience_violations
from gutopt.games.equilibrium import CorrelatedEquilibrium
from gutopt.games.lp import LinearProgram, SolverError, solve_lp

#: Named objectives of :func:`correlated_equilibrium`.
OBJECTIVES = ("welfare", "row", "col", "egalitarian")


def _obedience_rows(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Rows ``G`` with ``G vec(P) <= 0`` meaning obedience (``vec`` is row-major).

    Row player, told ``i``, must not gain by ``k != i``: ``sum_j P[i,j] (A[k,j] - A[i,j]) <= 0``.
    Column player, told ``j``, must not gain by ``l != j``: ``sum_i P[i,j] (B[i,l] - B[i,j]) <= 0``.
    """
    m, n = A.shape
    rows = []
    for i in range(m):
        for k in range(m):
            if k != i:
                g = np.zeros((m, n))
                g[i, :] = A[k, :] - A[i, :]
                rows.append(g.ravel())
    for j in range(n):
        for col in range(n):
            if col != j:
                g = np.zeros((m, n))
                g[:, j] = B[:, col] - B[:, j]
                rows.append(g.ravel())
    return np.array(rows).reshape(len(rows), m * n)


def correlated_equilibrium(
    A: ArrayLike,
    B: ArrayLike,
    objective: str | ArrayLike = "welfare",
    *,
    backend: str = "auto",
) -> CorrelatedEquilibrium:
    """Find the correlated equilibrium of ``(A, B)`` maximising a linear objective (one LP).

    Variables: the joint distribution ``P`` (m x n, ``P >= 0``, ``sum P = 1``) subject to the
    ``m(m-1) + n(n-1)`` obedience constraints (see :func:`_obedience_rows`). Inside the LP each
    player's obedience rows are scaled by that player's largest absolute payoff, and the
    objective is formed from scaled payoffs (``"welfare"`` maximises ``sum P (A + B) / s``
    with ``s = max(max|A|, max|B|)``, computed as ``A / s + B / s``, so payoffs near the float
    limit do not overflow); the answer is verified against the original payoffs, each
    player's obedience to its own ``row_tol`` / ``col_tol``.

    Parameters
    ----------
    A, B : array_like
        Row and column payoff matrices, shape ``(m, n)`` [payoff units].
    objective : str or array_like
        ``"welfare"``: maximise ``sum P (A + B)``; ``"row"``/``"col"``: that player's expected
        payoff; ``"egalitarian"``: maximise ``min(row value, col value)``; or an ``m x n``
        weight matrix ``W`` to maximise ``sum P W``. Ties among optimal ``P`` are resolved
        by the simplex method (a deterministic vertex).
    backend : str
        LP backend: ``"auto"``, ``"highspy"`` or ``"scipy"``.

    Returns
    -------
    CorrelatedEquilibrium
        With ``distribution`` the m x n joint probability matrix.

    Raises
    ------
    ValueError
        On invalid payoffs or an unknown objective name / wrongly shaped weight matrix.
    SolverError
        If HiGHS fails or the answer violates obedience beyond ``tol``.
    """
    start = time.perf_counter()
    a, b = as_payoff_pair(A, B)
    m, n = a.shape
    if isinstance(objective, str):
        if objective not in OBJECTIVES:
            raise ValueError(
                f"objective must be one of {OBJECTIVES} or an m x n array, got {objective!r}"
            )
        name = objective
    else:
        name = "custom"
    sa = float(np.max(np.abs(a))) or 1.0
    sb = float(np.max(np.abs(b))) or 1.0
    scale = max(sa, sb)
    if name == "custom":
        W = as_payoff_matrix(objective, "objective")
        if W.shape != a.shape:
            raise ValueError(
                f"objective weight matrix must have the payoff shape {a.shape}, got {W.shape}"
            )
    else:
        W = {"welfare": a / scale + b / scale, "row": a / sa, "col": b / sb}.get(name)
    G = _obedience_rows(a / sa, b / sb)
    nv = m * n
    if name == "egalitarian":
        # extra variable w <= row value, w <= col value; maximise w
        c = np.zeros(nv + 1)
        c[-1] = -1.0
        G = np.vstack(
            [
                np.hstack([G, np.zeros((G.shape[0], 1))]),
                np.hstack([-(a / scale).ravel(), [1.0]]),
                np.hstack([-(b / scale).ravel(), [1.0]]),
            ]
        )
        A_eq = np.hstack([np.ones(nv), [0.0]])[None, :]
        lb = np.zeros(nv + 1)
        lb[-1] = -np.inf
    else:
        w_scale = float(np.max(np.abs(W))) or 1.0
        c = -(W / w_scale).ravel()
        A_eq = np.ones((1, nv))
        lb = np.zeros(nv)
    problem = LinearProgram(
        c=c, A_ub=G, b_ub=np.zeros(G.shape[0]), A_eq=A_eq, b_eq=np.ones(1), lower=lb
    )
    sol = solve_lp(problem, backend=backend)
    if not sol.success:
        raise SolverError(f"correlated-equilibrium LP ({m}x{n}) failed: status {sol.describe()!r}")
    p = clean_distribution(sol.x[:nv]).reshape(m, n)
    row_tol, col_tol = certificate_tol(a), certificate_tol(b)
    row_gain, col_gain = obedience_violations(a, b, p)
    row_excess, col_excess = float(row_gain.max()), float(col_gain.max())
    if not (row_excess <= row_tol and col_excess <= col_tol):  # NaN fails too
        raise SolverError(
            f"correlated-equilibrium answer violates obedience: row player by {row_excess:.3g} "
            f"(tol {row_tol:.3g}), column player by {col_excess:.3g} (tol {col_tol:.3g})"
        )
    violation = max(row_excess, col_excess, 0.0)
    row_value, col_value = float((p * a).sum()), float((p * b).sum())
    if name == "egalitarian":
        value = min(row_value, col_value)
    elif name == "welfare":
        value = row_value + col_value
    elif name == "custom":
        value = float((p * W).sum())
    else:
        value = row_value if name == "row" else col_value
    return CorrelatedEquilibrium(
        distribution=p,
        row_value=row_value,
        col_value=col_value,
        objective=name,
        objective_value=value,
        max_violation=violation,
        status=sol.status,
        solve_time=time.perf_counter() - start,
        row_tol=row_tol,
        col_tol=col_tol,
        backend=sol.backend,
    )
