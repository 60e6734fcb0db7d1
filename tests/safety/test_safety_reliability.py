"""The filter never takes a solver's word: lying, raising and jammed solves end in a checked,
safe answer, with the violation the filter measured itself.

Faults are injected through the public backends (``OSQPBackend``, ``QPSolversBackend``) or
the OSQP and qpsolvers calls beneath them; every answer is checked against the Robotarium
rows assembled independently in ``tests/safety/_reference.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import osqp
import pytest
import qpsolvers

from safety import Fallback, QPStatus, SingleIntegratorBarrier, SolverSettings, UnicycleBarrier
from safety.backends import OSQPBackend, QPResult, QPSolversBackend
from safety.budget import DENSE_COST
from tests.safety._reference import ARENA, max_violation, robotarium_rows

D = 0.03  # projection distance of the UnicycleBarrier defaults
HEAD_ON = np.array([[-0.15, 0.15], [0.0, 0.0], [0.0, np.pi]])  # the pair
HEAD_ON_COMMAND = np.array([[0.2, 0.2], [0.0, 0.0]])


def _point_velocity(dxu, poses):
    """Projection point velocities (2xN) of unicycle commands (independent of safety)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack([c * dxu[0] - D * s * dxu[1], s * dxu[0] + D * c * dxu[1]])


def _unicycle_rows(poses):
    """Every v2 row of the default UnicycleBarrier, on the projection points (A v <= b)."""
    points = poses[:2] + D * np.vstack([np.cos(poses[2]), np.sin(poses[2])])
    n = poses.shape[1]
    return robotarium_rows(points, 0.12 + 2 * D, 150.0, ARENA, np.full(n, 0.2))


def _lie(kind):
    """A backend ``solve`` that claims an exact, polished answer with residual 0."""

    def solve(self, budget=None):
        v = -np.asarray(self._q, dtype=float)  # P = I: -q is the nominal (slacks 0)
        x = np.full_like(v, np.nan) if kind == "nan" else v
        rows = self._A.shape[0]
        return QPResult(
            x=x,
            y=np.zeros(rows),
            status=QPStatus.SOLVED,
            iterations=1,
            primal_residual=0.0,
            polished=True,
            raw_status="solved",
        )

    return solve


@pytest.mark.parametrize("kind", ["nominal", "nan"])
def test_a_lying_osqp_answer_is_checked_and_replaced(kind, monkeypatch):
    monkeypatch.setattr(OSQPBackend, "solve", _lie(kind))
    barrier = UnicycleBarrier()
    out = barrier(HEAD_ON_COMMAND, HEAD_ON)
    report = barrier.last_report
    assert np.isfinite(out).all()
    assert report.fallback is Fallback.RELAXED  # daqp, honest, solved the same (safe) QP
    A, b = _unicycle_rows(HEAD_ON)
    measured = max_violation(A, b, _point_velocity(out, HEAD_ON))
    assert measured <= 1e-6
    assert report.max_violation == pytest.approx(measured, abs=1e-9)
    # the nominal itself violates the pair row by 0.19 (the measurement)
    assert max_violation(A, b, _point_velocity(HEAD_ON_COMMAND, HEAD_ON)) > 0.18
    assert "violates a row" in report.detail or "not finite" in report.detail


@pytest.mark.parametrize("kind", ["nominal", "nan"])
def test_when_every_backend_lies_the_scaled_nominal_is_safe(kind, monkeypatch):
    monkeypatch.setattr(OSQPBackend, "solve", _lie(kind))
    monkeypatch.setattr(QPSolversBackend, "solve", _lie(kind))
    barrier = UnicycleBarrier()
    out = barrier(HEAD_ON_COMMAND, HEAD_ON)
    report = barrier.last_report
    assert report.fallback in (Fallback.SCALED, Fallback.BRAKE)
    assert np.isfinite(out).all()
    A, b = _unicycle_rows(HEAD_ON)
    assert max_violation(A, b, _point_velocity(out, HEAD_ON)) <= 1e-9
    assert report.max_violation <= 1e-9


