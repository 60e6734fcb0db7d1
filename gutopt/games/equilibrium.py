"""Result objects of the game solvers: :class:`Equilibrium` and :class:`CorrelatedEquilibrium`.

Notation, used throughout :mod:`gutopt.games`: a bimatrix game has ``m`` row strategies and
``n`` column strategies; ``A`` (m x n) is the row player's payoff and ``B`` (m x n) the column
player's, both in the caller's payoff units; both players maximise. ``x`` (m,) and ``y`` (n,)
are mixed strategies (probability vectors). Zero-sum means ``B = -A``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gutopt.games.lp import LPStatus


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False, kw_only=True)
class Equilibrium:
    """A verified Nash equilibrium ``(x, y)`` of a bimatrix game.

    Attributes
    ----------
    row_strategy : numpy.ndarray
        Row player's mixed strategy ``x``, shape ``(m,)``, on the simplex (read-only).
    col_strategy : numpy.ndarray
        Column player's mixed strategy ``y``, shape ``(n,)``, on the simplex (read-only).
    row_value : float
        Row player's expected payoff ``x^T A y`` [payoff units].
    col_value : float
        Column player's expected payoff ``x^T B y`` [payoff units]; ``-row_value`` when zero-sum.
    status : LPStatus
        ``LPStatus.OPTIMAL``: HiGHS solved the LP(s) to optimality (or the 2x2 closed form
        applied) and the answer passed :func:`~gutopt.games.is_nash` at tolerance ``tol``
        (a failure raises instead).
    solve_time : float
        Wall-clock time of the solver call that produced this equilibrium, including set-up
        and verification; for :func:`~gutopt.games.nash_equilibria` the whole enumeration
        [s].
    method : str
        ``"zero-sum-lp"``, ``"zero-sum-2x2"`` (closed form, see
        :mod:`gutopt.games.closed_form`) or ``"support-enumeration"``.
    degenerate : bool
        ``True`` if the equilibrium witnesses a degenerate game: a player has more pure best
        responses than its support size, or the support pair's indifference equations are
        singular (a continuum of equilibria). Then the equilibria found are extreme points
        and the enumeration may not list every equilibrium. Always ``False`` from
        :func:`~gutopt.games.solve_zero_sum` (optimal strategies need not be unique there).
    row_tol, col_tol : float
        Tolerance (that player's payoff units) at which each player's regret was checked:
        ``1e-9`` times the largest absolute payoff of that player (see
        :data:`~gutopt.games.certificates.CERTIFICATE_RTOL`).
    backend : str
        LP backend used (``"highspy"`` or ``"scipy"``; ``"closed-form"`` when no LP was
        solved).
    """

    row_strategy: np.ndarray
    col_strategy: np.ndarray
    row_value: float
    col_value: float
    status: LPStatus
    solve_time: float
    method: str
    degenerate: bool = False
    row_tol: float = 0.0
    col_tol: float = 0.0
    backend: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "row_strategy", _frozen(self.row_strategy))
        object.__setattr__(self, "col_strategy", _frozen(self.col_strategy))
        object.__setattr__(self, "row_value", float(self.row_value))
        object.__setattr__(self, "col_value", float(self.col_value))

    @property
    def tol(self) -> float:
        """The looser of ``row_tol`` and ``col_tol`` (one tolerance for :func:`is_nash`)."""
        return max(self.row_tol, self.col_tol)

    @property
    def row_support(self) -> tuple[int, ...]:
        """Indices of the row strategies played with positive probability."""
        return tuple(int(i) for i in np.flatnonzero(self.row_strategy > 0.0))

    @property
    def col_support(self) -> tuple[int, ...]:
        """Indices of the column strategies played with positive probability."""
        return tuple(int(j) for j in np.flatnonzero(self.col_strategy > 0.0))

    def __repr__(self) -> str:
        x = np.array2string(self.row_strategy, precision=4, suppress_small=True)
        y = np.array2string(self.col_strategy, precision=4, suppress_small=True)
        return (
            f"Equilibrium(row_strategy={x}, col_strategy={y}, row_value={self.row_value:.6g}, "
            f"col_value={self.col_value:.6g}, method={self.method!r}, "
            f"degenerate={self.degenerate})"
        )


@dataclass(frozen=True, eq=False, kw_only=True)
class CorrelatedEquilibrium:
    """A verified correlated equilibrium: a joint distribution over strategy pairs.

    Attributes
    ----------
    distribution : numpy.ndarray
        Joint probabilities ``P[i, j]`` of recommending ``(row i, column j)``, shape
        ``(m, n)``, non-negative, summing to 1 (read-only).
    row_value : float
        Row player's expected payoff ``sum(P * A)`` [payoff units].
    col_value : float
        Column player's expected payoff ``sum(P * B)`` [payoff units].
    objective : str
        Name of the maximised objective (``"welfare"``, ``"row"``, ``"col"``,
        ``"egalitarian"`` or ``"custom"``).
    objective_value : float
        Attained value of that objective [payoff units].
    max_violation : float
        Largest violation of an obedience constraint, ``>= 0`` after clipping (payoff units
        of the player concerned); each player's at most its ``row_tol`` / ``col_tol``.
    status : LPStatus
        ``LPStatus.OPTIMAL``: the LP was solved and every obedience constraint holds within
        ``tol`` (a failure raises instead).
    solve_time : float
        Wall-clock time of the call, including set-up and verification [s].
    row_tol, col_tol : float
        Tolerance of each player's obedience check, ``1e-9`` times that player's largest
        absolute payoff (its payoff units).
    backend : str
        LP backend used.
    """

    distribution: np.ndarray
    row_value: float
    col_value: float
    objective: str
    objective_value: float
    max_violation: float
    status: LPStatus
    solve_time: float
    row_tol: float
    col_tol: float
    backend: str

    def __post_init__(self) -> None:
        object.__setattr__(self, "distribution", _frozen(self.distribution))

    @property
    def tol(self) -> float:
        """The looser of ``row_tol`` and ``col_tol``."""
        return max(self.row_tol, self.col_tol)

    @property
    def row_marginal(self) -> np.ndarray:
        """Marginal distribution of the row recommendation, shape ``(m,)``."""
        return self.distribution.sum(axis=1)

    @property
    def col_marginal(self) -> np.ndarray:
        """Marginal distribution of the column recommendation, shape ``(n,)``."""
        return self.distribution.sum(axis=0)
