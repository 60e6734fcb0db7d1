"""The GUT: hand-computed decisions, conditional probabilities, ties and explanations."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt.games import MatrixGame
from gutopt.tree import GameNode, UtilityTree

# Root (zero-sum, team rows L/R, adversary columns u/d): A0 = [[3, 0], [0, 2]].
# 2x2 without saddle point: p(L) = (2 - 0) / (3 + 2) = 2/5, p(u) = 2/5, value 6/5.
ROOT = np.array([[3.0, 0.0], [0.0, 2.0]])
# Under L: saddle at (a, alpha): row a guarantees 4, column alpha concedes at most 4.
UNDER_L = np.array([[4.0, 5.0], [1.0, 2.0]])
# Under R: matching pennies, uniform for both.
UNDER_R = np.array([[1.0, -1.0], [-1.0, 1.0]])


def hand_tree(**kwargs):
    left = GameNode("left", ("a", "b"), ("alpha", "beta"), UNDER_L)
    right = GameNode("right", ("c", "d"), ("gamma", "delta"), UNDER_R)
    root = GameNode("root", ("L", "R"), ("u", "d"), ROOT, {"L": left, "R": right})
    return UtilityTree(root, **kwargs)


def test_hand_computed_two_level_example():
    d = hand_tree().decide()
    # Team paths, marginal over the adversary: P(L, a) = 2/5 * 1 = 0.4,
    # P(L, b) = 0, P(R, c) = P(R, d) = 3/5 * 1/2 = 0.3.
    assert dict(d.team_marginals) == pytest.approx(
        {("L", "a"): 0.4, ("L", "b"): 0.0, ("R", "c"): 0.3, ("R", "d"): 0.3}, abs=1e-12
    )
    assert d.team_path == ("L", "a")
    assert d.probability == pytest.approx(0.4)
    # along (L, a) the adversary's most probable response is d (3/5) then alpha (1)
    assert d.adversary_path == ("d", "alpha")
    # full table: 2 x 2 root outcomes, each followed by 2 x 2 child outcomes
    assert len(d.paths) == 16
    table = {(p.team, p.adversary): p.probability for p in d.paths}
    assert table[("L", "a"), ("u", "alpha")] == pytest.approx(0.4 * 0.4)
    assert table[("L", "a"), ("d", "alpha")] == pytest.approx(0.4 * 0.6)
    assert table[("L", "a"), ("d", "beta")] == pytest.approx(0.0, abs=1e-15)
    assert table[("R", "d"), ("u", "gamma")] == pytest.approx(0.6 * 0.4 * 0.25)
    assert sum(table.values()) == pytest.approx(1.0, abs=1e-12)
    # first paths in depth-first label order
    assert (d.paths[0].team, d.paths[0].adversary) == (("L", "a"), ("u", "alpha"))
    assert d.paths[0].nodes == ("root", "left")
    # evaluated nodes, pre-order; team-keyed children hang under (team, any adversary)
    assert [(e.node, e.depth, e.outcome) for e in d.equilibria] == [
        ("root", 0, None),
        ("left", 1, ("L", None)),
        ("right", 1, ("R", None)),
    ]
    root_eq = d.equilibria[0]
    assert root_eq.value == pytest.approx(1.2)
    assert root_eq.team_distribution == pytest.approx({"L": 0.4, "R": 0.6})
    assert root_eq.adversary_distribution == pytest.approx({"u": 0.4, "d": 0.6})
    np.testing.assert_array_equal(root_eq.payoff, ROOT)
    assert [e.node for e in d.chosen] == ["root", "left"]
    assert d.equilibria[1].value == pytest.approx(4.0)


def test_greedy_rule_follows_the_papers_algorithm():
    # Level by level: R (3/5) beats L (2/5); under R, c and d tie at 1/2 -> first label c.
    # The path rule instead picks (L, a): 0.4 > 0.3. The two rules genuinely differ here.
    d = hand_tree(rule="greedy").decide()
    assert d.team_path == ("R", "c")
    assert d.probability == pytest.approx(0.3)
    assert d.rule == "greedy"
    assert d.adversary_path == ("d", "gamma")  # 3/5 * 1/2 beats 2/5 * 1/2; gamma/delta tie


def test_outcome_keyed_children_and_leaves():
    # Under (T, x) a 3-strategy game, under (T, y) nothing (leaf), under B a 1x1 game.
    deep = GameNode("deep", ("p", "q", "r"), ("k",), np.array([[1.0], [3.0], [2.0]]))
    tiny = GameNode("tiny", ("only",), ("any",), np.array([[0.0]]))
    root = GameNode(
        "root",
        ("T", "B"),
        ("x", "y"),
        np.array([[3.0, 0.0], [0.0, 2.0]]),  # p(T) = 2/5, p(x) = 2/5
        {("T", "x"): deep, "B": tiny},
    )
    d = UtilityTree(root).decide()
    assert sum(p.probability for p in d.paths) == pytest.approx(1.0, abs=1e-12)
    table = {(p.team, p.adversary): p.probability for p in d.paths}
    # deep: column has a single strategy, row picks q (payoff 3) with probability 1
    assert table[("T", "q"), ("x", "k")] == pytest.approx(0.4 * 0.4)
    assert table[("T",), ("y",)] == pytest.approx(0.4 * 0.6)  # leaf: path of length 1
    assert table[("B", "only"), ("x", "any")] == pytest.approx(0.6 * 0.4)
    assert table[("B", "only"), ("y", "any")] == pytest.approx(0.6 * 0.6)
    assert d.team_marginals[("B", "only")] == pytest.approx(0.6)
    assert d.team_path == ("B", "only")
    outcomes = {e.node: e.outcome for e in d.equilibria}
    assert outcomes == {"root": None, "deep": ("T", "x"), "tiny": ("B", None)}


def test_state_dependent_payoff_changes_the_decision():
    # Level 2 is a pure coordination of the team with "nature": the state is the payoff of
    # cb. state > 1 -> cb dominates; state < 1 -> pp dominates.
    tactic = GameNode(
        "tactic",
        ("cb", "pp"),
        ("dir", "spd"),
        lambda s: np.array([[s, s], [1.0, 1.0]]),
    )
    root = GameNode("formation", ("circle",), ("any",), np.array([[0.0]]), {"circle": tactic})
    tree = UtilityTree(root)
    assert tree.decide(2.0).team_path == ("circle", "cb")
    assert tree.decide(0.5).team_path == ("circle", "pp")
    assert tree.depth == 2 and len(tree.nodes) == 2


def test_shared_node_is_solved_once_per_decision():
    calls = []

    def payoff(state):
        calls.append(state)
        return np.array([[1.0, -1.0], [-1.0, 1.0]])

    shared = GameNode("shared", ("a", "b"), ("x", "y"), payoff)
    root = GameNode("root", ("L", "R"), ("u", "d"), ROOT, {"L": shared, "R": shared})
    tree = UtilityTree(root)
    d = tree.decide("s0")
    assert calls == ["s0"]
    assert [e.node for e in d.equilibria] == ["root", "shared", "shared"]
    assert len(tree.nodes) == 2


def test_ties_are_broken_by_label_order_deterministically():
    # Everything uniform: all four team paths have probability 1/4 -> the first one.
    mp = np.array([[1.0, -1.0], [-1.0, 1.0]])
    child = GameNode("child", ("c1", "c2"), ("x", "y"), mp)
    root = GameNode("root", ("first", "second"), ("u", "d"), mp, {"first": child, "second": child})
    for rule in ("path", "greedy"):
        decisions = {UtilityTree(root, rule=rule).decide().team_path for _ in range(5)}
        assert decisions == {("first", "c1")}
    # Reordering the labels (and the matrix accordingly) moves the choice with them.
    root2 = GameNode("root", ("second", "first"), ("u", "d"), mp, {"first": child, "second": child})
    assert UtilityTree(root2).decide().team_path == ("second", "c1")


def test_general_sum_node_uses_the_selection_rule():
    # Battle of the sexes at the root: "row" selection picks the team's favourite pure
    # equilibrium (team strategy "opera", payoff 3).
    game = MatrixGame([[3.0, 0.0], [0.0, 2.0]], [[2.0, 0.0], [0.0, 3.0]])
    root = GameNode("root", ("opera", "football"), ("opera", "football"), game)
    d = UtilityTree(root, selection="row").decide()
    assert d.team_path == ("opera",) and d.probability == pytest.approx(1.0)
    assert d.equilibria[0].game.row_labels == ("opera", "football")  # default labels replaced
    assert not d.equilibria[0].game.is_zero_sum
    assert UtilityTree(root, selection="welfare").decide().team_path == ("opera",)


def test_explain_mentions_the_decision_and_every_node():
    d = hand_tree().decide()
    text = d.explain()
    assert text.splitlines()[0] == "GUT decision (most probable team path): L -> a"
    assert "P(team path) = 0.4000" in text
    for name in ("'root'", "'left' (under L/*)", "'right' (under R/*)"):
        assert name in text
    assert "team:      L 0.400, R 0.600" in text
    assert "0.2400  team L > a | adversary d > alpha" in text
    assert "  0.4000  L > a  <- chosen" in text
    # The path list is the tail: its header counts the listed and all paths, and max_paths
    # cuts it to the most probable ones, leaving everything above it unchanged.
    for max_paths, listed in ((None, 10), (3, 3), (100, len(d.paths))):
        short = d.explain() if max_paths is None else d.explain(max_paths=max_paths)
        head, _, tail = short.partition("Paths, most probable first")
        assert head == text.partition("Paths, most probable first")[0]
        header, *rows = tail.splitlines()
        assert header == f" ({listed} of {len(d.paths)}):" and len(rows) == listed
        probabilities = [float(r.split()[0]) for r in rows]
        assert probabilities == sorted(probabilities, reverse=True)
        assert probabilities[0] == pytest.approx(max(p.probability for p in d.paths), abs=5e-5)


def test_decision_is_immutable():
    d = hand_tree().decide()
    with pytest.raises(AttributeError):
        d.team_path = ("R", "c")  # type: ignore[misc]
    with pytest.raises(TypeError):
        d.team_marginals[("L", "a")] = 1.0  # type: ignore[index]
    with pytest.raises(ValueError, match="read-only"):
        d.equilibria[0].equilibrium.row_strategy[0] = 1.0


def test_equal_team_rows_tie_to_the_first_label():
    # cb and pp have identical payoff rows: the team is indifferent, the first label wins.
    node = GameNode("tactic", ("cb", "pp"), ("dir", "spd"), np.array([[1.0, 2.0], [1.0, 2.0]]))
    d = UtilityTree(node).decide()
    assert d.team_path == ("cb",) and d.probability == 1.0
    swapped = GameNode("tactic", ("pp", "cb"), ("dir", "spd"), np.array([[1.0, 2.0], [1.0, 2.0]]))
    assert UtilityTree(swapped).decide().team_path == ("pp",)