def test_the_reported_violation_is_measured_not_the_solvers(monkeypatch):
    # Robots 0.3 m apart closing at 0.1 m/s each: the pair row is active at the answer. A
    # backend that returns the optimum pushed 5e-7 (m^2/s) into the row, but reports a
    # residual of 0, is accepted (within feasibility_tol = 1e-6) and reported as measured.
    real = OSQPBackend.solve
    push = 5e-7 / (2 * 0.3)

    def slightly_off(self, budget=None):
        res = real(self, budget)
        x = res.x.copy()
        x[0] += push  # robot 0 a little faster towards robot 1
        return dataclasses.replace(res, x=x, primal_residual=0.0, polished=True, raw_status="ok")

    monkeypatch.setattr(OSQPBackend, "solve", slightly_off)
    barrier = SingleIntegratorBarrier()
    x = np.array([[0.0, 0.3], [0.0, 0.0]])
    out = barrier(np.array([[0.1, -0.1], [0.0, 0.0]]), x)
    report = barrier.last_report
    assert report.fallback is Fallback.NONE
    A, b = robotarium_rows(x, 0.17, 100.0, ARENA)
    assert max_violation(A, b, out) == pytest.approx(5e-7, rel=1e-6)
    assert report.max_violation == pytest.approx(5e-7, rel=1e-6)


class _Boom(Exception):
    pass


@pytest.mark.parametrize("error", [TypeError, ZeroDivisionError, MemoryError, KeyError, _Boom])
def test_no_osqp_exception_escapes(error, monkeypatch):
    def raising(self, *args, **kwargs):
        raise error("injected")

    A, b = _unicycle_rows(HEAD_ON)
    for target in ("_run", "update", "warm_start"):  # inside solve, the in-place update, ...
        barrier = UnicycleBarrier()
        barrier(HEAD_ON_COMMAND, HEAD_ON)  # workspace set up
        barrier(np.zeros((2, 2)), HEAD_ON)  # a feasible nominal: the next solve warm-starts
        with monkeypatch.context() as patch:
            patch.setattr(OSQPBackend, target, raising)
            out = barrier(HEAD_ON_COMMAND * 0.9, HEAD_ON)
        assert barrier.last_report.status is QPStatus.FAILED, target
        assert barrier.last_report.fallback is Fallback.RELAXED
        assert np.isfinite(out).all()
        assert max_violation(A, b, _point_velocity(out, HEAD_ON)) <= 1e-6
    fresh = UnicycleBarrier()
    with monkeypatch.context() as patch:  # OSQP's own setup raising, on the first call
        patch.setattr(osqp.OSQP, "setup", raising)
        out = fresh(HEAD_ON_COMMAND, HEAD_ON)
    assert fresh.last_report.status is QPStatus.FAILED
    assert max_violation(A, b, _point_velocity(out, HEAD_ON)) <= 1e-6
    out = fresh(HEAD_ON_COMMAND, HEAD_ON)  # and the next call works normally again
    assert fresh.last_report.fallback is Fallback.NONE


def test_backends_that_raise_everywhere_still_give_a_safe_command(monkeypatch):
    def raising(self, *args, **kwargs):
        raise MemoryError("injected")

    barrier = UnicycleBarrier()
    for cls in (OSQPBackend, QPSolversBackend):
        monkeypatch.setattr(cls, "solve", raising)
        monkeypatch.setattr(cls, "setup", raising)
    monkeypatch.setattr(qpsolvers, "solve_problem", raising)
    out = barrier(HEAD_ON_COMMAND, HEAD_ON)
    report = barrier.last_report
    assert report.status is QPStatus.FAILED
    assert report.fallback in (Fallback.SCALED, Fallback.BRAKE)
    A, b = _unicycle_rows(HEAD_ON)
    assert max_violation(A, b, _point_velocity(out, HEAD_ON)) <= 1e-9
    assert "MemoryError" in report.detail


def _jam(kind, n=100):
    if kind == "point":
        return np.full((2, n), 0.1)
    k = int(np.ceil(np.sqrt(n)))
    grid = np.stack(np.meshgrid(np.arange(k), np.arange(k)), 0).reshape(2, -1)[:, :n]
    return 0.01 * grid.astype(float) - 0.05


