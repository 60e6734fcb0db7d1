"""The typed result of one MPC solve."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

__all__ = ["MPCSolution", "SolveStatus"]


class SolveStatus(str, Enum):
    """How the returned plan was obtained.

    Attributes
    ----------
    OPTIMAL
        The solver converged: the plan satisfies the first-order optimality conditions
        to the settings' tolerance.
    ITERATION_LIMIT
        The iteration limit was reached (or the stationarity check failed) but the plan is
        finite, satisfies every bound and costs no more than the initial guess (the
        shifted previous plan when warm-started); it is returned as is.
    FALLBACK_SHIFTED
        The solver failed (non-finite output, bound violation or exception, or a plan
        costlier than the warm start); the previous plan shifted by one step is returned,
        projected onto the current bounds.
    FALLBACK_BRAKE
        The solver failed and there was no previous plan: zero input (stop).
    """

    OPTIMAL = "optimal"
    ITERATION_LIMIT = "iteration_limit"
    FALLBACK_SHIFTED = "fallback_shifted"
    FALLBACK_BRAKE = "fallback_brake"

    @property
    def solved(self) -> bool:
        """True when the plan came from this solve (not from a fallback)."""
        return self in (SolveStatus.OPTIMAL, SolveStatus.ITERATION_LIMIT)


@dataclass(frozen=True, kw_only=True, eq=False)
class MPCSolution:
    """Plan of one robot from one MPC solve.

    Attributes
    ----------
    u0 : ndarray
        ``(2,)`` first input, to apply now: (v [m/s], omega [rad/s]) for the unicycle,
        (vx, vy) [m/s] for the single integrator.
    inputs : ndarray
        ``(2, horizon)`` planned inputs, column k applied over step k.
    predicted_states : ndarray
        ``(nx, horizon + 1)`` predicted states (x [m], y [m][, theta [rad]]), column 0 the
        measured state; theta is continuous (not wrapped) along the plan.
    status : SolveStatus
        How the plan was obtained.
    iterations : int or None
        SQP iterations, or None where CasADi does not report them (batched and
        compiled solves).
    solve_time : float
        Wall-clock time of the solver call (in a batched solve: the batch time divided by
        the number of robots) [s].
    cost : float
        Optimal-control cost of the returned plan; NaN when unknown
        (FALLBACK_BRAKE, or a fallback after a solver exception).
    stationarity : float
        Infinity norm of the gradient of the Lagrangian at the returned plan (NaN for a
        fallback).
    """

    u0: NDArray[np.float64]
    inputs: NDArray[np.float64]
    predicted_states: NDArray[np.float64]
    status: SolveStatus
    iterations: int | None
    solve_time: float
    cost: float
    stationarity: float

    @property
    def solved(self) -> bool:
        """True when the plan came from this solve (not from a fallback)."""
        return self.status.solved
