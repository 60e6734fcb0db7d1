"""The fast paths give the old numbers: zero-copy calls, dense Hessian, real-time iteration."""

from __future__ import annotations

import pickle

import casadi as ca
import numpy as np
import pytest

from mpc import MPCSettings, Reference, SolveStatus, UnicycleMPC
from mpc.workspace import Workspace
from tests.mpc import _mpc_recording as recording
from tests.mpc._mpc_plant import MAX_WHEEL_SPEED, robotarium_step, wheel_speeds


@pytest.fixture(scope="module")
def recorded() -> dict[str, np.ndarray]:
    with np.load(recording.PATH) as data:
        return dict(data)


def _compare(got: dict[str, np.ndarray], recorded: dict[str, np.ndarray], name: str, atol: float):
    for key in ("inputs", "predicted", "stationarity"):
        expected = recorded[f"{name}_{key}"]
        np.testing.assert_allclose(got[key], expected, rtol=0, atol=atol, err_msg=key)
    np.testing.assert_allclose(got["cost"], recorded[f"{name}_cost"], rtol=atol, atol=0)
    np.testing.assert_array_equal(got["status"], recorded[f"{name}_status"])


def test_recorded_closed_loop_is_reproduced_when_solved_tightly(recorded):
    # Plans, predictions, costs, stationarity and statuses of the version before the
    # zero-copy solver calls, warm starts and a mid-run reset included, to 1e-9 (measured:
    # 0 on the recording's machine, 8e-14 on another processor's rounding).
    mpc = UnicycleMPC(MPCSettings(**recording.SETTINGS["tight"]))
    got = recording.run(mpc, states=recorded["tight_states"])
    _compare(got, recorded, "tight", atol=1e-9)


def test_recorded_closed_loop_is_reproduced_at_the_default_tolerance(recorded):
    # At the default tolerance the solver stops at the first iterate whose stationarity is
    # below it, so a last-bit difference of another processor can stop one solve an
    # iterate earlier or later (seen: one robot at one step, 2.4e-4 in its inputs, both
    # iterates within the tolerance), and the warm start carries that for a few steps.
    # Every other plan agrees to 1e-9; where one differs, both are converged iterates of
    # the same problem, and the run ends on the recorded numbers again.
    settings = MPCSettings(**recording.SETTINGS["default"])
    got = recording.run(UnicycleMPC(settings), states=recorded["default_states"])
    np.testing.assert_array_equal(got["status"], recorded["default_status"])
    inputs, expected = got["inputs"], recorded["default_inputs"]
    off = np.abs(inputs - expected).max(axis=(2, 3)) > 1e-9  # (step, robot)
    assert off.mean() < 0.05, f"{off.sum()} of {off.size} plans differ"
    assert not off[-5:].any()  # back on the recorded numbers by the end
    optimal = recording.STATUS_CODES.index("optimal")
    assert np.all(got["status"][off] == optimal)  # (equal to the recorded statuses, above)
    for stationarity in (got["stationarity"][off], recorded["default_stationarity"][off]):
        assert np.all(stationarity <= settings.tolerance)
    np.testing.assert_allclose(inputs[off], expected[off], rtol=0, atol=settings.tolerance)
    np.testing.assert_allclose(got["cost"], recorded["default_cost"], rtol=1e-6, atol=0)
    same = ~off
    for key in ("inputs", "predicted"):
        np.testing.assert_allclose(
            got[key][same], recorded[f"default_{key}"][same], rtol=0, atol=1e-9, err_msg=key
        )


def test_dense_hessian_gives_the_recorded_plans_when_solved_tightly(recorded):
    # The BLAS product only reorders the sums of J^T J: solved tightly, the plans agree with
    # the recorded sparse-product plans to 1e-9 (measured: 1.2e-11).  At the default
    # tolerance the weakly determined last inputs may move by up to the tolerance.
    settings = MPCSettings(**recording.SETTINGS["tight"], dense_hessian=True)
    got = recording.run(UnicycleMPC(settings), states=recorded["tight_states"])
    _compare(got, recorded, "tight", atol=1e-9)


