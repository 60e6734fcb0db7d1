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
    "velocity, scripted evader, 4 pursuers": {"n_pursuers": 4, "evader": "escape+change_speed"},
    "velocity, filter off, paper poses": {
        "n_pursuers": 3,
        "initial_poses": "paper",
        "safety_filter": False,
        "violation_penalty": 0.5,
        "evader": "waypoint",
    },
}


def _rollout(vec, fields, equal, steps=40):
    """Step ``vec`` and its single envs alike; ``equal(a, b, what)`` compares every output."""
    E = vec.n_envs
    singles = [pursuit_v0.parallel_env(**fields) for _ in range(E)]
    obs = vec.reset(seed=7)
    assert vec.agents == singles[0].possible_agents
    assert obs in vec.observation_space and vec.action_space.shape == (E, vec.n_agents, 2)
    assert vec.single_observation_space == singles[0].observation_space("pursuer_0")
    n = vec.config.n_pursuers
    for e, env in enumerate(singles):
        first, _ = env.reset(seed=7 + e)
        assert np.array_equal(obs[e], np.stack([first[a] for a in env.possible_agents]))
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(steps):  # the step limit 15 makes every env reset several times
        actions = rng.uniform(-1, 1, (E, vec.n_agents, 2))
        obs, rewards, terminated, truncated, infos = vec.step(actions)
        for e, env in enumerate(singles):
            step = {a: actions[e, j] for j, a in enumerate(env.possible_agents)}
            o, r, te, tr, info = env.step(step)
            equal(rewards[e], [r[a] for a in env.possible_agents], "rewards")
            single = info["pursuer_0"]
            for key in ("time", "captured", "violations", "filter_fallbacks", "tracking_failures"):
                assert infos[e][key] == single[key]
            distances = [info[a]["distance"] for a in env.possible_agents[:n]]
            equal(infos[e]["distances"], distances, "distances")
            assert terminated[e] == te["pursuer_0"] and truncated[e] == tr["pursuer_0"]
            final = np.stack([o[a] for a in env.possible_agents])
            if not env.agents:  # the vector env reset it with the next seed of its generator
                equal(infos[e]["final_observation"], final, "observations")
                o, _ = env.reset()
                final = np.stack([o[a] for a in env.possible_agents])
                resets += 1
            equal(obs[e], final, "observations")
    steps_per_episode = -(-15 // vec.config.action_repeat)  # no capture in these runs
    assert resets == E * (steps // steps_per_episode)


def _bits(a, b, what):
    assert np.array_equal(a, b), what


@pytest.mark.parametrize("case", CASES.values(), ids=CASES.keys())
def test_without_the_joint_filter_each_environment_is_the_single_env_to_the_bit(case):
    fields = {"n_pursuers": 2, "max_steps": 15, **case}
    vec = PursuitVectorEnv(3, joint_filter=False, **fields)
    assert vec.joint is None
    _rollout(vec, fields, _bits)


def test_one_environment_is_the_single_env_to_the_bit():
    fields = {"n_pursuers": 3, "max_steps": 15, "action_mode": "velocity"}
    vec = PursuitVectorEnv(1, **fields)
    assert vec.joint is None  # nothing to batch: its own filter
    _rollout(vec, fields, _bits)


@pytest.mark.parametrize("case", [{}, {"action_repeat": 2, "learn_evader": True}])
def test_with_the_joint_filter_velocity_rollouts_agree_with_the_single_envs_to_rounding(case):
    # The joint QP's answers are each environment's optimum to rounding, not its own OSQP
    # solve's bits: without a solver in the loop that stays at rounding over the rollouts.
    fields = {"n_pursuers": 4, "max_steps": 15, **case}
    vec = PursuitVectorEnv(4, **fields)
    assert vec.joint is not None

    def close(a, b, what):
        tol = 1e-6 if what == "observations" else 1e-9  # float32 observations: an ulp
        assert np.allclose(a, b, rtol=0, atol=tol), what

    _rollout(vec, fields, close, steps=60)


class _Checked:
    """The joint filter, each answer compared with every environment's own barrier."""

    def __init__(self, joint, own):
        self.joint, self.own, self.batch = joint, own, 0

    @property
    def last_report(self):
        return self.joint.last_report

    def __call__(self, nominal, poses):
        safe = self.joint(nominal, poses)
        self.batch += int(self.joint.last_report.batch.sum())
        for e, barrier in enumerate(self.own):
            assert np.abs(safe[e] - barrier(nominal[e], poses[e])).max() < 1e-6
        return safe


@pytest.mark.parametrize("mode", ["waypoint", "velocity"])
def test_with_the_joint_filter_each_environments_commands_are_its_own_filters(mode):
    # Every control step: the joint filter's answer against each environment's own barrier
    # on the same nominal commands and poses (within the filter's 1e-6 tolerance), along a
    # rollout whose MPC (waypoints) would amplify rounding differences between rollouts.
    from gutopt.episode.factory import make_barrier

    vec = PursuitVectorEnv(5, n_pursuers=3, max_steps=30, action_mode=mode)
    assert vec.joint is not None
    checked = _Checked(vec.joint, [make_barrier(vec.config.episode_config) for _ in range(5)])
    vec.joint = checked
    vec.reset(seed=3)
    rng = np.random.default_rng(1)
    for _ in range(60):
        vec.step(rng.uniform(-1, 1, (vec.n_envs, vec.n_agents, 2)))
    assert checked.batch > 0


@pytest.mark.parametrize("rule", ["all", "sum", "mean"])
def test_the_capture_rule_of_every_environment_is_the_episodes(rule):
    from gutopt.episode.components import is_captured

    vec = PursuitVectorEnv(2, n_pursuers=7, capture_rule=rule, capture_distance=0.3)
    rng = np.random.default_rng(5)
    d = rng.uniform(0.0, 0.1, (400, 7)) * rng.uniform(0, 4, (400, 1))
    got = vec._is_captured(d)
    want = [is_captured(vec.config.episode_config, row) for row in d]
    assert got.tolist() == want and 0 < sum(want) < len(want)


def test_bad_actions_are_refused():
    vec = PursuitVectorEnv(2, n_pursuers=3)
    with pytest.raises(RuntimeError, match="reset"):
        vec.step(np.zeros((2, 3, 2)))
    vec.reset(seed=0)
    with pytest.raises(ValueError, match="actions"):
        vec.step(np.zeros((2, 2, 2)))
    with pytest.raises(ValueError, match="n_envs"):
        PursuitVectorEnv(0)
    with pytest.raises(ValueError, match="joint_filter"):
        PursuitVectorEnv(2, joint_filter="yes")
    with pytest.raises(ValueError, match="config"):
        PursuitVectorEnv(2, config={"n_pursuers": 3})


def test_the_real_time_mpc_is_one_line_searched_sqp_step_and_a_flag():
    from dataclasses import replace

    from gutopt import constants
    from gutopt.control import MPCTracker
    from gutopt.envs import PursuitEnvConfig
    from mpc import MPCSettings

    settings = PursuitEnvConfig(mpc_real_time=True, mpc_horizon=12).mpc_settings()
    assert (settings.max_iter, settings.line_search, settings.horizon) == (1, 8, 12)
    assert settings.qp_warm_start  # as the episodes' real-time tracker
    # the default is the converged solve, MPCTracker(horizon=10, real_time=False)'s settings
    assert PursuitEnvConfig().mpc_settings() == MPCSettings(horizon=10, dt=constants.DT)
    converged = MPCTracker(horizon=10, compiled=False, real_time=False).settings
    assert PursuitEnvConfig().mpc_settings() == converged
    env = pursuit_v0.parallel_env(action_mode="waypoint", mpc_real_time=True)
    # the tracker compiles its solver where a C compiler is found; what MPCTracker() builds
    tracked = replace(env.tracker.settings, codegen=False)
    expected = MPCSettings.real_time(horizon=10, dt=constants.DT, qp_warm_start=True)
    assert tracked == expected == replace(MPCTracker(compiled=False).settings, codegen=False)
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
