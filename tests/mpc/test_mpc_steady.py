"""The steady path (mpc.steady) gives the general path's numbers to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import MPCSettings, SingleIntegratorMPC, SolveStatus, UnicycleMPC
from mpc.controller import _BOUND_SLACK
from mpc.steady import RowBounds, SteadyBatch
from mpc.workspace import Workspace

FIELDS = ("u0", "inputs", "predicted_states", "codes", "cost", "stationarity")


class _Counted:
    """Count the steady path's answers (accept not None) and its rescaled projections."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.accepted = self.declined = self.scaled = 0
        accept, scale = SteadyBatch.accept, SteadyBatch._scale

        def counted_accept(batch, work, bounds):
            answer = accept(batch, work, bounds)
            self.accepted += answer is not None
            self.declined += answer is None
            return answer

        def counted_scale(batch, u, magnitude, bounds):
            out = scale(batch, u, magnitude, bounds)
            self.scaled += out is not u
            return out

        monkeypatch.setattr(SteadyBatch, "accept", counted_accept)
        monkeypatch.setattr(SteadyBatch, "_scale", counted_scale)


def _general(mpc):
    """Solve every batch through the general path only."""
    mpc._solve_steady = lambda *args: None
    return mpc


def _assert_same(a, b, step):
    for field in FIELDS:
        x, y = getattr(a, field), getattr(b, field)
        assert x.shape == y.shape, (step, field)
        assert x.tobytes() == y.tobytes(), (step, field)  # bit for bit, NaN and -0.0 included


def _plant(kind, x, u, dt=0.033):
    if kind is SingleIntegratorMPC:
        return x + dt * u
    return x + dt * np.vstack([u[0] * np.cos(x[2]), u[0] * np.sin(x[2]), u[1]])


@pytest.mark.parametrize("kind", [UnicycleMPC, SingleIntegratorMPC])
def test_steady_path_equals_the_general_path_over_a_closed_loop(kind, monkeypatch):
    # Five robots chase points that jump and move (the wheel rows bind: projections
    # rescale), the speed limits change twice, one robot is dropped and comes back cold,
    # the team grows by a robot: every answer bit for bit the general path's.
    counted = _Counted(monkeypatch)
    settings = MPCSettings(horizon=8)
    fast, slow = kind(settings), _general(kind(settings))
    rng = np.random.default_rng(3)
    nx = fast.model.nx
    m = 5
    x = np.vstack([rng.uniform(-1.2, 1.2, (2, m)), rng.uniform(-np.pi, np.pi, (nx - 2, m))])
    limits = np.array([0.096, 0.126, 0.18, 0.2, 0.2])
    ids = [f"r{j}" for j in range(m)]
    for step in range(160):
        if step % 25 == 0:
            targets = rng.uniform(-1.2, 1.2, (2, m))
        if step == 60:
            limits = np.array([0.2, 0.18, 0.126, 0.096, 0.15])
        if step == 90:
            fast.reset("r2")
            slow.reset("r2")
        if step == 120:  # a sixth robot joins
            m = 6
            ids.append("r5")
            x = np.hstack([x, x[:, :1] + 0.3])
            targets = np.hstack([targets, [[0.0], [0.0]]])
            limits = np.append(limits, 0.2)
        velocity = 0.05 * np.vstack([np.cos(0.1 * step), np.sin(0.1 * step)]) * np.ones((2, m))
        args = dict(velocities=velocity, ids=ids, max_speed=limits)
        a = fast.solve_batch(x, targets, **args)
        b = slow.solve_batch(x, targets, **args)
        _assert_same(a, b, step)
        x = _plant(kind, x, a.u0)
    assert counted.accepted >= 140  # the steady path answered (not the general one) ...
    assert counted.scaled > 0  # ... rescaling plans into the rows on the way


def test_steady_path_falls_back_like_the_general_path_on_a_failed_solve(monkeypatch):
    # A failed evaluation in the steady path gives the general path's fallback: the
    # shifted previous plans, the same numbers.
    fast, slow = UnicycleMPC(MPCSettings(horizon=6)), _general(UnicycleMPC(MPCSettings(horizon=6)))
    x = np.array([[0.0, 0.5, -0.5], [0.0, -0.5, 0.5], [0.0, 1.0, 2.0]])
    targets = np.array([[0.8, -0.6, 0.1], [0.3, 0.4, -0.7]])
    for _ in range(5):
        a, b = fast.solve_batch(x, targets), slow.solve_batch(x, targets)
        _assert_same(a, b, "warm-up")
        x = _plant(UnicycleMPC, x, a.u0)
    call = Workspace.__call__
    monkeypatch.setattr(Workspace, "__call__", lambda self: False)
    a, b = fast.solve_batch(x, targets), slow.solve_batch(x, targets)
    _assert_same(a, b, "failed")
    assert set(a.statuses) == {SolveStatus.FALLBACK_SHIFTED}
    monkeypatch.setattr(Workspace, "__call__", call)
    a, b = fast.solve_batch(x, targets), slow.solve_batch(x, targets)
    _assert_same(a, b, "after")
    assert np.isfinite(a.u0).all()


@pytest.mark.parametrize("kind", [UnicycleMPC, SingleIntegratorMPC])
def test_row_projection_equals_the_models_projection(kind):
    # Random plans, many outside the box and over the rows: the steady path's projection
    # (robot rows) is the model's (columns) to the last bit.
    mpc = kind(MPCSettings(horizon=7))
    model, n = mpc.model, 7
    rng = np.random.default_rng(0)
    m = 9
    v_lim = rng.uniform(0.05, mpc.settings.max_speed, m)
    w_lim = rng.uniform(0.5, mpc.settings.max_angular_speed, m)
    bounds = model.input_bounds(v_lim, w_lim)
    rows = RowBounds.of(bounds, model.solver_box(bounds[0], bounds[1]), _BOUND_SLACK, n)
    steady = SteadyBatch(model.constraint_matrix(), (n, 2, model.nx), 1e-6, (0, 1))
    scaled = 0
    for _ in range(20):
        plans = rng.normal(size=(2, n, m)) * np.array([0.25, 4.0])[:, None, None]
        expected = model.project(plans, *bounds)
        got = steady.project(np.ascontiguousarray(plans.T), rows)
        assert got.T.tobytes() == np.ascontiguousarray(expected).tobytes()
        in_place = np.ascontiguousarray(plans.T)
        assert steady.project(in_place, rows, out=in_place) is in_place
        assert in_place.tobytes() == got.tobytes()
        clipped = np.minimum(np.maximum(plans, bounds[0][:, None, :]), bounds[1][:, None, :])
        scaled += not np.array_equal(expected, clipped)
    assert scaled > 0  # the rows rescaled some plans


def test_an_error_in_the_steady_checks_leaves_the_answer_to_the_general_path(monkeypatch):
    fast, slow = UnicycleMPC(MPCSettings(horizon=6)), _general(UnicycleMPC(MPCSettings(horizon=6)))
    x = np.array([[0.0, 0.5], [0.0, -0.5], [0.0, 1.0]])
    targets = np.array([[0.8, -0.6], [0.3, 0.4]])
    _assert_same(fast.solve_batch(x, targets), slow.solve_batch(x, targets), "cold")

    def broken(self, work, bounds):
        raise MemoryError("simulated")

    monkeypatch.setattr(SteadyBatch, "accept", broken)
    a, b = fast.solve_batch(x, targets), slow.solve_batch(x, targets)
    _assert_same(a, b, "broken checks")
    assert SolveStatus.OPTIMAL in a.statuses
