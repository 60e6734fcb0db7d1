import dataclasses

import numpy as np
import pytest

from gutopt import constants
from gutopt.control import PursuitCommand
from gutopt.episode import EpisodeConfig, PursuitEpisode, run_episode
from gutopt.pursuit import pure_pursuit
from gutopt.scenarios import Scenario
from safety import projection_points


def comparable(result):
    row = result.summary()
    row.pop("wall_time")
    return row


def test_one_pursuer_pp_at_ratio_1_5_captures_from_the_paper_poses():
    result = run_episode(EpisodeConfig(n_pursuers=1, speed_ratio=1.5, method="pp", seed=0))
    assert result.captured
    assert result.capture_time == pytest.approx(result.steps * constants.DT)
    assert result.final_distances[0] <= 0.3
    # lower bound: the initial distance closed at the relative top speed
    start = np.hypot(1.333 + 1.4, 0.830 + 0.8) - 0.3
    assert result.capture_time >= start / (1.5 * 0.12 + 0.12)


@pytest.mark.parametrize("n", [3, 5])
@pytest.mark.parametrize("method", ["gut", "cb", "pp", "voronoi", "gut-maximin-pure"])
def test_seeded_episodes_are_safe_and_respect_every_limit(n, method):
    cfg = EpisodeConfig(
        n_pursuers=n, method=method, speed_ratio=1.05, max_steps=900, seed=3, record_trajectory=True
    )
    result = run_episode(cfg)
    assert result.collisions == 0
    assert result.boundary_violations == 0
    assert result.actuator_violations == 0
    assert result.min_pair_distance >= constants.ROBOT_DIAMETER
    traj = result.trajectory
    assert traj.shape == (result.steps + 1, 3, n + 1)
    speeds = np.hypot(*np.diff(traj[:, :2, :], axis=0).transpose(1, 0, 2)) / constants.DT
    assert speeds[:, :n].max() <= cfg.pursuer_speed + 1e-9
    assert speeds[:, n].max() <= cfg.evader_speed + 1e-9
    if method.startswith("gut"):
        # A decision at t = 0 and then at the first step at least one decision period later,
        # up to the last step (the state of step k is at time k * DT).
        times = np.array([d.time for d in result.decisions])
        period, last = cfg.decision_period, (result.steps - 1) * constants.DT
        assert times[0] == 0.0
        assert np.all(np.diff(times) >= period - 1e-9)
        assert np.all(np.diff(times) < period + constants.DT)
        assert last - constants.DT < times[-1] + period
    else:
        assert result.decisions == ()


def test_same_seed_same_numbers_and_seeds_matter():
    cfg = EpisodeConfig(n_pursuers=3, method="gut", max_steps=300, seed=11, record_trajectory=True)
    a, b = run_episode(cfg), run_episode(cfg)
    assert comparable(a) == comparable(b)
    assert np.array_equal(a.trajectory, b.trajectory) and a.evader_modes == b.evader_modes
    # Another seed draws another evader: other mode switches, and an evader path that parts
    # from the first by more than a robot's diameter (its top speed is 0.12 m/s).
    c = run_episode(dataclasses.replace(cfg, seed=12))
    assert c.evader_modes != a.evader_modes
    apart = np.hypot(*(c.trajectory[:, :2, 3] - a.trajectory[:, :2, 3]).T)
    assert apart.max() > constants.ROBOT_DIAMETER


def test_capture_rules_all_and_sum():
    evader = np.array([0.0, 0.0, 0.0])
    angles = np.array([0.0, 2.1, 4.2])
    pursuers = np.vstack((0.25 * np.cos(angles), 0.25 * np.sin(angles), angles + np.pi))
    scenario = Scenario(pursuers, evader)
    cfg = EpisodeConfig(n_pursuers=3, method="pp", max_steps=5)
    assert PursuitEpisode(cfg, scenario=scenario).done  # every distance 0.25 <= 0.3
    summed = dataclasses.replace(cfg, capture_rule="sum")
    assert not PursuitEpisode(summed, scenario=scenario).done  # 0.75 > 0.3
    wide = dataclasses.replace(summed, capture_distance=0.76)
    result = run_episode(wide, scenario=scenario)
    assert result.captured and result.capture_time == 0.0 and result.steps == 0


