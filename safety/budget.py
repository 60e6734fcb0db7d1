"""A deterministic cap on the solver work of one barrier call.

Wall-clock limits would make answers depend on the machine's load; this budget counts work
instead, in *nonzero-iterations*: an ADMM iteration of OSQP on a problem whose constraint
matrix has ``nnz`` nonzeros, ``m`` rows and ``n`` columns costs ``nnz + m + n`` units, and a
dense active-set solve (daqp through qpsolvers) of an ``m x n`` problem is charged
``DENSE_COST * m * n`` units up front; setting up (factorising) a sparse workspace costs
``SETUP_COST * (nnz + m + n)``.  Measured on a 2-core development machine (OSQP 1.1.3,
daqp 0.11): about 4 ns per unit for OSQP iterations, 40-110 ns per dense entry for daqp and
about 170 ns per unit for an OSQP setup, hence ``DENSE_COST = 25`` and ``SETUP_COST = 40``.

:class:`WorkBudget` is created once per filter call from
:attr:`safety.settings.SolverSettings.work_limit`; the exact QP may use
``EXACT_SHARE`` of it, the relaxed fallback the rest.  A solve that would exceed what is
left is cut short (OSQP) or skipped (dense solvers) and counts as failed, so the call ends
in a cheaper documented fallback instead of running on.  On the small problems of a normal
closed loop (N <= 50, sparse crowds) the cap never binds: the iteration cap there is
``max_iter`` and every dense refinement fits.
"""

from __future__ import annotations

import math

__all__ = ["DENSE_COST", "EXACT_SHARE", "MIN_ITERATIONS", "SETUP_COST", "WorkBudget"]

DENSE_COST = 25.0
"""Budget units charged per entry of a dense solve's ``m x n`` constraint matrix."""

SETUP_COST = 40.0
"""Budget units charged per unit of size (``nnz + m + n``) for setting up a sparse solver."""

MIN_ITERATIONS = 25
"""A sparse solve is not even set up unless the budget affords this many iterations."""

EXACT_SHARE = 0.7
"""Fraction of the call's budget the exact QP (with its refinements) may use."""


class WorkBudget:
    """Remaining solver work of one call (see the module notes).

    The exact QP runs with :meth:`reserve_fallback` in force: the last ``1 - EXACT_SHARE``
    of the budget is kept for the fallback, which :meth:`release` then opens up.

    Parameters
    ----------
    limit : float or None
        Total units for the call; None means unlimited.
    """

    __slots__ = ("_floor", "limit", "remaining")

    def __init__(self, limit: float | None) -> None:
        self.limit = math.inf if limit is None else float(limit)
        self.remaining = self.limit
        self._floor = 0.0

    def reserve_fallback(self) -> None:
        """Keep ``1 - EXACT_SHARE`` of the limit out of reach until :meth:`release`."""
        if not math.isinf(self.limit):
            self._floor = (1.0 - EXACT_SHARE) * self.limit

    def release(self) -> None:
        """Make the reserved part available."""
        self._floor = 0.0

    @property
    def available(self) -> float:
        """Units that may still be spent now."""
        return max(0.0, self.remaining - self._floor)

    def iterations(self, size: int, max_iter: int) -> int:
        """Return the iterations affordable at ``size`` units each (at most ``max_iter``)."""
        available = self.remaining - self._floor
        if available >= size * max_iter:  # also when unlimited
            return max_iter
        return int(max(0.0, available) // max(size, 1))

    def dense_affordable(self, rows: int, cols: int) -> bool:
        """Whether a dense solve of an ``rows x cols`` problem fits in what is left."""
        return DENSE_COST * rows * cols <= self.available

    def charge_dense(self, rows: int, cols: int) -> None:
        """Book a dense solve of an ``rows x cols`` problem."""
        self.remaining -= DENSE_COST * rows * cols

    def sparse_affordable(self, size: int) -> bool:
        """Whether a sparse setup of ``size`` units plus ``MIN_ITERATIONS`` iterations fit."""
        return (SETUP_COST + MIN_ITERATIONS) * max(size, 1) <= self.available

    def charge_setup(self, size: int) -> None:
        """Book the setup of a sparse solve of ``size`` units."""
        self.remaining -= SETUP_COST * max(size, 1)

    def charge_iterations(self, iterations: int, size: int) -> None:
        """Book ``iterations`` ADMM iterations of ``size`` units each."""
        self.remaining -= float(iterations) * max(size, 1)
