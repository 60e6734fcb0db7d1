"""Certificates per player, bounded work on degenerate games, solver faults, bad input."""

from __future__ import annotations

import importlib
import warnings

import highspy
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import gutopt.games.support_enumeration as se
from gutopt.games import (
    LPStatus,
    MatrixGame,
    SolverError,
    available_backends,
    correlated_equilibrium,
    is_correlated_equilibrium,
    is_nash,
    nash_equilibria,
    nash_regrets,
    obedience_violations,
    solve_zero_sum,
)
from gutopt.games.certificates import CERTIFICATE_RTOL
from gutopt.games.support_enumeration import DegenerateGameWarning

small_integers = st.integers(-4, 4).map(float)
exponents = st.integers(-12, 12)


def scaled_bimatrices(max_side=3):
    """Integer payoffs (ties and degeneracy likely), each player scaled by its own 10^k."""
    shape = st.tuples(st.integers(1, max_side), st.integers(1, max_side))
    return shape.flatmap(
        lambda s: st.tuples(
            arrays(np.float64, s, elements=small_integers),
            arrays(np.float64, s, elements=small_integers),
            exponents,
            exponents,
        )
    ).map(lambda t: (t[0] * 10.0 ** t[2], t[1] * 10.0 ** t[3]))


def _scale(M):
    return float(np.max(np.abs(M)))


@settings(max_examples=150, deadline=None)
@given(scaled_bimatrices())
@example(([[1e10, 1e10]], [[0.0, 1.0]]))  # the issue's: column 0 has column regret 1
@example((np.array([[3.0, 0.0], [5.0, 1.0]]) * 1e-10, np.array([[3.0, 5.0], [0.0, 1.0]]) * 1e-10))
def test_every_certified_equilibrium_has_small_regret_for_each_player(AB):
    A, B = (np.asarray(M, dtype=float) for M in AB)
    for e in nash_equilibria(A, B):
        row_regret, col_regret = nash_regrets(A, B, e.row_strategy, e.col_strategy)
        assert row_regret <= CERTIFICATE_RTOL * _scale(A)
        assert col_regret <= CERTIFICATE_RTOL * _scale(B)
        assert e.row_tol == CERTIFICATE_RTOL * _scale(A)
        assert e.col_tol == CERTIFICATE_RTOL * _scale(B)
    eq = solve_zero_sum(A)
    row_regret, col_regret = nash_regrets(A, -A, eq.row_strategy, eq.col_strategy)
    assert max(row_regret, col_regret) <= CERTIFICATE_RTOL * _scale(A)
    for objective in ("welfare", "row", "col", "egalitarian"):
        ce = correlated_equilibrium(A, B, objective)
        row_gain, col_gain = obedience_violations(A, B, ce.distribution)
        assert row_gain.max() <= CERTIFICATE_RTOL * _scale(A)
        assert col_gain.max() <= CERTIFICATE_RTOL * _scale(B)


def test_the_issues_counterexamples():
    # A huge row payoff no longer loosens the column player's check.
    (only,) = nash_equilibria([[1e10, 1e10]], [[0.0, 1.0]])
    np.testing.assert_array_equal(only.col_strategy, [0.0, 1.0])
    # A prisoner's dilemma in units of 1e-10 is still a prisoner's dilemma.
    pd = np.array([[3.0, 0.0], [5.0, 1.0]]) * 1e-10
    (only,) = nash_equilibria(pd, pd.T)
    np.testing.assert_array_equal(only.row_strategy, [0.0, 1.0])
    np.testing.assert_array_equal(only.col_strategy, [0.0, 1.0])
    assert MatrixGame(pd, pd.T).solve().row_strategy.tolist() == [0.0, 1.0]
    # Row payoffs of 1e10 do not drown the column player's obedience rows in the LP.
    A = np.array([[2.0, -1.0, 0.0], [0.0, 1.0, -3.0], [1.0, 0.0, 2.0]]) * 1e10
    B = np.array([[1.0, 0.0, 2.0], [0.0, 3.0, -1.0], [2.0, 1.0, 0.0]])
    for objective in ("welfare", "row", "col", "egalitarian"):
        ce = correlated_equilibrium(A, B, objective)
        _, col_gain = obedience_violations(A, B, ce.distribution)
        assert col_gain.max() <= 1e-9


def test_welfare_near_the_float_limit_is_scaled_before_summing():
    A = np.array([[1.7e308, 0.0], [0.0, 1.0e308]])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no overflow, no inf / inf
        ce = correlated_equilibrium(A, A, "welfare")
    np.testing.assert_array_equal(ce.distribution, [[1.0, 0.0], [0.0, 0.0]])
    assert ce.row_value == 1.7e308 and ce.col_value == 1.7e308
    small = correlated_equilibrium(A / 1e300, A / 1e300, "welfare")  # the same game
    np.testing.assert_array_equal(small.distribution, ce.distribution)


class _LPCounter:
    def __init__(self, monkeypatch, limit):
        self.calls = 0
        real = se.solve_lp

        def counted(*args, **kwargs):
            self.calls += 1
            if self.calls > limit:  # fail fast instead of running for minutes
                raise AssertionError(f"more than {limit} support LPs")
            return real(*args, **kwargs)

        monkeypatch.setattr(se, "solve_lp", counted)