def test_capture_rule_mean_tests_the_average_distance():
    # distances 0.2, 0.3, 0.5: mean 1/3 m; the farthest pursuer is still 0.5 m away
    evader = np.array([0.0, 0.0, 0.0])
    radii, angles = np.array([0.2, 0.3, 0.5]), np.array([0.0, 2.1, 4.2])
    pursuers = np.vstack((radii * np.cos(angles), radii * np.sin(angles), angles + np.pi))
    scenario = Scenario(pursuers, evader)
    cfg = EpisodeConfig(n_pursuers=3, method="pp", max_steps=5, capture_rule="mean")
    assert not PursuitEpisode(
        dataclasses.replace(cfg, capture_distance=0.33), scenario=scenario
    ).done
    assert PursuitEpisode(dataclasses.replace(cfg, capture_distance=0.334), scenario=scenario).done
    assert not PursuitEpisode(
        dataclasses.replace(cfg, capture_rule="all", capture_distance=0.334), scenario=scenario
    ).done


def test_one_pursuer_voronoi_is_pure_pursuit():
    cfg = EpisodeConfig(n_pursuers=1, speed_ratio=1.05, method="pp", max_steps=400, seed=5)
    pp = comparable(run_episode(cfg))
    voronoi = comparable(run_episode(dataclasses.replace(cfg, method="voronoi")))
    assert pp.pop("method") == "pp" and voronoi.pop("method") == "voronoi"
    assert voronoi == pp


def test_the_authors_scenario_evader_stays_in_the_arena_at_its_speed():
    cfg = EpisodeConfig(
        n_pursuers=3,
        method="voronoi",
        evader="authors-waypoint",
        evader_speed=0.1,
        capture_rule="mean",
        capture_distance=0.33,
        max_steps=600,
        seed=2,
        record_trajectory=True,
    )
    result = run_episode(cfg)
    assert result.boundary_violations == 0 and result.collisions == 0
    speeds = np.hypot(*np.diff(result.trajectory[:, :2, 3], axis=0).T) / constants.DT
    assert speeds.max() <= 0.1 + 1e-9
    assert result.evader_modes[0][1].approach == "random_waypoint"


class StandStill:
    """References at the proportional law's own projection points: nothing to track."""

    name = "still"
    decisions = failures = ()

    def reset(self):
        pass

    def command(self, state):
        p = projection_points(state.pursuers, 0.05)
        return PursuitCommand(tactic=pure_pursuit(p, p, np.zeros_like(p), 0.1))


def test_custom_controller_and_proportional_ablation():
    cfg = EpisodeConfig(n_pursuers=3, method="pp", max_steps=120, tracking="proportional")
    result = run_episode(cfg, controller=StandStill())
    assert not result.captured and result.steps == 120
    assert max(e.path_length for e in result.pursuer_energy) < 0.02  # only barrier nudges
    moving = run_episode(cfg)
    assert moving.mean_path_length > 0.3 * 120 * constants.DT * cfg.pursuer_speed
    with pytest.raises(ValueError, match="n_pursuers = 3 pursuers, got one of 1"):
        PursuitEpisode(cfg, scenario=Scenario(np.zeros((3, 1)), np.array([1.0, 0.0, 0.0])))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "greedy"}, "method"),
        ({"speed_ratio": 0.0}, "speed_ratio"),
        ({"speed_ratio": 2.0}, "must be at most the robots' 0.2 m/s, got 2.0 x 0.12 m/s"),
        ({"n_pursuers": 4}, "initial poses"),
        ({"n_pursuers": 0}, "n_pursuers"),
        ({"capture_distance": float("nan")}, "capture_distance"),
        ({"capture_distance": 0.0}, "capture_distance"),
        ({"capture_distance": 3.8}, "capture_distance must be at most the arena's diagonal"),
        ({"capture_rule": "median"}, "capture_rule"),
        ({"method": "voronoi-greedy"}, "method"),
        ({"evader": "teleport"}, "evader"),
        ({"tracking": "pid"}, "tracking"),
        ({"max_steps": 2.5}, "integer"),
        ({"decision_period": 0.01}, "decision_period"),
    ],
)
def test_bad_configs_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EpisodeConfig(**kwargs)
