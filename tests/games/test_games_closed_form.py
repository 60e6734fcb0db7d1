"""The 2x2 closed form of solve_zero_sum against analytic answers and the HiGHS LP."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from gutopt.games import LPStatus, MatrixGame, is_nash, solve_zero_sum
from gutopt.games.closed_form import solve_2x2


def _exact_mixed(A):
    """The indifference solution in exact rational arithmetic (no saddle point assumed)."""
    (a, b), (c, d) = ((Fraction(v) for v in row) for row in A)
    total = a - b - c + d
    return (d - c) / total, (d - b) / total, (a * d - b * c) / total


def test_mixed_game_analytic():
    # [[3, -1], [-2, 1]]: no saddle point; x = (3/7, 4/7), y = (2/7, 5/7), value 1/7
    eq = solve_zero_sum([[3.0, -1.0], [-2.0, 1.0]])
    assert eq.method == "zero-sum-2x2" and eq.backend == "closed-form"
    assert eq.status is LPStatus.OPTIMAL and not eq.degenerate
    np.testing.assert_allclose(eq.row_strategy, [3 / 7, 4 / 7], rtol=0, atol=1e-15)
    np.testing.assert_allclose(eq.col_strategy, [2 / 7, 5 / 7], rtol=0, atol=1e-15)
    assert eq.row_value == pytest.approx(1 / 7, abs=1e-15) and eq.col_value == -eq.row_value
    assert eq.solve_time > 0


def test_matching_pennies_exact_half():
    eq = solve_zero_sum([[1.0, -1.0], [-1.0, 1.0]])
    assert eq.method == "zero-sum-2x2"
    assert eq.row_strategy.tolist() == [0.5, 0.5] and eq.col_strategy.tolist() == [0.5, 0.5]
    assert eq.row_value == 0.0


def test_strict_saddle_is_pure():
    # 2 is the smallest of row 1 ([4, 2]) and the largest of column 1 ([1, 2]), strictly
    eq = solve_zero_sum([[3.0, 1.0], [4.0, 2.0]])
    assert eq.method == "zero-sum-2x2"
    assert eq.row_strategy.tolist() == [0.0, 1.0] and eq.col_strategy.tolist() == [0.0, 1.0]
    assert eq.row_value == 2.0


@pytest.mark.parametrize(
    "A",
    [
        [[1.0, 1.0], [0.0, 1.0]],  # weak saddle points (0, 0) and (0, 1): columns tie
        [[2.0, 5.0], [2.0, 5.0]],  # equal rows
        [[1.0, 1.0], [1.0, 1.0]],  # constant game
        [[3.0, 3.0], [1.0, 4.0]],  # weak saddle (0, 0) not strict in its row
    ],
)
def test_ties_go_to_the_lp(A):
    assert solve_2x2(np.array(A)) is None
    eq = solve_zero_sum(A)
    lp = solve_zero_sum(A, closed_form=False)
    assert eq.method == "zero-sum-lp" and eq.backend == lp.backend
    assert eq.row_strategy.tolist() == lp.row_strategy.tolist()
    assert eq.col_strategy.tolist() == lp.col_strategy.tolist()
    assert eq.row_value == lp.row_value


def test_agrees_with_highs_on_random_games():
    rng = np.random.default_rng(13)
    kinds = {"pure": 0, "mixed": 0, "lp": 0}
    for k in range(400):
        # continuous payoffs and small integers (ties and weak saddle points are common)
        A = rng.normal(size=(2, 2)) * 10.0 ** rng.uniform(-3, 3)
        if k % 2:
            A = rng.integers(-2, 3, size=(2, 2)).astype(float)
        eq = solve_zero_sum(A)
        lp = solve_zero_sum(A, backend="highspy", closed_form=False)
        scale = max(1.0, float(np.abs(A).max()))
        assert eq.row_value == pytest.approx(lp.row_value, rel=1e-12, abs=1e-12 * scale)
        assert is_nash(A, -A, eq.row_strategy, eq.col_strategy, tol=1e-12 * scale)
        if eq.method == "zero-sum-lp":
            kinds["lp"] += 1
            assert solve_2x2(A) is None
            continue
        # a unique equilibrium: the LP finds the same strategies
        np.testing.assert_allclose(eq.row_strategy, lp.row_strategy, rtol=0, atol=1e-12)
        np.testing.assert_allclose(eq.col_strategy, lp.col_strategy, rtol=0, atol=1e-12)
        if eq.row_strategy.min() == 0.0:
            kinds["pure"] += 1
            # a pure answer is exactly the LP's (0s and 1s)
            assert eq.row_strategy.tolist() == lp.row_strategy.tolist()
            assert eq.col_strategy.tolist() == lp.col_strategy.tolist()
        else:
            kinds["mixed"] += 1
            x0, y0, value = _exact_mixed(A)
            assert eq.row_strategy[0] == pytest.approx(float(x0), rel=1e-12)
            assert eq.col_strategy[0] == pytest.approx(float(y0), rel=1e-12)
            assert eq.row_value == pytest.approx(float(value), rel=1e-12, abs=1e-12 * scale)
    assert min(kinds.values()) >= 20, kinds


def test_closed_form_off_and_larger_games_use_the_lp():
    A = [[3.0, -1.0], [-2.0, 1.0]]
    assert solve_zero_sum(A, closed_form=False).method == "zero-sum-lp"
    assert solve_zero_sum([[3.0, -1.0, 0.0], [-2.0, 1.0, 0.5]]).method == "zero-sum-lp"
    game = MatrixGame(A, row_labels=("a", "b"), col_labels=("x", "y"))
    assert game.solve().method == "zero-sum-2x2"
    assert game.solve(closed_form=False).method == "zero-sum-lp"


def test_bad_input_still_named():
    with pytest.raises(ValueError, match="A must"):
        solve_zero_sum([[1.0, np.nan], [0.0, 1.0]])
