"""Discrete models against closed forms, NumPy twins against CasADi, projections."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mpc import MPCSettings
from mpc.models import SingleIntegratorModel, UnicycleModel
from tests.mpc._mpc_plant import robotarium_step


def _step(model, x, u):
    xs, us = ca.SX.sym("x", model.nx), ca.SX.sym("u", 2)
    return np.array(ca.Function("f", [xs, us], [model.step(xs, us)])(x, u)).ravel()


def _arc(x, u, dt):
    """Closed-form unicycle motion under constant (v, omega != 0)."""
    v, w = u
    th = x[2] + w * dt
    return np.array(
        [x[0] + v / w * (np.sin(th) - np.sin(x[2])), x[1] - v / w * (np.cos(th) - np.cos(x[2])), th]
    )


def test_exact_discretisation_is_the_arc():
    model = UnicycleModel(MPCSettings())
    rng = np.random.default_rng(0)
    for _ in range(50):
        x = rng.uniform(-np.pi, np.pi, 3)
        u = np.array([rng.uniform(-0.2, 0.2), rng.choice([-1, 1]) * rng.uniform(1e-3, 3.64)])
        np.testing.assert_allclose(_step(model, x, u), _arc(x, u, 0.033), rtol=0, atol=1e-12)
    # omega = 0 is a straight line (no division by zero)
    np.testing.assert_allclose(
        _step(model, [0, 0, 0.3], [0.2, 0.0]),
        [0.033 * 0.2 * np.cos(0.3), 0.033 * 0.2 * np.sin(0.3), 0.3],
        atol=1e-16,
    )


def test_rk4_close_to_exact_and_euler_is_the_robotarium_step():
    exact = UnicycleModel(MPCSettings())
    rk4 = UnicycleModel(MPCSettings(discretization="rk4"))
    euler = UnicycleModel(MPCSettings(discretization="euler"))
    rng = np.random.default_rng(1)
    for _ in range(30):
        x = np.array([*rng.uniform(-1, 1, 2), rng.uniform(-3, 3)])
        u = np.array([rng.uniform(0, 0.1), rng.uniform(-1.5, 1.5)])  # inside the wheel limits
        np.testing.assert_allclose(_step(rk4, x, u), _step(exact, x, u), atol=1e-10)
        out = _step(euler, x, u)
        expected = robotarium_step(x, u)
        np.testing.assert_allclose(out[:2], expected[:2], atol=1e-15)
        assert np.cos(out[2] - expected[2]) == pytest.approx(1.0)


@pytest.mark.parametrize("method", ["exact", "rk4", "euler", "single integrator"])
def test_numpy_rollout_equals_casadi_step(method):
    # Both come from one discrete_step; the test keeps them from drifting apart: 200 robots
    # with random states and inputs beyond the limits, 12 steps, the CasADi step iterated.
    if method == "single integrator":
        model = SingleIntegratorModel(MPCSettings(horizon=12))
    else:
        model = UnicycleModel(MPCSettings(discretization=method, horizon=12))
    rng = np.random.default_rng(2)
    x0 = rng.uniform(-2.0, 2.0, (model.nx, 200))
    inputs = rng.uniform(-1.0, 1.0, (2, 12, 200)) * np.array([[[0.3]], [[5.0]]])
    states = model.rollout(x0, inputs)
    xs, us = ca.SX.sym("x", model.nx), ca.SX.sym("u", 2)
    step = ca.Function("step", [xs, us], [model.step(xs, us)]).map(200)
    x = x0
    np.testing.assert_array_equal(states[:, 0], x0)
    for k in range(12):
        x = np.array(step(x, inputs[:, k]))
        np.testing.assert_allclose(states[:, k + 1], x, rtol=0, atol=1e-12)
    if method == "single integrator":  # the closed form x_N = x_0 + dt sum(u)
        expected = x0 + 0.033 * inputs.sum(axis=1)
        np.testing.assert_allclose(states[:, -1], expected, rtol=0, atol=1e-14)


@settings(max_examples=60, deadline=None)
@given(
    v=st.floats(-1.0, 1.0),
    w=st.floats(-10.0, 10.0),
    v_cap=st.floats(0.0, 0.2),
    w_cap=st.floats(0.0, 3.636),
)
def test_unicycle_projection_lands_in_every_bound_and_keeps_feasible_inputs(v, w, v_cap, w_cap):
    model = UnicycleModel(MPCSettings(horizon=1))
    bounds = model.input_bounds(np.array([v_cap]), np.array([w_cap]))
    u = model.project(np.array([[[v]], [[w]]]), *bounds)[:, 0, 0]
    assert abs(u[0]) <= v_cap + 1e-15 and abs(u[1]) <= w_cap + 1e-15
    assert np.all(np.abs(model.constraint_matrix() @ u) <= 0.4)  # strictly: no rounding excess
    again = model.project(u[:, None, None], *bounds)[:, 0, 0]
    np.testing.assert_allclose(again, u, rtol=1e-14, atol=1e-300)


@settings(max_examples=60, deadline=None)
@given(vx=st.floats(-1.0, 1.0), vy=st.floats(-1.0, 1.0), cap=st.floats(0.0, 0.2))
def test_single_integrator_projection_is_inside_the_speed_disc(vx, vy, cap):
    model = SingleIntegratorModel(MPCSettings(horizon=1))
    u = model.project(
        np.array([[[vx]], [[vy]]]), *model.input_bounds(np.array([cap]), np.array([1.0]))
    )
    assert np.hypot(*u[:, 0, 0]) <= cap + 1e-15


def test_speed_polygon_loses_at_most_cos_pi_over_sides():
    model = SingleIntegratorModel(MPCSettings(speed_polygon_sides=8))
    _, _, _, ubg = model.input_bounds(np.array([0.2]), np.array([1.0]))
    assert ubg[0, 0] == pytest.approx(0.2 * np.cos(np.pi / 8))
    # the polygon's vertices lie on the circle of radius max_speed
    normals = model.constraint_matrix()
    vertex = np.linalg.solve(normals[:2], ubg[:2, 0])
    assert np.hypot(*vertex) == pytest.approx(0.2)
