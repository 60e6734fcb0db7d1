"""Faults: infeasible QPs and solver failures fall back, bad input raises ValueError."""

from __future__ import annotations

import numpy as np
import pytest

import safety.engine
from safety import (
    Fallback,
    QPStatus,
    SingleIntegratorBarrier,
    SolverSettings,
    UnicycleBarrier,
    WheelLimits,
)
from safety.backends import QPResult
from tests.safety._reference import ARENA, max_violation, robotarium_rows


def test_robot_outside_the_box_is_infeasible_and_relaxed_within_speed_limits():
    # Octagon mode: the wall row asks for v_x <= -c (0.2 + 0.085)^3 * ... beyond the limit.
    pts = np.array([[1.9, 0.0], [0.0, 0.0]])
    barrier = SingleIntegratorBarrier(speed_limit="octagon")
    out = barrier(np.zeros((2, 2)), pts)
    r = barrier.last_report
    assert r.status is QPStatus.INFEASIBLE
    assert r.fallback is Fallback.RELAXED and r.fallback_used
    assert np.isfinite(out).all()
    assert np.all(np.linalg.norm(out, axis=0) <= 0.2 + 1e-6)
    assert out[0, 0] < -0.18  # heads back into the arena as fast as allowed
    assert r.max_violation > 0
    # the next call (robot still outside) works again from a clean state
    out2 = barrier(np.zeros((2, 2)), pts + 0.033 * out)
    assert np.isfinite(out2).all()


def test_jammed_pair_with_no_room_is_relaxed():
    # Two overlapping robots pinned against the wall in prescale-free octagon mode with a
    # tiny speed limit: separation faster than the limit allows is required.
    pts = np.array([[1.45, 1.5], [0.0, 0.0]])
    barrier = SingleIntegratorBarrier(speed_limit="octagon", max_speed=0.001)
    out = barrier(np.zeros((2, 2)), pts)
    assert barrier.last_report.fallback is Fallback.RELAXED
    assert np.all(np.linalg.norm(out, axis=0) <= 0.001 + 1e-9)


class _Failing:
    name = "failing"

    def __init__(self, *args):
        pass

    def setup(self, *args):
        pass

    def update(self, *args):
        pass

    def warm_start(self, *args):
        pass

    def solve(self, budget=None):
        return QPResult.failed("mock failure", iterations=3, solve_time=1e-6)


def test_solver_failure_falls_back_to_relaxed_then_the_scaled_nominal(monkeypatch):
    pts = np.array([[0.0, 0.2], [0.0, 0.0]])
    dx = np.array([[0.2, -0.2], [0.0, 0.0]])
    real = safety.engine.make_backend
    calls = []

    def first_fails(solver, settings):  # the engine creates its exact-QP backend first
        calls.append(solver)
        return _Failing() if len(calls) == 1 else real(solver, settings)

    monkeypatch.setattr(safety.engine, "make_backend", first_fails)
    barrier = SingleIntegratorBarrier()
    out = barrier(dx, pts)
    assert barrier.last_report.status is QPStatus.FAILED
    assert barrier.last_report.fallback is Fallback.RELAXED
    assert np.isfinite(out).all()
    A, b = robotarium_rows(pts, 0.17, 100.0, ARENA)
    assert max_violation(A, b, out) <= 1e-6  # a safe state: the relaxed QP is the exact one

    monkeypatch.setattr(safety.engine, "make_backend", lambda s, st: _Failing())
    monkeypatch.setattr(safety.engine, "QPSolversBackend", _Failing)
    scaled = SingleIntegratorBarrier()
    out = scaled(dx, pts)
    report = scaled.last_report
    assert report.fallback is Fallback.SCALED
    # each robot keeps its direction at a reduced speed that keeps every row (no solver)
    factor = out[0] / dx[0]
    assert np.all((factor > 0) & (factor < 1)) and np.array_equal(out[1], [0.0, 0.0])
    assert max_violation(A, b, out) <= 1e-12
    assert report.max_violation <= 1e-12
    # exact QP, then the relaxed QP on the refiner and on the solver (the moderate weight
    # is skipped: nothing is violated at rest, so there is no slack to weigh): 3 each
    assert report.iterations == 9
    assert "mock failure" in report.detail


def test_iteration_cap_reaches_a_safe_answer_without_raising():
    settings = SolverSettings(max_iter=1, refine_solver=None, polish=False)
    barrier = UnicycleBarrier(solver_settings=settings)
    poses = np.array([[0.0, 0.3], [0.0, 0.0], [0.0, np.pi]])  # safe now, closing head-on
    out = barrier(np.array([[0.2, 0.2], [0.0, 0.0]]), poses)
    r = barrier.last_report
    assert r.status is QPStatus.MAX_ITER
    assert r.fallback is Fallback.SCALED
    assert np.isfinite(out).all() and np.all(np.abs(out[0]) < 0.2)
    assert r.max_violation <= 1e-12


