"""Hypothesis property tests on random games."""

from __future__ import annotations

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.optimize import linprog

from gutopt.games import (
    correlated_equilibrium,
    is_nash,
    nash_equilibria,
    obedience_violations,
    solve_zero_sum,
)

payoff_entries = st.floats(-100.0, 100.0, allow_nan=False, allow_infinity=False, width=64)
# small integers make ties and degenerate games likely
integer_entries = st.integers(-3, 3).map(float)


def matrices(max_side, elements=payoff_entries):
    return st.tuples(st.integers(1, max_side), st.integers(1, max_side)).flatmap(
        lambda s: arrays(np.float64, s, elements=elements)
    )


def bimatrices(max_side, elements=payoff_entries):
    return st.tuples(st.integers(1, max_side), st.integers(1, max_side)).flatmap(
        lambda s: st.tuples(
            arrays(np.float64, s, elements=elements), arrays(np.float64, s, elements=elements)
        )
    )


def independent_value(A):
    """Game value from the column player's minimax LP (the other side of the duality)."""
    m, n = A.shape
    shift = 1.0 - A.min()  # positive payoffs: value = 1 / max sum(q), A+shift q <= 1
    res = linprog(-np.ones(n), A_ub=A + shift, b_ub=np.ones(m), bounds=(0, None), method="highs")
    return 1.0 / -res.fun - shift


@settings(max_examples=150, deadline=None)
@given(st.one_of(matrices(7), matrices(5, integer_entries)))
def test_zero_sum_value_equals_both_worst_cases(A):
    eq = solve_zero_sum(A)
    x, y = eq.row_strategy, eq.col_strategy
    assert np.all(x >= 0) and np.all(y >= 0)
    assert abs(x.sum() - 1) < 1e-12 and abs(y.sum() - 1) < 1e-12
    tol = eq.tol
    assert abs((x @ A).min() - eq.row_value) <= tol  # row strategy's worst case
    assert abs((A @ y).max() - eq.row_value) <= tol  # column strategy's worst case
    assert eq.col_value == -eq.row_value
    assert abs(independent_value(A) - eq.row_value) <= 1e-7 * max(1.0, np.abs(A).max())


@settings(max_examples=100, deadline=None)
@given(st.one_of(bimatrices(4), bimatrices(3, integer_entries)))
def test_every_returned_equilibrium_is_nash(AB):
    A, B = AB
    eqs = nash_equilibria(A, B)
    assert len(eqs) >= 1
    for e in eqs:
        assert is_nash(A, B, e.row_strategy, e.col_strategy, tol=e.tol)
        assert e.row_value == np.float64(e.row_strategy @ A @ e.col_strategy)
    # no duplicates
    for i in range(len(eqs)):
        for j in range(i):
            assert not (
                np.allclose(eqs[i].row_strategy, eqs[j].row_strategy, atol=1e-9)
                and np.allclose(eqs[i].col_strategy, eqs[j].col_strategy, atol=1e-9)
            )


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 4), st.integers(1, 4))
def test_nondegenerate_games_have_an_odd_number_of_equilibria(seed, m, n):
    # Gaussian payoffs are nondegenerate with probability 1, and a nondegenerate bimatrix
    # game has an odd number of equilibria (Lemke-Howson / index theory).
    rng = np.random.default_rng(seed)
    A, B = rng.normal(size=(m, n)), rng.normal(size=(m, n))
    eqs = nash_equilibria(A, B)
    assert not any(e.degenerate for e in eqs)
    assert len(eqs) % 2 == 1


@settings(max_examples=60, deadline=None)
@given(matrices(4))
@example(np.array([[-41.32446102784102, 1e-4, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]))
def test_zero_sum_equilibria_share_the_value(A):
    # In a zero-sum game every equilibrium pays the game value (interchangeability).
    value = solve_zero_sum(A).row_value
    for e in nash_equilibria(A, -A):
        assert abs(e.row_value - value) <= 1e-8 * max(1.0, np.abs(A).max())


@settings(max_examples=80, deadline=None)
@given(st.one_of(bimatrices(4), bimatrices(3, integer_entries)))
def test_correlated_obedience_holds_and_beats_nash_welfare(AB):
    A, B = AB
    ce = correlated_equilibrium(A, B, "welfare")
    P = ce.distribution
    assert np.all(P >= 0) and abs(P.sum() - 1) < 1e-12
    row_gain, col_gain = obedience_violations(A, B, P)
    assert row_gain.max() <= ce.tol and col_gain.max() <= ce.tol  # every obedience constraint
    # every Nash equilibrium is a correlated equilibrium, so the max-welfare CE is no worse
    scale = max(1.0, np.abs(A).max(), np.abs(B).max())
    for e in nash_equilibria(A, B):
        assert ce.objective_value >= e.row_value + e.col_value - 1e-8 * scale
        nash_P = np.outer(e.row_strategy, e.col_strategy)
        rg, cg = obedience_violations(A, B, nash_P)
        assert rg.max() <= e.tol * 10 and cg.max() <= e.tol * 10