@pytest.mark.parametrize("size", [7, 10])
def test_an_all_zero_game_returns_a_bounded_documented_answer(size, monkeypatch):
    counter = _LPCounter(monkeypatch, se.MAX_DEGENERATE_PAIRS)
    zeros = np.zeros((size, size))
    with pytest.warns(DegenerateGameWarning, match="incomplete"):
        eqs = nash_equilibria(zeros, zeros)
    assert counter.calls == se.MAX_DEGENERATE_PAIRS
    pure = [e for e in eqs if len(e.row_support) == 1 and len(e.col_support) == 1]
    assert len(pure) == size * size  # every pure pair is an equilibrium, all of them listed
    assert len(eqs) == size * size + se.MAX_DEGENERATE_PAIRS  # each LP: a new equilibrium
    assert all(e.degenerate for e in eqs)
    keys = {(e.row_strategy.tobytes(), e.col_strategy.tobytes()) for e in eqs}
    assert len(keys) == len(eqs)


def test_the_degenerate_cap_is_a_parameter_and_a_small_game_is_complete():
    zeros = np.zeros((3, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error", DegenerateGameWarning)  # 19 pairs: under the cap
        eqs = nash_equilibria(zeros, zeros)
    assert len(eqs) == 9 + 9 * 1 + 1  # 9 pure, 9 on 2x2 supports, 1 on the full support
    with pytest.warns(DegenerateGameWarning):
        fewer = nash_equilibria(zeros, zeros, max_degenerate_pairs=4)
    assert len(fewer) == 9 + 4
    rng = np.random.default_rng(5)  # nondegenerate: the cap does not apply
    A, B = rng.normal(size=(5, 5)), rng.normal(size=(5, 5))
    with warnings.catch_warnings():
        warnings.simplefilter("error", DegenerateGameWarning)
        assert len(nash_equilibria(A, B, max_degenerate_pairs=1)) % 2 == 1


def test_duplicates_are_found_among_many_equilibria():
    found = se._Found(4, 3)
    rng = np.random.default_rng(0)
    points = [(rng.dirichlet(np.ones(4)), rng.dirichlet(np.ones(3))) for _ in range(3000)]
    for x, y in points:
        found.add(x, y, False)
    for x, y in points[::7]:  # the same points up to solver round-off
        found.add(x + 4e-10, y - 4e-10, True)
    assert len(found) == len(points)
    assert sum(d for _, _, d in found.items) == len(points[::7])  # the flag was merged
    found.add(points[0][0] + 2e-9, points[0][1], False)  # farther than 1e-9: a new one
    assert len(found) == len(points) + 1


def test_a_highs_failure_is_a_solver_error(monkeypatch):
    def broken(self):
        raise RuntimeError("HiGHS crashed")

    monkeypatch.setattr(highspy.Highs, "run", broken)
    with pytest.raises(SolverError, match="HiGHS crashed"):
        solve_zero_sum([[1.0, 2.0], [3.0, 0.0]], backend="highspy", closed_form=False)
    with pytest.raises(SolverError, match="HiGHS crashed"):  # ties: the closed form defers
        solve_zero_sum([[1.0, 1.0], [0.0, 1.0]], backend="highspy")
    # a unique 2x2 equilibrium needs no LP
    eq = solve_zero_sum([[1.0, 2.0], [3.0, 0.0]], backend="highspy")
    assert eq.method == "zero-sum-2x2" and eq.row_value == pytest.approx(1.5)
    with pytest.raises(SolverError):
        nash_equilibria([[1.0, 0.0], [0.0, 1.0]], [[0.0, 1.0], [1.0, 0.0]], backend="highspy")


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: is_nash([[1.0]], [[1.0]], [1.0], [1.0], tol="a"), "tol must be a finite"),
        (lambda: is_nash([[1.0]], [[1.0]], [1.0], [1.0], tol=None), "tol must be a finite"),
        (lambda: is_correlated_equilibrium([[1.0]], [[1.0]], [[1.0]], tol=[1]), "tol must be"),
        (lambda: nash_equilibria([[1.0]], [[1.0]], max_support_pairs=None), "max_support_pairs"),
        (lambda: nash_equilibria([[1.0]], [[1.0]], max_support_pairs=2.5), "max_support_pairs"),
        (lambda: nash_equilibria([[1.0]], [[1.0]], max_degenerate_pairs=0), "max_degenerate"),
        (lambda: MatrixGame([[1.0, 2.0]], col_labels=5), "col_labels must be a sequence"),
        (lambda: MatrixGame([[1.0, 2.0]], row_labels=3.0), "row_labels must be a sequence"),
    ],
)
def test_bad_arguments_name_themselves(call, message):
    with pytest.raises(ValueError, match=message):
        call()


# A zero-sum game that hypothesis found: the support LP for rows (0, 2), columns (0, 1) is
# infeasible by 6e-8, but HiGHS' dual simplex without presolve stopped with "Unknown"
# (entries 1e-6 apart), which nash_equilibria raised as a SolverError.
BADLY_SCALED = np.array([[-41.32446102784102, 0.0001, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


@pytest.mark.parametrize("backend", available_backends())
def test_a_solve_without_a_verdict_is_repeated_with_presolve(backend, monkeypatch):
    calls = []
    impl = importlib.import_module(f"gutopt.games._lp_{backend}")
    real = impl.solve

    def spy(problem, *, presolve=False):
        solution = real(problem, presolve=presolve)
        calls.append((presolve, solution.status))
        return solution

    monkeypatch.setattr(impl, "solve", spy)
    eqs = nash_equilibria(BADLY_SCALED, -BADLY_SCALED, backend=backend)
    assert (False, LPStatus.ERROR) in calls and (True, LPStatus.INFEASIBLE) in calls
    value = solve_zero_sum(BADLY_SCALED, backend=backend).row_value
    assert len(eqs) == 3 and all(abs(e.row_value - value) <= 1e-9 for e in eqs)
    for e in eqs:
        assert is_nash(BADLY_SCALED, -BADLY_SCALED, e.row_strategy, e.col_strategy, tol=e.tol)