def test_solver_exception_is_reported_not_raised(monkeypatch):
    barrier = SingleIntegratorBarrier()
    pts = np.array([[0.0, 0.2], [0.0, 0.0]])
    dx = np.array([[0.2, -0.2], [0.0, 0.0]])
    barrier(np.zeros_like(dx), pts)  # nominal feasible: no active set to reuse next call
    backend = barrier._engine._backend

    def boom(*args, **kwargs):
        raise ValueError("numerical trouble")

    monkeypatch.setattr(backend, "_run", boom)
    out = barrier(dx * 0.9, pts)
    assert barrier.last_report.status is QPStatus.FAILED
    assert barrier.last_report.fallback is Fallback.RELAXED
    assert np.isfinite(out).all()


@pytest.mark.parametrize(
    "dxi, x, message",
    [
        (np.array([[np.nan, 0.0], [0.0, 0.0]]), np.zeros((2, 2)), "dxi must be finite, got nan"),
        (np.zeros((2, 2)), np.array([[np.inf, 0.0], [0.0, 0.0]]), "x must be finite, got inf"),
        (np.zeros((3, 2)), np.zeros((2, 2)), "dxi must be a 2xN"),
        (np.zeros(4), np.zeros((2, 2)), "dxi must be a 2xN"),
        (np.zeros((2, 2)), np.zeros((4, 2)), "x must be a 2xN or 3xN"),
        (
            np.zeros((2, 3)),
            np.zeros((2, 2)),
            "dxi and x must have one column per robot each, got 3",
        ),
        ("fast", np.zeros((2, 2)), "dxi must be a numeric 2xN array"),
    ],
)
def test_invalid_input_raises_value_error_naming_it(dxi, x, message):
    with pytest.raises(ValueError, match=message):
        SingleIntegratorBarrier()(dxi, x)


def test_unicycle_invalid_input():
    barrier = UnicycleBarrier()
    with pytest.raises(ValueError, match="x must be a 3xN"):
        barrier(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="dxu must be finite"):
        barrier(np.array([[0.0, np.nan], [0.0, 0.0]]), np.zeros((3, 2)))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"safety_radius": -0.1}, "safety_radius"),
        ({"barrier_gain": 0.0}, "barrier_gain"),
        ({"boundary": (0.0, 0.1, -1.0, 1.0)}, "boundary must have both sides longer"),
        ({"boundary": (0.0, 1.0, np.nan, 1.0)}, "boundary must be 4 finite"),
        ({"boundary_gain": -1.0}, "boundary_gain"),
        ({"max_speed": -0.2}, "max_speed"),
        ({"max_speed": [[0.2, 0.2]]}, "max_speed"),
        ({"speed_limit": "circle"}, "speed_limit must be one of"),
        ({"solver": "gurobi-dreams"}, "solver must be one of .*, got 'gurobi-dreams'"),
        ({"num_robots": -1}, "num_robots must be an integer >= 0, got -1"),
        ({"num_robots": True}, "num_robots must be an integer >= 0, got True"),
        ({"safety_radius": True}, "safety_radius must be a finite number > 0, got True"),
        ({"barrier_gain": "100"}, "barrier_gain must be a finite number > 0, got '100'"),
        ({"num_robots": 3, "max_speed": [0.1, 0.2]}, "num_robots must be None or the 2 robots"),
    ],
)
def test_invalid_settings_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SingleIntegratorBarrier(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"eps_abs": 0.0}, "eps_abs"),
        ({"max_iter": 0}, "max_iter"),
        ({"max_iter": 2.5}, "max_iter"),
        ({"check_termination": False}, "check_termination must be an integer >= 1, got False"),
        ({"refine_solver": 3}, "refine_solver must be a str or None, got int 3"),
        ({"screen_margin": -1.0}, "screen_margin"),
        ({"solver_options": [1, 2]}, "solver_options"),
    ],
)
def test_invalid_solver_settings_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        SolverSettings(**kwargs)


def test_numpy_numbers_are_accepted_as_settings():
    settings = SolverSettings(max_iter=np.int64(50), eps_abs=np.float32(1e-5))
    assert settings.max_iter == 50 and type(settings.max_iter) is int
    barrier = SingleIntegratorBarrier(safety_radius=np.array(0.17), num_robots=np.int32(2))
    assert barrier.settings.safety_radius == 0.17 and barrier.num_robots == 2


