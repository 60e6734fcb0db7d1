"""Result type and interface shared by the QP backends.

Every backend solves ``min 1/2 v^T P v + q^T v  s.t.  l <= A v <= u`` (names as in
:mod:`safety.settings`) with a sparsity pattern fixed between :meth:`QPBackend.setup` calls.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum
from typing import Protocol

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from safety.budget import WorkBudget

__all__ = ["QPBackend", "QPResult", "QPStatus", "max_row_violation"]


class QPStatus(str, Enum):
    """Solver outcome, normalised across backends."""

    SOLVED = "solved"
    """Converged to the requested accuracy."""
    INACCURATE = "solved_inaccurate"
    """Converged to a looser accuracy only."""
    INFEASIBLE = "infeasible"
    """The rows admit no velocity (certified by the solver or by ``l > u``)."""
    MAX_ITER = "max_iter"
    """Iteration or time limit reached."""
    FAILED = "failed"
    """Numerical failure, non-finite answer, or solver error."""
    SKIPPED = "skipped"
    """No QP was needed (no rows: the nominal is returned unchanged)."""

    @property
    def usable(self) -> bool:
        """Whether an answer with this status may be returned (after a feasibility check)."""
        return self in (QPStatus.SOLVED, QPStatus.INACCURATE, QPStatus.SKIPPED)


@dataclass(frozen=True, kw_only=True)
class QPResult:
    """Answer of one QP solve.

    Attributes
    ----------
    x : numpy.ndarray or None
        Primal solution ``v`` (None when the solver returned nothing usable).
    y : numpy.ndarray or None
        Row multipliers (positive: upper bound active, negative: lower bound active).
    status : QPStatus
        Normalised outcome.
    iterations : int
        Solver iterations (0 when not reported).
    solve_time : float
        Solver time [s] (as reported by the solver, or measured around the call).
    primal_residual : float
        ``max(max(A x - u), max(l - A x), 0)`` in row units (inf without ``x``).
    polished : bool
        Whether an active-set polish / exact refinement produced ``x``.
    raw_status : str
        The solver's own status text.
    """

    x: NDArray[np.float64] | None
    y: NDArray[np.float64] | None
    status: QPStatus
    iterations: int = 0
    solve_time: float = 0.0
    primal_residual: float
    polished: bool
    raw_status: str

    @classmethod
    def failed(
        cls,
        reason: str,
        *,
        status: QPStatus = QPStatus.FAILED,
        iterations: int = 0,
        solve_time: float = 0.0,
    ) -> QPResult:
        """Return a result without an answer (``x = y = None``, infinite residual).

        Parameters
        ----------
        reason : str
            Why (stored as ``raw_status``): the solver's status, an exception, the budget.
        status : QPStatus, optional
            ``FAILED`` (default), ``INFEASIBLE`` or ``MAX_ITER``.
        iterations : int, optional
            Iterations spent before the failure.
        solve_time : float, optional
            Time spent before the failure [s].
        """
        return cls(
            x=None,
            y=None,
            status=status,
            iterations=iterations,
            solve_time=solve_time,
            primal_residual=np.inf,
            polished=False,
            raw_status=reason,
        )


def max_row_violation(
    A: sp.csc_matrix, x: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> float:
    """Largest violation of ``l <= A x <= u`` (0 when all rows hold).

    Parameters
    ----------
    A : scipy.sparse.csc_matrix
        Constraint matrix.
    x : numpy.ndarray
        Point to check.
    lower, upper : numpy.ndarray
        Row bounds (may be infinite).

    Returns
    -------
    float
        The violation in row units (NaN if ``x`` has a NaN).
    """
    if A.shape[0] == 0:
        return 0.0
    ax = A @ x
    return float(np.max(np.maximum(ax - upper, lower - ax), initial=0.0))  # NaN stays NaN


class QPBackend(Protocol):
    """What the barrier needs from a solver."""

    name: str

    def setup(
        self,
        P: sp.csc_matrix,
        q: NDArray[np.float64],
        A: sp.csc_matrix,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Start a new problem (new sparsity pattern)."""
        ...

    def update(
        self,
        q: NDArray[np.float64],
        A_data: NDArray[np.float64] | None,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> None:
        """Replace the values of the current problem in place (same pattern)."""
        ...

    def warm_start(self, x: NDArray[np.float64] | None, y: NDArray[np.float64] | None) -> None:
        """Set the starting point of the next solve."""
        ...

    def solve(self, budget: WorkBudget | None = None) -> QPResult:
        """Solve the current problem within ``budget`` (None: unlimited).

        A backend reports failures (numerical trouble, an exhausted budget, a solver
        exception) as ``QPStatus.FAILED`` rather than raising; the filter also guards every
        call, so a backend that raises anyway only costs a fallback.
        """
        ...
