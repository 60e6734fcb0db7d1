"""Batched solves, per-robot warm starts, speed limits as runtime parameters."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import MPCSettings, Reference, SolveStatus, UnicycleMPC
from tests.mpc._mpc_plant import robotarium_step


@pytest.fixture(scope="module")
def pair() -> tuple[UnicycleMPC, UnicycleMPC]:
    return UnicycleMPC(), UnicycleMPC()


def _scenario(m: int, seed: int):
    rng = np.random.default_rng(seed)
    states = np.vstack(
        [rng.uniform(-1.4, 1.4, m), rng.uniform(-0.8, 0.8, m), rng.uniform(-np.pi, np.pi, m)]
    )
    targets = np.vstack([rng.uniform(-1.4, 1.4, m), rng.uniform(-0.8, 0.8, m)])
    velocities = rng.uniform(-0.05, 0.05, (2, m))
    speeds = rng.choice([0.096, 0.126, 0.18, 0.2], m)
    return states, targets, velocities, speeds


def test_solve_many_equals_a_loop_of_solve_over_a_closed_loop(pair):
    batch, single = pair
    batch.reset()
    single.reset()
    m = 6
    states, targets, velocities, speeds = _scenario(m, seed=1)
    ids = [f"p{j}" for j in range(m)]
    for step in range(40):
        refs = [
            Reference.moving(targets[:, j] + velocities[:, j] * step * 0.033, velocities[:, j])
            for j in range(m)
        ]
        many = batch.solve_many(states, refs, ids=ids, max_speed=speeds)
        loop = [
            single.solve(states[:, j], refs[j], max_speed=speeds[j], robot_id=ids[j])
            for j in range(m)
        ]
        for a, b in zip(many, loop, strict=True):
            np.testing.assert_allclose(a.inputs, b.inputs, rtol=0, atol=1e-12)
            np.testing.assert_allclose(a.predicted_states, b.predicted_states, rtol=0, atol=1e-12)
            assert a.status is b.status
            assert a.cost == pytest.approx(b.cost, rel=1e-12)
        for j in range(m):
            states[:, j] = robotarium_step(states[:, j], many[j].u0)


def test_per_robot_speed_limits_hold_and_bind(pair):
    mpc, _ = pair
    mpc.reset()
    m = 4
    states = np.zeros((3, m))
    goals = [np.array([1.0, 0.0])] * m
    caps = np.array([0.05, 0.096, 0.126, 0.18])
    plans = mpc.solve_many(states, goals, max_speed=caps)
    for plan, cap in zip(plans, caps, strict=True):
        assert np.abs(plan.inputs[0]).max() <= cap + 1e-12
        assert plan.u0[0] == pytest.approx(cap, abs=1e-6)  # a far goal straight ahead: full speed
    # a scalar applies to all; max_angular_speed as well
    plans = mpc.solve_many(states, goals, max_speed=0.1, max_angular_speed=0.5)
    assert all(np.abs(p.inputs[0]).max() <= 0.1 + 1e-12 for p in plans)
    assert all(np.abs(p.inputs[1]).max() <= 0.5 + 1e-12 for p in plans)


def test_warm_starts_are_kept_per_robot_id(pair):
    mpc, reference = pair
    mpc.reset()
    reference.reset()
    states, targets, _, _ = _scenario(3, seed=2)
    refs = [targets[:, j] for j in range(3)]
    mpc.solve_many(states, refs, ids=["a", "b", "c"])
    assert mpc.warm_ids == {"a", "b", "c"}
    # the same robots in another order, under other ids in between: each uses its own plan
    mpc.solve_many(states[:, :1], [targets[:, 2]], ids=["z"])
    order = [2, 0, 1]
    again = mpc.solve_many(states[:, order], [refs[j] for j in order], ids=["c", "a", "b"])
    reference.solve_many(states, refs, ids=["a", "b", "c"])
    expected = reference.solve_many(states, refs, ids=["a", "b", "c"])
    for got, j in zip(again, order, strict=True):
        np.testing.assert_allclose(got.inputs, expected[j].inputs, atol=1e-12)
    mpc.reset(["a", "z"])
    assert mpc.warm_ids == {"b", "c"}
    mpc.reset("b")
    assert mpc.warm_ids == {"c"}
    mpc.reset()
    assert mpc.warm_ids == frozenset()


def test_warm_starts_reduce_iterations():
    mpc = UnicycleMPC()
    cold_mpc = UnicycleMPC()
    x = np.array([-0.8, 0.4, 2.0])
    x_cold = x.copy()
    velocity = np.array([0.06, -0.02])
    warm_its, cold_its = [], []
    for step in range(150):
        ref = Reference.moving(np.array([0.2, 0.0]) + velocity * step * 0.033, velocity)
        warm = mpc.solve(x, ref)
        cold_mpc.reset()
        cold = cold_mpc.solve(x_cold, ref)
        warm_its.append(warm.iterations)
        cold_its.append(cold.iterations)
        x = robotarium_step(x, warm.u0)
        x_cold = robotarium_step(x_cold, cold.u0)
    assert np.mean(warm_its[1:]) < 0.6 * np.mean(cold_its[1:])


def test_solution_fields_are_consistent():
    mpc = UnicycleMPC(MPCSettings(horizon=12))
    plan = mpc.solve([0.1, -0.2, 0.3], Reference.moving([0.5, 0.5], [0.02, 0.0]))
    assert plan.status is SolveStatus.OPTIMAL and plan.solved
    assert plan.inputs.shape == (2, 12)
    assert plan.predicted_states.shape == (3, 13)
    np.testing.assert_array_equal(plan.u0, plan.inputs[:, 0])
    np.testing.assert_allclose(plan.predicted_states[:, 0], [0.1, -0.2, 0.3])
    # the prediction is the model rolled out under the plan
    rolled = mpc.model.rollout(np.array([[0.1], [-0.2], [0.3]]), plan.inputs[:, :, None])[:, :, 0]
    np.testing.assert_allclose(plan.predicted_states, rolled, atol=1e-12)
    assert plan.iterations is not None and plan.iterations >= 1
    assert plan.solve_time > 0 and np.isfinite(plan.cost) and plan.stationarity <= 1e-3


def test_threaded_batches_give_the_serial_answers():
    serial, threaded = UnicycleMPC(), UnicycleMPC(MPCSettings(threads=2))
    states, targets, velocities, speeds = _scenario(5, seed=7)
    refs = [Reference.moving(targets[:, j], velocities[:, j]) for j in range(5)]
    for _ in range(2):  # cold, then warm
        a = serial.solve_many(states, refs, max_speed=speeds)
        b = threaded.solve_many(states, refs, max_speed=speeds)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x.inputs, y.inputs)


@pytest.mark.parametrize("moving", [False, True])
def test_solve_batch_equals_solve_many_bit_for_bit_over_a_closed_loop(pair, moving):
    arrays, objects = pair
    arrays.reset()
    objects.reset()
    m = 5
    states, targets, velocities, speeds = _scenario(m, seed=2)
    ids = [("episode", j) for j in range(m)]
    for step in range(30):
        points = targets + velocities * step * 0.033
        if moving:
            refs = [Reference.moving(points[:, j], velocities[:, j]) for j in range(m)]
        else:
            refs = [points[:, j] for j in range(m)]
        many = objects.solve_many(states, refs, ids=ids, max_speed=speeds)
        batch = arrays.solve_batch(
            states, points, velocities if moving else None, ids=ids, max_speed=speeds
        )
        assert batch.u0.tobytes() == np.stack([s.u0 for s in many], axis=1).tobytes()
        assert batch.inputs.tobytes() == np.stack([s.inputs for s in many], axis=2).tobytes()
        assert batch.statuses == tuple(s.status for s in many)
        assert batch.failures == int(batch.fallback.sum()) == 0
        states = np.stack([robotarium_step(states[:, j], batch.u0[:, j]) for j in range(m)], 1)


def test_solve_batch_rejects_bad_arrays_naming_them(pair):
    mpc, _ = pair
    states = np.zeros((3, 2))
    with pytest.raises(ValueError, match="positions"):
        mpc.solve_batch(states, np.zeros((2, 3)))
    with pytest.raises(ValueError, match="velocities"):
        mpc.solve_batch(states, np.zeros((2, 2)), np.zeros((2, 1)))
    with pytest.raises(ValueError, match="finite"):
        mpc.solve_batch(states, np.array([[0.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="ids"):
        mpc.solve_batch(states, np.zeros((2, 2)), ids=[0, 0])
