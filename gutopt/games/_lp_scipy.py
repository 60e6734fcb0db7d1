"""LP backend: ``scipy.optimize.linprog(method="highs")`` (see :mod:`gutopt.games.lp`)."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linprog

from gutopt.games.lp import FEASIBILITY_TOL, INFEASIBLE, OPTIMAL, UNBOUNDED, LPSolution

_STATUS = {0: OPTIMAL, 2: INFEASIBLE, 3: UNBOUNDED}


def solve(
    c: np.ndarray,
    G: np.ndarray,
    h: np.ndarray,
    A: np.ndarray,
    b: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
) -> LPSolution:
    """Solve the LP with linprog's HiGHS dual simplex (arguments: see ``solve_lp``)."""
    start = time.perf_counter()
    res = linprog(
        c,
        A_ub=G if G.shape[0] else None,
        b_ub=h if G.shape[0] else None,
        A_eq=A if A.shape[0] else None,
        b_eq=b if A.shape[0] else None,
        bounds=np.column_stack([lb, ub]),
        method="highs-ds",
        options={
            "presolve": False,
            "primal_feasibility_tolerance": FEASIBILITY_TOL,
            "dual_feasibility_tolerance": FEASIBILITY_TOL,
        },
    )
    elapsed = time.perf_counter() - start
    status = _STATUS.get(res.status, f"error: {res.message}")
    if status == OPTIMAL:
        x = np.asarray(res.x, dtype=float)
        z = -np.asarray(res.ineqlin.marginals, dtype=float) if G.shape[0] else np.zeros(0)
        y = -np.asarray(res.eqlin.marginals, dtype=float) if A.shape[0] else np.zeros(0)
        objective = float(res.fun)
    else:
        x = np.full(c.shape[0], np.nan)
        z = np.full(G.shape[0], np.nan)
        y = np.full(A.shape[0], np.nan)
        objective = float("nan")
    return LPSolution(x, z, y, objective, status, elapsed, "scipy")
