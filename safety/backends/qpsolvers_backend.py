"""Any QP solver known to qpsolvers, fed the same constraint assembly.

Two-sided rows ``l <= A v <= u`` become ``G v <= h`` with ``G = [A_u; -A_l]`` and
``h = [u; -l]`` over the rows with a finite upper (resp. lower) bound.  Dense solvers (daqp,
cvxopt, quadprog, ...) receive dense arrays, sparse ones CSC matrices.  Warm starts pass the
previous primal as ``initvals`` (solvers that ignore it just start cold).
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import qpsolvers
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.backends.base import QPResult, QPStatus, max_row_violation
from safety.budget import WorkBudget

__all__ = ["QPSolversBackend"]


class QPSolversBackend:
    """Stateless-per-solve backend around :func:`qpsolvers.solve_problem`.

    Parameters
    ----------
    solver : str
        A name from ``qpsolvers.available_solvers``.
    options : dict, optional
        Keyword arguments for the solver (tolerances, iteration caps, ...).

    Raises
    ------
    ValueError
        If ``solver`` is not installed.
    """

    def __init__(self, solver: str, options: dict | None = None) -> None:
        if solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"solver must be an installed qpsolvers backend "
                f"{sorted(qpsolvers.available_solvers)}, got {solver!r}"
            )
        self.name = solver
        self._dense = solver not in qpsolvers.sparse_solvers
        self._options = dict(options or {})
        self._P: sp.csc_matrix | None = None
        self._q = np.zeros(0)
        self._A: sp.csc_matrix | None = None
        self._lower = np.zeros(0)
        self._upper = np.zeros(0)
        self._x0: NDArray[np.float64] | None = None
        self._check_options()

    def _check_options(self) -> None:
        """Raise ValueError now, not in the control loop, if the solver rejects its options."""
        one = np.ones((1, 1))
        P = one if self._dense else sp.csc_matrix(one)
        problem = qpsolvers.Problem(P, np.zeros(1), P, np.ones(1))
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                qpsolvers.solve_problem(problem, self.name, **self._options)
        except Exception as exc:  # any rejection of the options is a configuration error
            raise ValueError(
                f"solver_options must be options {self.name} accepts, got {self._options!r} "
                f"({self.name} rejected them: {exc!r})"
            ) from exc

    def setup(
        self,
        P: sp.csc_matrix,
        q: NDArray[np.float64],
        A: sp.csc_matrix,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Store a new problem.

        Parameters
        ----------
        P : scipy.sparse.csc_matrix
            Cost matrix.
        q : numpy.ndarray
            Linear cost.
        A : scipy.sparse.csc_matrix
            Constraint matrix (kept by reference).
        lower, upper : numpy.ndarray
            Row bounds.
        """
        self._P, self._q, self._A = P, q, A
        self._lower, self._upper = lower, upper
        self._x0 = None

    def update(
        self,
        q: NDArray[np.float64],
        A_data: NDArray[np.float64] | None,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Replace the values of the stored problem.

        Parameters
        ----------
        q : numpy.ndarray
            Linear cost.
        A_data : numpy.ndarray or None
            New CSC data of ``A`` (None: unchanged).
        lower, upper : numpy.ndarray
            Row bounds.
        """
        if self._A is not None and A_data is not None and A_data is not self._A.data:
            self._A.data[:] = A_data
        self._q, self._lower, self._upper = q, lower, upper

    def warm_start(self, x: NDArray[np.float64] | None, y: NDArray[np.float64] | None) -> None:
        """Remember ``x`` as ``initvals`` for the next solve (``y`` is not used).

        Parameters
        ----------
        x : numpy.ndarray or None
            Primal start.
        y : numpy.ndarray or None
            Ignored.
        """
        self._x0 = None if x is None else np.array(x)

    @property
    def dense(self) -> bool:
        """Whether the solver gets dense arrays (its cost grows with rows x columns)."""
        return self._dense

    def solve(self, budget: WorkBudget | None = None) -> QPResult:
        """Convert to one-sided rows and solve.

        Parameters
        ----------
        budget : WorkBudget or None, optional
            For a dense solver, the solve is skipped (``FAILED``, "over the work budget")
            unless its ``rows x columns`` cost fits, and is charged otherwise; sparse
            solvers are not metered.

        Returns
        -------
        QPResult
            The answer; solver exceptions are reported as ``QPStatus.FAILED``.
        """
        if self._A is None or self._P is None:
            return QPResult.failed("no problem")
        A, lower, upper = self._A, self._lower, self._upper
        if budget is not None and self._dense:
            rows = A.shape[0]
            if not budget.dense_affordable(rows, A.shape[1]):
                return QPResult.failed("over the work budget")
            budget.charge_dense(rows, A.shape[1])
        fin_u, fin_l = np.flatnonzero(np.isfinite(upper)), np.flatnonzero(np.isfinite(lower))
        G = sp.vstack([A[fin_u], -A[fin_l]], format="csc")
        h = np.concatenate([upper[fin_u], -lower[fin_l]])
        P = self._P
        if self._dense:
            G, P = G.toarray(), P.toarray()
        problem = qpsolvers.Problem(P, self._q, G if h.size else None, h if h.size else None)
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sol = qpsolvers.solve_problem(
                    problem, self.name, initvals=self._x0, **self._options
                )
        except Exception as exc:  # solver libraries raise many types; report, never crash
            elapsed = time.perf_counter() - t0
            return QPResult.failed(f"{self.name} error: {exc!r}", solve_time=elapsed)
        elapsed = time.perf_counter() - t0
        if not sol.found or sol.x is None or not np.isfinite(sol.x).all():
            return QPResult.failed("not found", solve_time=elapsed)
        x = np.asarray(sol.x, dtype=np.float64)
        y = np.zeros(A.shape[0])
        if sol.z is not None and h.size:
            z = np.asarray(sol.z, dtype=np.float64)
            np.add.at(y, fin_u, z[: fin_u.size])
            np.subtract.at(y, fin_l, z[fin_u.size :])
        self._x0 = x
        violation = max_row_violation(A, x, lower, upper)
        return QPResult(
            x=x,
            y=y,
            status=QPStatus.SOLVED,
            solve_time=elapsed,
            primal_residual=violation,
            polished=True,
            raw_status="found",
        )
