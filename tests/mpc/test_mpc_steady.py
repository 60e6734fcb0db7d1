"""The steady path (mpc.steady) gives the general path's numbers to the last bit."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import BatchSolution, MPCSettings, SingleIntegratorMPC, SolveStatus, UnicycleMPC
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
    # The steady path answered most steps (not the general one; measured 136-142 of the
    # unicycle's 160 and 157 of the integrator's, by the BLAS kernels' rounding) ...
    assert counted.accepted >= 120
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


_EDGE = np.array([0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, np.inf, -np.inf, np.nan])


def _plans(rng, shape):
    plans = rng.normal(size=shape) * rng.choice([1e-3, 1.0, 1e3], size=shape)
    mask = rng.random(shape) < 0.3
    plans[mask] = rng.choice(_EDGE, size=int(mask.sum()))
    return plans


@pytest.mark.parametrize(
    "g_rows",
    [
        np.array([[2.0, 0.11], [2.0, -0.11]]),  # the unicycle's wheel rows
        np.array([[0.3, -1.7], [np.pi, 1e-3]]),
        np.array([[0.0, -0.0], [-2.0, 5.0]]),
        np.array([[1.0, 0.0], [0.5, 0.5], [0.0, 1.0]]),  # three rows: the broadcast form
        np.zeros((0, 2)),
    ],
)
def test_rows_equal_the_broadcast_products_bit_for_bit(g_rows):
    # rows() of two-row G runs on same-shape arrays (u A + swap(u) B): the values of
    # u_0 G[:, 0] + u_1 G[:, 1] to the last bit, signed zeros, infinities and NaN included.
    steady = SteadyBatch(g_rows, (6, 2, 3), 1e-6, (0, 1))
    rng = np.random.default_rng(11)
    for shape in [(1, 6, 2), (5, 6, 2), (19, 6, 2)]:
        for _ in range(20):
            plans = _plans(rng, shape)
            with np.errstate(invalid="ignore", over="ignore"):
                expected = plans[:, :, 0:1] * g_rows[:, 0] + plans[:, :, 1:2] * g_rows[:, 1]
                got = steady.rows(plans)
            assert got.shape == expected.shape
            assert got.tobytes() == expected.tobytes()


def test_scale_equals_the_where_formula():
    # _scale divides only where a row is over its cap: np.where(over, ubg / |Gu|, 1)'s
    # ratios (zeros, infinities and NaN in the magnitudes included).
    mpc = UnicycleMPC(MPCSettings(horizon=5))
    model, n = mpc.model, 5
    rng = np.random.default_rng(2)
    m = 7
    bounds = model.input_bounds(rng.uniform(0.05, 0.2, m), rng.uniform(0.5, 3.0, m))
    rows = RowBounds.of(bounds, model.solver_box(bounds[0], bounds[1]), _BOUND_SLACK, n)
    steady = SteadyBatch(model.constraint_matrix(), (n, 2, 3), 1e-6, (0, 1))
    scaled = 0
    for _ in range(40):
        u = rng.normal(size=(m, n, 2))
        magnitude = np.abs(rng.normal(size=(m, n, 2))) * 0.5
        mask = rng.random(magnitude.shape) < 0.2
        magnitude[mask] = rng.choice([0.0, np.inf, np.nan, 1e-300], size=int(mask.sum()))
        over = magnitude > rows.ubg
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            ratio = np.where(over, rows.ubg / magnitude, 1.0)
            expected = u * np.min(ratio, axis=2, initial=1.0)[:, :, None] if over.any() else u
            got = steady._scale(u, magnitude, rows)
        assert got.tobytes() == expected.tobytes()
        scaled += got is not u
    assert scaled > 0


def test_cost_check_equals_the_array_formula():
    # The cost check in Python floats (few robots) and in numpy (many): the general
    # path's cost <= guess + 1e-9 max(1, |guess|), ties and |guess| = 1 included.
    rng = np.random.default_rng(4)
    special = np.array([0.0, -0.0, 1.0, -1.0, 1e-9, 1e300, -1e300, 0.5, 2.0])
    outcomes = set()
    for m in [1, 2, 5, 32, 33, 190]:
        for _ in range(200):
            guess = rng.choice(special, size=(m, 1)) * rng.choice([1.0, 1.0 + 1e-12], (m, 1))
            cost = guess[:, 0] + rng.choice([0.0, -1e-9, 1e-9, 2e-9, 1e-10, -1.0], m) * (
                rng.choice([1.0, np.abs(guess[:, 0]).max() + 1.0])
            )
            with np.errstate(over="ignore", invalid="ignore"):
                expected = bool(
                    np.all(cost[:, None] <= guess + 1e-9 * np.maximum(1.0, np.abs(guess)))
                )
            got = SteadyBatch._no_costlier(cost, guess)
            assert got == expected, (m, cost, guess)
            outcomes.add(got)
    assert outcomes == {True, False}


def test_row_bounds_flags():
    # The implications the steady checks rely on hold for the closed loop's bounds; a zero
    # speed limit turns the exact-clip premise off.
    mpc = UnicycleMPC(MPCSettings(horizon=4))
    model = mpc.model
    for v_lim, exact in [(np.array([0.126, 0.2, 0.05]), True), (np.array([0.1, 0.0, 0.2]), False)]:
        bounds = model.input_bounds(v_lim, np.full(3, 3.0))
        rows = RowBounds.of(bounds, model.solver_box(bounds[0], bounds[1]), _BOUND_SLACK, 4)
        assert rows.box_implied and rows.rows_implied
        assert rows.exact_clip is exact
        assert np.all(rows.box_lo <= rows.lbu) and np.all(rows.ubu <= rows.box_hi)
        assert np.all(rows.row_lo <= -rows.ubg) and np.all(rows.ubg <= rows.row_hi)
    unrelated = RowBounds.of(
        bounds, (bounds[0] + 1.0, bounds[1] - 1.0), _BOUND_SLACK, 4
    )  # a solver box tighter than the model's: the box check is not implied
    assert not unrelated.box_implied


@pytest.mark.parametrize("zero_limit", [False, True])
def test_plans_known_inside_are_not_projected_again_and_the_numbers_stay(zero_limit, monkeypatch):
    # write_guess skips the projection of rows accept stored inside their bounds (the same
    # bits: tested against the general path over a closed loop); a zero speed limit (the
    # clip could swap a zero's sign) makes it project again.
    projected = []
    project = SteadyBatch.project

    def counted(self, plans, bounds, out=None):
        projected.append(1)
        return project(self, plans, bounds, out)

    monkeypatch.setattr(SteadyBatch, "project", counted)
    settings = MPCSettings(horizon=8)
    fast, slow = UnicycleMPC(settings), _general(UnicycleMPC(settings))
    rng = np.random.default_rng(8)
    m = 4
    x = np.vstack([rng.uniform(-1.0, 1.0, (2, m)), rng.uniform(-np.pi, np.pi, (1, m))])
    # (limits the wheel rows do not cut, |2 v| + L |omega| < their cap: plans clip, no rescale)
    limits = np.array([0.12, 0.0 if zero_limit else 0.09, 0.12, 0.1])
    steps, skipped = 80, 0
    for step in range(steps):
        if step % 20 == 0:
            targets = rng.uniform(-1.2, 1.2, (2, m))
        before = len(projected)
        a = fast.solve_batch(x, targets, max_speed=limits, max_angular_speed=1.0)
        b = slow.solve_batch(x, targets, max_speed=limits, max_angular_speed=1.0)
        _assert_same(a, b, step)
        skipped += step > 0 and len(projected) == before
        x = _plant(UnicycleMPC, x, a.u0)
    if zero_limit:
        assert skipped == 0
    else:
        assert skipped > steps // 2


def test_batch_solution_of_is_the_keyword_constructors_object():
    fields = dict(
        u0=np.zeros((2, 3)),
        inputs=np.ones((2, 4, 3)),
        predicted_states=np.full((3, 5, 3), 2.0),
        codes=np.array([0, 1, 2], dtype=np.int8),
        cost=np.array([1.0, 2.0, np.nan]),
        stationarity=np.array([0.0, 1e-3, np.nan]),
        solve_time=0.25,
    )
    fast, slow = BatchSolution._of(*fields.values()), BatchSolution(**fields)
    assert type(fast) is BatchSolution and vars(fast).keys() == vars(slow).keys()
    assert all(getattr(fast, k) is v for k, v in fields.items())
    assert fast.failures == slow.failures == 1 and fast.statuses == slow.statuses


def test_failures_counts_the_fallback_codes():
    # counted in Python for a few robots, by numpy for many: the same count
    rng = np.random.default_rng(6)
    for m in [1, 3, 32, 33, 200]:
        for _ in range(20):
            codes = rng.integers(0, 4, m).astype(np.int8)
            batch = BatchSolution._of(codes, codes, codes, codes, codes, codes, 0.0)
            expected = int(np.count_nonzero(codes >= 2))
            assert type(batch.failures) is int and batch.failures == expected
            assert batch.failures == sum(s.solved is False for s in batch.statuses)
