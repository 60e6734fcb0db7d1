"""Bad input raises ValueError naming the problem; solver failures raise SolverError."""

from __future__ import annotations

import numpy as np
import pytest

import gutopt.games.zero_sum as zero_sum_module
from gutopt.games import (
    LinearProgram,
    LPSolution,
    LPStatus,
    SolverError,
    available_backends,
    correlated_equilibrium,
    is_nash,
    nash_equilibria,
    solve_lp,
    solve_zero_sum,
)

BAD_MATRICES = [
    (np.zeros((0, 2)), "non-empty"),
    (np.zeros((2, 0)), "non-empty"),
    (np.array([1.0, 2.0]), "2-D"),
    (np.array([[1.0, np.nan]]), "finite"),
    (np.array([[1.0, np.inf]]), "finite"),
    ([["a", "b"]], "numeric"),
]


@pytest.mark.parametrize(("A", "match"), BAD_MATRICES)
def test_zero_sum_bad_payoff(A, match):
    with pytest.raises(ValueError, match=f"A must .*{match}"):
        solve_zero_sum(A)


@pytest.mark.parametrize(("A", "match"), BAD_MATRICES)
def test_bimatrix_bad_payoff(A, match):
    with pytest.raises(ValueError, match=match):
        nash_equilibria(A, A)
    with pytest.raises(ValueError, match=match):
        correlated_equilibrium(A, A)


def test_mismatched_shapes():
    with pytest.raises(ValueError, match=r"same shape, got \(2, 2\) and \(2, 3\)"):
        nash_equilibria(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="same shape"):
        is_nash(np.zeros((2, 2)), np.zeros((3, 2)), [1, 0], [1, 0])


def test_unknown_names():
    with pytest.raises(ValueError, match="backend must be one of"):
        solve_zero_sum(np.eye(2), backend="glpk")
    with pytest.raises(ValueError, match="objective must be one of"):
        correlated_equilibrium(np.eye(2), np.eye(2), "utilitarian")
    with pytest.raises(ValueError, match=r"weight matrix must have the payoff shape \(2, 2\)"):
        correlated_equilibrium(np.eye(2), np.eye(2), np.ones((3, 3)))


def test_support_pair_cap():
    rng = np.random.default_rng(0)  # Gaussian payoffs: nondegenerate, so the cap applies
    A, B = rng.normal(size=(12, 12)), rng.normal(size=(12, 12))
    with pytest.raises(ValueError, match="support pairs"):
        nash_equilibria(A, B, max_support_pairs=1000)


def test_is_nash_checks():
    A = np.array([[1.0, -1.0], [-1.0, 1.0]])
    assert is_nash(A, -A, [0.5, 0.5], [0.5, 0.5])
    assert not is_nash(A, -A, [1.0, 0.0], [0.5, 0.5])  # column player deviates
    assert not is_nash(A, -A, [0.6, 0.6], [0.5, 0.5])  # not a distribution
    assert not is_nash(A, -A, [1.5, -0.5], [0.5, 0.5])
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        is_nash(A, -A, [1.0], [0.5, 0.5])
    with pytest.raises(ValueError, match="y must be finite"):
        is_nash(A, -A, [0.5, 0.5], [np.nan, 0.5])
    with pytest.raises(ValueError, match="tol"):
        is_nash(A, -A, [0.5, 0.5], [0.5, 0.5], tol=-1.0)


def _failed(status, message):
    def fake(problem, *, backend="auto"):
        return LPSolution.failed(problem, status, message, backend="x")

    return fake


def test_solver_failure_raises(monkeypatch):
    monkeypatch.setattr(zero_sum_module, "solve_lp", _failed(LPStatus.ERROR, "Time limit reached"))
    with pytest.raises(SolverError, match="error: Time limit reached"):
        solve_zero_sum(np.eye(2), closed_form=False)


def _optimal(x, z, objective):
    def fake(problem, *, backend="auto"):
        return LPSolution(
            x=x, z=z, y=np.zeros(1), objective=objective, status=LPStatus.OPTIMAL,
            solve_time=0.0, backend="x",
        )  # fmt: skip

    return fake


