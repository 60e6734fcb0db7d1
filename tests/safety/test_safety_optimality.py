"""The filter returns the exact optimum of the Robotarium's QP and satisfies every row."""

from __future__ import annotations

import numpy as np
import pytest

from safety import Fallback, SingleIntegratorBarrier, SolverSettings
from tests.safety._reference import (
    ARENA,
    max_violation,
    prescale,
    random_nominal,
    random_points,
    reference_solve,
    robotarium_rows,
)

COUNTS = (2, 5, 20, 50)
CONFIGS_PER_COUNT = 50  # 4 x 50 = 200 configurations per speed-limit mode


def _check_against_reference(barrier, rng, n, kind, mode, ds, gamma, limit):
    pts = random_points(rng, n, ds, kind)
    dx = random_nominal(rng, pts)
    out = barrier(dx, pts)
    report = barrier.last_report
    assert out.shape == (2, n)
    assert np.isfinite(out).all()
    assert report.fallback is Fallback.NONE
    limits = np.full(n, limit)
    A, b = robotarium_rows(pts, ds, gamma, ARENA, limits if mode == "octagon" else None)
    nominal = prescale(dx, limits) if mode == "prescale" else dx
    ref = reference_solve(nominal, A, b)
    assert max_violation(A, b, out) <= 1e-6
    assert np.abs(out - ref).max() <= 1e-4
    return np.abs(out - ref).max(), report


@pytest.mark.parametrize("mode, ds", [("prescale", 0.17), ("octagon", 0.15)])
def test_200_random_configurations_match_independent_optimum(mode, ds):
    rng = np.random.default_rng(20240531)
    barrier = SingleIntegratorBarrier(safety_radius=ds, speed_limit=mode)
    worst, active = 0.0, 0
    for n in COUNTS:
        for k in range(CONFIGS_PER_COUNT):
            kind = "cluster" if k % 2 else "spread"
            dev, report = _check_against_reference(barrier, rng, n, kind, mode, ds, 100.0, 0.2)
            worst = max(worst, dev)
            active += report.num_active
    # The configurations must exercise the constraints, otherwise the test proves nothing.
    assert active > 200 * 3
    print(f"\n{mode}: max deviation from the clarabel optimum over 200 configs = {worst:.2e}")


@pytest.mark.parametrize("solver", ["daqp", "clarabel", "proxqp", "cvxopt"])
def test_qpsolvers_backends_give_the_same_optimum(solver):
    import qpsolvers

    assert solver in qpsolvers.available_solvers, f"{solver}: pip install -e '.[dev]'"
    options = {
        "proxqp": {"eps_abs": 1e-9, "eps_rel": 0.0},
        "cvxopt": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10},
    }.get(solver, {})
    rng = np.random.default_rng(7)
    barrier = SingleIntegratorBarrier(
        safety_radius=0.15,
        speed_limit="octagon",
        solver=solver,
        solver_settings=SolverSettings(solver_options=options),
    )
    for n in (2, 5, 20):
        for k in range(6):
            _check_against_reference(
                barrier, rng, n, "cluster" if k % 2 else "spread", "octagon", 0.15, 100.0, 0.2
            )
    assert barrier.last_report.solver == solver


def test_history_does_not_change_the_answer():
    """Warm starts and in-place updates along a trajectory give what a fresh filter gives."""
    rng = np.random.default_rng(3)
    pts = random_points(rng, 20, 0.17, "cluster")
    goals = random_points(rng, 20, 0.17, "spread")
    persistent = SingleIntegratorBarrier()
    for t in range(120):
        dx = goals - pts
        out = persistent(dx, pts)
        if t % 20 == 19:
            fresh = SingleIntegratorBarrier()(dx, pts)
            assert np.abs(out - fresh).max() <= 1e-7
        pts = pts + 0.033 * out


def test_exact_in_a_jam_where_admm_alone_stalls():
    """50 robots packed at contact, all driven to the centre: many degenerate active rows."""
    rng = np.random.default_rng(11)
    n, ds = 50, 0.17
    pts = random_points(rng, n, ds, "cluster", margin=0.002)
    dx = 0.2 * (pts.mean(axis=1, keepdims=True) - pts)
    barrier = SingleIntegratorBarrier(safety_radius=ds, speed_limit="octagon")
    out = barrier(dx, pts)
    A, b = robotarium_rows(pts, ds, 100.0, ARENA, np.full(n, 0.2))
    assert barrier.last_report.num_active > 20
    assert max_violation(A, b, out) <= 1e-6
    assert np.abs(out - reference_solve(dx, A, b)).max() <= 1e-4
