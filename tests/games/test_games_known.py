"""Known games with analytic equilibria, on every installed LP backend."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest

from gutopt.games import (
    LPStatus,
    MatrixGame,
    available_backends,
    correlated_equilibrium,
    is_correlated_equilibrium,
    is_nash,
    nash_equilibria,
    solve_zero_sum,
)

BACKENDS = available_backends()

MATCHING_PENNIES = np.array([[1.0, -1.0], [-1.0, 1.0]])
RPS = np.array([[0.0, -1.0, 1.0], [1.0, 0.0, -1.0], [-1.0, 1.0, 0.0]])
# Row 1 = [4, 2] guarantees 2; column 1 = [1, 2] concedes at most 2: saddle point (1, 1).
SADDLE = np.array([[3.0, 1.0], [4.0, 2.0]])
# Prisoner's dilemma (cooperate, defect): defect strictly dominates for both.
PD_A = np.array([[3.0, 0.0], [5.0, 1.0]])
PD_B = PD_A.T
# Battle of the sexes: two pure equilibria and the mixed one x = (3/5, 2/5), y = (2/5, 3/5).
BOS_A = np.array([[3.0, 0.0], [0.0, 2.0]])
BOS_B = np.array([[2.0, 0.0], [0.0, 3.0]])


def _assert_strategies(eq, x, y, atol=1e-9):
    np.testing.assert_allclose(eq.row_strategy, x, atol=atol)
    np.testing.assert_allclose(eq.col_strategy, y, atol=atol)


@pytest.mark.parametrize("backend", BACKENDS)
def test_matching_pennies(backend):
    eq = solve_zero_sum(MATCHING_PENNIES, backend=backend)
    assert eq.row_value == pytest.approx(0.0, abs=1e-12)
    _assert_strategies(eq, [0.5, 0.5], [0.5, 0.5])
    eqs = nash_equilibria(MATCHING_PENNIES, -MATCHING_PENNIES, backend=backend)
    assert len(eqs) == 1
    _assert_strategies(eqs[0], [0.5, 0.5], [0.5, 0.5])
    assert not eqs[0].degenerate


@pytest.mark.parametrize("backend", BACKENDS)
def test_rock_paper_scissors_value_zero_uniform(backend):
    eq = solve_zero_sum(RPS, backend=backend)
    assert eq.row_value == pytest.approx(0.0, abs=1e-12)
    assert eq.col_value == pytest.approx(0.0, abs=1e-12)
    _assert_strategies(eq, np.full(3, 1 / 3), np.full(3, 1 / 3))
    eqs = nash_equilibria(RPS, -RPS, backend=backend)
    assert len(eqs) == 1
    _assert_strategies(eqs[0], np.full(3, 1 / 3), np.full(3, 1 / 3))


@pytest.mark.parametrize("backend", BACKENDS)
def test_pure_saddle_point(backend):
    eq = solve_zero_sum(SADDLE, backend=backend, closed_form=False)
    assert eq.row_value == pytest.approx(2.0)
    assert eq.col_value == pytest.approx(-2.0)
    _assert_strategies(eq, [0.0, 1.0], [0.0, 1.0])
    assert eq.row_support == (1,) and eq.col_support == (1,)
    assert eq.method == "zero-sum-lp" and eq.status is LPStatus.OPTIMAL and eq.backend == backend
    assert eq.solve_time > 0


@pytest.mark.parametrize("backend", BACKENDS)
def test_prisoners_dilemma_unique_defect(backend):
    eqs = nash_equilibria(PD_A, PD_B, backend=backend)
    assert len(eqs) == 1
    _assert_strategies(eqs[0], [0.0, 1.0], [0.0, 1.0])
    assert eqs[0].row_value == 1.0 and eqs[0].col_value == 1.0


@pytest.mark.parametrize("backend", BACKENDS)
def test_battle_of_the_sexes_three_equilibria(backend):
    eqs = nash_equilibria(BOS_A, BOS_B, backend=backend)
    assert len(eqs) == 3
    # enumeration order: pure pairs first (row-major), then the mixed pair
    _assert_strategies(eqs[0], [1, 0], [1, 0])
    _assert_strategies(eqs[1], [0, 1], [0, 1])
    _assert_strategies(eqs[2], [0.6, 0.4], [0.4, 0.6])
    assert [e.row_value for e in eqs] == pytest.approx([3.0, 2.0, 1.2])
    assert [e.col_value for e in eqs] == pytest.approx([2.0, 3.0, 1.2])
    assert not any(e.degenerate for e in eqs)
    for e in eqs:
        assert is_nash(BOS_A, BOS_B, e.row_strategy, e.col_strategy)


@pytest.mark.parametrize("backend", BACKENDS)
def test_3x3_diagonal_game_unique_completely_mixed(backend):
    # Zero-sum "hide and seek" diag(1, 2, 3): x_i = y_i = (1/a_i) / sum_k (1/a_k),
    # value 1 / sum_k (1/a_k) = 6/11; completely mixed, hence unique (Kaplansky).
    A = np.diag([1.0, 2.0, 3.0])
    inv = [Fraction(1, a) for a in (1, 2, 3)]
    value = 1 / sum(inv)
    p = [float(q * value) for q in inv]  # (6/11, 3/11, 2/11)
    eq = solve_zero_sum(A, backend=backend)
    assert eq.row_value == pytest.approx(float(value), abs=1e-12)
    _assert_strategies(eq, p, p)
    eqs = nash_equilibria(A, -A, backend=backend)
    assert len(eqs) == 1
    _assert_strategies(eqs[0], p, p)


@pytest.mark.parametrize("backend", BACKENDS)
def test_von_stengel_3x2_three_equilibria(backend):
    # von Stengel (2007), "Equilibrium computation for two-player games", Fig. 3.
    A = np.array([[3.0, 3.0], [2.0, 5.0], [0.0, 6.0]])
    B = np.array([[3.0, 2.0], [2.0, 6.0], [3.0, 1.0]])
    eqs = nash_equilibria(A, B, backend=backend)
    expected = [
        ([1, 0, 0], [1, 0]),
        ([0.8, 0.2, 0], [2 / 3, 1 / 3]),
        ([0, 1 / 3, 2 / 3], [1 / 3, 2 / 3]),
    ]
    assert len(eqs) == len(expected)
    for e, (x, y) in zip(eqs, expected, strict=True):
        _assert_strategies(e, x, y)


@pytest.mark.parametrize("backend", BACKENDS)
def test_degenerate_game_flagged_and_verified(backend):
    # Every profile is an equilibrium: a continuum, degenerate everywhere.
    A = np.ones((2, 2))
    eqs = nash_equilibria(A, A, backend=backend)
    assert len(eqs) >= 1
    assert all(e.degenerate for e in eqs)
    assert all(is_nash(A, A, e.row_strategy, e.col_strategy) for e in eqs)
    # Row 0 weakly dominates row 1 (tie in column 1): the column player has two best
    # responses to the pure row strategy 0, more than its support size 1.
    A2 = np.array([[1.0, 1.0], [0.0, 1.0]])
    B2 = np.array([[1.0, 1.0], [1.0, 0.0]])
    eqs2 = nash_equilibria(A2, B2, backend=backend)
    assert any(e.degenerate for e in eqs2)
    assert all(is_nash(A2, B2, e.row_strategy, e.col_strategy) for e in eqs2)
    # (row 0, col 0) and (row 0, col 1) are both equilibria
    pure = {(e.row_support, e.col_support) for e in eqs2}
    assert {((0,), (0,)), ((0,), (1,))} <= pure


@pytest.mark.parametrize("backend", BACKENDS)
def test_degenerate_unequal_support_extreme_point_found(backend):
    # Against x = row 0 both columns pay 1, so every y with y0 >= 1/2 (row 0 a best
    # response) is an equilibrium: the segment from (e0, e0) to (e0, (1/2, 1/2)). The second
    # extreme point has supports of sizes 1 and 2; it is found through the equal-size pair
    # ({0, 1}, {0, 1}), whose LP is feasible only with x1 = 0 (t = 0).
    A = np.array([[1.0, 0.0], [0.0, 1.0]])
    B = np.array([[1.0, 1.0], [1.0, 0.0]])
    eqs = nash_equilibria(A, B, backend=backend)
    assert len(eqs) == 2
    _assert_strategies(eqs[0], [1, 0], [1, 0])
    _assert_strategies(eqs[1], [1, 0], [0.5, 0.5])
    assert all(e.degenerate for e in eqs)
    assert eqs[1].row_value == pytest.approx(0.5) and eqs[1].col_value == pytest.approx(1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_correlated_chicken_max_welfare(backend):
    # Chicken (dare, chicken); the max-welfare correlated equilibrium puts 1/2 on
    # (chicken, chicken) and 1/4 on each asymmetric outcome: welfare 10.5 > any Nash (10, 9.33).
    A = np.array([[0.0, 7.0], [2.0, 6.0]])
    B = A.T
    ce = correlated_equilibrium(A, B, "welfare", backend=backend)
    np.testing.assert_allclose(ce.distribution, [[0.0, 0.25], [0.25, 0.5]], atol=1e-9)
    assert ce.objective_value == pytest.approx(10.5)
    assert ce.row_value == pytest.approx(5.25) and ce.col_value == pytest.approx(5.25)
    assert is_correlated_equilibrium(A, B, ce.distribution)
    np.testing.assert_allclose(ce.row_marginal, [0.25, 0.75], atol=1e-9)
    # the row player's best correlated equilibrium is its favourite pure Nash (dare, chicken)
    ce_row = correlated_equilibrium(A, B, "row", backend=backend)
    assert ce_row.row_value == pytest.approx(7.0)
    ce_eg = correlated_equilibrium(A, B, "egalitarian", backend=backend)
    assert ce_eg.objective_value == pytest.approx(5.25)
    # Most mass on (dare, dare): told "dare", switching gains 2 P00 - P01 (row) and
    # 2 P00 - P10 (column), so P01, P10 >= 2 P00 and P00 <= 1/5, at P = [[.2, .4], [.4, 0]].
    crash = np.array([[1.0, 0.0], [0.0, 0.0]])
    ce_custom = correlated_equilibrium(A, B, crash, backend=backend)
    assert ce_custom.objective == "custom"
    assert ce_custom.objective_value == pytest.approx(0.2)
    np.testing.assert_allclose(ce_custom.distribution, [[0.2, 0.4], [0.4, 0.0]], atol=1e-9)


def test_backends_agree():
    # highspy and scipy are both dependencies: both backends run, here and in CI.
    assert BACKENDS == ("highspy", "scipy")
    rng = np.random.default_rng(7)
    for _ in range(20):
        A = rng.normal(size=(5, 4))
        fast, slow = (solve_zero_sum(A, backend=b) for b in BACKENDS)
        assert (fast.backend, slow.backend) == BACKENDS
        assert fast.row_value == pytest.approx(slow.row_value, abs=1e-9)
        # a generic game has unique optimal strategies: both backends find the same ones
        np.testing.assert_allclose(fast.row_strategy, slow.row_strategy, atol=1e-9)
        np.testing.assert_allclose(fast.col_strategy, slow.col_strategy, atol=1e-9)
        B = rng.normal(size=(4, 3))
        pairs = [nash_equilibria(A[:4, :3], B, backend=b) for b in BACKENDS]
        assert len(pairs[0]) == len(pairs[1]) and len(pairs[0]) % 2 == 1
        for e, f in zip(*pairs, strict=True):
            np.testing.assert_allclose(e.row_strategy, f.row_strategy, atol=1e-9)
            np.testing.assert_allclose(e.col_strategy, f.col_strategy, atol=1e-9)


class TestMatrixGame:
    def test_labels_and_zero_sum(self):
        g = MatrixGame(SADDLE, row_labels=["a", "b"], col_labels=("x", "y"))
        assert g.is_zero_sum and g.is_constant_sum
        assert g.row_labels == ("a", "b") and g.col_labels == ("x", "y")
        np.testing.assert_array_equal(g.col_payoff, -SADDLE)
        assert g.row_index("b") == 1 and g.col_index("x") == 0
        with pytest.raises(ValueError, match=r"label must be one of \('a', 'b'\), got 'z'"):
            g.row_index("z")
        eq = g.solve()
        assert eq.method == "zero-sum-2x2" and eq.row_value == pytest.approx(2.0)
        assert g.solve(closed_form=False).method == "zero-sum-lp"
        assert g.is_nash(eq.row_strategy, eq.col_strategy)
        assert not g.row_payoff.flags.writeable

    def test_default_labels(self):
        g = MatrixGame(np.zeros((2, 3)))
        assert g.row_labels == ("r0", "r1") and g.col_labels == ("c0", "c1", "c2")

    def test_constant_sum_uses_zero_sum_lp(self):
        A = np.array([[1.0, 2.0], [3.0, 4.0]])
        g = MatrixGame(A, 10.0 - A)
        assert not g.is_zero_sum and g.is_constant_sum
        for closed_form, method in ((True, "zero-sum-2x2"), (False, "zero-sum-lp")):
            eq = g.solve(closed_form=closed_form)
            assert eq.method == method
            assert eq.row_value == pytest.approx(3.0) and eq.col_value == pytest.approx(7.0)

    def test_general_sum_selection(self):
        g = MatrixGame(BOS_A, BOS_B)
        assert not g.is_zero_sum and not g.is_constant_sum
        np.testing.assert_allclose(g.solve("row").row_strategy, [1, 0])
        # both pure equilibria have welfare 5; tie -> higher row value -> (row 0, col 0)
        np.testing.assert_allclose(g.solve("welfare").row_strategy, [1, 0])
        np.testing.assert_allclose(g.solve("first").row_strategy, [1, 0])
        swapped = MatrixGame(BOS_B, BOS_A)
        np.testing.assert_allclose(swapped.solve("row").row_strategy, [0, 1])
        assert len(g.nash_equilibria()) == 3
        assert g.correlated_equilibrium().objective_value >= 5.0 - 1e-9
        with pytest.raises(ValueError, match="selection"):
            g.solve("best")

    @pytest.mark.parametrize(
        ("kwargs", "match"),
        [
            ({"row_labels": ["a"]}, "row_labels must have 2 entries"),
            ({"row_labels": ["a", "a"]}, "unique"),
            ({"col_labels": ["x", ""]}, "non-empty strings"),
            ({"col_labels": "xy"}, "sequence of strings"),
            ({"col_payoff": np.zeros((3, 2))}, "same shape"),
        ],
    )
    def test_bad_input(self, kwargs, match):
        with pytest.raises(ValueError, match=match):
            MatrixGame(np.zeros((2, 2)), **kwargs)


@pytest.mark.parametrize("backend", BACKENDS)
def test_equal_strategies_give_their_mass_to_the_first(backend):
    # Columns 0 and 2 are equal: the column player's 2/3 on "column 0 or 2" goes to column 0.
    # Rows 0 and 2 are equal: all of the row player's mass goes to row 0.
    A = np.array([[0.0, 2.0, 0.0], [1.0, 0.0, 1.0]])
    eq = solve_zero_sum(A, backend=backend)
    _assert_strategies(eq, [1 / 3, 2 / 3], [2 / 3, 1 / 3, 0.0])
    assert eq.col_strategy[2] == 0.0
    B = np.array([[2.0, 1.0], [0.0, 0.0], [2.0, 1.0]])
    eq = solve_zero_sum(B, backend=backend)
    assert tuple(eq.row_strategy) == (1.0, 0.0, 0.0)
    assert tuple(eq.col_strategy) == (0.0, 1.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_answers_do_not_depend_on_earlier_solves(backend):
    # The highspy backend reuses one HiGHS instance per thread; a fresh thread has a fresh
    # instance, so equal bits there prove no basis or state leaks between solves.
    import threading

    rng = np.random.default_rng(3)
    A = rng.normal(size=(12, 9))
    first = solve_zero_sum(A, backend=backend)
    for _ in range(20):
        solve_zero_sum(rng.normal(size=(12, 9)), backend=backend)
    again = solve_zero_sum(A, backend=backend)
    fresh = {}
    thread = threading.Thread(target=lambda: fresh.update(e=solve_zero_sum(A, backend=backend)))
    thread.start()
    thread.join()
    for other in (again, fresh["e"]):
        assert np.array_equal(first.row_strategy, other.row_strategy)
        assert np.array_equal(first.col_strategy, other.col_strategy)
        assert first.row_value == other.row_value