def test_missing_wheel_coefficients_raise_even_without_asserts():
    # The engine's wheel rows need this call's coefficients: a ValueError, not an assert
    # that ``python -O`` would remove.
    engine = UnicycleBarrier(wheel_limits=WheelLimits())._engine
    points, nominal = np.array([[0.0, 0.5], [0.0, 0.0]]), np.zeros((2, 2))
    with pytest.raises(ValueError, match=r"wheel_coef must be an array of shape \(2, 2, 2\)"):
        engine.filter(nominal, points, 0.0)
    with pytest.raises(ValueError, match="got shape"):
        engine.filter(nominal, points, 0.0, wheel_coef=np.zeros((3, 2, 2)))


def test_per_robot_limit_fixes_the_robot_count():
    barrier = SingleIntegratorBarrier(max_speed=[0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="pinned"):
        barrier(np.zeros((2, 2)), np.zeros((2, 2)))


@pytest.mark.parametrize(
    "solver, options",
    [
        ("osqp", {"no_such_option": 1}),
        ("osqp", {"solver_type": "indirect"}),
        ("daqp", {"no_such_option": 1}),
    ],
)
def test_bad_solver_options_raise_at_construction(solver, options):
    import qpsolvers

    assert solver == "osqp" or solver in qpsolvers.available_solvers, f"{solver}: '.[dev]'"
    with pytest.raises(ValueError, match="rejected"):
        SingleIntegratorBarrier(
            solver=solver, solver_settings=SolverSettings(solver_options=options)
        )


def test_osqp_setup_error_in_the_loop_falls_back(monkeypatch):
    import osqp

    barrier = SingleIntegratorBarrier()
    pts = np.array([[0.0, 0.2], [0.0, 0.0]])
    dx = np.array([[0.2, -0.2], [0.0, 0.0]])

    def broken_setup(self, *args, **kwargs):
        raise osqp.OSQPException(7)

    monkeypatch.setattr(osqp.OSQP, "setup", broken_setup)
    out = barrier(dx, pts)  # first call sets up: fails, reported, relaxed on the refiner
    assert barrier.last_report.status is QPStatus.FAILED
    assert barrier.last_report.fallback is not Fallback.NONE
    assert np.isfinite(out).all()
    monkeypatch.undo()
    barrier(dx, pts)  # the workspace is rebuilt cleanly afterwards
    assert barrier.last_report.fallback is Fallback.NONE


def test_relaxed_fallback_works_without_the_exact_refiner():
    # OSQP alone on the badly scaled relaxed QP: the moderate-weight attempt rescues it.
    pts = np.array([[1.9, 0.0], [0.0, 0.0]])
    barrier = SingleIntegratorBarrier(
        speed_limit="octagon", solver_settings=SolverSettings(refine_solver=None)
    )
    out = barrier(np.zeros((2, 2)), pts)
    assert barrier.last_report.fallback is Fallback.RELAXED
    assert out[0, 0] < -0.18 and np.linalg.norm(out[:, 0]) <= 0.2 + 1e-6


@pytest.mark.parametrize("active_set", [True, False])
def test_last_fallback_used_is_the_reports_flag_without_the_report(active_set):
    # The closed loop reads last_fallback_used every step: it must be the report's
    # fallback_used after every kind of answer (the shortcut's, the engine's, a fallback).
    barrier = UnicycleBarrier(
        wheel_limits=WheelLimits(), solver_settings=SolverSettings(active_set=active_set)
    )
    assert barrier.last_fallback_used is False and barrier.last_report is None
    rng = np.random.default_rng(5)
    seen, shortcut = set(), 0
    for step in range(40):
        poses = np.vstack([rng.uniform(-1.2, 1.2, (2, 4)), rng.uniform(-np.pi, np.pi, (1, 4))])
        if step % 3 == 0:  # robot 0 beyond the wall: its rows cannot all hold (a fallback)
            poses[:, 0] = (1.75, 0.0, 0.0)
        if step % 5 == 1:  # two robots close together, driving at each other
            poses[:, 1] = (0.0, 0.0, 0.0)
            poses[:, 2] = (0.16, 0.0, np.pi)
        dxu = np.vstack([rng.uniform(-0.2, 0.2, (1, 4)), rng.uniform(-2.0, 2.0, (1, 4))])
        barrier(dxu, poses)
        used = barrier.last_fallback_used
        assert type(used) is bool and used == barrier.last_report.fallback_used, step
        seen.add(used)
        shortcut += barrier.last_report.shortcut in ("nominal", "active set")
    assert seen == {True, False}
    assert shortcut > 0 or not active_set  # the dense shortcut's answers and the engine's
