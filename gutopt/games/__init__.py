"""Two-player matrix games solved exactly as linear programs (HiGHS).

- :func:`solve_zero_sum`: value and both optimal strategies of a zero-sum game (one LP; a
  2x2 game with a unique equilibrium in closed form, :mod:`gutopt.games.closed_form`).
- :func:`nash_equilibria`: all equilibria of a nondegenerate bimatrix game by support
  enumeration (one LP per support pair), with a ``degenerate`` flag otherwise (and a
  capped list with a :class:`DegenerateGameWarning` on games with too many).
- :func:`correlated_equilibrium`: one LP over the joint distribution.
- :func:`is_nash`, :func:`is_correlated_equilibrium`: certificates; every solver answer
  passes them before it is returned, else :class:`SolverError` is raised.
- :class:`MatrixGame`: labelled facade over those functions.

Payoffs are in the caller's units; ``A`` (row player) and ``B`` (column player) are
``m x n`` and both players maximise.
"""

from __future__ import annotations

from gutopt.games.certificates import (
    is_correlated_equilibrium,
    is_nash,
    nash_regrets,
    obedience_violations,
)
from gutopt.games.correlated import correlated_equilibrium
from gutopt.games.equilibrium import CorrelatedEquilibrium, Equilibrium
from gutopt.games.lp import (
    LinearProgram,
    LPSolution,
    LPStatus,
    SolverError,
    available_backends,
    solve_lp,
)
from gutopt.games.matrix_game import MatrixGame
from gutopt.games.support_enumeration import DegenerateGameWarning, nash_equilibria
from gutopt.games.zero_sum import solve_zero_sum

__all__ = [
    "CorrelatedEquilibrium",
    "DegenerateGameWarning",
    "Equilibrium",
    "LPSolution",
    "LPStatus",
    "LinearProgram",
    "MatrixGame",
    "SolverError",
    "available_backends",
    "correlated_equilibrium",
    "is_correlated_equilibrium",
    "is_nash",
    "nash_equilibria",
    "nash_regrets",
    "obedience_violations",
    "solve_lp",
    "solve_zero_sum",
]
