"""Closed-loop behaviour of the unicycle MPC on the Robotarium v2 simulator step."""

from __future__ import annotations

import numpy as np
import pytest

from mpc import MPCSettings, Reference, SingleIntegratorMPC, SolveStatus, UnicycleMPC
from tests.mpc._mpc_plant import DT, MAX_WHEEL_SPEED, robotarium_step, wheel_speeds

GOAL = np.array([1.0, 0.0])


@pytest.fixture(scope="module")
def mpc() -> UnicycleMPC:
    return UnicycleMPC()


def run_to_goal(mpc: UnicycleMPC, heading: float, steps: int = 300):
    mpc.reset()
    x = np.array([0.0, 0.0, heading])
    states, inputs, statuses = [x], [], []
    for _ in range(steps):
        plan = mpc.solve(x, GOAL)
        statuses.append(plan.status)
        inputs.append(plan.u0)
        x = robotarium_step(x, plan.u0)
        states.append(x)
    return np.array(states), np.array(inputs), statuses


@pytest.mark.parametrize("heading", [0.0, np.pi / 2, np.pi, -2.5])
def test_reaches_goal_one_metre_away_and_settles(mpc, heading):
    states, inputs, statuses = run_to_goal(mpc, heading)
    dist = np.hypot(states[:, 0] - GOAL[0], states[:, 1] - GOAL[1])
    arrival = int(np.argmax(dist < 0.02))
    assert dist[arrival] < 0.02
    # 1 m at 0.2 m/s is 5 s; turning around (pi at 3.6 rad/s) adds under 1 s.
    assert arrival * DT < 7.0
    # stays there: inside 0.02 m for the rest of the run, no chattering, no spinning
    assert np.all(dist[arrival:] < 0.02)
    last = inputs[-60:]  # the last 2 s
    assert np.abs(last[:, 0]).max() < 1e-3
    assert np.abs(last[:, 1]).sum() * DT < 0.01  # rad turned in the last 2 s
    assert np.all(np.abs(np.diff(np.sign(last[:, 1][np.abs(last[:, 1]) > 1e-3]))) == 0)
    assert all(status is SolveStatus.OPTIMAL for status in statuses)


@pytest.mark.parametrize("heading", [np.pi, -2.5])
def test_target_behind_turns_around_instead_of_reversing(mpc, heading):
    states, inputs, _ = run_to_goal(mpc, heading, steps=120)
    # it turns in place first and never drives backwards noticeably
    assert inputs[:, 0].min() > -0.01
    assert np.abs(inputs[:5, 1]).min() > 3.0
    # and ends up facing the goal
    final_heading = states[-1, 2]
    assert abs(np.arctan2(np.sin(final_heading), np.cos(final_heading))) < 0.1


def test_every_input_within_the_robot_limits_and_per_call_speed(mpc):
    mpc.reset()
    rng = np.random.default_rng(3)
    x = np.array([0.0, 0.0, 0.0])
    for step in range(300):
        if step % 60 == 0:
            goal = rng.uniform([-1.4, -0.8], [1.4, 0.8])
            v_cap = rng.choice([0.096, 0.126, 0.18, 0.2])
            w_cap = rng.choice([1.0, 3.636])
        plan = mpc.solve(x, goal, max_speed=v_cap, max_angular_speed=w_cap)
        v, w = plan.inputs
        assert np.all(np.abs(v) <= v_cap)
        assert np.all(np.abs(w) <= w_cap)
        for k in range(plan.inputs.shape[1]):
            assert np.all(np.abs(wheel_speeds(plan.inputs[:, k])) <= MAX_WHEEL_SPEED)
        x = robotarium_step(x, plan.u0)


def _circle(t, radius=0.5, speed=0.1):
    rate = speed / radius
    position = radius * np.array([np.cos(rate * t), np.sin(rate * t)])
    velocity = speed * np.array([-np.sin(rate * t), np.cos(rate * t)])
    return position, velocity


@pytest.mark.parametrize(("kind", "bound"), [("trajectory", 0.006), ("moving", 0.012)])
def test_circle_at_0_1_m_per_s_tracked_with_bounded_error(mpc, kind, bound):
    mpc.reset()
    n = mpc.horizon
    x = np.array([0.5, 0.0, np.pi / 2])
    errors = []
    for k in range(int(30 / DT)):
        t = k * DT
        position, velocity = _circle(t)
        if kind == "trajectory":
            ref = Reference.trajectory(np.stack([_circle(t + i * DT)[0] for i in range(n + 1)], 1))
        else:
            ref = Reference.moving(position, velocity)
        x = robotarium_step(x, mpc.solve(x, ref).u0)
        errors.append(np.hypot(*(x[:2] - _circle(t + DT)[0])))
    steady = np.array(errors[-300:])  # the last 10 s, after three quarters of a lap
    assert steady.max() < bound
    assert steady.max() - steady.min() < 0.002  # steady: no oscillation


def _chase(mpc, with_velocity: bool, speed=0.1, steps=300):
    mpc.reset()
    x = np.array([0.0, 0.0, 0.0])
    velocity = np.array([speed, 0.0])
    lag = []
    for k in range(steps):
        target = np.array([0.3, 0.0]) + velocity * k * DT
        ref = Reference.moving(target, velocity) if with_velocity else Reference.point(target)
        x = robotarium_step(x, mpc.solve(x, ref).u0)
        lag.append(np.hypot(*(x[:2] - (target + velocity * DT))))
    return float(np.mean(lag[-90:]))


def test_moving_point_tracked_with_less_lag_than_the_same_point_fixed(mpc):
    lag_moving = _chase(mpc, with_velocity=True)
    lag_fixed = _chase(mpc, with_velocity=False)
    assert lag_moving < 0.005
    assert lag_moving < 0.2 * lag_fixed


def test_single_integrator_reaches_goal_within_speed_disc():
    mpc = SingleIntegratorMPC(MPCSettings(max_speed=0.15))
    x = np.array([-0.5, 0.3])
    goal = np.array([0.7, -0.4])
    for _ in range(400):  # 1.39 m at about 0.15 m/s: 9.5 s
        plan = mpc.solve(x, goal)
        assert np.all(np.hypot(*plan.inputs) <= 0.15 + 1e-12)
        x = x + DT * plan.u0
    assert np.hypot(*(x - goal)) < 1e-3
