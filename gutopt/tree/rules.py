"""Level-by-level decision rules of the GUT, on the levels' games and equilibria.

* ``"greedy"``: the paper's Algorithm 1: at every level the team's most probable strategy of
  that level's equilibrium, descending under the adversary's most probable strategy where the
  child depends on it.
* ``"uniform"``: no equilibrium: at every level the team strategy with the best payoff
  averaged over a uniformly random adversary (the Laplace criterion).
* ``"maximin"``: no equilibrium: at every level the team strategy with the best pure worst
  case, ``max_i min_j A_ij`` (the security level of pure strategies).

The two payoff rules descend, where a child depends on the adversary's move, under the
adversary's pure best response to the chosen team strategy (the column minimising the team's
payoff in a zero-sum game, maximising the adversary's own payoff otherwise). Ties go to the
first label, like everywhere in the tree.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TypeVar

import numpy as np

from gutopt._validation import check_choice
from gutopt.games import MatrixGame
from gutopt.tree.decision import Decision, LevelEquilibrium, Outcome

__all__ = [
    "LEVEL_RULES",
    "first_max",
    "has_pure_saddle_point",
    "level_by_level",
    "team_path_by_rule",
]

T = TypeVar("T")

#: Rules that choose one level at a time (see the module notes).
LEVEL_RULES: tuple[str, ...] = ("greedy", "uniform", "maximin")


def first_max(items: Sequence[T], values: Sequence[float], tol: float) -> T:
    """Return the first item whose value is within ``tol`` of the maximum."""
    top = max(values)
    for item, v in zip(items, values, strict=True):
        if v >= top - tol:
            return item
    raise AssertionError("unreachable: max() is attained")


def _choose(level: LevelEquilibrium, rule: str, tie_tol: float) -> tuple[int, int]:
    """Row and column indices chosen at one level under ``rule``."""
    eq = level.equilibrium
    if rule == "greedy":
        rows, cols = list(eq.row_strategy), list(eq.col_strategy)
        i = first_max(list(range(len(rows))), rows, tie_tol)
        j = first_max(list(range(len(cols))), cols, tie_tol)
        return i, j
    a = level.game.row_payoff
    scores = a.mean(axis=1) if rule == "uniform" else a.min(axis=1)
    tol = tie_tol * (1.0 + float(np.max(np.abs(a))))  # payoffs carry units: relative ties
    i = first_max(list(range(a.shape[0])), [float(s) for s in scores], tol)
    adversary = -a[i] if level.game.is_zero_sum else level.game.col_payoff[i]
    j = first_max(list(range(a.shape[1])), [float(v) for v in adversary], tol)
    return i, j


def level_by_level(
    levels: Mapping[tuple[Outcome, ...], LevelEquilibrium], rule: str, tie_tol: float = 1e-9
) -> tuple[str, ...]:
    """Team path chosen one level at a time under ``rule`` (one of :data:`LEVEL_RULES`).

    Parameters
    ----------
    levels : mapping
        Every evaluated node by its context (outcomes from the root), as in a
        :class:`~gutopt.tree.Decision`; the root's context is ``()``.
    rule : str
        ``"greedy"``, ``"uniform"`` or ``"maximin"``.
    tie_tol : float
        Tie tolerance: absolute for probabilities, relative to the largest payoff otherwise.

    Returns
    -------
    tuple of str
        The team strategy at each level, root first.
    """
    check_choice(rule, "rule", LEVEL_RULES)
    context: tuple[Outcome, ...] = ()
    team: list[str] = []
    while context in levels:
        level = levels[context]
        i, j = _choose(level, rule, tie_tol)
        s, a = level.team_strategies[i], level.adversary_strategies[j]
        team.append(s)
        outcome_key: tuple[Outcome, ...] = (*context, (s, a))
        context = outcome_key if outcome_key in levels else (*context, (s, None))
    return tuple(team)


def team_path_by_rule(decision: Decision, rule: str, tie_tol: float = 1e-9) -> tuple[str, ...]:
    """Return the team path another rule would choose from the same solved games.

    Parameters
    ----------
    decision : Decision
        A decision of :meth:`~gutopt.tree.UtilityTree.decide` (any rule).
    rule : str
        ``"path"`` (most probable team path) or one of :data:`LEVEL_RULES`.
    tie_tol : float
        Tie tolerance (see :class:`~gutopt.tree.UtilityTree`).

    Returns
    -------
    tuple of str
    """
    if rule == "path":
        paths, probs = list(decision.team_marginals), list(decision.team_marginals.values())
        return first_max(paths, probs, tie_tol)
    levels = {level.context: level for level in decision.equilibria}
    return level_by_level(levels, rule, tie_tol)


def has_pure_saddle_point(game: MatrixGame, tol: float = 1e-9) -> bool:
    """Tell whether a game has an equilibrium in pure strategies.

    Zero-sum: the pure security levels meet, ``max_i min_j A_ij == min_j max_i A_ij`` (then
    the LP's equilibrium may still be mixed only where payoffs tie). General-sum: some cell is
    a best response for both players. Comparisons allow ``tol`` relative to the largest
    payoff. A game without one has only mixed equilibria.

    Parameters
    ----------
    game : MatrixGame
        The game (team = row player).
    tol : float
        Relative tolerance [dimensionless].
    """
    a = game.row_payoff
    scale = tol * (1.0 + float(np.max(np.abs(a))))
    if game.is_zero_sum:
        return float(np.min(np.max(a, axis=0)) - np.max(np.min(a, axis=1))) <= scale
    b = game.col_payoff
    scale = max(scale, tol * (1.0 + float(np.max(np.abs(b)))))
    row_best = a >= np.max(a, axis=0, keepdims=True) - scale
    col_best = b >= np.max(b, axis=1, keepdims=True) - scale
    return bool(np.any(row_best & col_best))
