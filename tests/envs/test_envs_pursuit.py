"""The PettingZoo pursuit-evasion environment: PettingZoo's own API tests, and its behaviour."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest
from pettingzoo.test import (
    api_test,
    parallel_api_test,
    parallel_seed_test,
    render_test,
    seed_test,
)

from gutopt import constants
from gutopt.envs import PursuitEnvConfig, PursuitParallelEnv, pursuit_v0
from gutopt.scenarios import Scenario, default_scenario

# Small step limits keep PettingZoo's tests (hundreds of cycles) to a second or two.
SETTINGS = {
    "velocity, filter": {"n_pursuers": 3, "max_steps": 80},
    "waypoint, learnt evader": {
        "n_pursuers": 2,
        "learn_evader": True,
        "action_mode": "waypoint",
        "max_steps": 40,
    },
    "no filter, penalised": {
        "n_pursuers": 3,
        "safety_filter": False,
        "violation_penalty": 1.0,
        "max_steps": 60,
        "action_repeat": 2,
    },
}


@pytest.mark.parametrize("fields", SETTINGS.values(), ids=SETTINGS.keys())
def test_pettingzoo_api_seed_and_render_tests_pass_without_a_warning(fields):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo reports most defects as warnings
        parallel_api_test(pursuit_v0.parallel_env(**fields), num_cycles=200)
        api_test(pursuit_v0.env(**fields), num_cycles=200)
        seed_test(lambda: pursuit_v0.env(**fields), num_cycles=30)
        parallel_seed_test(lambda: pursuit_v0.parallel_env(**fields), num_cycles=30)
        render_test(lambda render_mode=None: pursuit_v0.env(render_mode=render_mode, **fields))


def _two_robots(fields, gap=0.6):
    """A pursuer and a learnt evader face to face on the x axis, ``gap`` m apart."""
    env = pursuit_v0.parallel_env(n_pursuers=1, learn_evader=True, **fields)
    scenario = Scenario(
        pursuers=np.array([[-gap / 2], [0.0], [0.0]]), evader=np.array([gap / 2, 0.0, np.pi])
    )
    return env, scenario


def test_observations_follow_the_documented_layout():
    env = pursuit_v0.parallel_env(n_pursuers=3, initial_poses="paper")
    obs, _ = env.reset(seed=0)
    poses = default_scenario(3).poses()
    half = np.array([1.6, 1.0])
    xy = poses[:2] / half[:, None]
    o = obs["pursuer_1"]
    assert o.dtype == np.float32 and o.shape == (4 * 3 + 7,)
    np.testing.assert_allclose(o[:6], [*xy[:, 1], 1.0, 0.0, 0.0, 0.0], atol=1e-7)
    np.testing.assert_allclose(o[6:8], xy[:, 3] - xy[:, 1], atol=1e-7)  # the evader first
    np.testing.assert_allclose(o[10:12], xy[:, 0] - xy[:, 1], atol=1e-7)  # then pursuer 0
    np.testing.assert_allclose(o[14:16], xy[:, 2] - xy[:, 1], atol=1e-7)  # then pursuer 2
    assert o[-1] == 0.0
    # After one step the velocities are the displacement over 0.033 s, over 0.2 m/s.
    before = env.sim.poses.copy()
    obs, *_ = env.step({a: np.array([1.0, 0.0]) for a in env.agents})
    v = (env.sim.poses[:2, 1] - before[:2, 1]) / constants.DT / constants.MAX_LINEAR_SPEED
    np.testing.assert_allclose(obs["pursuer_1"][4:6], v, atol=1e-6)
    assert obs["pursuer_1"][-1] == pytest.approx(1 / 5000)
    assert env.state().shape == env.state_space.shape == (6 * 4 + 1,)
    assert env.state_space.contains(env.state())


def test_a_free_velocity_action_is_executed_exactly_through_the_filter():
    # One pursuer far from everything, driving straight ahead at 90 % of its top speed (the
    # speed octagon is inscribed in the top speed's circle: 92.4 % along an axis): every
    # row of the barrier holds, so the filter returns the command bit for bit.
    env = pursuit_v0.parallel_env(n_pursuers=1, initial_poses="paper", speed_ratio=1.5)
    env.reset(seed=0)
    x0 = env.sim.poses[:, 0].copy()
    _, _, _, _, infos = env.step({"pursuer_0": np.array([0.9, 0.0], dtype=np.float32)})
    step = env.sim.poses[:, 0] - x0
    v = float(np.float32(0.9)) * (1.5 * 0.12)
    np.testing.assert_allclose(step, [v * constants.DT * np.cos(x0[2]), 0.0, 0.0], atol=1e-15)
    assert infos["pursuer_0"]["filter_fallbacks"] == 0  # (the evader's command was corrected)


def test_the_filter_keeps_a_head_on_pair_apart_and_without_it_the_arena_counts_the_collision():
    fields = {"capture_distance": 0.05, "max_steps": 150}
    ahead = {"pursuer_0": np.array([1.0, 0.0]), "evader_0": np.array([1.0, 0.0])}

    def run(**extra):
        env, scenario = _two_robots({**fields, **extra})
        env.reset(seed=1, options={"scenario": scenario})
        closest, collisions, rewards, penalties = np.inf, 0, 0.0, 0.0
        while env.agents:
            _, r, _, _, infos = env.step(ahead)
            closest = min(closest, float(np.hypot(*(env.sim.poses[:2, 0] - env.sim.poses[:2, 1]))))
            v = infos["pursuer_0"]["violations"]
            collisions += v["collisions"]
            penalties += sum(v.values())
            rewards += r["pursuer_0"]
        return closest, collisions, rewards, penalties

    closest, collisions, *_ = run()
    assert collisions == 0 and closest >= 0.12 - 1e-6  # the certificate's safety radius
    closest, collisions, *_ = run(safety_filter=False)
    assert collisions > 0 and closest < 0.05  # they drove into each other
    _, _, plain, _ = run(safety_filter=False, violation_penalty=0.0)
    _, _, penalised, counted = run(safety_filter=False, violation_penalty=2.5)
    assert counted > 0 and penalised == pytest.approx(plain - 2.5 * counted, abs=1e-9)


def test_capture_terminates_every_agent_and_the_rewards_add_up():
    # A waypoint on the (still) evader: the MPC drives the pursuer to it.
    fields = {"action_mode": "waypoint", "max_steps": 2000}  # capture within 0.3 m
    env, scenario = _two_robots(fields, gap=1.2)
    env.reset(seed=0, options={"scenario": scenario})
    target = env.sim.poses[:2, 1] / np.array([1.6, 1.0])  # the evader's position
    d0 = float(env.sim.distances[0])
    total = {"pursuer_0": 0.0, "evader_0": 0.0}
    steps = 0
    while env.agents:
        # The evader's waypoint is its own position (the filter still makes it give way).
        actions = {"pursuer_0": target, "evader_0": env.sim.poses[:2, 1] / np.array([1.6, 1.0])}
        _, r, term, trunc, infos = env.step(actions)
        steps += 1
        for a in total:
            total[a] += r[a]
    assert term == {"pursuer_0": True, "evader_0": True} and not any(trunc.values())
    assert infos["pursuer_0"]["captured"] and env.agents == []
    d = infos["pursuer_0"]["distance"]
    assert d <= 0.3 < d0
    expected = 10.0 * (d0 - d) - 0.01 * steps + 10.0
    assert total["pursuer_0"] == pytest.approx(expected, abs=1e-9)
    assert total["evader_0"] == pytest.approx(-expected, abs=1e-9)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(actions)


def test_truncation_at_the_step_limit_and_action_repeat():
    env = pursuit_v0.parallel_env(n_pursuers=3, max_steps=9, action_repeat=4)
    env.reset(seed=2)
    times = []
    while env.agents:
        _, _, term, trunc, infos = env.step({a: np.zeros(2) for a in env.agents})
        times.append(infos["pursuer_0"]["time"])
    np.testing.assert_allclose(times, [4 * constants.DT, 8 * constants.DT, 9 * constants.DT])
    assert all(trunc.values()) and not any(term.values())


def test_a_waypoint_is_reached_by_the_mpc():
    env, scenario = _two_robots({"action_mode": "waypoint", "capture_distance": 0.01}, gap=2.0)
    env.reset(seed=0, options={"scenario": scenario})
    goal = np.array([-0.2, 0.6])  # metres
    action = goal / np.array([1.6, 1.0])
    stay = scenario.evader[:2] / np.array([1.6, 1.0])
    for _ in range(400):
        env.step({"pursuer_0": action, "evader_0": stay})
    assert np.hypot(*(env.sim.poses[:2, 0] - goal)) < 0.02


def test_seeding_repeats_episodes_and_seedless_resets_follow_the_seeded_generator():
    def rollout(env, seed):
        obs, _ = env.reset(seed=seed)
        out = [obs["pursuer_0"]]
        for _ in range(20):
            obs, *_ = env.step({a: np.array([0.5, -0.3]) for a in env.agents})
        out.append(obs["pursuer_0"])
        obs, _ = env.reset()  # the next episode's seed comes from the seeded generator
        out.append(obs["pursuer_0"])
        return np.array(out)

    a = rollout(pursuit_v0.parallel_env(), 11)
    b = rollout(pursuit_v0.parallel_env(), 11)
    c = rollout(pursuit_v0.parallel_env(), 12)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[0], c[0]) and not np.array_equal(a[2], a[0])


def test_rgb_array_pictures_show_the_robots_moving():
    env = pursuit_v0.parallel_env(n_pursuers=3, render_mode="rgb_array", initial_poses="paper")
    env.reset(seed=0)
    first = env.render()
    for _ in range(60):
        env.step({a: np.array([1.0, 0.0]) for a in env.agents})
    later = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape == later.shape and np.abs(first.astype(int) - later).sum() > 0
    env.close()
    human = pursuit_v0.parallel_env(render_mode="human")
    human.reset(seed=0)
    assert human.render() is None
    human.close()


def test_bad_settings_and_actions_are_refused_by_name():
    with pytest.raises(ValueError, match="n_pursuers"):
        PursuitEnvConfig(n_pursuers=0)
    with pytest.raises(ValueError, match="action_mode"):
        PursuitEnvConfig(action_mode="torque")
    with pytest.raises(ValueError, match="n_pursuers"):
        PursuitEnvConfig(n_pursuers=2, initial_poses="paper")
    with pytest.raises(ValueError, match="speed_ratio x evader_speed"):
        PursuitEnvConfig(speed_ratio=2.0)
    with pytest.raises(ValueError, match="render_mode"):
        PursuitParallelEnv(render_mode="ansi")
    env = pursuit_v0.parallel_env(n_pursuers=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="missing"):
        env.step({"pursuer_0": np.zeros(2)})
    with pytest.raises(ValueError, match=r"actions\['pursuer_1'\]"):
        env.step({"pursuer_0": np.zeros(2), "pursuer_1": np.array([np.nan, 0.0])})
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)


def test_gutopt_imports_without_the_environments():
    code = (
        "import sys\n"
        "for m in ('pettingzoo', 'gymnasium', 'optuna'):\n"
        "    sys.modules[m] = None\n"
        "import gutopt, gutopt.episode, gutopt.control, gutopt.pursuit\n"
        "print(sorted(m for m in sys.modules if m.startswith('gutopt.envs')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
