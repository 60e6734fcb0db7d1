"""LP backend: HiGHS through ``highspy`` (see :mod:`gutopt.games.lp`).

Builds the row-wise sparse model from the dense ``A_ub``/``A_eq`` and runs the dual simplex
with presolve off (the game LPs are tiny and dense; presolve only adds overhead).
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Iterator

import highspy
import numpy as np

from gutopt.games.lp import FEASIBILITY_TOL, LinearProgram, LPSolution, LPStatus

_STATUS = {
    highspy.HighsModelStatus.kOptimal: LPStatus.OPTIMAL,
    highspy.HighsModelStatus.kInfeasible: LPStatus.INFEASIBLE,
    highspy.HighsModelStatus.kUnbounded: LPStatus.UNBOUNDED,
}
_INF = highspy.kHighsInf
_LOCAL = threading.local()


@contextlib.contextmanager
def _stdout_silenced() -> Iterator[None]:
    """Point file descriptor 1 at ``os.devnull`` for the duration (C-level writes included).

    highspy >= 1.16 prints its copyright banner from the ``Highs()`` constructor, before any
    option can switch logging off. The redirection lasts for the construction only, once per
    thread; anything another thread writes to stdout in that instant is lost with it.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


def _new_highs() -> highspy.Highs:
    """Construct a HiGHS instance without its banner on stdout."""
    try:
        with _stdout_silenced():
            return highspy.Highs()
    except OSError:  # no usable file descriptor 1 (e.g. a closed stdout): banner and all
        return highspy.Highs()


def _solver() -> highspy.Highs:
    """Return the calling thread's HiGHS instance, created once with the module's options.

    Reusing one instance saves its construction (about 50 us, a fifth of a 2x2 solve);
    ``passModel`` replaces the model and discards the previous basis, so every solve starts
    cold and its answer does not depend on earlier solves.
    """
    solver = getattr(_LOCAL, "solver", None)
    if solver is None:
        solver = _new_highs()
        solver.setOptionValue("output_flag", False)
        solver.setOptionValue("presolve", "off")
        solver.setOptionValue("solver", "simplex")
        solver.setOptionValue("primal_feasibility_tolerance", FEASIBILITY_TOL)
        solver.setOptionValue("dual_feasibility_tolerance", FEASIBILITY_TOL)
        _LOCAL.solver = solver
    return solver


def _model(problem: LinearProgram) -> highspy.HighsLp:
    """Assemble the HiGHS LP: rows ``[A_ub; A_eq]``, bounds ``(-inf, b_ub]`` and ``b_eq``."""
    c, A_ub, b_ub, A_eq, b_eq = problem.c, problem.A_ub, problem.b_ub, problem.A_eq, problem.b_eq
    lower, upper = problem.lower, problem.upper
    M = np.vstack([A_ub, A_eq])
    rows, cols = np.nonzero(M)
    lp = highspy.HighsLp()
    n, m = c.shape[0], M.shape[0]
    lp.num_col_ = n
    lp.num_row_ = m
    lp.col_cost_ = c
    lp.col_lower_ = np.where(np.isfinite(lower), lower, -_INF)
    lp.col_upper_ = np.where(np.isfinite(upper), upper, _INF)
    lp.row_lower_ = np.concatenate([np.full(A_ub.shape[0], -_INF), b_eq])
    lp.row_upper_ = np.concatenate([b_ub, b_eq])
    lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
    lp.a_matrix_.num_col_ = n
    lp.a_matrix_.num_row_ = m
    start = np.zeros(m + 1, dtype=np.int32)
    np.cumsum(np.bincount(rows, minlength=m), out=start[1:])
    lp.a_matrix_.start_ = start
    lp.a_matrix_.index_ = cols.astype(np.int32)
    lp.a_matrix_.value_ = M[rows, cols]
    return lp


def solve(problem: LinearProgram, *, presolve: bool = False) -> LPSolution:
    """Solve the LP with HiGHS' dual simplex (presolve off unless asked for)."""
    start = time.perf_counter()
    solver = _solver()
    solver.clearSolver()
    solver.passModel(_model(problem))
    if presolve:
        solver.setOptionValue("presolve", "on")
    try:
        run_status = solver.run()
    finally:
        if presolve:
            solver.setOptionValue("presolve", "off")
    model_status = solver.getModelStatus()
    status = _STATUS.get(model_status, LPStatus.ERROR)
    if status is not LPStatus.OPTIMAL:
        message = ""
        if status is LPStatus.ERROR:
            message = solver.modelStatusToString(model_status)
            if run_status != highspy.HighsStatus.kOk:
                message += f" (run status {run_status})"
        elapsed = time.perf_counter() - start
        return LPSolution.failed(problem, status, message, backend="highspy", solve_time=elapsed)
    sol = solver.getSolution()
    x = np.asarray(sol.col_value, dtype=float)
    row_dual = -np.asarray(sol.row_dual, dtype=float)
    n_ineq = problem.num_inequalities
    elapsed = time.perf_counter() - start
    return LPSolution(
        x=x,
        z=row_dual[:n_ineq],
        y=row_dual[n_ineq:],
        objective=float(problem.c @ x),
        status=status,
        solve_time=elapsed,
        backend="highspy",
    )
