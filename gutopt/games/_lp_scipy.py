"""LP backend: ``scipy.optimize.linprog(method="highs-ds")`` (see :mod:`gutopt.games.lp`)."""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import linprog

from gutopt.games.lp import FEASIBILITY_TOL, LinearProgram, LPSolution, LPStatus

_STATUS = {0: LPStatus.OPTIMAL, 2: LPStatus.INFEASIBLE, 3: LPStatus.UNBOUNDED}


def solve(problem: LinearProgram, *, presolve: bool = False) -> LPSolution:
    """Solve the LP with linprog's HiGHS dual simplex (presolve off unless asked for)."""
    p = problem
    start = time.perf_counter()
    res = linprog(
        p.c,
        A_ub=p.A_ub if p.num_inequalities else None,
        b_ub=p.b_ub if p.num_inequalities else None,
        A_eq=p.A_eq if p.num_equalities else None,
        b_eq=p.b_eq if p.num_equalities else None,
        bounds=np.column_stack([p.lower, p.upper]),
        method="highs-ds",
        options={
            "presolve": presolve,
            "primal_feasibility_tolerance": FEASIBILITY_TOL,
            "dual_feasibility_tolerance": FEASIBILITY_TOL,
        },
    )
    elapsed = time.perf_counter() - start
    status = _STATUS.get(res.status, LPStatus.ERROR)
    if status is not LPStatus.OPTIMAL:
        message = "" if status is not LPStatus.ERROR else str(res.message)
        return LPSolution.failed(p, status, message, backend="scipy", solve_time=elapsed)
    return LPSolution(
        x=np.asarray(res.x, dtype=float),
        z=-np.asarray(res.ineqlin.marginals, dtype=float) if p.num_inequalities else np.zeros(0),
        y=-np.asarray(res.eqlin.marginals, dtype=float) if p.num_equalities else np.zeros(0),
        objective=float(res.fun),
        status=status,
        solve_time=elapsed,
        backend="scipy",
    )
