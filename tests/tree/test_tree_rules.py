"""The ablation rules of the GUT (no equilibrium): uniform adversary and pure maximin."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gutopt.tree import GameNode, UtilityTree, team_path_by_rule
from tests.tree.test_tree_structure import random_trees

# Zero-sum root without a saddle point: maximin -1 (row T) < minimax 1. Equilibrium
# p(T) = 3/7 so the path rule plays B; the uniform adversary gives means 1 and -0.5 -> T;
# the pure worst cases are -1 and -2 -> T.
ROOT = np.array([[3.0, -1.0], [-2.0, 1.0]])
# Under T: means 0.5 / 0.4 -> x; worst cases -4 / 0 -> y. Outcome-keyed children only under
# T's worst column (-1 at column "r"): the payoff rules descend under it.
UNDER_TR = np.array([[5.0, -4.0], [0.4, 0.4]])
UNDER_TL = np.array([[-9.0], [9.0]])
UNDER_B = np.array([[1.0], [2.0]])


def tree(rule):
    root = GameNode(
        "root",
        ("T", "B"),
        ("l", "r"),
        ROOT,
        {
            ("T", "l"): GameNode("tl", ("u", "v"), ("k",), UNDER_TL),
            ("T", "r"): GameNode("tr", ("x", "y"), ("m", "n"), UNDER_TR),
            "B": GameNode("b", ("p", "q"), ("k",), UNDER_B),
        },
    )
    return UtilityTree(root, rule=rule)


def test_hand_computed_choices_of_every_rule():
    assert tree("path").decide().team_path[0] == "B"
    uniform = tree("uniform").decide()
    assert uniform.team_path == ("T", "x")  # the adversary's best reply to T is r
    assert uniform.rule == "uniform"
    assert "uniform adversary" in uniform.explain()
    maximin = tree("maximin").decide()
    assert maximin.team_path == ("T", "y")
    # the equilibria are still solved and reported; the chosen path's probability is its
    # marginal under them
    assert [e.node for e in maximin.equilibria] == ["root", "tl", "tr", "b"]
    assert maximin.probability == pytest.approx(maximin.team_marginals[("T", "y")])


def test_ties_go_to_the_first_label():
    node = GameNode("n", ("a", "b"), ("x", "y"), np.array([[1.0, 0.0], [0.0, 1.0]]))
    for rule in ("uniform", "maximin"):
        assert UtilityTree(node, rule=rule).decide().team_path == ("a",)


def _reference(node, rule):
    """Independent walk over the nodes themselves (not the decision's contexts)."""
    path = []
    while node is not None:
        a = node.game().row_payoff
        score = a.mean(axis=1) if rule == "uniform" else a.min(axis=1)
        i = int(np.flatnonzero(score >= score.max() - 1e-9 * (1 + np.abs(a).max()))[0])
        reply = -a[i] if node.game().is_zero_sum else node.game().col_payoff[i]
        j = int(np.flatnonzero(reply >= reply.max() - 1e-9 * (1 + np.abs(a).max()))[0])
        path.append(node.team_strategies[i])
        node, _ = node.child(node.team_strategies[i], node.adversary_strategies[j])
    return tuple(path)


@settings(max_examples=60, deadline=None)
@given(random_trees(), st.sampled_from(["uniform", "maximin"]))
def test_payoff_rules_match_an_independent_walk(root, rule):
    d = UtilityTree(root, rule=rule).decide()
    assert d.team_path == _reference(root, rule)
    assert d.team_path in d.team_marginals


@settings(max_examples=40, deadline=None)
@given(random_trees(), st.sampled_from(["path", "greedy", "uniform", "maximin"]))
def test_any_rule_can_be_replayed_on_any_decision(root, rule):
    # team_path_by_rule re-decides from a decision's solved games (e.g. of the path rule)
    # exactly as a tree built with that rule does.
    replayed = team_path_by_rule(UtilityTree(root).decide(), rule)
    assert replayed == UtilityTree(root, rule=rule).decide().team_path


def test_unknown_rule():
    with pytest.raises(ValueError, match="rule must be one of"):
        team_path_by_rule(tree("path").decide(), "softmax")


@pytest.mark.parametrize(
    ("a", "b", "pure"),
    [
        (np.array([[3.0, -1.0], [-2.0, 1.0]]), None, False),  # maximin -1 < minimax 1
        (np.array([[4.0, 5.0], [1.0, 2.0]]), None, True),  # saddle at (0, 0)
        (np.array([[1.0, -1.0], [-1.0, 1.0]]), None, False),  # matching pennies
        (np.array([[2.0, 0.0], [0.0, 1.0]]), np.array([[1.0, 0.0], [0.0, 2.0]]), True),  # BoS
        (np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[0.0, 1.0], [1.0, 0.0]]), False),
    ],
)
def test_pure_saddle_points(a, b, pure):
    from gutopt.games import MatrixGame, nash_equilibria
    from gutopt.tree import has_pure_saddle_point

    game = MatrixGame(a, b)
    assert has_pure_saddle_point(game) is pure
    # independent check: support enumeration lists a pure equilibrium iff one exists
    eqs = nash_equilibria(a, -a if b is None else b)
    some_pure = any(
        np.count_nonzero(e.row_strategy > 1e-12) == 1
        and np.count_nonzero(e.col_strategy > 1e-12) == 1
        for e in eqs
    )
    assert some_pure is pure
