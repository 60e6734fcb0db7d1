"""What one filter call did: :class:`FilterReport`."""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum

from safety.backends.base import QPStatus

__all__ = ["Fallback", "FilterReport"]


class Fallback(str, Enum):
    """Which answer was returned.

    The chain is: the exact QP, accepted only after its answer has been checked against
    every row (never on the solver's word); if it is infeasible, fails, runs out of work
    (:mod:`safety.budget`) or its answer violates a row by more than ``feasibility_tol``,
    the relaxed QP, which keeps every row that standing still satisfies, puts a slack on
    the most violated other rows and holds the rest (:mod:`safety.fallback`); if no
    relaxed answer passes its own check, each robot's nominal scaled down until it is safe
    (:mod:`safety.scaled`), which needs no solver.  The filter never raises for a
    numerical reason or a solver error and never returns NaN.
    """

    NONE = "none"
    """The exact QP's answer (checked)."""
    RELAXED = "relaxed"
    """The relaxed QP's answer (rows violated at rest may stay violated, minimally)."""
    SCALED = "scaled"
    """Each robot's nominal times a factor in (0, 1]: rows that hold at rest keep holding,
    violated rows get no worse."""
    BRAKE = "brake"
    """All velocities zero (the scaled nominal with every factor zero)."""


@dataclass(frozen=True, kw_only=True)
class FilterReport:
    """Diagnostics of one barrier call (``barrier.last_report``).

    Attributes
    ----------
    status : QPStatus
        Outcome of the exact QP (``SKIPPED`` when there were no rows).
    fallback : Fallback
        Which answer was returned.
    solver : str
        Backend name.
    iterations : int
        Solver iterations in this call, all attempts together (0 if not reported).
    solve_time : float
        Time inside the solver(s) [s].
    total_time : float
        Wall time of the whole call, validation and assembly included [s].
    num_robots : int
        N.
    num_rows : int
        Rows of the exact QP actually solved (two-sided rows, after screening), wheel rows
        included.
    num_pairs : int
        All pairs, N(N-1)/2.
    num_pairs_kept : int
        Pairs whose rows were kept by the screening (the others provably cannot bind).
    num_active : int
        Rows of the exact QP with a nonzero multiplier at its answer (0 after a fallback).
    max_correction : float
        ``max_i ||dx_i - dx_nominal_i||`` [m/s] between returned and nominal single-integrator
        velocities (for the unicycle barrier: of the projection points).
    max_violation : float
        Largest violation of the exact QP's rows by the returned velocities, measured by the
        filter, never taken from the solver (row units: m^2/s for pairs, rad/s for wheel
        rows, m/s for the rest): without a fallback over the rows of the solved QP (at most
        ``feasibility_tol``) and, in prescale mode, the pairs left out by the screening
        (with octagon rows those are implied by the speed rows, :mod:`safety.pairs`); after
        a fallback over every row, every pair included.
    workspace_rebuilt : bool
        Whether a new sparsity pattern had to be set up in this call.
    num_wheel_rows : int
        Wheel rows among ``num_rows``: two two-sided rows (left and right wheel) per robot
        with :class:`safety.settings.WheelLimits`, else 0.  They are never screened out.
    detail : str
        Why the exact answer was not used (the solver's status, an exception, the check
        that failed, the work budget), and why a relaxed answer was refused; empty
        without a fallback.
    shortcut : str
        How the exact answer was found without the solver: ``"nominal"`` (the nominal
        satisfies every row, so it is the optimum), ``"active set"`` (the previous call's
        active rows, KKT-certified; ``SolverSettings(active_set=True)``), ``"updated active
        set"`` (that guess with rows dropped or added, certified the same way;
        :mod:`safety.shortcut`), ``"dual active set"`` (daqp's active set of the dense QP,
        certified the same way; ``iterations`` are daqp's), ``"separable"`` (the exact
        per-robot projections of the QP without its pair rows, which satisfy every pair
        row; ``SolverSettings(separable=True)``, :mod:`safety.engine`); empty when the
        solver ran or a fallback was used.
    """

    status: QPStatus
    fallback: Fallback
    solver: str
    iterations: int
    solve_time: float
    total_time: float
    num_robots: int
    num_rows: int
    num_pairs: int
    num_pairs_kept: int
    num_active: int
    max_correction: float
    max_violation: float
    workspace_rebuilt: bool
    num_wheel_rows: int = 0
    detail: str = ""
    shortcut: str = ""

    @classmethod
    def empty(cls, solver: str, total_time: float) -> FilterReport:
        """Return the report of a call without robots (no QP, nothing returned).

        Parameters
        ----------
        solver : str
            Backend name.
        total_time : float
            Wall time of the call [s].
        """
        return cls(
            status=QPStatus.SKIPPED,
            fallback=Fallback.NONE,
            solver=solver,
            iterations=0,
            solve_time=0.0,
            total_time=total_time,
            num_robots=0,
            num_rows=0,
            num_pairs=0,
            num_pairs_kept=0,
            num_active=0,
            max_correction=0.0,
            max_violation=0.0,
            workspace_rebuilt=False,
        )

    @classmethod
    def from_fields(cls, base: dict[str, object], **more: object) -> FilterReport:
        """Return the report with the fields ``base`` and ``more``, every field given.

        The same object as the keyword constructor, built without its per-field frozen
        assignments (a closed loop asks for one report per control step).

        Parameters
        ----------
        base : dict
            Field values by name (not modified).
        **more
            The remaining field values.

        Raises
        ------
        TypeError
            If a field is missing or a name is not a field.
        """
        report = object.__new__(cls)
        values = report.__dict__
        values.update(base, **more)
        if values.keys() != _FIELDS:
            missing, extra = sorted(_FIELDS - values.keys()), sorted(values.keys() - _FIELDS)
            raise TypeError(f"FilterReport fields missing {missing}, unknown {extra}")
        return report

    @property
    def fallback_used(self) -> bool:
        """Whether the exact QP's answer was replaced."""
        return self.fallback is not Fallback.NONE


_FIELDS = frozenset(f.name for f in fields(FilterReport))