def test_wrong_answer_fails_certificate(monkeypatch):
    # An "optimal" answer that is not an equilibrium must be rejected, not returned:
    # row 0 pure, claimed value 0.5.
    garbage = _optimal(np.array([1.0, 0.0, 0.5]), np.array([0.5, 0.5]), -0.5)
    monkeypatch.setattr(zero_sum_module, "solve_lp", garbage)
    with pytest.raises(SolverError, match="certificate"):
        solve_zero_sum(np.array([[1.0, -1.0], [-1.0, 1.0]]), closed_form=False)


def test_nan_answer_fails_certificate(monkeypatch):
    nan_answer = _optimal(np.full(3, np.nan), np.full(2, np.nan), np.nan)
    monkeypatch.setattr(zero_sum_module, "solve_lp", nan_answer)
    with pytest.raises(SolverError, match="certificate"):
        solve_zero_sum(np.array([[1.0, -1.0], [-1.0, 1.0]]), closed_form=False)


def test_a_closed_form_failing_its_certificate_falls_back_to_the_lp(monkeypatch):
    pennies = np.array([[1.0, -1.0], [-1.0, 1.0]])
    wrong = (np.array([1.0, 0.0]), np.array([0.5, 0.5]), 0.0)  # row 0 pure: exploitable
    monkeypatch.setattr(zero_sum_module, "solve_2x2", lambda A: wrong)
    eq = solve_zero_sum(pennies)
    assert eq.method == "zero-sum-lp"
    np.testing.assert_allclose(eq.row_strategy, [0.5, 0.5], atol=1e-12)
    nan = (np.full(2, np.nan), np.full(2, np.nan), np.nan)
    monkeypatch.setattr(zero_sum_module, "solve_2x2", lambda A: nan)
    assert solve_zero_sum(pennies).method == "zero-sum-lp"


@pytest.mark.parametrize("backend", available_backends())
def test_solve_lp_shapes_and_status(backend):
    # min -x0 - x1 s.t. x0 + x1 <= 1, x >= 0  -> objective -1, dual z = 1
    lp = LinearProgram(c=[-1.0, -1.0], A_ub=np.ones((1, 2)), b_ub=np.ones(1), lower=np.zeros(2))
    sol = solve_lp(lp, backend=backend)
    assert sol.success and sol.status is LPStatus.OPTIMAL and sol.backend == backend
    assert sol.objective == pytest.approx(-1.0) and sol.message == ""
    assert sol.z == pytest.approx([1.0]) and sol.y.shape == (0,)
    infeasible = LinearProgram(
        c=np.zeros(1), A_ub=np.ones((1, 1)), b_ub=-np.ones(1), lower=np.zeros(1), upper=np.ones(1)
    )
    sol = solve_lp(infeasible, backend=backend)
    assert sol.status is LPStatus.INFEASIBLE and not sol.success
    assert np.all(np.isnan(sol.x)) and sol.z.shape == (1,) and np.isnan(sol.objective)
    unbounded = solve_lp(LinearProgram(c=[-1.0], lower=np.zeros(1)), backend=backend)
    # HiGHS without presolve may only tell "unbounded or infeasible" (an error status)
    assert unbounded.status in (LPStatus.UNBOUNDED, LPStatus.ERROR) and not unbounded.success
    assert unbounded.status is LPStatus.UNBOUNDED or "unbounded" in unbounded.message.lower()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"c": np.zeros(2), "A_ub": np.ones((1, 3)), "b_ub": np.ones(1)},
        {"c": np.zeros(2), "A_eq": np.ones((2, 2)), "b_eq": np.ones(1)},
        {"c": np.zeros(2), "lower": np.zeros(3)},
        {"c": np.zeros((2, 2))},
    ],
)
def test_linear_program_shapes_must_fit(kwargs):
    with pytest.raises(ValueError, match="LinearProgram shapes must fit"):
        LinearProgram(**kwargs)
    with pytest.raises(ValueError, match="problem must be a LinearProgram"):
        solve_lp(kwargs)
