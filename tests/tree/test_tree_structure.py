"""GUT construction checks and property tests of the conditional-probability module."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gutopt.games import MatrixGame
from gutopt.tree import GameNode, UtilityTree

MP = np.array([[1.0, -1.0], [-1.0, 1.0]])


def leaf(name="leaf", payoff=MP):
    return GameNode(name, ("a", "b"), ("x", "y"), payoff)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": ""}, "name must be a non-empty string"),
        ({"team_strategies": ("a", "a")}, "team_strategies must be unique"),
        ({"team_strategies": "ab"}, "team_strategies must be a sequence of strings"),
        ({"adversary_strategies": ()}, "at least one strategy"),
        ({"payoff": np.zeros((3, 2))}, r"payoff must be 2x2 .* got \(3, 2\)"),
        ({"payoff": np.array([[np.nan, 0.0], [0.0, 0.0]])}, "finite"),
        ({"payoff": "oops"}, "payoff must be a MatrixGame or an 2x2 array"),
        ({"payoff": MatrixGame(MP, row_labels=("p", "q"))}, "labels .* differ"),
        ({"children": {"z": leaf()}}, "child key 'z' is not a team strategy"),
        ({"children": {("a", "z"): leaf()}}, r"child key \('a', 'z'\) is not a \(team, adv"),
        ({"children": {("a",): leaf()}}, "child key must be a team strategy or"),
        ({"children": {"a": "not a node"}}, "child under 'a' must be a GameNode"),
        ({"children": {"a": leaf(), ("a", "x"): leaf()}}, "both a team key and outcome keys"),
    ],
)
def test_node_validation(kwargs, match):
    args = {
        "name": "n",
        "team_strategies": ("a", "b"),
        "adversary_strategies": ("x", "y"),
        "payoff": MP,
    }
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        GameNode(**args)


def test_node_normalises_payoff_and_children():
    node = GameNode("n", ["a", "b"], ["x", "y"], MP.tolist(), {"a": leaf()})
    assert node.team_strategies == ("a", "b")
    assert isinstance(node.payoff, MatrixGame) and node.payoff.row_labels == ("a", "b")
    assert node.payoff.is_zero_sum
    with pytest.raises(TypeError):
        node.children["b"] = leaf()  # type: ignore[index]
    assert node.child("a", "y") == (node.children["a"], "a")
    assert node.child("b", "x") == (None, None)
    assert not node.is_leaf and leaf().is_leaf


def test_callable_payoff_errors_name_the_node():
    bad_shape = GameNode("tactics", ("a", "b"), ("x", "y"), lambda s: np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"GameNode 'tactics': payoff must be 2x2"):
        UtilityTree(bad_shape).decide()
    bad_value = GameNode("tactics", ("a", "b"), ("x", "y"), lambda s: np.full((2, 2), np.inf))
    with pytest.raises(ValueError, match=r"GameNode 'tactics'.*finite"):
        UtilityTree(bad_value).decide()


def test_tree_options_validated():
    with pytest.raises(ValueError, match="root must be a GameNode"):
        UtilityTree(MP)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="rule must be one of"):
        UtilityTree(leaf(), rule="best")
    with pytest.raises(ValueError, match="tie_tol"):
        UtilityTree(leaf(), tie_tol=-1.0)
    with pytest.raises(ValueError, match="selection"):
        UtilityTree(leaf(), selection="max")
    with pytest.raises(ValueError, match="backend"):
        UtilityTree(leaf(), backend="cplex")


@st.composite
def random_trees(draw, max_depth=3):
    """A random GUT of depth <= max_depth, branching 1..3 per side, mixed child keys."""
    counter = iter(range(10_000))

    def build(depth):
        m, n = draw(st.integers(1, 3)), draw(st.integers(1, 3))
        team = tuple(f"t{i}" for i in range(m))
        adv = tuple(f"a{j}" for j in range(n))
        seed = draw(st.integers(0, 2**31 - 1))
        payoff = np.random.default_rng(seed).normal(size=(m, n))
        if draw(st.booleans()):
            payoff = np.round(payoff)  # ties and pure saddles
        children = {}
        if depth < max_depth:
            for i, s in enumerate(team):
                kind = draw(st.sampled_from(["none", "team", "outcome"]))
                if kind == "team":
                    children[s] = build(depth + 1)
                elif kind == "outcome":
                    for a in adv[: draw(st.integers(1, n))]:
                        if draw(st.booleans()) or i == 0:
                            children[(s, a)] = build(depth + 1)
        return GameNode(f"n{next(counter)}", team, adv, payoff, children)

    return build(1)


@settings(max_examples=60, deadline=None)
@given(random_trees(), st.sampled_from(["path", "greedy"]))
def test_path_probabilities_are_conditional_products_summing_to_one(root, rule):
    d = UtilityTree(root, rule=rule).decide()
    assert sum(p.probability for p in d.paths) == pytest.approx(1.0, abs=1e-12)
    assert sum(d.team_marginals.values()) == pytest.approx(1.0, abs=1e-12)
    levels = {e.context: e for e in d.equilibria}
    for path in d.paths:
        # recompute P(path) = prod p_team(s) p_adv(a) along the contexts independently
        node, context, prob = root, (), 1.0
        for s, a in zip(path.team, path.adversary, strict=True):
            eq = levels[context]
            assert eq.node == node.name
            prob *= eq.team_distribution[s] * eq.adversary_distribution[a]
            node, key = node.child(s, a)
            context = (*context, (s, a) if isinstance(key, tuple) else (s, None))
        assert node is None  # the path ends at a leaf outcome
        assert path.probability == pytest.approx(prob, abs=1e-15)
    # the marginal of the chosen team path is what the decision reports
    assert d.probability == pytest.approx(d.team_marginals[d.team_path], abs=1e-15)
    if rule == "path":
        assert d.probability >= max(d.team_marginals.values()) - 1e-9
    assert d.probability > 0
    consistent = [p for p in d.paths if p.team == d.team_path]
    assert d.adversary_path in {p.adversary for p in consistent}
    assert len(d.chosen) == len(d.team_path)
