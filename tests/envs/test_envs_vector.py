"""The vector env: a batch of single environments, the MPC batched over all of them."""

from __future__ import annotations

import numpy as np
import pytest

from gutopt.envs import PursuitVectorEnv, pursuit_v0

CASES = {
    "waypoint, learnt evader": {"action_mode": "waypoint", "learn_evader": True},
    "velocity, learnt evader": {"action_mode": "velocity", "learn_evader": True},
    # the scripted evader draws from each environment's own stream; repeats of 2 steps
    "waypoint, scripted evader": {"action_mode": "waypoint", "action_repeat": 2},
    "waypoint, real-time MPC": {"action_mode": "waypoint", "mpc_real_time": True},
}


@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_each_environment_of_the_batch_is_the_single_env_of_its_seed(case):
    fields = {"n_pursuers": 2, "max_steps": 15, **case}
    vec = PursuitVectorEnv(3, **fields)
    singles = [pursuit_v0.parallel_env(**fields) for _ in range(3)]
    obs = vec.reset(seed=7)
    assert vec.agents == singles[0].possible_agents
    assert obs in vec.observation_space and vec.action_space.shape == (3, vec.n_agents, 2)
    assert vec.single_observation_space == singles[0].observation_space("pursuer_0")
    for e, env in enumerate(singles):
        first, _ = env.reset(seed=7 + e)
        assert np.array_equal(obs[e], np.stack([first[a] for a in env.possible_agents]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(40):  # the step limit 15 makes every env reset several times
        actions = rng.uniform(-1, 1, (3, vec.n_agents, 2))
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for e, env in enumerate(singles):
            step = {a: actions[e, j] for j, a in enumerate(env.possible_agents)}
            o, r, te, tr, info = env.step(step)
            assert np.array_equal(rewards[e], [r[a] for a in env.possible_agents])
            single = info["pursuer_0"]
            for key in ("time", "captured", "violations", "filter_fallbacks", "tracking_failures"):
                assert infos[e][key] == single[key]
            distances = [info[a]["distance"] for a in env.possible_agents[:2]]
            assert np.array_equal(infos[e]["distances"], distances)
            assert terminated[e] == te["pursuer_0"] and truncated[e] == tr["pursuer_0"]
            final = np.stack([o[a] for a in env.possible_agents])
            if not env.agents:  # the vector env reset it with the next seed of its generator
                assert np.array_equal(infos[e]["final_observation"], final)
                o, _ = env.reset()
                final = np.stack([o[a] for a in env.possible_agents])
                resets += 1
            assert np.array_equal(obs[e], final)
    steps_per_episode = -(-15 // vec.config.action_repeat)  # no capture in these runs
    assert resets == 3 * (40 // steps_per_episode)


def test_bad_actions_are_refused():
    vec = PursuitVectorEnv(2, n_pursuers=3)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 3, 2)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="n_envs"):
        PursuitVectorEnv(0)
    with pytest.raises(ValueError, match="config"):
        PursuitVectorEnv(2, config={"n_pursuers": 3})


def test_the_real_time_mpc_is_one_line_searched_sqp_step_and_a_flag():
    from dataclasses import replace

    from gutopt import constants
    from gutopt.envs import PursuitEnvConfig
    from mpc import MPCSettings

    settings = PursuitEnvConfig(mpc_real_time=True, mpc_horizon=12).mpc_settings()
    assert (settings.max_iter, settings.line_search, settings.horizon) == (1, 8, 12)
    # the default is what the episodes' MPCTracker(horizon=10) builds: results unchanged
    assert PursuitEnvConfig().mpc_settings() == MPCSettings(horizon=10, dt=constants.DT)
    env = pursuit_v0.parallel_env(action_mode="waypoint", mpc_real_time=True)
    # the tracker compiles its solver where a C compiler is found (same plans to the bit)
    tracked = replace(env.tracker.settings, codegen=False)
    assert tracked == MPCSettings.real_time(horizon=10, dt=constants.DT)
    with pytest.raises(ValueError, match="mpc_real_time"):
        PursuitEnvConfig(mpc_real_time="yes")


def test_batched_observations_are_each_environments_own():
    from gutopt.envs.observations import observations

    rng = np.random.default_rng(3)
    poses = np.concatenate((rng.uniform(-3, 3, (5, 2, 4)), rng.uniform(-9, 9, (5, 1, 4))), axis=1)
    velocities = rng.uniform(-0.3, 0.3, (5, 2, 4))
    fractions = np.array([-0.1, 0.0, 0.5, 1.0, 1.3])
    for observers in (np.arange(3), np.arange(4)):
        batch = observations(poses, velocities, fractions, observers)
        assert batch.shape == (5, len(observers), 4 * 3 + 7)
        for e in range(5):
            one = observations(poses[e], velocities[e], float(fractions[e]), observers)
            assert np.array_equal(batch[e], one)
        assert np.array_equal(
            batch[:, :, -1], np.clip(fractions, 0, 1)[:, None].repeat(len(observers), 1)
        )