def test_dense_hessian_function_equals_the_sparse_product():
    sparse = UnicycleMPC(MPCSettings(horizon=12))._problem.solver.get_function("nlp_hess_l")
    dense = UnicycleMPC(MPCSettings(horizon=12, dense_hessian=True))._problem.solver
    dense = dense.get_function("nlp_hess_l")
    rng = np.random.default_rng(0)
    for _ in range(5):
        u = rng.uniform(-0.2, 0.2, 24) * np.tile([1.0, 15.0], 12)
        p = rng.uniform(-1.0, 1.0, sparse.size1_in(1))
        args = [u, p, 1.0, np.zeros(sparse.size1_in(3))]
        a, b = np.array(sparse(*args)), np.array(dense(*args))
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13 * np.abs(a).max())
        np.testing.assert_allclose(a, a.T, atol=0)  # symmetric, as the QP needs
        assert np.linalg.eigvalsh(a).min() > -1e-12  # and positive semidefinite


def _to_goal(mpc: UnicycleMPC, heading: float, steps: int = 240):
    mpc.reset()
    x = np.array([0.0, 0.0, heading])
    inputs, statuses = [], []
    for _ in range(steps):
        plan = mpc.solve(x, [1.0, 0.0])
        inputs.append(plan.inputs)
        statuses.append(plan.status)
        x = robotarium_step(x, plan.u0)
    return x, np.array(inputs), statuses


@pytest.mark.parametrize("heading", [0.0, np.pi])
def test_real_time_iteration_reaches_the_goal_as_the_full_solve_does(heading):
    full_x, _, _ = _to_goal(UnicycleMPC(), heading)
    rti_x, inputs, statuses = _to_goal(UnicycleMPC(MPCSettings.real_time()), heading)
    assert np.hypot(*(rti_x[:2] - [1.0, 0.0])) < 0.006  # settled at the goal (fade zone)
    assert np.hypot(*(rti_x[:2] - full_x[:2])) < 1e-3
    # every returned input within the limits, and the statuses say what happened
    assert np.all(np.isfinite(inputs))
    assert np.abs(inputs[:, 0]).max() <= 0.2
    assert all(np.all(np.abs(wheel_speeds(u)) <= MAX_WHEEL_SPEED) for u in inputs[:, :, 0])
    assert SolveStatus.FALLBACK_BRAKE not in statuses


def test_real_time_iteration_tracks_a_moving_point_like_the_full_solve():
    errors = {}
    for max_iter in (20, 1):
        mpc = UnicycleMPC(MPCSettings.real_time() if max_iter == 1 else MPCSettings())
        x = np.array([0.0, 0.0, 0.0])
        velocity = np.array([0.08, 0.03])
        lag = []
        for k in range(240):
            target = np.array([0.3, 0.0]) + velocity * k * 0.033
            x = robotarium_step(x, mpc.solve(x, Reference.moving(target, velocity)).u0)
            lag.append(np.hypot(*(x[:2] - (target + velocity * 0.033))))
        errors[max_iter] = np.array(lag)
    assert errors[1][-90:].max() < 0.005
    np.testing.assert_allclose(errors[1][-90:], errors[20][-90:], atol=2e-4)


@pytest.mark.parametrize("heading", [np.pi / 2, -2.5])
def test_real_time_line_search_shortens_steps_instead_of_discarding_plans(heading):
    # Turning towards and settling at a goal: a full single Gauss-Newton step sometimes
    # raises the cost and is discarded for the shifted plan (measured: 16 and 8 of 240);
    # with the line search it is shortened and every plan comes from the solve.
    counts = {}
    for line_search in (0, 8):
        mpc = UnicycleMPC(MPCSettings(max_iter=1, line_search=line_search))
        _, inputs, statuses = _to_goal(mpc, heading)
        assert np.all(np.isfinite(inputs))
        counts[line_search] = sum(s is SolveStatus.FALLBACK_SHIFTED for s in statuses)
        if line_search:
            assert all(s.solved for s in statuses)
            # and it says when a plan is not yet converged
            assert SolveStatus.ITERATION_LIMIT in statuses
    assert counts[0] >= 3 and counts[8] == 0


