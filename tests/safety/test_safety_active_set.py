"""The warm active-set step: certified optima only, identical to the solver's, fewer solves."""

from __future__ import annotations

import numpy as np
import qpsolvers

from safety import SingleIntegratorBarrier, SolverSettings, UnicycleBarrier, WheelLimits
from safety.active_set import active_set_solve


def _qp(rng, n=6, m=10):
    A = rng.normal(size=(m, n))
    v_nom = rng.normal(size=n)
    upper = A @ v_nom - rng.uniform(0.1, 1.0, m)  # every row violated by the nominal
    lower = np.full(m, -np.inf)
    return A, lower, upper, v_nom


def test_right_active_set_gives_the_optimum_wrong_one_is_rejected():
    rng = np.random.default_rng(0)
    found = 0
    for _ in range(40):
        A, lower, upper, v_nom = _qp(rng)
        x = qpsolvers.solve_qp(np.eye(6), -v_nom, A, upper, solver="daqp")
        if x is None:
            continue
        active = np.abs(A @ x - upper) < 1e-9
        y = np.where(active, 1.0, 0.0)
        got = active_set_solve(A, lower, upper, v_nom, y, 1e-9)
        assert got is not None and np.abs(got.x - x).max() < 1e-9
        found += 1
        wrong = y.copy()
        wrong[np.flatnonzero(active)[0]] = 0.0  # drop one active row: primal infeasible
        assert active_set_solve(A, lower, upper, v_nom, wrong, 1e-9) is None
        flipped = -y  # the lower side of rows with no lower bound: -inf, rejected
        assert active_set_solve(A, lower, upper, v_nom, flipped, 1e-9) is None
    assert found > 20


def _crossing(n, steps, barrier, unicycle):
    theta = 2 * np.pi * np.arange(n) / n
    x = np.vstack([np.cos(theta), 0.7 * np.sin(theta)])
    goal = -x.copy()
    if unicycle:
        x = np.vstack([x, theta + np.pi])
    outs, iters = [], []
    for _ in range(steps):
        pos = x[:2]
        dxi = np.clip(0.8 * (goal - pos), -0.15, 0.15)
        if unicycle:
            c, s = np.cos(x[2]), np.sin(x[2])
            nominal = np.vstack([c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / 0.05])
        else:
            nominal = dxi
        out = barrier(nominal, x)
        outs.append(out)
        iters.append(barrier.last_report.iterations)
        if unicycle:
            x = x + 0.033 * np.vstack([out[0] * np.cos(x[2]), out[0] * np.sin(x[2]), out[1]])
        else:
            x = x + 0.033 * out
    return outs, iters


def test_same_answers_with_and_without_the_step_in_closed_loops():
    on = SolverSettings(active_set=True)
    cases = [
        (lambda s: SingleIntegratorBarrier(speed_limit="octagon", solver_settings=s), False),
        (lambda s: SingleIntegratorBarrier(solver_settings=s), False),  # prescale, screening
        (lambda s: UnicycleBarrier(wheel_limits=WheelLimits(), solver_settings=s), True),
    ]
    for make, unicycle in cases:
        warm, warm_iters = _crossing(12, 250, make(on), unicycle)
        fresh = make(SolverSettings())
        reference = _crossing(12, 250, fresh, unicycle)[0]
        for k, (out, ref) in enumerate(zip(warm, reference, strict=True)):
            assert np.abs(out - ref).max() <= 1e-6, k
        assert sum(i == 0 for i in warm_iters) > 100  # most calls needed no OSQP iteration
