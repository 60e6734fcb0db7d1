"""Terminal costs against the DARE, and the MPC against the LQR it must reduce to."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

from mpc import (
    CostWeights,
    MPCSettings,
    SingleIntegratorMPC,
    UnicycleMPC,
    single_integrator_terminal_cost,
    unicycle_linearization,
    unicycle_terminal_cost,
)


def test_unicycle_linearization_is_the_hand_derived_one():
    s = MPCSettings(nominal_speed=0.12)
    dt, v0 = s.dt, 0.12
    a, b = unicycle_linearization(s)
    np.testing.assert_allclose(a, [[1, 0, 0], [0, 1, v0 * dt], [0, 0, 1]], atol=1e-14)
    np.testing.assert_allclose(b, [[dt, 0], [0, v0 * dt**2 / 2], [0, dt]], atol=1e-14)
    a_e, b_e = unicycle_linearization(MPCSettings(nominal_speed=0.12, discretization="euler"))
    np.testing.assert_allclose(b_e, [[dt, 0], [0, 0], [0, dt]], atol=1e-14)
    np.testing.assert_allclose(a_e, a, atol=1e-14)


def test_unicycle_terminal_cost_is_the_dare_position_block():
    w = CostWeights(position=2.0, speed=0.3, turn=0.01, terminal=1.5)
    s = MPCSettings(weights=w, dt=0.05, max_speed=0.18)  # nominal speed max_speed / 2
    dt, v0 = 0.05, 0.09
    a = np.array([[1, 0, 0], [0, 1, v0 * dt], [0, 0, 1.0]])
    b = np.array([[dt, 0], [0, v0 * dt**2 / 2], [0, dt]])
    q, r = np.diag([2.0, 2.0, 0.0]), np.diag([0.3, 0.01])
    p = scipy.linalg.solve_discrete_are(a, b, q, r)
    np.testing.assert_allclose(unicycle_terminal_cost(s), 1.5 * p[:2, :2], rtol=1e-9)
    np.testing.assert_allclose(UnicycleMPC(s).terminal_cost, 1.5 * p[:2, :2], rtol=1e-9)
    # the DARE solution: residual of the Riccati equation vanishes
    k = np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    np.testing.assert_allclose(a.T @ p @ a - a.T @ p @ b @ k + q, p, atol=1e-8)
    # cross-track error costs more than along-track error
    assert p[1, 1] > p[0, 0]


def test_single_integrator_terminal_cost_is_the_dare_solution():
    w = CostWeights(position=4.0, speed=0.2)
    s = MPCSettings(weights=w)
    p = scipy.linalg.solve_discrete_are(
        np.eye(2), s.dt * np.eye(2), 4.0 * np.eye(2), 0.2 * np.eye(2)
    )
    np.testing.assert_allclose(single_integrator_terminal_cost(s), p, rtol=1e-10)
    np.testing.assert_allclose(SingleIntegratorMPC(s).terminal_cost, p, rtol=1e-10)


@pytest.mark.parametrize("horizon", [1, 5, 20])
def test_unconstrained_single_integrator_mpc_is_the_lqr(horizon):
    # With the DARE terminal cost the finite-horizon MPC is the infinite-horizon LQR, for any
    # horizon, as long as no constraint is active (large speed limit, no rate cost).
    w = CostWeights(position=3.0, speed=0.1, speed_rate=0.0)
    s = MPCSettings(horizon=horizon, max_speed=50.0, weights=w, tolerance=1e-10)
    mpc = SingleIntegratorMPC(s)
    k, _, _ = control.dlqr(np.eye(2), s.dt * np.eye(2), 3.0 * np.eye(2), 0.1 * np.eye(2))
    rng = np.random.default_rng(horizon)
    for _ in range(5):
        x, goal = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        mpc.reset()
        plan = mpc.solve(x, goal)
        np.testing.assert_allclose(plan.u0, -k @ (x - goal), rtol=1e-8, atol=1e-10)
        # and the whole plan is the LQR closed loop
        e = x - goal
        for step in range(horizon):
            np.testing.assert_allclose(plan.inputs[:, step], -k @ e, rtol=1e-7, atol=1e-10)
            e = e - s.dt * k @ e