def test_real_time_settings():
    s = MPCSettings.real_time(horizon=12)
    assert (s.max_iter, s.line_search, s.horizon) == (1, 8, 12)
    assert MPCSettings.real_time(line_search=3).line_search == 3
    with pytest.raises(ValueError, match="line_search"):
        MPCSettings(line_search=-1)
    with pytest.raises(ValueError, match="line_search"):
        MPCSettings(line_search=2.0)


def test_single_solves_report_iterations_and_batches_do_not():
    mpc = UnicycleMPC(MPCSettings(horizon=6))
    plan = mpc.solve([0.0, 0.0, 0.0], [0.5, 0.5])
    assert plan.iterations is not None and plan.iterations >= 1
    assert all(p.iterations is None for p in mpc.solve_many(np.zeros((3, 2)), [[1, 0], [0, 1]]))


def test_returned_plans_do_not_alias_the_reused_solver_arrays():
    mpc = UnicycleMPC(MPCSettings(horizon=6))
    first = mpc.solve_many(np.zeros((3, 2)), [[1.0, 0.0], [0.0, 1.0]])
    kept = [(p.inputs.copy(), p.predicted_states.copy(), p.u0.copy()) for p in first]
    mpc.solve_many(np.ones((3, 2)), [[-1.0, 0.0], [0.0, -1.0]])
    for plan, (inputs, predicted, u0) in zip(first, kept, strict=True):
        np.testing.assert_array_equal(plan.inputs, inputs)
        np.testing.assert_array_equal(plan.predicted_states, predicted)
        np.testing.assert_array_equal(plan.u0, u0)


def test_a_used_mpc_pickles_with_its_warm_starts():
    mpc = UnicycleMPC(MPCSettings(horizon=6))
    states, goals = np.zeros((3, 2)), [[1.0, 0.0], [0.0, 1.0]]
    mpc.solve_many(states, goals)
    copy = pickle.loads(pickle.dumps(mpc))
    assert copy.warm_ids == {0, 1}
    for a, b in zip(copy.solve_many(states, goals), mpc.solve_many(states, goals), strict=True):
        np.testing.assert_array_equal(a.inputs, b.inputs)


def test_workspace_layout_is_one_row_per_mapped_column():
    x, y = ca.MX.sym("x", 3), ca.MX.sym("y", 2)
    function = ca.Function("f", [x, y], [ca.vertcat(2 * x, y[0] * y[1]), ca.sum1(x)]).map(4)
    work = Workspace(function)
    assert [a.shape for a in work.inputs] == [(4, 3), (4, 2)]
    assert [a.shape for a in work.outputs] == [(4, 4), (4, 1)]
    xs, ys = np.arange(12.0).reshape(4, 3), np.arange(8.0).reshape(4, 2)
    work.inputs[0][:], work.inputs[1][:] = xs, ys
    assert work()
    expected = np.array(function(xs.T, ys.T)[0]).T
    np.testing.assert_array_equal(work.outputs[0], expected)
    np.testing.assert_array_equal(work.outputs[1][:, 0], xs.sum(axis=1))
    assert work.stats() == {} or isinstance(work.stats(), dict)


def test_workspace_reports_failures_and_rejects_sparse_signatures():
    x = ca.MX.sym("x")
    raising = ca.Function("g", [x], [x.attachAssert(x > 0, "x must be positive")])
    work = Workspace(raising)
    work.inputs[0][:] = -1.0
    assert not work()
    work.inputs[0][:] = 2.0
    assert work() and work.outputs[0][0, 0] == 2.0
    sparse = ca.Function("h", [x], [ca.MX(ca.Sparsity.diag(2), x)])
    with pytest.raises(ValueError, match="dense outputs"):
        Workspace(sparse)
