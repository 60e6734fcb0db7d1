"""Solver failures give a reported, finite, in-bounds fallback; bad input raises ValueError."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from mpc import CostWeights, MPCSettings, Reference, SolveStatus, UnicycleMPC, as_reference
from tests.mpc._mpc_plant import MAX_WHEEL_SPEED, wheel_speeds


def _broken(real: ca.Function, mode: str) -> ca.Function:
    """A CasADi function with the fused solver's signature that fails in one of three ways.

    ``raise``: evaluation raises (a failed assertion); ``code``: the real solver on a NaN
    parameter (CasADi returns an error code); ``nan``: every output NaN.
    """
    args = [ca.MX.sym(real.name_in(i), real.sparsity_in(i)) for i in range(real.n_in())]
    if mode == "raise":
        trip = args[0].attachAssert(ca.sum1(args[0]) * 0 > 1, "solver crashed")
        outs = [trip] + [ca.MX.zeros(real.sparsity_out(i)) for i in range(1, real.n_out())]
    elif mode == "code":
        outs = real(*args[:1], args[1] * np.nan, *args[2:])
    else:
        outs = [ca.MX.nan(real.sparsity_out(i)) for i in range(real.n_out())]
    return ca.Function("broken_fused", args, list(outs))


def _break(mpc: UnicycleMPC, mode: str) -> None:
    mpc._fused = _broken(mpc._fused, mode)
    mpc._maps.clear()
    mpc._workspaces.clear()


@pytest.mark.parametrize("mode", ["raise", "code", "nan"])
def test_failed_solve_falls_back_to_shifted_plan_then_brake(mode):
    mpc = UnicycleMPC()
    x = np.array([0.0, 0.0, 0.0])
    good = mpc.solve(x, [1.0, 0.0], max_speed=0.18)
    _break(mpc, mode)
    shifted = mpc.solve(x, [1.0, 0.0], max_speed=0.12)
    assert shifted.status is SolveStatus.FALLBACK_SHIFTED and not shifted.solved
    # the previous plan shifted by one step and projected onto the new, lower speed limit
    expected = np.clip(np.column_stack([good.inputs[:, 1:], good.inputs[:, -1:]]), -0.12, 0.12)
    np.testing.assert_allclose(shifted.inputs[0], expected[0], atol=1e-12)
    assert np.all(np.isfinite(shifted.inputs)) and np.all(np.isfinite(shifted.predicted_states))
    # a robot without a previous plan brakes
    braked = mpc.solve_many(np.zeros((3, 2)), [[1.0, 0.0], [0.0, 1.0]], ids=["new", "other"])
    for plan in braked:
        assert plan.status is SolveStatus.FALLBACK_BRAKE
        np.testing.assert_array_equal(plan.inputs, 0.0)
        np.testing.assert_array_equal(plan.predicted_states, np.zeros((3, 21)))


def test_iteration_limit_is_reported_and_still_feasible():
    mpc = UnicycleMPC(MPCSettings(max_iter=1, tolerance=1e-8))
    plan = mpc.solve([0.0, 0.0, np.pi / 2], [1.0, 0.0])
    assert plan.status is SolveStatus.ITERATION_LIMIT and plan.solved
    assert plan.stationarity > 1e-7
    assert np.all(np.abs(plan.inputs[0]) <= 0.2 + 1e-12)
    assert all(np.all(np.abs(wheel_speeds(u)) <= MAX_WHEEL_SPEED) for u in plan.inputs.T)
    # with enough iterations the same problem converges, to a lower cost
    full = UnicycleMPC(MPCSettings(tolerance=1e-8)).solve([0.0, 0.0, np.pi / 2], [1.0, 0.0])
    assert full.status is SolveStatus.OPTIMAL and full.iterations > 1
    assert full.cost < plan.cost - 1e-3


@pytest.mark.parametrize(
    ("state", "message"),
    [([0.0, 0.0], "shape"), ([0.0, np.nan, 0.0], "finite"), ([[0.0, 0.0, 0.0]], "shape")],
)
def test_bad_state_raises(state, message):
    with pytest.raises(ValueError, match=message):
        UnicycleMPC(MPCSettings(horizon=5)).solve(state, [1.0, 0.0])


def test_bad_batch_arguments_raise():
    mpc = UnicycleMPC(MPCSettings(horizon=5))
    states = np.zeros((3, 2))
    with pytest.raises(ValueError, match="states"):
        mpc.solve_many(np.zeros((2, 2)), [[1, 0], [0, 1]])
    with pytest.raises(ValueError, match="references"):
        mpc.solve_many(states, [[1, 0]])
    with pytest.raises(ValueError, match="distinct"):
        mpc.solve_many(states, [[1, 0], [0, 1]], ids=[7, 7])
    with pytest.raises(ValueError, match="max_speed"):
        mpc.solve_many(states, [[1, 0], [0, 1]], max_speed=[0.1, 0.3])  # above the robot's 0.2
    with pytest.raises(ValueError, match="max_speed"):
        mpc.solve_many(states, [[1, 0], [0, 1]], max_speed=[0.1, 0.1, 0.1])
    with pytest.raises(ValueError, match="max_angular_speed"):
        mpc.solve(states[:, 0], [1, 0], max_angular_speed=-1.0)
    with pytest.raises(ValueError, match=r"references\[1\]"):
        mpc.solve_many(states, [[1, 0], [np.inf, 0]])


def test_reference_validation():
    with pytest.raises(ValueError, match="xy"):
        Reference.point([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="velocity"):
        Reference.moving([0, 0], [np.nan, 0])
    with pytest.raises(ValueError, match="positions"):
        Reference.trajectory(np.zeros((3, 21)))
    with pytest.raises(ValueError, match=r"\(2, 21\)"):
        UnicycleMPC().solve([0, 0, 0], Reference.trajectory(np.zeros((2, 20))))
    with pytest.raises(ValueError, match="length-2"):
        as_reference(np.zeros(3))
    ref = Reference.moving([1.0, 2.0], [0.5, -1.0])
    np.testing.assert_allclose(ref.positions(2, 0.1), [[1.0, 1.05, 1.1], [2.0, 1.9, 1.8]])
    with pytest.raises(ValueError):
        ref.position[0] = 5.0  # read-only


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"horizon": 0}, "horizon"),
        ({"horizon": 2.5}, "horizon"),
        ({"dt": -0.1}, "dt"),
        ({"max_speed": float("nan")}, "max_speed"),
        ({"discretization": "midpoint"}, "discretization"),
        ({"solver": "no_such_solver"}, "solver"),
        ({"qp_solver": "no_such_qp"}, "qp_solver"),
        ({"speed_polygon_sides": 5}, "speed_polygon_sides"),
        ({"nominal_speed": 0.0}, "nominal_speed"),
        ({"weights": {"position": 1.0}}, "weights"),
        ({"horizon": True}, r"MPCSettings\.horizon must be an integer >= 1, got True"),
        ({"dt": True}, r"MPCSettings\.dt must be a finite number > 0, got True"),
        ({"line_search": -1}, r"MPCSettings\.line_search must be an integer >= 0, got -1"),
        ({"dense_hessian": 1}, r"MPCSettings\.dense_hessian must be True or False, got 1"),
        ({"codegen_dir": 3}, r"MPCSettings\.codegen_dir must be a str or None, got 3"),
    ],
)
def test_settings_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MPCSettings(**kwargs)


def test_numpy_numbers_are_accepted_and_normalised():
    settings = MPCSettings(horizon=np.int64(5), dt=np.float32(0.05), max_iter=np.int32(3))
    assert (settings.horizon, settings.max_iter) == (5, 3)
    assert type(settings.horizon) is int and type(settings.dt) is float
    assert CostWeights(position=np.int64(2)).position == 2.0


@pytest.mark.parametrize("field", ["position", "speed", "turn", "heading_fade"])
def test_weights_that_must_be_positive(field):
    with pytest.raises(ValueError, match=field):
        CostWeights(**{field: 0.0})
    with pytest.raises(ValueError, match="reverse"):
        CostWeights(reverse=-1.0)


class _Injected(Exception):
    pass


@pytest.mark.parametrize(
    "error", [ValueError, MemoryError, TypeError, ZeroDivisionError, _Injected]
)
def test_no_exception_of_the_casadi_evaluation_escapes(error, monkeypatch):
    # The fault is injected where CasADi evaluates the solver: the evaluation callable of
    # Function.buffer(), which every solve (single or batched) runs.
    mpc = UnicycleMPC(MPCSettings(horizon=8))
    x = np.array([0.0, 0.0, 0.0])
    good = mpc.solve(x, [1.0, 0.0])
    real_buffer = ca.Function.buffer

    def failing_buffer(self):
        buffer, _evaluate = real_buffer(self)

        def evaluate():
            raise error("injected solver failure")

        return buffer, evaluate

    monkeypatch.setattr(ca.Function, "buffer", failing_buffer)
    mpc._workspaces.clear()  # workspaces are rebuilt through Function.buffer
    shifted = mpc.solve(x, [1.0, 0.0])
    assert shifted.status is SolveStatus.FALLBACK_SHIFTED
    np.testing.assert_allclose(shifted.inputs[:, :-1], good.inputs[:, 1:], atol=1e-12)
    braked = mpc.solve_many(np.zeros((3, 2)), [[1.0, 0.0], [0.0, 1.0]], ids=["a", "b"])
    assert [p.status for p in braked] == [SolveStatus.FALLBACK_BRAKE] * 2
    assert all(np.all(p.inputs == 0.0) for p in braked)


def test_a_failure_while_building_a_batch_solver_is_a_fallback(monkeypatch):
    mpc = UnicycleMPC(MPCSettings(horizon=8))

    def no_memory(self, *args, **kwargs):
        raise MemoryError("injected")

    monkeypatch.setattr(ca.Function, "map", no_memory)
    plans = mpc.solve_many(np.zeros((3, 3)), [[1.0, 0.0]] * 3)
    assert [p.status for p in plans] == [SolveStatus.FALLBACK_BRAKE] * 3
    monkeypatch.undo()
    plans = mpc.solve_many(np.zeros((3, 3)), [[1.0, 0.0]] * 3, ids=[5, 6, 7])
    assert all(p.solved for p in plans)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda m: m.solve([0, 0, 0], [1, 0], robot_id=[1]), "robot_id must be hashable"),
        (lambda m: m.solve("abc", [1, 0]), "state must be numeric"),
        (lambda m: m.solve([0, 0, 0], [1, 0], max_speed="fast"), "max_speed must be numeric"),
        (
            lambda m: m.solve([0, 0, 0], [1, 0], max_angular_speed={}),
            "max_angular_speed must be numeric",
        ),
        (lambda m: m.solve_many(np.zeros((3, 2)), [[1, 0], [0, 1]], ids=5), "ids must be a seq"),
        (lambda m: m.solve_many(np.zeros((3, 2)), [[1, 0], [0, 1]], ids="ab"), "ids must be a"),
        (lambda m: m.solve_many(np.zeros((3, 2)), [[1, 0], [0, 1]], ids=[[1], [2]]), "hashable"),
        (lambda m: m.solve_many(np.zeros((3, 2)), None), "references must be a list or tuple"),
        (lambda m: m.solve_many(np.zeros((3, 2)), 7), "references must be a list or tuple"),
        (lambda m: m.solve_many([["a"]], [[1, 0]]), "states must be numeric"),
    ],
)
def test_bad_arguments_name_themselves(call, message):
    with pytest.raises(ValueError, match=message):
        call(UnicycleMPC(MPCSettings(horizon=5)))