class _WorkMeter:
    """Counts the solver work of one call the way safety.budget defines it."""

    def __init__(self, monkeypatch):
        self.osqp = 0.0
        self.dense = 0.0
        real_run = OSQPBackend._run
        real_solve_problem = qpsolvers.solve_problem

        def run(backend):
            info, x, y = real_run(backend)
            size = backend._A.nnz + sum(backend._A.shape)  # nonzeros + rows + columns
            self.osqp += int(info.iter) * size
            return info, x, y

        def solve_problem(problem, solver, **kwargs):
            rows = 0 if problem.G is None else problem.G.shape[0]
            self.dense += DENSE_COST * rows * problem.P.shape[0]
            if self.dense > 1e8:  # far beyond any budget: do not spend minutes on it
                raise RuntimeError("dense solve far beyond the work budget")
            return real_solve_problem(problem, solver, **kwargs)

        monkeypatch.setattr(OSQPBackend, "_run", run)
        monkeypatch.setattr(qpsolvers, "solve_problem", solve_problem)

    @property
    def total(self):
        return self.osqp + self.dense


@pytest.mark.parametrize("kind", ["point", "grid"])
@pytest.mark.parametrize("mode", ["prescale", "octagon", "unicycle+wheels"])
def test_a_jam_of_100_robots_is_answered_safely_within_the_work_budget(kind, mode, monkeypatch):
    from safety import WheelLimits

    rng = np.random.default_rng(3)
    pts = _jam(kind)
    n = pts.shape[1]
    meter = _WorkMeter(monkeypatch)
    if mode == "unicycle+wheels":
        barrier = UnicycleBarrier(wheel_limits=WheelLimits())
        poses = np.vstack([pts, rng.uniform(-np.pi, np.pi, n)])
        dxu = np.vstack([rng.uniform(-0.2, 0.2, n), rng.uniform(-2.0, 2.0, n)])
        out = barrier(dxu, poses)
        A, b = _unicycle_rows(poses)
        v = _point_velocity(out, poses)
    else:
        barrier = SingleIntegratorBarrier(speed_limit=mode)
        dx = rng.uniform(-0.2, 0.2, (2, n))
        out = barrier(dx, pts)
        limits = np.full(n, 0.2) if mode == "octagon" else None
        A, b = robotarium_rows(pts, 0.17, 100.0, ARENA, limits)
        v = out
    report = barrier.last_report
    assert meter.total <= SolverSettings().work_limit * (1 + 1e-12)
    assert np.isfinite(out).all()
    lhs = A @ v.T.ravel()
    held = b >= 0  # rows standing still satisfies (speed, wheels, boundary, safe pairs)
    if report.fallback.value == "none":  # prescale: separating fast enough may be feasible
        assert max_violation(A, b, v) <= 1e-6
    elif report.fallback.value == "relaxed":
        assert np.all(lhs[held] <= b[held] + 1e-4)
    else:  # scaled nominal or brake: nothing that holds breaks, nothing violated gets worse
        assert np.all(lhs[held] <= b[held] + 1e-9)
        assert np.all(lhs[~held] <= 1e-9)
    assert report.max_violation == pytest.approx(max_violation(A, b, v), rel=1e-6, abs=1e-9)


def test_the_work_limit_can_be_lifted():
    settings = SolverSettings(work_limit=None)
    assert settings.work_limit is None
    with pytest.raises(ValueError, match="work_limit"):
        SolverSettings(work_limit=0.0)
    with pytest.raises(ValueError, match="work_limit"):
        SolverSettings(work_limit="fast")


def test_a_robot_leaving_a_jam_keeps_moving_when_the_solvers_fail(monkeypatch):
    # Three robots on one spot, one of them commanded away from the others: with every
    # solver failing, the scaled nominal lets that one go and stops the two closing in.
    def failing(self, budget=None):
        return QPResult.failed("injected")

    monkeypatch.setattr(OSQPBackend, "solve", failing)
    monkeypatch.setattr(QPSolversBackend, "solve", failing)
    pts = np.array([[0.0, 0.05, 0.1], [0.0, 0.0, 0.0]])
    dx = np.array([[-0.15, 0.1, -0.1], [0.0, 0.0, 0.0]])  # 0 leaves; 1 and 2 close in
    barrier = SingleIntegratorBarrier()
    out = barrier(dx, pts)
    assert barrier.last_report.fallback is Fallback.SCALED
    np.testing.assert_array_equal(out[:, 0], dx[:, 0])
    np.testing.assert_array_equal(out[:, 1:], 0.0)
