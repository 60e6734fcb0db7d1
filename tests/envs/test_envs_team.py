"""The Gymnasium team-decision environment: Gymnasium's checker, and the GUT replayed in it."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from gutopt import EpisodeConfig, run_episode
from gutopt.envs import TEAM_ENV_ID, GUTTeamEnv, gut_policy, team_paths
from gutopt.envs.team_features import DIAGONAL
from gutopt.pursuit import build_pursuit_gut


def test_gymnasium_env_checker_passes_without_a_warning():
    env = gymnasium.make(TEAM_ENV_ID, n_pursuers=3, max_steps=300)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


def _replay(env, policy):
    env.reset(seed=env.unwrapped.config.seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(env))
        assert env.observation_space.contains(obs)
        total += reward
        done = terminated or truncated
    return total, terminated, env.unwrapped.result()


@pytest.mark.parametrize(
    "fields",
    [
        {"n_pursuers": 3, "speed_ratio": 1.05, "seed": 0},
        {"n_pursuers": 5, "speed_ratio": 0.8, "seed": 4},
    ],
    ids=["3v1 1.05 seed 0", "5v1 0.8 seed 4"],
)
def test_the_gut_reference_policy_reproduces_run_episode_on_the_same_seed(fields):
    env = gymnasium.make(TEAM_ENV_ID, **fields)
    total, captured, result = _replay(env, gut_policy)
    reference = run_episode(EpisodeConfig(method="gut", **fields))
    assert reference.captured and captured
    assert result.capture_time == reference.capture_time
    assert result.steps == reference.steps
    assert result.mean_path_length == reference.mean_path_length
    ours = [(d.time, d.formation, d.tactic) for d in result.decisions]
    theirs = [(d.time, d.formation, d.tactic) for d in reference.decisions]
    assert ours == theirs
    # The return is minus the time to capture.
    assert total == pytest.approx(-reference.capture_time, abs=1e-9)


def test_the_agent_s_path_is_followed_and_logged_with_its_probability():
    env = gymnasium.make(TEAM_ENV_ID, n_pursuers=3, speed_ratio=1.05, max_steps=600)
    paths = env.unwrapped.paths
    circle_pp = paths.index(("circle", "pp"))
    _, _, result = _replay(env, lambda e: circle_pp)
    assert result.decision_counts() == {"circle/pp": len(result.decisions)}
    for record in result.decisions:
        decision = record.decision
        assert decision.team_path == ("circle", "pp")
        assert record.probability == decision.team_marginals[("circle", "pp")]
        if decision.rule == "agent":  # the GUT would have chosen otherwise here
            assert [lev.node for lev in decision.chosen] == ["formation", "tactic|circle"]
    gut = run_episode(EpisodeConfig(n_pursuers=3, speed_ratio=1.05, method="gut", max_steps=600))
    assert "circle/pp" not in gut.decision_counts()  # so the agent's choice made a difference


def test_observation_carries_the_games_payoffs():
    env = gymnasium.make(TEAM_ENV_ID, n_pursuers=3, speed_ratio=1.05)
    obs, info = env.reset(seed=2)
    names = env.unwrapped.feature_names
    env.step(info["gut_action"])
    decision = env.unwrapped.result().decisions[0].decision
    root = next(lev for lev in decision.equilibria if lev.node == "formation")
    cost1 = [
        obs[names.index(f"cost1/{f}/{a}")]
        for f in ("circle", "semicircle")
        for a in ("infiltrate", "escape")
    ]
    np.testing.assert_allclose(cost1, -root.payoff.ravel() / DIAGONAL, rtol=1e-6)
    semi = next(lev for lev in decision.equilibria if lev.node == "tactic|semicircle")
    cost2 = [
        obs[names.index(f"cost2/semicircle/{t}/{b}")]
        for t in ("pp", "cb")
        for b in ("change_direction", "change_speed")
    ]
    np.testing.assert_allclose(cost2, -semi.payoff.ravel() / DIAGONAL, rtol=1e-6)
    assert obs[names.index("time")] == 0.0 and obs[names.index("path/0")] == 0.0
    assert obs[names.index("pursuer_speed")] == pytest.approx(1.05 * 0.12 / 0.2)


def test_team_paths_follow_the_decision_s_marginals():
    tree = build_pursuit_gut()
    paths = team_paths(tree)
    assert paths == (
        ("circle", "pp"),
        ("circle", "cb"),
        ("semicircle", "pp"),
        ("semicircle", "cb"),
    )
    env = gymnasium.make(TEAM_ENV_ID)
    env.reset(seed=0)
    env.step(0)
    assert tuple(env.unwrapped.result().decisions[0].decision.team_marginals) == paths


def test_truncation_rewards_the_step_limit_s_time():
    env = gymnasium.make(TEAM_ENV_ID, n_pursuers=5, speed_ratio=0.8, max_steps=70)
    total, captured, result = _replay(env, gut_policy)
    assert not captured and result.steps == 70
    assert total == pytest.approx(-70 * 0.033, abs=1e-9)


def test_rgb_array_render_and_bad_arguments():
    env = gymnasium.make(TEAM_ENV_ID, render_mode="rgb_array")
    env.reset(seed=0)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3
    env.close()
    with pytest.raises(ValueError, match=r"config\.method"):
        GUTTeamEnv(method="cb")
    with pytest.raises(ValueError, match="n_pursuers"):
        GUTTeamEnv(n_pursuers=2)  # the paper's poses need 1, 3 or 5
    team = GUTTeamEnv()
    team.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        team.step(7)
