"""The Game-theoretic Utility Tree (GUT) of Yang & Parasuraman, Section III-C.

A :class:`GameNode` is one game-theoretic utility computation unit (a labelled matrix game
between the team and its adversary, with fixed or state-dependent payoffs); children hang
under team strategies or ``(team, adversary)`` outcomes. :meth:`UtilityTree.decide` solves
each node's equilibrium, computes every root-to-leaf path probability and returns an
explainable :class:`Decision`.
"""

from __future__ import annotations

from gutopt.tree.decision import Decision, LevelEquilibrium, PathProbability
from gutopt.tree.node import ChildKey, GameNode, Payoff
from gutopt.tree.rules import LEVEL_RULES, has_pure_saddle_point, team_path_by_rule
from gutopt.tree.utility_tree import RULES, UtilityTree

__all__ = [
    "LEVEL_RULES",
    "RULES",
    "ChildKey",
    "Decision",
    "GameNode",
    "LevelEquilibrium",
    "PathProbability",
    "Payoff",
    "UtilityTree",
    "has_pure_saddle_point",
    "team_path_by_rule",
]
