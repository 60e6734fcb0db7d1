"""The typed results of MPC solves: one robot's plan, and a batch's plans as arrays."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

__all__ = ["STATUS_ORDER", "BatchSolution", "MPCSolution", "SolveStatus"]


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


#: Status of each code in :attr:`BatchSolution.codes` (code ``k`` is ``STATUS_ORDER[k]``).
STATUS_ORDER: tuple[SolveStatus, ...] = tuple(SolveStatus)


@dataclass(frozen=True, kw_only=True, eq=False)
class BatchSolution:
    """Plans of M robots from one batched solve, as arrays (column / entry j is robot j).

    What :meth:`mpc.TrackingMPC.solve_batch` returns: the same numbers as the M
    :class:`MPCSolution` of :meth:`~mpc.TrackingMPC.solve_many`, without building one object
    per robot (the closed loop's fast path).

    Attributes
    ----------
    u0 : ndarray
        ``(nu, M)`` first inputs, to apply now: (v [m/s], omega [rad/s]) per column for the
        unicycle, (vx, vy) [m/s] for the single integrator.
    inputs : ndarray
        ``(nu, horizon, M)`` planned inputs.
    predicted_states : ndarray
        ``(nx, horizon + 1, M)`` predicted states (theta continuous along the plan).
    codes : ndarray of int8
        ``(M,)`` status codes: robot j's status is ``STATUS_ORDER[codes[j]]``.
    cost, stationarity : ndarray
        ``(M,)`` as in :class:`MPCSolution` (NaN for fallbacks where unknown).
    solve_time : float
        Wall-clock time of the one solver call for all M robots [s].
    """

    u0: NDArray[np.float64]
    inputs: NDArray[np.float64]
    predicted_states: NDArray[np.float64]
    codes: NDArray[np.int8]
    cost: NDArray[np.float64]
    stationarity: NDArray[np.float64]
    solve_time: float

    @classmethod
    def _of(
        cls,
        u0: NDArray[np.float64],
        inputs: NDArray[np.float64],
        predicted_states: NDArray[np.float64],
        codes: NDArray[np.int8],
        cost: NDArray[np.float64],
        stationarity: NDArray[np.float64],
        solve_time: float,
    ) -> BatchSolution:
        """Return the keyword constructor's object, without its per-field frozen assignments.

        For the MPC's steady path (one batch per control step); the arguments are the
        fields, in order.
        """
        batch = object.__new__(cls)
        batch.__dict__.update(
            u0=u0,
            inputs=inputs,
            predicted_states=predicted_states,
            codes=codes,
            cost=cost,
            stationarity=stationarity,
            solve_time=solve_time,
        )
        return batch

    @property
    def statuses(self) -> tuple[SolveStatus, ...]:
        """Each robot's :class:`SolveStatus`."""
        return tuple(STATUS_ORDER[k] for k in self.codes.tolist())

    @property
    def fallback(self) -> NDArray[np.bool_]:
        """``(M,)``: whose plan is a fallback (``FALLBACK_SHIFTED`` or ``FALLBACK_BRAKE``)."""
        return self.codes >= _FIRST_FALLBACK

    @property
    def failures(self) -> int:
        """Robots whose plan is a fallback (``FALLBACK_SHIFTED`` or ``FALLBACK_BRAKE``)."""
        codes = self.codes
        if codes.size <= _SCALAR_COUNT:  # (a closed loop asks every step: Python ints)
            return sum(code >= _FIRST_FALLBACK for code in codes.tolist())
        return int(np.count_nonzero(codes >= _FIRST_FALLBACK))


_FIRST_FALLBACK = STATUS_ORDER.index(SolveStatus.FALLBACK_SHIFTED)
_SCALAR_COUNT = 32  # up to this many robots ``failures`` counts in Python
