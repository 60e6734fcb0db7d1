"""QP backends: OSQP with a persistent workspace, or any solver known to qpsolvers."""

from __future__ import annotations

import qpsolvers

from safety._validation import check_instance
from safety.backends.base import QPBackend, QPResult, QPStatus, max_row_violation
from safety.backends.osqp_backend import OSQPBackend
from safety.backends.qpsolvers_backend import QPSolversBackend
from safety.settings import SolverSettings

__all__ = [
    "OSQPBackend",
    "QPBackend",
    "QPResult",
    "QPSolversBackend",
    "QPStatus",
    "available_solvers",
    "make_backend",
    "max_row_violation",
]


def available_solvers() -> list[str]:
    """Names accepted by ``solver=``: ``"osqp"`` (direct, persistent) and qpsolvers' others.

    Returns
    -------
    list of str
        Sorted solver names.
    """
    return sorted({"osqp", *qpsolvers.available_solvers})


def make_backend(solver: str, settings: SolverSettings) -> QPBackend:
    """Create the backend for a solver name.

    Parameters
    ----------
    solver : str
        ``"osqp"`` for the persistent OSQP workspace, otherwise a qpsolvers name
        (``"daqp"``, ``"proxqp"``, ``"clarabel"``, ``"cvxopt"``, ...).
    settings : SolverSettings
        Numerical settings (``solver_options`` go to qpsolvers backends).

    Returns
    -------
    QPBackend
        A fresh backend.

    Raises
    ------
    ValueError
        If the solver name is unknown or not installed.
    """
    check_instance(solver, str, "solver", optional=False)
    if solver == "osqp":
        return OSQPBackend(settings)
    if solver not in qpsolvers.available_solvers:
        raise ValueError(f"solver must be one of {available_solvers()}, got {solver!r}")
    return QPSolversBackend(solver, dict(settings.solver_options))
